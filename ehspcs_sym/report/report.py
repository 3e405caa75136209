"""``ehspcs-gen report``: the paper's working conditions, side by side with its figures.

Runs the step scenario and the holding scenario at 70, 140 and 210 kN on the
built-in model, writes the plots (Fig. 8, 9, 10 analogues) and a Markdown
report comparing the stage energies with the paper's Fig. 10 and Table 2,
explains why Table 1 and Table 2 do not fit together, and fits the leakage
and friction parameters to Table 2 as a separate, labelled parameter set.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ehspcs_sym.analysis.energy import (EnergyReport, EnergyTerms, analyse, energy_terms, markdown, power_samples,
                                       stage_power_rows)
from ehspcs_sym.analysis.fit import FitResult, fit_table2
from ehspcs_sym.paper_data import FIG10_RATIOS_PERCENT, TABLE2
from ehspcs_sym.laws import check_laws
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.files import write_tree
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.report.fit_section import fitted_section
from ehspcs_sym.report.model_report import model_report_sections
from ehspcs_sym.report import parallel
from ehspcs_sym.report.figures import prepared_painter
from ehspcs_sym.report.parallel import Beside, Drawer
from ehspcs_sym.report.plots import energy_plot, fig8_signals, panels_plot
from ehspcs_sym.report.readings import Reading, readings
from ehspcs_sym.codegen.build import structure_digest
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.simulate.run import Plant, SimulateOptions, Trajectory, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS

HOLD_LOADS = (70e3, 140e3, 210e3)
DELIVERING = 1e-3
"""A hold counts for the paper's trends only if the cylinder delivers at least 0.1 % of the electric input."""


@dataclass(frozen=True)
class Run:
    label: str
    trajectory: Trajectory
    energy: EnergyReport


class _Runs:
    """The runs of one report: each model derived once (other values are run-time data, checked as ``--set``
    is), each (values, scenario) simulated, analysed and sampled once, and one compiled plant and one set of
    energy terms per model structure."""

    def __init__(self):
        self._systems: dict = {}
        self._digests: dict[int, str] = {}  # id of a system held in _systems -> its structure digest
        self._structures: dict = {}
        self._runs: dict = {}
        self._samples: dict = {}

    def system(self, overrides: dict[str, float] | None = None, model: str | None = None):
        key = (model, tuple(sorted((overrides or {}).items())))
        if key not in self._systems:
            if key[1]:  # the model's derivation with other values: nothing is re-derived, the laws are checked
                system = with_parameter_values(self.system(None, model), dict(key[1]))
                check_laws(system)
            else:
                system = compile_model(model)
            self._systems[key] = system
            self._digests[id(system)] = structure_digest(system.graph)
        return self._systems[key]

    def _digest(self, system) -> str:
        known = self._digests.get(id(system))
        return known if known is not None else structure_digest(system.graph)

    def shared(self, system) -> tuple[Plant, EnergyTerms]:
        structure = self._digest(system)
        if structure not in self._structures:
            self._structures[structure] = (prepare_plant(system), energy_terms(system))
        return self._structures[structure]

    def _key(self, system, scenario) -> tuple:
        return self._digest(system), tuple(sorted(system.graph.parameter_values.items())), scenario

    def run(self, system, scenario) -> tuple[Trajectory, EnergyReport]:
        key = self._key(system, scenario)
        if key not in self._runs:
            plant, terms = self.shared(system)
            trajectory = simulate(system, scenario, SimulateOptions(), plant)
            self._runs[key] = (trajectory, analyse(system, trajectory, plant.numeric(system), terms, plant.library))
        return self._runs[key]

    def samples(self, system, scenario) -> dict[str, np.ndarray]:
        """:func:`~ehspcs_sym.analysis.energy.power_samples` of the run, computed once."""
        key = self._key(system, scenario)
        if key not in self._samples:
            trajectory, _ = self.run(system, scenario)
            plant, terms = self.shared(system)
            self._samples[key] = power_samples(system, trajectory, plant.library, terms)
        return self._samples[key]


def _figures(runs: _Runs, system, scenario, label: str, parameter_set: str = "Table 1 (as printed)") -> tuple[Run, dict]:
    """The run and what its figures draw, by file name: the energy figure, and the Fig. 8 analogue of a step
    (drawn by a :class:`~ehspcs_sym.report.figures.Painter`, in the drawing process where there is one)."""
    trajectory, energy = runs.run(system, scenario)
    plant, _ = runs.shared(system)
    paper_model = system.graph.name == "ehspcs" and parameter_set == "Table 1 (as printed)"  # compare only the paper's model
    paper = [FIG10_RATIOS_PERCENT[s.name] for s in energy.stages] if scenario.name == "step" and paper_model else None
    title = figure_title(system, scenario, parameter_set)
    panels = fig8_signals(system, trajectory, plant.library) if scenario.name == "step" else None
    plots = {f"{label}_energy.png": energy_plot(trajectory, energy, runs.samples(system, scenario), paper, title)}
    if panels is not None:
        plots[f"{label}_fig8.png"] = panels_plot(panels, trajectory, title)
    return Run(label, trajectory, energy), plots


def _run(runs: _Runs, system, scenario, label: str, drawer: Drawer, parameter_set: str = "Table 1 (as printed)") -> Run:
    """The run, its figures handed to ``drawer``."""
    run, plots = _figures(runs, system, scenario, label, parameter_set)
    for name, plot in plots.items():
        drawer.submit(name, plot)
    return run


def figure_title(system, scenario, parameter_set: str) -> str:
    """Every figure's title: model, scenario, load and parameter set."""
    return f"{system.graph.name}: {scenario.name} scenario, load {scenario.load:g} N, parameters: {parameter_set}"


def _holding_arithmetic(system) -> list[str]:
    """The numbers behind the Table 1 / Table 2 mismatch, from the model's own parameters."""
    p = system.graph.parameter_values
    lines = []
    for load in HOLD_LOADS:
        pressure = load / p["A"]
        leakage = pressure / p["R_p"]
        torque = p["D_p"] * pressure
        current = torque / p["m"]
        copper = p["R_w"] * current**2
        speed = leakage / p["D_p"]
        lines.append(
            f"| {load / 1e3:.0f} kN | {pressure / 1e6:.1f} MPa | {leakage:.3g} m^3/s | {speed:.3g} rad/s | "
            f"{torque:.0f} N m | {current:.0f} A | {copper / 1e6:.2f} MW | {TABLE2[load]['electric_input']} W |"
        )
    return lines


@dataclass(frozen=True)
class ReadingRuns:
    """One reading of the paper's tables run through both working conditions."""

    reading: Reading
    step: EnergyReport
    holds: tuple[tuple[float, dict[str, float]], ...]  # (load, steady mean stage powers [W])
    notes: tuple[str, ...] = ()  # how a moving reading's rows were found (solved, or the closed loop where the drive cannot)


RIG = Reading(
    "ehspcs_rig", "the rig (ehspcs_rig)",
    "Table 1's machine with what a rig has: cross-port relief valves (31.5 MPa), anti-cavitation checks on a 0.5 MPa "
    "charge, end stops at +-50 mm, seal friction, the pole piece (500 N preload, 1e5 N/m) and a drive limited to "
    "380 V, 100 A and 1571 rad/s (every assumed value in ehspcs_rig.toml with its reason). It starts held still at "
    "mid-stroke; its step presses the pole piece.", 1.0, {}, 0.0, "ehspcs_rig")
"""The rig as a column of the study: the built-in ``ehspcs_rig`` with its own values."""


def _steady_powers(runs: _Runs, system, scenario) -> dict[str, float]:
    """Table 2's columns: the mean stage powers over the second half of the run (the steady part), from the samples."""
    trajectory, _ = runs.run(system, scenario)
    steady = trajectory.t >= trajectory.t[-1] / 2  # the stage powers at these rows only (no other sample is needed)
    plant, terms = runs.shared(system)
    samples = stage_power_rows(system, trajectory.states[steady], trajectory.inputs[steady], plant.library, terms)
    return {name: float(samples[f"P_{name}"].mean()) for name in system.stage_names}


def _reading_runs(runs: _Runs, reading: Reading) -> ReadingRuns:
    system = runs.system(reading.parameters, reading.model)
    step = runs.run(system, SCENARIOS["step"])[1]
    holds, notes = [], []
    for load in HOLD_LOADS:
        force = load * reading.load_scale
        moving = _moving_powers(runs, system, force, reading.command_speed) if reading.command_speed else None
        if moving is not None and abs(moving[1]) <= SimulateOptions().u_max:
            holds.append((load, moving[0]))
            notes.append(f"{force:.6g} N: the steady motion at {reading.command_speed:g} m/s, solved ({moving[1]:.4g} V)")
            continue
        scenario = replace(SCENARIOS["hold"].with_options(load=force), x_rate=reading.command_speed)
        holds.append((load, _steady_powers(runs, system, scenario)))
        if moving is not None:
            notes.append(f"{force:.6g} N: the closed loop's run (the steady motion at {reading.command_speed:g} m/s needs "
                         f"{moving[1]:.4g} V, beyond the drive's {SimulateOptions().u_max:g} V)")
    return ReadingRuns(reading, step, tuple(holds), tuple(notes))


def _moving_powers(runs: _Runs, system, load: float, speed: float) -> tuple[dict[str, float], float] | None:
    """A moving reading's row: the stage powers of the piston moving steadily at ``speed`` against ``load``, and the
    voltage that takes (:func:`~ehspcs_sym.analysis.capability.steady_motion`), or None where there is no such
    steady state.  The closed loop is built for piecewise-constant commands and lags a ramp: at 7 cm/s against
    70 N it moved at 6.13 cm/s, 24 mm behind, and its mean powers were those of the wrong speed."""
    from ehspcs_sym.analysis.capability import CapabilityError, steady_motion

    plant, terms = runs.shared(system)
    try:
        point = steady_motion(system, load, speed, plant.steady_equations(system))
    except CapabilityError:
        return None
    states = np.array([[point[s.name] for s in system.states]])
    inputs = np.array([[point[name] for name in system.inputs]])
    samples = stage_power_rows(system, states, inputs, plant.library, terms)
    return {name: float(samples[f"P_{name}"][0]) for name in system.stage_names}, point["U"]


def _powers(energy: EnergyReport) -> dict[str, float]:
    return {s.name: s.mean_power_W for s in energy.stages}


def _trends(runs: ReadingRuns) -> tuple[bool, bool, bool]:
    """(Fig. 10 shares fall along the chain; PMSM loss > pump loss > cylinder loss at every load; efficiency falls with load)."""
    shares = [s.efficiency for s in runs.step.stages]
    falling = all(a > b for a, b in zip(shares, shares[1:])) and shares[-1] > 0
    ordered, efficiency = True, []
    for _, p in runs.holds:
        # a trend means nothing while the load drives the machine, or while the cylinder does no work (a still piston):
        # every stage positive and the cylinder delivering at least DELIVERING of the electric input
        delivering = all(p[n] > 0 for n in p) and p["cylinder_output"] >= DELIVERING * p["electric_input"]
        losses = (p["electric_input"] - p["pmsm_output"], p["pmsm_output"] - p["pump_output"], p["pump_output"] - p["cylinder_output"])
        ordered &= delivering and losses[0] > losses[1] > losses[2] > 0
        efficiency.append(p["cylinder_output"] / p["electric_input"] if delivering else float("nan"))
    return falling, ordered, all(a > b for a, b in zip(efficiency, efficiency[1:]))  # NaN compares False


def _study(all_runs: list[ReadingRuns]) -> list[str]:
    """The reproduction study: every reading next to the paper, Fig. 10 and Table 2 with its efficiency column."""
    names = ["electric_input", "pmsm_output", "pump_output", "cylinder_output"]
    yes = {True: "yes", False: "no"}
    lines = [
        "## Reproduction study: the paper against each reading of its tables",
        "",
        "Each reading is a parameter-set file in `ehspcs_sym/data/readings/` with its rationale, applied to the",
        "built-in paper model; none is a default. The last column is the rig (`ehspcs_rig`), the paper's machine with",
        "relief and check valves, end stops, friction, the pole piece and drive limits. Fig. 10 (step, shares of the",
        "electric input):",
        "",
        "| reading | " + " | ".join(names) + " |",
        "| --- " * (len(names) + 1) + "|",
        "| paper, Fig. 10 | " + " | ".join(f"{FIG10_RATIOS_PERCENT[n]:.3g} %" for n in names) + " |",
        *(f"| {r.reading.label} | " + " | ".join(f"{100 * s.efficiency:.3g} %" for s in r.step.stages) + " |" for r in all_runs),
        "",
        "Table 2 (steady holding: mean stage powers over the second half of each 2 s run, 1-2 s, once the start is",
        "over, and the efficiency cylinder/electric; a reading with a command speed gives the steady motion at that",
        "speed, solved, where the drive reaches it, else its closed-loop run, as listed under the table):",
        "",
        "| reading | load | " + " | ".join(names) + " | efficiency |",
        "| --- " * (len(names) + 3) + "|",
    ]
    for load in HOLD_LOADS:
        paper = TABLE2[load]
        lines.append(f"| paper, Table 2 | {load / 1e3:.0f} kN | " + " | ".join(f"{paper[n]} W" for n in names) + f" | {paper['efficiency']} % |")
    for runs in all_runs:
        for load, p in runs.holds:
            efficiency = 100 * p["cylinder_output"] / p["electric_input"] if p["electric_input"] else float("nan")
            lines.append(f"| {runs.reading.label} | {load * runs.reading.load_scale:.6g} N | "
                         + " | ".join(f"{p[n]:.4g} W" for n in names) + f" | {efficiency:.4g} % |")
    lines += [
        "",
        "Which of the paper's trends each reading reproduces:",
        "",
        "| reading | Fig. 10 shares fall along the chain | PMSM loss > pump loss > cylinder loss (Table 2) | efficiency falls with load |",
        "| --- | --- | --- | --- |",
        "| paper | yes | yes | yes |",
        *(f"| {r.reading.label} | " + " | ".join(yes[t] for t in _trends(r)) + " |" for r in all_runs),
        "",
        "A trend counts only where every stage delivers power (positive powers, the cylinder at least 0.1 % of the input): where the",
        "drive cannot hold the load, the load pushes the piston back and drives the machine (negative powers and",
        "'efficiencies'), and where it holds, the piston is still and does no work (a cylinder column near 0).",
        "Table 2's cylinder column is exactly F x 7.0e-5 m/s: a slowly moving piston, which no still hold gives.",
        "",
        *(f"- **{r.reading.label}**: {r.reading.rationale}" + (f" Rows: {'; '.join(r.notes)}." if r.notes else "")
          for r in all_runs),
        "",
    ]
    return lines


def _paper_needs(system) -> list[str]:
    """What Table 2's watts would need of the machine, computed from Table 2 and Table 1's drive constants."""
    p = system.graph.parameter_values
    lines = [
        "## What the paper's numbers would need",
        "",
        "Reading Table 2's stage losses as the model's own losses: the PMSM loss as copper loss R_w i^2 gives the",
        "current, hence the torque K_t i and the pump pressure K_t i / D_p; the load over that pressure is the",
        "piston area it needs; the pump loss as leakage dp^2/R_p gives the leakage resistance; the cylinder column",
        "over the load is the piston speed:",
        "",
        "| load | current | pump pressure | piston area needed (Table 1: "
        f"{p['A']:.4g} m^2) | R_p needed (Table 1: {p['R_p']:.3g}) | piston speed |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for load in HOLD_LOADS:
        row = TABLE2[load]
        current = ((row["electric_input"] - row["pmsm_output"]) / p["R_w"]) ** 0.5
        pressure = p["m"] * current / p["D_p"]
        leakage_resistance = pressure**2 / (row["pmsm_output"] - row["pump_output"])
        lines.append(
            f"| {load / 1e3:.0f} kN (Table 2) | {current:.3g} A | {pressure / 1e3:.4g} kPa | {load / pressure:.4g} m^2 | "
            f"{leakage_resistance:.3g} Pa s/m^3 | {row['cylinder_output'] / load:.3g} m/s |"
        )
    lines += [
        "",
        "A 70 kN load at the pressure these watts allow needs a piston of square metres; the same pressure on",
        "Table 1's piston holds tens of newtons, which is the 'loads in N' reading above.",
        "",
    ]
    return lines


def write_report(out: Path) -> Path:
    """Run everything and write ``out/report.md`` with its figures; returns the report's path.

    The folder is written by :func:`ehspcs_sym.files.write_tree` with a
    manifest: only the report's own files are replaced, and a folder the
    report does not own is refused.  (The command line answers from
    :mod:`ehspcs_sym.report.result_cache` when nothing changed.)
    """
    write_tree(report_files(), out, "ehspcs-gen report")
    return out / "report.md"


@paused_collection()
def report_files(drawer: Drawer | None = None) -> dict[str, bytes | str]:
    """Run everything: the report's files by name, ``report.md`` and its figures.

    The rig's half (which shares no run with the paper model's) is computed in
    a worker beside this process where a CPU is free for it, and the figures
    of both halves are drawn by ``drawer`` as each is made
    (:mod:`ehspcs_sym.report.parallel`; without one, a drawer forked here
    when the rig's worker is).  The cyclic garbage collector is paused
    throughout, in the workers too (they inherit the state): its walks of the
    heap took about 8 % of the report's CPU, and what it would have freed is
    about 11 MB (peak resident 358 MB against 347 MB).
    """
    if drawer is None:
        with Drawer(prepared_painter, fork=parallel.parallel_pays()) as drawer:
            return report_files(drawer)
    runs = _Runs()
    system = runs.system()  # before the rig's worker is forked: it inherits what this imported and cached (a fifth of its own derivation)
    with Beside(_rig_column, drawer, fork=drawer.forked) as rig:
        sections = model_report_sections(linearise_at(system))  # the generic sections every model's report has (issue 13)
        for name, plot in sections.plots.items():  # the longest figure first: queued early, it is not the last one drawn
            drawer.submit(name, plot)
        step = _run(runs, system, SCENARIOS["step"], "step", drawer)
        holds = [_run(runs, system, SCENARIOS["hold"].with_options(load=load), f"hold_{load / 1e3:.0f}kN", drawer) for load in HOLD_LOADS]
        fit = fit_table2(system, TABLE2)
        fitted = runs.system(fit.values)
        refit = [_run(runs, fitted, SCENARIOS["hold"].with_options(load=load), f"fitted_hold_{load / 1e3:.0f}kN", drawer) for load in HOLD_LOADS]
        study = [_reading_runs(runs, reading) for reading in readings()]
        rig_step, rig_study, rig_figures = rig.result()
    files: dict[str, bytes | str] = dict(sorted(drawer.results(also=rig_figures).items()))  # one order, whoever drew what
    study.append(rig_study)
    text = _compose(system, step, holds, fit, refit, study, [_steady_powers(runs, fitted, SCENARIOS["hold"].with_options(load=load)) for load in HOLD_LOADS]) + _rig_section(rig_step)
    files["report.md"] = text + "\n## The model itself\n\nThe sections every model's report has, for the built-in model at rest.\n\n" + sections.markdown.replace("\n## ", "\n### ").replace("## ", "### ", 1)
    files.update(sections.files)
    return files


def _rig_column(drawer: Drawer) -> tuple[Run, ReadingRuns, tuple[str, ...]]:
    """The rig's half of the report, which shares no run with the paper model's: its step, its column of the
    reproduction study, and the names of its figures (handed to ``drawer`` as soon as the step has run)."""
    runs = _Runs()
    rig = runs.system(None, RIG.model)
    step, plots = _figures(runs, rig, SCENARIOS["step"], "rig_step", "ehspcs_rig.toml (Table 1 and the assumed values)")
    for name, plot in plots.items():
        drawer.submit(name, plot)
    return step, _reading_runs(runs, RIG), tuple(plots)


def _rig_section(run: Run) -> str:
    """The rig's step: its Fig. 8 analogue (rod force, position and command) and its energy (no paper bars: not the paper's model)."""
    shares = " / ".join(f"{100 * s.efficiency:.4g}" for s in run.energy.stages)
    lines = [
        "",
        "## The rig: the step against the pole piece",
        "",
        "`ehspcs_rig` starts held still at mid-stroke with the rod pressing the pole piece (600 N at x = 0) and steps",
        f"3 mm into it. Stage shares of the electric input: {shares} % (falling along the chain, the cylinder doing",
        f"work on the pole piece); balance residual {run.energy.balance_residual:.1e}; final position error",
        f"{run.trajectory.x_ref[-1] - run.trajectory.output('x')[-1]:.2g} m. The figures are not set beside the paper's:",
        "this is not the paper's model.",
        "",
        "![rig Fig. 8 analogue](rig_step_fig8.png)",
        "",
        "![rig energy](rig_step_energy.png)",
        "",
        *(f"- {w}" for w in run.trajectory.warnings),
        "",
        markdown(run.energy, run.trajectory),
    ]
    return "\n".join(lines)


def _stage_row(label: str, energy: EnergyReport) -> str:
    return f"| {label} | " + " | ".join(f"{100 * s.efficiency:.3g} %" for s in energy.stages) + " |"


def _compose(system, step: Run, holds: list[Run], fit: FitResult, refit: list[Run], study: list[ReadingRuns],
             refit_means: list[dict[str, float]]) -> str:
    stage_names = [s.name for s in step.energy.stages]
    header = "| | " + " | ".join(stage_names) + " |"
    rule = "| --- " * (len(stage_names) + 1) + "|"
    lines = [
        "# EHSPCS energy transmission: this model next to the paper",
        "",
        "Generated by `ehspcs-gen report` from the built-in model (Table 1 values, R_g1 = R_g2 assumed), simulated",
        "in the generated C with the fuzzy equivalent sliding-mode controller (docs/controller.md), energies",
        "integrated exactly over every sample. Paper figures: Sec. 5.2 (Fig. 10) and Sec. 5.3 (Table 2) of",
        '"Research on Energy Transmission Mechanism of the Electro-Hydraulic Servo Pump Control System".',
        "",
        *_study(study),
        *_paper_needs(system),
        "## Dynamic position following (+3 mm at 0.75 s, no load)",
        "",
        "![Fig. 8 analogue](step_fig8.png)",
        "",
        "![Fig. 9 and 10 analogues](step_energy.png)",
        "",
        "Energy of each stage as a share of the electric input:",
        "",
        header, rule,
        _stage_row("this model", step.energy),
        "| paper, Fig. 10 | " + " | ".join(f"{FIG10_RATIOS_PERCENT[n]:.3g} %" for n in stage_names) + " |",
        "",
        markdown(step.energy, step.trajectory),
        "Without a load almost all of the electric energy heats the winding during the voltage pulse of the",
        "step; the piston's 3 mm need a fraction of a joule. The paper's 87.4 / 77.7 / 72.6 % were measured on",
        "its rolling-mill rig under load, which Table 1's model does not describe.",
        "",
        "## Steady-state position holding at 70, 140, 210 kN",
        "",
        "Mean stage powers over the 2 s run, next to Table 2:",
        "",
        "| load | " + " | ".join(stage_names) + " | balance residual |",
        "| --- " * (len(stage_names) + 2) + "|",
    ]
    for load, run in zip(HOLD_LOADS, holds):
        cells = " | ".join(f"{s.mean_power_W:.4g} W (paper {TABLE2[load][s.name]} W)" for s in run.energy.stages)
        lines.append(f"| {load / 1e3:.0f} kN | {cells} | {run.energy.balance_residual:.1e} |")
    lines += ["", *(f"- {w}" for run in holds for w in run.trajectory.warnings if "cannot hold" in w), ""]
    lines += [f"![hold {run.label}]({run.label}_energy.png)" for run in holds]
    lines += [
        "",
        "## Why Table 1 and Table 2 do not fit together",
        "",
        "Holding a force F on the piston needs the pressure difference F/A. With Table 1's pump leakage",
        "resistance that pressure drives a leakage flow the pump must replace by turning, and the motor must",
        "give the pump the torque D_p F/A, which costs R_w i^2 in the winding at i = torque / K_t:",
        "",
        "| load | pressure F/A | leakage F/(A R_p) | pump speed to replace it | holding torque | current | copper loss alone | Table 2 electric |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *_holding_arithmetic(system),
        "",
        "The model therefore needs megawatts where Table 2 reports watts, and with the supply limited to",
        "380 V it cannot hold the load at all: the voltage saturates and the load pushes the piston back",
        "(the warnings above). Table 2's watts imply a very different machine (a much larger area, a",
        "much smaller leakage or displacement, or a holding brake); they cannot come from Table 1.",
        "",
        *fitted_section(system, fit, TABLE2, refit, refit_means),
    ]
    return "\n".join(lines)
