"""What the energy table says about its stages: their cells and the note under the table, at the run's resolution.

A stage's energy is a number the run resolves only down to what its own
energy balance resolves (:func:`resolved_energy_J`): a shaft of a motor
without friction, or the power into an inertia over a run that starts and
ends at rest, integrates to -2e-21 J against 2e-5 J supplied, rounding, not
energy that flowed back.  Such a stage prints as ``0 (< bound)`` (as the
report's hold tables print a mean power below the balance's resolution) and
takes no part in the note that says which shares are not efficiencies; that
note names the load as the cause only where the model has a load input and
the run's load is not 0.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from ehspcs_sym.analysis.energy import EnergyReport, StageEnergy

ROUNDING = 2.0**-52
"""A double's relative spacing at 1: the balance cannot resolve less than this of the magnitudes it sums."""


def share_number(value: float, digits: int = 3) -> str:
    """``value`` to ``digits`` significant digits as every share and percentage is printed (the energy tables, the
    report's Fig. 10 and hold tables, its sentences, the sensitivity table's efficiencies): ``0``, never ``-0``, for
    a negative zero (a stage that took nothing, over a first stage that took less than nothing) or a value that
    rounds to 0.  The JSON and CSV numbers are the values as computed."""
    text = f"{value:.{digits}g}"
    return "0" if float(text) == 0 else text


def percent(value: float, digits: int = 3) -> str:
    """A percentage ``value`` as the tables and sentences print it: ``5.44 %``, ``0 %`` (:func:`share_number`)."""
    return f"{share_number(value, digits)} %"


def resolved_energy_J(report: "EnergyReport") -> float:
    """The smallest energy ``report``'s run resolves: what its balance leaves over, ``|E_supplied - E_absorbed -
    E_R - dH|``, and never less than :data:`ROUNDING` times the sum of those terms' magnitudes (a balance that
    closes to the last bit still has its terms' rounding)."""
    terms = (report.energy_supplied_J, report.energy_absorbed_by_sources_J, report.energy_dissipated_J,
             report.stored_change_J)
    left = abs(terms[0] - terms[1] - terms[2] - terms[3])
    return max(left, ROUNDING * sum(abs(t) for t in terms))


def unresolved(stage: "StageEnergy", bound: float) -> bool:
    """Whether ``stage``'s energy is non-zero but smaller than the run resolves (``bound``, J)."""
    return stage.energy_J != 0 and abs(stage.energy_J) < bound


def stage_row(stage: "StageEnergy", bound: float) -> str:
    """The table row of ``stage``: mean power, energy and share, or ``0 (< bound)`` and 0 % where its energy is
    below what the run resolves (``bound``, J; the power's bound is it over the run's duration)."""
    if unresolved(stage, bound):
        duration = stage.energy_J / stage.mean_power_W
        return f"| {stage.name} | 0 (< {bound / duration:.2g}) | 0 (< {bound:.2g}) | 0 % |"
    share = percent(100 * stage.efficiency) if math.isfinite(stage.efficiency) else "-"
    return f"| {stage.name} | {stage.mean_power_W:.6g} | {stage.energy_J:.6g} | {share} |"


def share_note(report: "EnergyReport", load_acts: bool) -> list[str]:
    """A line under the stage table where its shares are not efficiencies: a stage that delivered negative
    energy beyond what the run resolves (the load drove it back: -140 % of the input), or a first stage that
    took none (no share at all).  ``load_acts``: the model has a load input and the run's load is not 0, so
    the load may be named as what drove the machine."""
    if not report.stages:
        return []
    first = report.stages[0]
    if first.energy_J <= 0:
        return ["", f"The first stage ({first.name}) took {first.energy_J:.3g} J: the shares are not efficiencies "
                    "(nothing, or less than nothing, entered it)."]
    bound = resolved_energy_J(report)
    backwards = [st.name for st in report.stages if st.energy_J < -bound]
    if not backwards:
        return []
    one = len(backwards) == 1
    cause = (f"power flowed back through {'that stage' if one else 'those stages'} (the load drove the machine)"
             if load_acts else f"{'its power was' if one else 'their powers were'} negative on balance over the run")
    return ["", f"Negative energy at {', '.join(backwards)}: {cause}, so "
                f"{'its share is not an efficiency' if one else 'their shares are not efficiencies'}."]
