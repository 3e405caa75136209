"""The force-speed envelope of ``capability --plot``, with the paper's working points marked.

It draws what it is handed (a :class:`~ehspcs_sym.analysis.capability.Capability`)
and computes nothing.  The paper's points -- the three holds of Table 2 at the
speed its cylinder column implies (F x 7.0e-5 m/s, FACTS) -- are marked only
when the model is the paper's or built on it.
"""

from __future__ import annotations

from pathlib import Path

from ehspcs_sym.analysis.capability import Capability
from ehspcs_sym.files import figure_png, write_file
from ehspcs_sym.paper_data import TABLE2


def plot_capability(result: Capability, target: Path, paper_points: bool = True) -> Path:
    """Write the envelope plot to ``target`` (through the one writer)."""
    write_file(target, capability_png(result, paper_points))
    return target


def capability_png(result: Capability, paper_points: bool = True) -> bytes:
    """The envelope as PNG bytes."""
    from ehspcs_sym.report.plots import new_figure

    figure = new_figure(7, 4.5, margins=(0.85, 0.2, 0.6, 0.4))
    axis = figure.subplots()
    forces = [abs(p.rod_force_N) for p in result.envelope]
    speeds = [p.speed_m_s for p in result.envelope]
    bound = f"U <= {result.u_max:g} V" + (f", i <= {result.i_max:g} A" if result.i_max else "") + (
        f", omega <= {result.omega_max:g} rad/s" if result.omega_max else "")  # a point where i binds is below u_max
    axis.plot(forces, speeds, "o-", label=f"steady envelope ({bound})")
    for binding, marker in (("current", "s"), ("speed", "^")):
        chosen = [(f, v) for f, v, p in zip(forces, speeds, result.envelope) if p.binding == binding]
        if chosen:
            axis.plot(*zip(*chosen), marker, color="C3", label=f"{binding} limit binds")
    unit = result.load_unit
    load = "" if f"{abs(result.hold.load_N):.4g}" == f"{result.max_hold_force_N:.4g}" else f", load F {result.hold.load_N:.4g} {unit}"
    axis.axvline(result.max_hold_force_N, color="C1", ls="--",
                 label=f"max hold: {result.units.force_words} {result.max_hold_force_N:.4g} {unit}{load} ({result.hold.binding} limit)")
    if paper_points:
        loads = sorted(TABLE2)
        axis.plot(loads, [7.0e-5] * len(loads), "kx", ms=9,
                  label="paper's holds (Table 2: 70/140/210 kN, 7e-5 m/s)")
        axis.set_xscale("log")
    axis.set_xlabel(f"{result.units.force_words} [{result.load_unit}]")
    axis.set_ylabel(f"steady {result.units.speed_words} [{result.speed_unit}]")
    held = f"; {', '.join(result.held_inputs)} held at 0" if result.held_inputs else ""  # the other inputs
    axis.set_title(f"capability: {result.model}, {bound}{held}")  # the rig's binding limit too
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(fontsize=8)
    return figure_png(figure)
