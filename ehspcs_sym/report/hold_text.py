"""What the report says about a holding run: whether it held, what happened where it did not, and which digits count.

A hold row of the report is a mean over part of a closed-loop run; the run's
own warnings (:func:`~ehspcs_sym.simulate.run.simulate`: the health notes, the
physics estimate and the machine events) say whether it held.  A run did not
hold where one of them says so: the drive cannot hold the load (pushed back,
or at most some load), the piston is on an end stop, the position has not
settled, or it cycles or grows (a limit cycle, unstable: said in place of
not settled).  The row then says what happened, in the run's own words, shortened.

A still piston's cylinder power is a mean of ``F v`` with ``v`` at rounding:
a mean power smaller than what the run's energy balance resolves is printed
as 0 with that bound (:func:`power_cell`).
"""

from __future__ import annotations

import re

from ehspcs_sym.analysis.energy import EnergyReport
from ehspcs_sym.analysis.stage_text import percent

WINDOW_S = 1.0
"""The length of the window Table 2's means are taken over (1-2 s of each 2 s run)."""

_STOP = re.compile(r"piston at the (\w+) stop(?: \(\w+\))? after (\S+ ms) \(on it (\d+%) of the run")
_PUSHED = re.compile(r"the load (pushes|pulls) the (?:piston|shaft) (back|forward) at (\S+ \S+/s)")
_AT_MOST = re.compile(r"holds (a load F of at most .+)$")


def hold_outcome(warnings: tuple[str, ...], final_error_m: float | None) -> str | None:
    """What a hold run did where it did not hold, from its ``warnings`` and final position error; None where it held.

    >>> hold_outcome(("piston at the retracted stop after 14.9 ms (on it 99% of the run, deepest 0.177 mm in)",
    ...               "the drive cannot hold 70 kN; at 380 V it holds a load F of at most 571 N (rod force 1.17 kN; "
    ...               "speed limit binds)"), 0.05)
    'on the retracted end stop from 14.9 ms (99% of the run), 50 mm from the command; holds a load F of at most 571 N (rod force 1.17 kN; speed limit binds)'
    """
    parts = []
    for warning in warnings:
        if stop := _STOP.match(warning):
            parts.append(f"on the {stop[1]} end stop from {stop[2]} ({stop[3]} of the run)")
        elif pushed := _PUSHED.search(warning):
            parts.append(f"{'pushed' if pushed[1] == 'pushes' else 'pulled'} {pushed[2]} at {pushed[3]}")
        elif warning.startswith(("a limit cycle", "unstable")):  # the health names these instead of "not settled"
            parts.append("in a limit cycle" if warning.startswith("a limit cycle") else "unstable")
    failed = any(w.startswith(("the drive cannot hold", "not settled", "piston at the ", "a limit cycle", "unstable"))
                 for w in warnings)
    if not failed:
        return None
    if final_error_m is not None:
        parts.append(f"{distance(abs(final_error_m))} from the command")
    text = ", ".join(parts) if parts else "not settled"
    most = [m[1] for w in warnings if w.startswith("the drive cannot hold") and (m := _AT_MOST.search(w))]
    return text + (f"; holds {most[0]}" if most else "")


def distance(metres: float) -> str:
    """A distance as a reader reads it: ``50 mm``, ``327 m``, ``3.2 um``."""
    if metres >= 1:
        return f"{metres:.3g} m"
    if metres >= 1e-3:
        return f"{1e3 * metres:.3g} mm"
    return f"{1e6 * metres:.3g} um"


def resolution_W(energy: EnergyReport | None) -> float | None:
    """The smallest mean power over the window that the run resolves: its energy-balance residual
    ``|r| E_in`` spread over :data:`WINDOW_S` (None for a row that is no run)."""
    if energy is None:
        return None
    return abs(energy.balance_residual * energy.energy_in_J) / WINDOW_S


def power_cell(power: float, resolution: float | None) -> str:
    """A mean power, or ``0 W (< bound)`` where it is smaller than the run resolves (rounding, not work)."""
    if resolution is not None and abs(power) < resolution:
        return f"0 W (< {resolution:.2g})"
    return f"{power:.4g} W"


def efficiency_cell(delivered: float, supplied: float, resolution: float | None) -> str:
    """The efficiency ``delivered / supplied`` in percent, 0 where the delivered power is below what the run resolves."""
    if not supplied:
        return "nan %"
    if resolution is not None and abs(delivered) < resolution:
        return "0 %"
    return percent(100 * delivered / supplied, 4)
