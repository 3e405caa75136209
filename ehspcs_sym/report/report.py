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
from ehspcs_sym.analysis.efficiency_bound import EfficiencyBound, steady_efficiency_bound
from ehspcs_sym.analysis.fit import FitResult, fit_table2
from ehspcs_sym.paper_data import FIG10_RATIOS_PERCENT, TABLE2
from ehspcs_sym.laws import check_laws
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.files import write_tree
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.stage_text import percent, share_number
from ehspcs_sym.report.fit_section import fitted_section
from ehspcs_sym.report.hold_text import hold_outcome, resolution_W
from ehspcs_sym.report.model_report import model_report_sections
from ehspcs_sym.report import parallel
from ehspcs_sym.report.figures import prepared_painter
from ehspcs_sym.report.parallel import Beside, Drawer
from ehspcs_sym.report.plots import energy_plot, fig8_signals, panels_plot
from ehspcs_sym.report.readings import Reading, readings
from ehspcs_sym.report.study import CHANNEL_FREE, DELIVERING, HOLD_LOADS, ReadingRuns, steady_holds_lines, study_lines
from ehspcs_sym.codegen.build import structure_digest
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.simulate.run import Plant, SimulateOptions, Trajectory, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS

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
        self._digests: dict[int, str] = {}  # id of a system held in _held -> its structure digest
        self._held: list = []  # every system digested, kept so that its id stays its own
        self._structures: dict = {}
        self._runs: dict = {}
        self._samples: dict = {}
        self._bounds: dict = {}

    def system(self, overrides: dict[str, float] | None = None, model: str | None = None):
        key = (model, tuple(sorted((overrides or {}).items())))
        if key not in self._systems:
            if key[1]:  # the model's derivation with other values: nothing is re-derived, the laws are checked
                system = self.with_values(self.system(None, model), dict(key[1]))
                check_laws(system)
            else:
                system = compile_model(model)
            self._systems[key] = system
        return self._systems[key]

    def with_values(self, system, values: dict[str, float]):
        """:func:`~ehspcs_sym.pipeline.with_parameter_values` of ``system``, known to have its structure digest
        (the values are no part of it: 15 ms of srepr saved for each value set)."""
        other = with_parameter_values(system, values)
        self._remember(other, self._digest(system))
        return other

    def _digest(self, system) -> str:
        """The :func:`~ehspcs_sym.codegen.build.structure_digest` of ``system``'s graph, computed once per system."""
        known = self._digests.get(id(system))
        return known if known is not None else self._remember(system, structure_digest(system.graph))

    def _remember(self, system, digest: str) -> str:
        self._held.append(system)
        self._digests[id(system)] = digest
        return digest

    def shared(self, system) -> tuple[Plant, EnergyTerms]:
        structure = self._digest(system)
        if structure not in self._structures:
            self._structures[structure] = (prepare_plant(system, structure), energy_terms(system))
        return self._structures[structure]

    def _key(self, system, scenario) -> tuple:
        return self._digest(system), tuple(sorted(system.graph.parameter_values.items())), scenario

    def run(self, system, scenario) -> tuple[Trajectory, EnergyReport]:
        key = self._key(system, scenario)
        if key not in self._runs:
            plant, terms = self.shared(system)
            trajectory = simulate(system, scenario, SimulateOptions(), plant)
            numeric = plant.numeric(system) if trajectory.integrator == "zoh" else None  # (a Radau run's are not read)
            self._runs[key] = (trajectory, analyse(system, trajectory, numeric, terms, plant.library))
        return self._runs[key]

    def samples(self, system, scenario) -> dict[str, np.ndarray]:
        """:func:`~ehspcs_sym.analysis.energy.power_samples` of the run, computed once."""
        key = self._key(system, scenario)
        if key not in self._samples:
            trajectory, _ = self.run(system, scenario)
            plant, terms = self.shared(system)
            self._samples[key] = power_samples(system, trajectory, plant.library, terms)
        return self._samples[key]

    def efficiency_bound(self, system) -> EfficiencyBound | None:
        """:func:`~ehspcs_sym.analysis.efficiency_bound.steady_efficiency_bound` of ``system``, once per value set
        (None where the model has no linear steady motion: the rig's stops and valves)."""
        from ehspcs_sym.analysis.capability import CapabilityError

        key = self._key(system, None)
        if key not in self._bounds:
            plant, terms = self.shared(system)
            if not plant.space.linear:  # the bound is that of a linear steady map (and no 0.05 s of a law's limits)
                self._bounds[key] = None
                return None
            try:
                self._bounds[key] = steady_efficiency_bound(
                    system, lambda states, inputs: stage_power_rows(system, states, inputs, plant.library, terms),
                    plant.steady_equations(system))
            except CapabilityError:
                self._bounds[key] = None
        return self._bounds[key]

    def pushed_back(self, system, load: float, voltage: float) -> tuple[float, dict[str, float]] | None:
        """The steady state a voltage-limited hold heads to (:func:`~ehspcs_sym.analysis.capability.steady_at_voltage`):
        its speed and stage powers, or None where the model has no such steady motion (stops, valves)."""
        from ehspcs_sym.analysis.capability import CapabilityError, steady_at_voltage

        plant, _ = self.shared(system)
        try:
            point = steady_at_voltage(system, load, voltage, plant.steady_equations(system))
        except CapabilityError:
            return None
        return point["v"], self.point_powers(system, point)

    def point_powers(self, system, point: dict[str, float]) -> dict[str, float]:
        """The stage powers at one steady state (every state and input by name)."""
        plant, terms = self.shared(system)
        states = np.array([[point[s.name] for s in system.states]])
        inputs = np.array([[point[name] for name in system.inputs]])
        samples = stage_power_rows(system, states, inputs, plant.library, terms)
        return {name: float(samples[f"P_{name}"][0]) for name in system.stage_names}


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
    """Every figure's title: model, scenario, load (in the unit of the model's ``F``) and parameter set."""
    from ehspcs_sym.analysis.rod_force import load_text

    return f"{system.graph.name}: {scenario.name} scenario, {load_text(scenario.load, system)}, parameters: {parameter_set}"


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
    holds, notes, outcomes, resolutions = [], [], [], []
    for load in HOLD_LOADS:
        force = load * reading.load_scale
        moving = _moving_powers(runs, system, force, reading.command_speed) if reading.command_speed else None
        if moving is not None and abs(moving[1]) <= SimulateOptions().u_max:
            holds.append((load, moving[0]))
            outcomes.append(None)
            resolutions.append(None)
            notes.append(f"{force:.6g} N: the steady motion at {reading.command_speed:g} m/s, solved ({moving[1]:.4g} V)")
            continue
        scenario = replace(SCENARIOS["hold"].with_options(load=force), x_rate=reading.command_speed)
        holds.append((load, _steady_powers(runs, system, scenario)))
        trajectory, energy = runs.run(system, scenario)
        outcomes.append(hold_outcome(trajectory.warnings, trajectory.health.final_error_m if trajectory.health else None))
        resolutions.append(resolution_W(energy))
        if moving is not None:
            notes.append(f"{force:.6g} N: the closed loop's run (the steady motion at {reading.command_speed:g} m/s needs "
                         f"{moving[1]:.4g} V, beyond the drive's {SimulateOptions().u_max:g} V)")
    return ReadingRuns(reading, step, tuple(holds), tuple(notes), tuple(outcomes), tuple(resolutions),
                       runs.efficiency_bound(system))


def _moving_powers(runs: _Runs, system, load: float, speed: float) -> tuple[dict[str, float], float] | None:
    """A moving reading's row: the stage powers of the piston moving steadily at ``speed`` against ``load``, and the
    voltage that takes (:func:`~ehspcs_sym.analysis.capability.steady_motion`), or None where there is no such
    steady state.  The closed loop is built for piecewise-constant commands and lags a ramp: at 7 cm/s against
    70 N it moved at 6.13 cm/s, 24 mm behind, and its mean powers were those of the wrong speed."""
    from ehspcs_sym.analysis.capability import CapabilityError, steady_motion

    plant, _ = runs.shared(system)
    try:
        point = steady_motion(system, load, speed, plant.steady_equations(system))
    except CapabilityError:
        return None
    return runs.point_powers(system, point), point["U"]


def _powers(energy: EnergyReport) -> dict[str, float]:
    return {s.name: s.mean_power_W for s in energy.stages}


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
    about 11 MB (peak resident 358 MB against 347 MB).  Once every figure is
    drawn the drawer is closed (:meth:`~ehspcs_sym.report.parallel.Drawer.close`):
    its process ends while the text is composed.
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
        u_max = SimulateOptions().u_max  # what else the text needs of this half, before waiting for the rig's
        refit_means = [_steady_powers(runs, fitted, SCENARIOS["hold"].with_options(load=load)) for load in HOLD_LOADS]
        pushed = [runs.pushed_back(system, load, u_max) for load in HOLD_LOADS]
        refit_pushed = [runs.pushed_back(fitted, load, u_max) for load in HOLD_LOADS]
        channel_free = runs.efficiency_bound(runs.with_values(system, {"R_g1": CHANNEL_FREE * system.graph.parameter_values["R_g2"]}))
        rig_text, rig_study, rig_figures = rig.result()
    files: dict[str, bytes | str] = dict(sorted(drawer.results(also=rig_figures).items()))  # one order, whoever drew what
    drawer.close()  # no more jobs: the drawing process ends while the text is composed
    study.append(rig_study)
    parts = _Parts(step, holds, fit, refit, study, refit_means=refit_means, pushed=pushed, refit_pushed=refit_pushed,
                   channel_free=channel_free)
    text = _compose(system, parts) + rig_text
    files["report.md"] = text + "\n## The model itself\n\nThe sections every model's report has, for the built-in model at rest.\n\n" + sections.markdown.replace("\n## ", "\n### ").replace("## ", "### ", 1)
    files.update(sections.files)
    return files


STEP_PAPER_NOTE = (
    "Without a load almost all of the electric energy heats the winding during the voltage pulse of the",
    "step; the piston's 3 mm need a fraction of a joule. The paper gives its 87.4 / 77.7 / 72.6 % as found",
    "\"during the experiment\" (Sec. 5.2) on its experimental platform, a lithium battery rolling machine",
    "(Sec. 5.1); it states no load for the step, and this run has none.",
)
"""What the report says of the paper's Fig. 10 beside the step: only what Sec. 5.1 and 5.2 say (no load is stated)."""


def _rig_column(drawer: Drawer) -> tuple[str, ReadingRuns, tuple[str, ...]]:
    """The rig's half of the report, which shares no run with the paper model's: the text of its step's section
    (:func:`_rig_section`), its column of the reproduction study, and the names of its figures (handed to
    ``drawer`` as soon as the step has run).  The section is written here, not from the step's run in the
    caller: the run (its samples, 7.5 MB pickled) took 0.03-0.04 s to hand back, at the end of the critical
    path, for a few numbers of its last sample."""
    runs = _Runs()
    rig = runs.system(None, RIG.model)
    step, plots = _figures(runs, rig, SCENARIOS["step"], "rig_step", "ehspcs_rig.toml (Table 1 and the assumed values)")
    for name, plot in plots.items():
        drawer.submit(name, plot)
    return _rig_section(step), _reading_runs(runs, RIG), tuple(plots)


def _rig_section(run: Run) -> str:
    """The rig's step: its Fig. 8 analogue (rod force, position and command) and its energy (no paper bars: not the paper's model)."""
    shares = " / ".join(share_number(100 * s.efficiency, 4) for s in run.energy.stages)
    work = _rig_cylinder_words(run.energy.stages[-1].efficiency)
    lines = [
        "",
        "## The rig: the step against the pole piece",
        "",
        "`ehspcs_rig` starts held still at mid-stroke with the rod pressing the pole piece (600 N at x = 0) and steps",
        f"3 mm into it. Stage shares of the electric input: {shares} % (falling along the chain,",
        f"{work}); balance residual {run.energy.balance_residual:.1e}; final position error",
        f"{run.trajectory.x_ref[-1] - run.trajectory.output('x')[-1]:.2g} m. The figures are not set beside the paper's:",
        "this is not the paper's model.",
        *_unfollowed_text(run.trajectory.unfollowed),
        "",
        "![rig Fig. 8 analogue](rig_step_fig8.png)",
        "",
        "![rig energy](rig_step_energy.png)",
        "",
        *(f"- {w}" for w in run.trajectory.warnings
          if not (run.trajectory.unfollowed and w == run.trajectory.unfollowed.warning())),
        "",
        markdown(run.energy, run.trajectory),
    ]
    return "\n".join(lines)


def _rig_cylinder_words(share: float) -> str:
    """The rig's cylinder share in words, by the study's rule (:data:`~ehspcs_sym.report.study.DELIVERING`): its
    0.0154 % of the input is work on the pole piece, but below what the study's trends count."""
    if share >= DELIVERING:
        return "the cylinder doing work on the pole piece"
    return f"the cylinder's work on the pole piece below the {100 * DELIVERING:g} % of the input a trend of the study counts"


def _unfollowed_text(mode) -> list[str]:
    """The rig step's one sentence on a mode its Radau samples damp out (said in the text, not as a warning)."""
    if mode is None:
        return []
    sentence = mode.sentence()
    return [f"In its Radau samples {sentence}."]


def _stage_row(label: str, energy: EnergyReport) -> str:
    return f"| {label} | " + " | ".join(percent(100 * s.efficiency) for s in energy.stages) + " |"


@dataclass(frozen=True)
class _Parts:
    """What the report's text is written from: the paper model's runs, the fit, the study, and the steady states."""

    step: Run
    holds: list[Run]
    fit: FitResult
    refit: list[Run]
    study: list[ReadingRuns]
    refit_means: list[dict[str, float]]  # the fitted set's holds: mean stage powers over 1-2 s
    pushed: list  # per hold load: (speed, stage powers) of the steady push-back at u_max (runs.pushed_back), or None
    refit_pushed: list  # the same for the fitted set
    channel_free: EfficiencyBound | None  # the best steady efficiency with R_g1 -> 0


def _compose(system, parts: _Parts) -> str:
    step, holds = parts.step, parts.holds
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
        *study_lines(parts.study, parts.channel_free),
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
        "| paper, Fig. 10 | " + " | ".join(percent(FIG10_RATIOS_PERCENT[n]) for n in stage_names) + " |",
        "",
        markdown(step.energy, step.trajectory),
        *STEP_PAPER_NOTE,
        "",
        "## Position holding at 70, 140, 210 kN (the paper's steady-state holding)",
        "",
        "Mean stage powers over t = 0-2 s, the whole run with its start (the study's Table 2 above takes t = 1-2 s of",
        "the same runs), next to Table 2:",
        "",
        "| load | " + " | ".join(stage_names) + " | piston speed at 2 s | balance residual |",
        "| --- " * (len(stage_names) + 3) + "|",
    ]
    for load, run in zip(HOLD_LOADS, holds):
        cells = " | ".join(f"{s.mean_power_W:.4g} W (paper {TABLE2[load][s.name]} W)" for s in run.energy.stages)
        lines.append(f"| {load / 1e3:.0f} kN | {cells} | {run.trajectory.output('v')[-1]:.4g} m/s | {run.energy.balance_residual:.1e} |")
    lines += ["", *(f"- {w}" for run in holds for w in run.trajectory.warnings if "cannot hold" in w), ""]
    lines += steady_holds_lines(stage_names, parts.pushed, holds[0].trajectory.design.u_max)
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
        *fitted_section(system, parts.fit, TABLE2, parts.refit, parts.refit_means, pushed=parts.refit_pushed),
    ]
    return "\n".join(lines)
