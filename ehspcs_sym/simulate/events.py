"""What happened physically in a run of a model with limits: relief, stops, cavitation, the drive's capability.

Read from the model's structure (:mod:`~ehspcs_sym.simulate.machine_parts`): its ``relief_valve``,
``end_stop`` and ``check_valve`` instances, each on its own bonds and states with its own parameters (a
parameter or output of some name decides nothing), and, for a constant load, the largest load the drive holds
still (:func:`~ehspcs_sym.analysis.capability.capability`).  Each statement is one plain sentence; a model
without these parts gets none.
"""

from __future__ import annotations

import numpy as np

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.simulate.machine_parts import MachineParts, machine_parts


def machine_events(system: SymbolicSystem, trajectory, u_max: float, capable=None,
                   parts: MachineParts | None = None) -> list[str]:
    """Plain statements of what the machine did: valves, stops, and whether the drive can hold the load
    (``capable(system, u_max, position)`` gives the :func:`~ehspcs_sym.analysis.capability.capability` held at the
    run's last commanded position to compare the load with, None where there is none, as
    :meth:`~ehspcs_sym.simulate.run.Plant.capability` does; None: computed here; ``parts``: the model's
    :func:`~ehspcs_sym.simulate.machine_parts.machine_parts`, found here when None).  The load is the input ``F``
    of either sign, whichever way its bond points: it is compared with the hold that pushes against it
    (:meth:`~ehspcs_sym.analysis.capability.Capability.load_limit`), at ``+u_max`` or ``-u_max``."""
    parts = parts or machine_parts(system)
    notes = relief_events(system, trajectory, parts) + stop_events(system, trajectory, parts)
    notes += check_events(system, trajectory, parts)
    load = trajectory.scenario.load
    if load and "F" in system.inputs:
        held = float(trajectory.x_ref[-1])  # the position the run holds (a spring to ground takes its share there)
        result = capable(system, u_max, held) if capable else _capability(system, u_max, held)
        beyond = result.load_limit(load) if result is not None else None
        if beyond is not None:  # the load (input F, of either sign) exceeds the hold that pushes against it
            most, hold = beyond
            volts = u_max if hold is result.hold else -u_max
            limits = ", ".join([f"{volts:g} V", *([f"{result.i_max:g} A"] if result.i_max else []),
                                *([f"{result.omega_max:g} rad/s"] if result.omega_max else [])])
            units = result.units
            shown, limit = _apart(load, most, units.load)
            rod = force_text(hold.rod_force_N, 3, units.load)
            said = [*([f"{units.force_words} {rod}"] if rod != force_text(most, 3, units.load) else []),  # the rod carries more than F
                    *([f"{hold.binding} limit binds"] if result.i_max or result.omega_max else [])]
            said += [f"{', '.join(result.held_inputs)} held at 0"] if result.held_inputs else []  # as capability's holds
            bound = f"of at most {limit}" if most >= 0 else f"down to {limit}"  # a pulling load: at most in magnitude
            notes.append(f"the drive cannot hold {shown}; at {limits} it holds a load F {bound}"
                         + (f" ({'; '.join(said)})" if said else ""))
    return notes


def relief_events(system: SymbolicSystem, trajectory, parts: MachineParts) -> list[str]:
    """Whether the relief valves opened (``dp > p_set`` across any of them) and for how long, in one statement;
    one that never opened is said with its largest ``dp`` and its setting."""
    values, duration = system.graph.parameter_values, trajectory.t[-1] - trajectory.t[0]
    measured = [(part, part.instance.value("p_set", values), parts.efforts(system, trajectory, part.bond))
                for part in parts.reliefs]
    measured = [m for m in measured if m[2] is not None]
    if not measured:
        return []
    opened = np.zeros(len(trajectory.t), dtype=bool)
    for _, setting, dp in measured:
        opened |= dp > setting
    if opened.any():
        return [f"relief valve open {float(np.count_nonzero(opened) * trajectory.scenario.h):.3g} s of {duration:.3g} s"]
    largest = max(float(dp.max()) for *_, dp in measured)
    settings = sorted({setting for _, setting, _ in measured})
    where = "chamber pressure difference" if all(part.chambers for part, *_ in measured) else \
        "pressure difference across a relief valve"
    return [f"relief valve never opened (largest {where} {largest / 1e6:.3g} MPa, "
            f"setting {' / '.join(f'{p / 1e6:.3g}' for p in settings)} MPa)"]


def stop_events(system: SymbolicSystem, trajectory, parts: MachineParts) -> list[str]:
    """Each end stop's contacts (:func:`stop_contacts`, on the stop's own rod position), and a command beyond
    its stroke (:func:`command_beyond`)."""
    values, notes = system.graph.parameter_values, []
    for part in parts.stops:
        if part.state is None:
            continue
        position = trajectory.states[:, trajectory.state_names.index(part.state)]
        half, width = part.instance.value("stroke", values) / 2, part.instance.value("w", values)
        said = stop_contacts(trajectory.t, position, half, width)
        beyond = command_beyond(trajectory, position, half)
        label = f" ({part.instance.name})" if len(parts.stops) > 1 else ""
        notes += [note.replace(" stop after", f" stop{label} after", 1) for note in said]
        notes += [note.replace("the stroke", f"the stroke{label}", 1) for note in beyond]
    return notes


def command_beyond(trajectory, position: np.ndarray, half: float) -> list[str]:
    """A statement when the commanded position lies outside the stops at ``+-half``, or none.

    The command is of the output ``x``; the stop's own ``position`` is compared with it when the two differ by a
    constant over the run (the same velocity integrated from another origin): the command is moved by that
    constant.  Otherwise the two positions are not the same coordinate and nothing is said.
    """
    if "x" not in trajectory.output_names:
        return []
    offset = position - trajectory.output("x")
    scale = max(float(np.abs(position).max()), half)
    if float(np.ptp(offset)) > 1e-9 * scale:
        return []
    command = trajectory.x_ref + float(offset[0])
    far = float(command[np.argmax(np.abs(command))])
    if abs(far) <= half:
        return []
    side, stop = ("extended", half) if far > 0 else ("retracted", -half)
    return [f"the commanded position {1e3 * (far - offset[0]):.4g} mm lies beyond the {side} stop at {1e3 * (stop - offset[0]):.4g} mm "
            f"(the stroke is {2e3 * half:.4g} mm): the piston cannot reach it"]


def check_events(system: SymbolicSystem, trajectory, parts: MachineParts) -> list[str]:
    """A node the check valves protect that still fell below 0 (gauge), or none."""
    lows = [(part, parts.efforts(system, trajectory, part.bond)) for part in parts.checks]
    lows = [(part, float(p.min())) for part, p in lows if p is not None]
    if not lows:
        return []
    part, lowest = min(lows, key=lambda item: item[1])
    if lowest >= 0:
        return []
    where = "a chamber" if part.chambers else f"the node check valve {part.instance.name} protects"
    return [f"{where} fell to {lowest / 1e6:.3g} MPa (gauge) despite the check valves"]


def stop_contacts(t: np.ndarray, x: np.ndarray, half: float, width: float) -> list[str]:
    """When and how long the piston is on each end stop, and how deep, by the stops' smooth contact law.

    Parameters
    ----------
    t, x
        Sample times (s) and rod positions (m, 0 at mid-stroke).
    half
        Half the stroke (m): the stops sit at ``+-half``.
    width
        The contact law's transition width ``w`` (m; 0 for a sharp stop).

    Returns
    -------
    list of str
        One statement per stop the piston reached.

    Notes
    -----
    The law (:mod:`ehspcs_sym.components.end_stop`) rounds the contact over the
    penetration ``|z| ~ w``: a stop carries ``k ramp(z) switch(z)``, which is
    already ``0.03 k w`` at ``z = -w`` (3 kN for the rig's 1e10 N/m and 10 um)
    and what holds a load still sits a few um *short* of ``z = 0``.  So the
    piston is on a stop where ``z > -w`` (where the law's switch exceeds
    ``(1 - 1/sqrt 2)/2 = 0.15``); the first contact, the share of the run and
    the depth (the largest ``z`` on it, negative when the piston never passes
    the nominal stop) all follow that one rule.
    """
    notes = []
    for side, z in (("retracted", -x - half), ("extended", x - half)):
        touching = z > -width if width > 0 else z >= 0
        if touching.any():
            first, deepest = int(np.argmax(touching)), float(z[touching].max())
            depth = f"deepest {1e3 * deepest:.3g} mm in" if deepest >= 0 else f"at most {-1e3 * deepest:.3g} mm short of it"
            rule = f"; on it: within the contact law's {1e3 * width:.3g} mm of the stop" if width > 0 else ""
            notes.append(f"piston at the {side} stop after {1e3 * (t[first] - t[0]):.3g} ms "
                         f"(on it {100 * touching.mean():.0f}% of the run, {depth}{rule})")
    return notes


def _capability(system: SymbolicSystem, u_max: float, position: float = 0.0):
    """The capability's holds at ``position`` (no envelope: the warning compares the holds), or None where the model
    has no steady state at a drive limit."""
    from ehspcs_sym.analysis.capability import CapabilityError, capability

    try:
        return capability(system, u_max, position=position, trace=False)
    except CapabilityError:
        return None


def _apart(load: float, most: float, unit: str = "N") -> tuple[str, str]:
    """The load (4 digits) and the most held (3), with more digits where rounding would show the load no larger
    than the most held ("cannot hold 14.89 kN; it holds a load F of at most 14.9 kN" for a limit of 14883.4 N);
    ``unit``: the load's (:func:`force_text`)."""
    def newtons(text: str) -> float:
        number, unit = text.split()
        return abs(float(number)) * (1e3 if unit == "kN" else 1.0)

    for extra in range(8):
        shown, limit = force_text(load, 4 + extra, unit), force_text(most, 3 + extra, unit)
        if newtons(shown) > newtons(limit):
            return shown, limit
    return shown, limit


def force_text(newtons: float, digits: int = 4, unit: str = "N") -> str:
    """A load as the warnings say it, with its sign: ``-70 kN``, ``500 N``; in another ``unit`` (a torque's
    ``N*m``) as it is: ``200 N*m``."""
    if unit != "N":
        return f"{newtons:.{digits}g} {unit}"
    return f"{newtons / 1e3:.{digits}g} kN" if abs(newtons) >= 1e3 else f"{newtons:.{digits}g} N"
