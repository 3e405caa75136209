"""What happened physically in a run of a model with limits: relief, stops, cavitation, the drive's capability.

Read from the trajectory's outputs and the model's parameters by name: the
relief valves (``p_relief``, outputs ``p1`` and ``p2``), the end stops
(``stroke``, ``w_contact``, output ``x``), the charge pressure (``p_charge``), and, for a
constant load, the largest load the drive holds still
(:func:`~ehspcs_sym.analysis.capability.capability`).  Each statement is one
plain sentence; a model without these parts gets none.
"""

from __future__ import annotations

import numpy as np

from ehspcs_sym.equations import SymbolicSystem


def machine_events(system: SymbolicSystem, trajectory, u_max: float, capable=None) -> list[str]:
    """Plain statements of what the machine did: valves, stops, and whether the drive can hold the load
    (``capable(system, u_max, position)`` gives the :func:`~ehspcs_sym.analysis.capability.capability` held at the
    run's last commanded position to compare the load with, None where there is none, as
    :meth:`~ehspcs_sym.simulate.run.Plant.capability` does; None: computed here).  The load is the input ``F``
    of either sign, whichever way its bond points: it is compared with the hold that pushes against it
    (:meth:`~ehspcs_sym.analysis.capability.Capability.load_limit`), at ``+u_max`` or ``-u_max``."""
    values = system.graph.parameter_values
    names = trajectory.output_names
    t, duration = trajectory.t, trajectory.t[-1] - trajectory.t[0]
    notes = []
    if {"p1", "p2"} <= set(names) and "p_relief" in values:
        difference = np.abs(trajectory.output("p1") - trajectory.output("p2"))
        open_time = float(np.count_nonzero(difference > values["p_relief"]) * trajectory.scenario.h)
        if open_time > 0:
            notes.append(f"relief valve open {open_time:.3g} s of {duration:.3g} s")
        else:
            notes.append(f"relief valve never opened (largest chamber pressure difference {difference.max() / 1e6:.3g} MPa, "
                         f"setting {values['p_relief'] / 1e6:.3g} MPa)")
    if "x" in names and "stroke" in values:
        notes += stop_contacts(t, trajectory.output("x"), values["stroke"] / 2, values.get("w_contact", 0.0))
    if {"p1", "p2"} <= set(names) and "p_charge" in values:
        lowest = min(trajectory.output("p1").min(), trajectory.output("p2").min())
        if lowest < 0:
            notes.append(f"a chamber fell to {lowest / 1e6:.3g} MPa (gauge) despite the check valves")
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
            notes.append(f"the drive cannot hold {shown}; at {limits} it holds a load F of at most {limit}"
                         + (f" ({'; '.join(said)})" if said else ""))
    return notes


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
