"""The report's reproduction study as text: Fig. 10 and Table 2 for every reading, with what each hold run did.

Drawn from what it is handed (:class:`ReadingRuns`, made by :mod:`ehspcs_sym.report.report`): the stage shares
of each reading's step, its hold rows (means over t = 1-2 s, or a solved steady motion), what each run did
where it did not hold (:func:`~ehspcs_sym.report.hold_text.hold_outcome`), the best steady efficiency each
reading allows (:mod:`~ehspcs_sym.analysis.efficiency_bound`), and which of the paper's trends it reproduces.
"""

from __future__ import annotations

from dataclasses import dataclass

from ehspcs_sym.analysis.efficiency_bound import EfficiencyBound
from ehspcs_sym.analysis.energy import EnergyReport
from ehspcs_sym.analysis.stage_text import percent
from ehspcs_sym.paper_data import FIG10_RATIOS_PERCENT, TABLE2
from ehspcs_sym.report.hold_text import efficiency_cell, power_cell
from ehspcs_sym.report.readings import Reading

HOLD_LOADS = (70e3, 140e3, 210e3)
PAPER_HOLD = "the paper's holding (Sec. 5.3); simulated or measured: not said"
"""The paper's Table 2 rows in the study's "held?" column: Sec. 5.3 says only that Table 2 shows "the power values
and transfer efficiency" after "the simulation and experimental results" of Fig. 11, not which of them it lists."""
CHANNEL_FREE = 1e-9
"""R_g1 / R_g2 at which the best steady efficiency without the assumed high-pressure channel is evaluated (R_g1 = 0
divides by zero in eq. (15); the bound at 1e-9 is the limit's to 1e-9)."""
DELIVERING = 1e-3
"""A row counts for the paper's trends (the step's Fig. 10 shares and each hold of Table 2) only if every stage
delivers power and the cylinder at least 0.1 % of the electric input."""


@dataclass(frozen=True)
class ReadingRuns:
    """One reading of the paper's tables run through both working conditions."""

    reading: Reading
    step: EnergyReport
    holds: tuple[tuple[float, dict[str, float]], ...]  # (load, mean stage powers over 1-2 s [W], or a solved motion's)
    notes: tuple[str, ...] = ()  # how a moving reading's rows were found (solved, or the closed loop where the drive cannot)
    outcomes: tuple[str | None, ...] = ()  # per hold: what the run did where it did not hold (hold_outcome); None: held
    resolutions: tuple[float | None, ...] = ()  # per hold: the smallest mean power the run resolves [W]; None: solved
    bound: EfficiencyBound | None = None  # the best steady cylinder/electric efficiency (None: not computed)


def trends(runs: ReadingRuns) -> tuple[bool, bool, bool]:
    """(Fig. 10 shares fall along the chain; PMSM loss > pump loss > cylinder loss at every load; efficiency falls with load).

    A trend means nothing while the load drives the machine, or while the cylinder does no work (a still piston):
    the step and every hold count only with every stage positive and the cylinder delivering at least
    :data:`DELIVERING` of the electric input (the rig's step, its cylinder at 0.0154 %, falls along the chain but
    delivers nothing to speak of: no)."""
    shares = [s.efficiency for s in runs.step.stages]
    falling = all(a > b for a, b in zip(shares, shares[1:])) and shares[-1] >= DELIVERING * shares[0] > 0
    ordered, efficiency = True, []
    for _, p in runs.holds:
        delivering = all(p[n] > 0 for n in p) and p["cylinder_output"] >= DELIVERING * p["electric_input"]
        losses = (p["electric_input"] - p["pmsm_output"], p["pmsm_output"] - p["pump_output"], p["pump_output"] - p["cylinder_output"])
        ordered &= delivering and losses[0] > losses[1] > losses[2] > 0
        efficiency.append(p["cylinder_output"] / p["electric_input"] if delivering else float("nan"))
    return falling, ordered, all(a > b for a, b in zip(efficiency, efficiency[1:]))  # NaN compares False


def study_lines(all_runs: list[ReadingRuns], channel_free: EfficiencyBound | None = None) -> list[str]:
    """The reproduction study: every reading next to the paper, Fig. 10 and Table 2 with its efficiency column."""
    names = ["electric_input", "pmsm_output", "pump_output", "cylinder_output"]
    yes = {True: "yes", False: "no"}
    lines = [
        "## Reproduction study: the paper against each reading of its tables",
        "",
        "Each reading is a parameter-set file in `ehspcs_sym/data/readings/` with its rationale, applied to the",
        "built-in paper model; none is a default. The last column is the rig (`ehspcs_rig`), the paper's machine with",
        "relief and check valves, end stops, friction, the pole piece and drive limits. Fig. 10 (step, shares of the",
        "electric input), and the best cylinder/electric efficiency each reading allows at any steady motion:",
        "",
        "| reading | " + " | ".join(names) + " | best steady efficiency (any load, any voltage) |",
        "| --- " * (len(names) + 2) + "|",
        "| paper, Fig. 10 | " + " | ".join(percent(FIG10_RATIOS_PERCENT[n]) for n in names) + " | |",
        *(f"| {r.reading.label} | " + " | ".join(percent(100 * s.efficiency) for s in r.step.stages) + f" | {_bound_cell(r.bound)} |"
          for r in all_runs),
        "",
        *_bound_lines(all_runs, channel_free),
        "Table 2 (the holding scenario: mean stage powers over t = 1-2 s of each 2 s closed-loop run, and the efficiency",
        "cylinder/electric; a reading with a command speed gives the steady motion at that speed, solved, where the",
        "drive reaches it, else its closed-loop run, as listed under the table). The 1-2 s window leaves out the",
        "start but is no steady state of a run that is pushed back: such a run is still speeding up towards its steady",
        "push-back (solved for Table 1 as printed in the holding section below). The last column is what the run did:",
        "",
        "| reading | load | " + " | ".join(names) + " | efficiency | held? |",
        "| --- " * (len(names) + 4) + "|",
    ]
    for load in HOLD_LOADS:
        paper = TABLE2[load]
        lines.append(f"| paper, Table 2 | {load / 1e3:.0f} kN | " + " | ".join(f"{paper[n]} W" for n in names)
                     + f" | {paper['efficiency']} % | {PAPER_HOLD} |")
    for runs in all_runs:
        for (load, p), outcome, resolution in zip(runs.holds, runs.outcomes, runs.resolutions):
            held = "solved (steady motion)" if resolution is None else ("yes" if outcome is None else f"no: {outcome}")
            lines.append(f"| {runs.reading.label} | {load * runs.reading.load_scale:.6g} N | "
                         + " | ".join(power_cell(p[n], resolution) for n in names)
                         + f" | {efficiency_cell(p['cylinder_output'], p['electric_input'], resolution)} | {held} |")
    lines += [
        "",
        "Which of the paper's trends each reading reproduces:",
        "",
        "| reading | Fig. 10 shares fall along the chain | PMSM loss > pump loss > cylinder loss (Table 2) | efficiency falls with load |",
        "| --- | --- | --- | --- |",
        "| paper | yes | yes | yes |",
        *(f"| {r.reading.label} | " + " | ".join(yes[t] for t in trends(r)) + " |" for r in all_runs),
        "",
        *_study_footnote(all_runs),
        "",
        *(f"- **{r.reading.label}**: {r.reading.rationale}" + (f" Rows: {'; '.join(r.notes)}." if r.notes else "")
          for r in all_runs),
        "",
    ]
    return lines


def _study_footnote(all_runs: list[ReadingRuns]) -> list[str]:
    """What the rows that are no trend are: pushed back, on an end stop, or still; said for the cases the runs show."""
    outcomes = [o for r in all_runs for o in r.outcomes if o is not None]
    lines = [f"A trend counts only where every stage delivers power (positive powers, the cylinder at least "
             f"{100 * DELIVERING:g} % of the electric input), in the step's Fig. 10 shares as in every hold of Table 2."]
    if any("pushed back" in o for o in outcomes):
        lines.append("Where the drive cannot hold the load and nothing stops the piston, the load pushes it back and drives the "
                     "machine (negative powers and 'efficiencies').")
    if any("end stop" in o for o in outcomes):
        stopped = sorted({r.reading.label for r in all_runs for o in r.outcomes if o is not None and "end stop" in o})
        lines.append(f"Where the load drives the piston onto an end stop (the rows of {', '.join(stopped)}), the stop carries the load: "
                     "the piston is still, far from its command, and the drive, saturated against its limits, pumps its "
                     "power into leakage, the same watts whatever the load. Such a row is no hold, though its cylinder "
                     "column is 0.")
    lines += [
        "Where the run holds, the piston is still and does no work: its cylinder column is 0 within rounding. A mean "
        "power smaller than the run's energy balance resolves (its residual |r| E_in spread over the 1 s window) is "
        "printed as 0 W with that bound.",
        "Table 2's cylinder column is exactly F x 7.0e-5 m/s: a slowly moving piston, which no still hold gives.",
    ]
    return lines


def _bound_cell(bound: EfficiencyBound | None) -> str:
    return percent(100 * bound.efficiency) if bound is not None else "not computed (not a linear model)"


def _bound_lines(all_runs: list[ReadingRuns], channel_free: EfficiencyBound | None) -> list[str]:
    """How the best steady efficiency is found, and what it says about Fig. 10 (``channel_free``: the first reading's
    bound without the assumed high-pressure channel resistance, R_g1 -> 0)."""
    first = next((r for r in all_runs if r.bound is not None), None)
    if first is None:
        return []
    b, paper = first.bound, FIG10_RATIOS_PERCENT["cylinder_output"]
    above = [(r.reading.label, 100 * r.bound.efficiency) for r in all_runs if r.bound is not None and 100 * r.bound.efficiency > paper]
    return [
        "The best steady efficiency is the largest cylinder_output / electric_input over every steady motion (every",
        "derivative 0 but the position's, any load F and any voltage U): the steady state is linear in (F, v) and each",
        "stage power a quadratic form of it, so the ratio depends on v/F alone and its maximum is the largest root of",
        "det(M_out - eta M_in) = 0, from four steady solves (`ehspcs_sym/analysis/efficiency_bound.py`). For",
        f"{first.reading.label} it is {percent(100 * b.efficiency)}, at v/F = {b.speed_per_newton:.3g} m/s per N and",
        f"U/F = {b.voltage_per_newton:.3g} V per N (e.g. {1 / b.voltage_per_newton * 100:.3g} N at "
        f"{b.speed_per_newton / b.voltage_per_newton * 100:.3g} m/s and 100 V)"
        + (f"; {percent(100 * channel_free.efficiency)} with R_g1 -> 0 (the assumed channel resistance left out, evaluated at "
           f"R_g1 = {CHANNEL_FREE:g} R_g2)" if channel_free is not None else "")
        + f". {'Both are' if channel_free is not None else 'It is'} below Fig. 10's {percent(paper)}: no steady motion of "
        f"{first.reading.label} delivers the share of the input that the paper reports"
        + (f"; the bound is above it for {' / '.join(f'{label} ({percent(value)})' for label, value in above)}." if above else ".")
        + " The rig is nonlinear (valves, stops): not computed.",
        "",
    ]


def steady_holds_lines(stage_names: list[str], pushed: list, u_max: float) -> list[str]:
    """The steady states the voltage-limited holds head to, where the model has them; neither window is one."""
    if not any(pushed):
        return ["Neither window is a steady state; the model's steady motion under these loads is not solved here.", ""]
    return [
        f"Neither window is a steady state: at {u_max:g} V the drive cannot hold these loads, and each run is still moving",
        f"towards the steady push-back below (every derivative 0 but the position's, U = {u_max:g} V, solved from the",
        "model's steady equations: `steady_at_voltage` in `ehspcs_sym/analysis/capability.py`). Its powers are the",
        "steady state's; the means over either window are those of a piston still speeding up:",
        "",
        "| load | steady speed | " + " | ".join(stage_names) + " |",
        "| --- " * (len(stage_names) + 2) + "|",
        *(f"| {load / 1e3:.0f} kN | {p[0]:.4g} m/s | " + " | ".join(f"{p[1][n]:.4g} W" for n in stage_names) + " |"
          for load, p in zip(HOLD_LOADS, pushed) if p is not None),
        "",
    ]


