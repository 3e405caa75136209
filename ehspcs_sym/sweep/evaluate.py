"""One sweep point, end to end: check the values, run the scenario, analyse its energy, measure the run.

Everything that depends only on the model's structure is prepared once per
worker (:func:`prepare`): the derived system, its symbolic state space and
compiled library (:class:`~ehspcs_sym.simulate.run.Plant`), the symbolic side
of the energy analysis, and the probes of the motor current and the
hydraulic pressures.  Each point then only does what depends on its values,
on the very code path of ``ehspcs-gen energy --set``: the value checks of
``--set`` (compiled once per structure, :mod:`ehspcs_sym.sweep.values`), :func:`~ehspcs_sym.simulate.run.simulate` (the exact ZOH transition
``expm`` of the balanced generator, the controller design, the closed loop in
the generated C) and :func:`~ehspcs_sym.analysis.energy.analyse` (Van Loan's
interval integrals of every power).

A point's ``status``: ``ok``; ``infeasible`` (it ran, but the drive cannot do
what the scenario asks, e.g. hold the load: the metrics are those of the
run); ``oscillating`` (it ran, but the loop-health verdict of
:mod:`~ehspcs_sym.simulate.health` is a limit cycle, a growing
oscillation, or undetermined, a swing over a window too short to tell: the
metrics are those of the run); ``unsettled`` (it ran, but the error at its
end is outside the settle band and still changing: the health's ``settling``
is ``unsettled``; the metrics are those of the run); ``unstable`` (the run
diverged: numerically, or its error grows away from the command with the
drive at its limits, the health's ``settling`` ``diverging``); ``error``
(invalid values, or a run refused before it starts: no rest state, a rest
beyond the drive's limit, a controller that cannot be designed).
The last two have NaN metrics and a message.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from ehspcs_sym.analysis.energy import EnergyTerms, analyse, energy_terms
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError, non_finite_refusal
from ehspcs_sym.graph import ElementKind
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.model.checks import override_parameters
from ehspcs_sym.model.format import default_model_path, parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.simulate.health import SETTLE_BAND_NO_STEP_M, SETTLE_FRACTION, SETTLE_TOLERANCE_M, settle_band
from ehspcs_sym.simulate.integrators import TransitionPrecisionError
from ehspcs_sym.simulate.reduced import DesignError
from ehspcs_sym.simulate.run import (Plant, SimulateOptions, SimulationError, StartRefusal, Trajectory, prepare_plant,
                                     simulate)
from ehspcs_sym.simulate.scenarios import Scenario
from ehspcs_sym.sweep.values import LawCheck, ValueCheck, compile_law_check, compile_value_check

logger = logging.getLogger(__name__)

STATUSES = ("ok", "error", "unstable", "infeasible", "oscillating", "unsettled")
OSCILLATING = ("limit cycle", "unstable", "undetermined")
"""The loop-health verdicts (:class:`~ehspcs_sym.simulate.health.LoopHealth` ``oscillation``) of an ``oscillating`` row:
"undetermined" (an error that swings without shrinking over a window too short to tell) is no ok run either."""
_VOLUME_PER_PRESSURE = "m^3/Pa"
SWEEP_OPTIONS = ("--set", "--scenario", "--load", "--controller", "--t-end", "--grid", "--sample", "--dist")
"""The options of ``ehspcs-gen sweep`` whose advice a row's message carries, as the command's own refusal would
(:meth:`~ehspcs_sym.errors.EhspcsError.lines`): never an option a sweep lacks (``--u-max``, ``--h``)."""


@dataclass(frozen=True)
class ModelSpec:
    """How any process rebuilds the model: the file's text, its name in messages, the fixed ``--set`` values.

    ``base`` gives swept parameters the values of one point valid with the fixed ones (every point replaces
    them): a sweep sets it when the fixed values are refused beside the file's values of the swept
    parameters, which no point runs (:func:`ehspcs_sym.sweep.api.fixed_values_system`).
    """

    text: str
    source: str
    overrides: Mapping[str, float] = field(default_factory=dict)
    base: Mapping[str, float] = field(default_factory=dict)

    @staticmethod
    def from_file(path=None, overrides: Mapping[str, float] | None = None) -> "ModelSpec":
        """The text of a model file (the built-in model if None), read as ``load_model`` reads it."""
        from ehspcs_sym.model.format import model_source

        text, source = model_source(path)
        return ModelSpec(text, source, dict(overrides or {}))

    def system(self) -> SymbolicSystem:
        """Parse, apply the fixed values and ``base`` (checked as ``--set``) and derive."""
        graph = parse_model(self.text, self.source)
        if self.overrides or self.base:
            graph = override_parameters(graph, {**self.overrides, **self.base})
        return compile_graph(graph)


@dataclass(frozen=True)
class RunSettings:
    """What every point runs: the scenario (with ``--load``, ``--t-end``) and the simulation options."""

    scenario: Scenario
    options: SimulateOptions = SimulateOptions()


@dataclass(frozen=True)
class Probes:
    """Per-sample measurements beyond the energy: the motor current and the hydraulic pressures.

    ``function(states, inputs, parameters)`` returns a ``(k, samples)`` array:
    row 0 the flow of the voltage source (the current, if the model has a source
    driven by ``U``, else absent), then the effort of every C whose capacitance
    is a volume per pressure.
    """

    has_current: bool
    pressures: tuple[str, ...]
    function: object


@dataclass(frozen=True)
class PreparedModel:
    """Everything per structure that a worker keeps between points."""

    system: SymbolicSystem
    plant: Plant
    terms: EnergyTerms
    probes: Probes
    value_check: ValueCheck
    law_check: LawCheck

    @property
    def stage_names(self) -> tuple[str, ...]:
        return self.system.stage_names


def metric_columns(stage_names: Sequence[str]) -> tuple[str, ...]:
    """The metric columns of a sweep's table, in order."""
    return (
        "energy_in_J", "energy_out_J", "energy_dissipated_J", "balance_residual",
        "energy_supplied_J", "energy_absorbed_by_sources_J",
        *(f"efficiency_{name}" for name in stage_names),
        "final_error_m", "settle_time_s", "max_abs_U_V", "max_abs_i_A", "max_p_Pa",
    )


def _pressure_capacitors(system: SymbolicSystem) -> list:
    """The C elements whose capacitance has the unit of volume per pressure (their effort is a pressure)."""
    from ehspcs_sym.check import symbol_dimensions
    from ehspcs_sym.units import dimension_of, parse_unit

    try:
        dims = symbol_dimensions(system.graph, [])
        wanted = parse_unit(_VOLUME_PER_PRESSURE)
    except (EhspcsError, ValueError):
        return []
    found = []
    for element in system.graph.elements:
        if element.kind is not ElementKind.C:
            continue
        value = element.law.linear_value if element.law is not None else element.value
        try:
            if value is not None and dimension_of(value, dims) == wanted:
                found.append(element)
        except (EhspcsError, ValueError, TypeError):
            continue
    return found


def make_probes(system: SymbolicSystem) -> Probes:
    """Lambdify, once, the current of the source driven by ``U`` and the pressures of the hydraulic capacitors."""
    bonds = system.graph.bonds_of
    expressions, has_current = [], False
    source = next((e for e in system.graph.elements if e.kind.is_source and e.input == "U"), None)
    if source is not None:
        expressions.append(system.flows[bonds[source.name][0].index])
        has_current = True
    capacitors = _pressure_capacitors(system)
    expressions += [system.efforts[bonds[c.name][0].index] for c in capacitors]
    variables = [system.state_symbols, system.input_symbols, system.parameter_symbols]
    function = lambdified(variables, expressions, "numpy") if expressions else None
    return Probes(has_current, tuple(c.name for c in capacitors), function)


def prepare(system: SymbolicSystem, plant: Plant | None = None) -> PreparedModel:
    """The per-structure work, done once per worker (``plant`` when the library was shipped in)."""
    plant = plant or prepare_plant(system)
    return PreparedModel(
        system, plant, energy_terms(system), make_probes(system),
        compile_value_check(system.graph), compile_law_check(system),
    )


def settle_time(trajectory: Trajectory) -> float:
    """Time from the command's step until ``|x_ref - x|`` stays within the band for good, NaN if it never does.

    The band is :data:`SETTLE_FRACTION` of the step, or
    :data:`SETTLE_BAND_NO_STEP_M` for a command without a step (measured from 0).
    """
    s = trajectory.scenario
    step = abs(s.x_step - s.x_start)
    band = settle_band(s)
    start = s.t_step if step > 0 and s.t_step > 0 else 0.0
    error = np.abs(trajectory.x_ref - trajectory.output("x"))
    after = trajectory.t >= start - 1e-12
    if not after.any():  # the run ends before the step: nothing settled (see settle_time_note)
        return float("nan")
    outside = np.flatnonzero(after & (error > band))
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(trajectory.t) - 1:
        return float("nan")
    return float(trajectory.t[last + 1] - start)


def settle_time_note(trajectory: Trajectory) -> str | None:
    """Why :func:`settle_time` is NaN for a run that ends before the command's step (None otherwise)."""
    s = trajectory.scenario
    if s.x_step != s.x_start and s.t_step > 0 and trajectory.t[-1] < s.t_step - 1e-12:
        return (f"settle_time_s is NaN: the run ends at {trajectory.t[-1]:.6g} s, before the command's step at "
                f"{s.t_step:g} s (a longer --t-end includes it)")
    return None


def settled_in_band_note(trajectory: Trajectory, settle: float, note: str) -> str:
    """``note`` reworded where it would contradict ``settle_time_s``: health's "not settled" (the error at the end
    beyond the 1 um of a held position, :data:`~ehspcs_sym.simulate.health.SETTLE_TOLERANCE_M`) of a run that did
    settle into :func:`settle_time`'s band, a looser one (2 % of a 3 mm step: 60 um)."""
    if not note.startswith("not settled:") or not np.isfinite(settle) or trajectory.health is None:
        return note
    s = trajectory.scenario
    step = abs(s.x_step - s.x_start) > 0 and s.t_step > 0
    unit = trajectory.position_unit
    band = f"{100 * SETTLE_FRACTION:g} % band" if step else \
        (f"{SETTLE_BAND_NO_STEP_M * 1e6:g} um band" if unit == "m" else f"{SETTLE_BAND_NO_STEP_M:g} {unit} band")
    error = trajectory.health.final_error_m
    error_text = f"{abs(error) * 1e6:.3g} um" if unit == "m" else f"{abs(error):.3g} {unit}"
    held = f"{SETTLE_TOLERANCE_M * 1e6:g} um" if unit == "m" else f"{SETTLE_TOLERANCE_M:g} {unit}"
    return (f"settled into the {band} at {settle:.3g} s (settle_time_s); the error at the end, {error_text}, is more "
            f"than the {held} of a held position")


def _probe_maxima(prepared: PreparedModel, trajectory: Trajectory, parameters: list[float]) -> tuple[float, float]:
    probes = prepared.probes
    if probes.function is None:
        return float("nan"), float("nan")
    rows = np.asarray(probes.function(trajectory.states.T, trajectory.inputs.T, parameters), dtype=float)
    rows = np.broadcast_to(rows.reshape(len(rows), -1), (len(rows), len(trajectory.t)))
    current = float(np.max(np.abs(rows[0]))) if probes.has_current else float("nan")
    pressures = rows[1:] if probes.has_current else rows
    return current, float(np.max(pressures)) if pressures.size else float("nan")


def measure(prepared: PreparedModel, system: SymbolicSystem, trajectory: Trajectory) -> dict[str, float]:
    """The metric columns of one run (energy from :func:`~ehspcs_sym.analysis.energy.analyse`)."""
    numeric = prepared.plant.space.numeric(system.graph.parameter_values)
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # as energy: a non-finite power is refused
        report = analyse(system, trajectory, numeric, prepared.terms)
    parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
    current, pressure = _probe_maxima(prepared, trajectory, parameters)
    row = {
        "energy_in_J": report.energy_in_J,
        "energy_out_J": report.energy_out_J,
        "energy_dissipated_J": report.energy_dissipated_J,
        "balance_residual": report.balance_residual,
        "energy_supplied_J": report.energy_supplied_J,
        "energy_absorbed_by_sources_J": report.energy_absorbed_by_sources_J,
    }
    row.update({f"efficiency_{stage.name}": float(stage.efficiency) for stage in report.stages})
    row.update({
        "final_error_m": float(trajectory.x_ref[-1] - trajectory.output("x")[-1]),
        "settle_time_s": settle_time(trajectory),
        "max_abs_U_V": float(np.max(np.abs(trajectory.input("U")))),
        "max_abs_i_A": current,
        "max_p_Pa": pressure,
    })
    return row


def evaluate_point(prepared: PreparedModel, values: Mapping[str, float], settings: RunSettings) -> dict:
    """``status``, ``message`` and the metrics of one point; never raises for a bad point."""
    nan_row = dict.fromkeys(metric_columns(prepared.stage_names), float("nan"))
    try:
        graph = prepared.value_check.apply(values)  # override_parameters, compiled
        prepared.law_check.check(values)  # check_laws, as compile_graph runs it for --set, compiled
        system = replace(prepared.system, graph=graph)
        trajectory = simulate(system, settings.scenario, settings.options, prepared.plant)
        metrics = measure(prepared, system, trajectory)
    except SimulationError as exc:
        # a run refused before its first sample (no rest state, a rest beyond the drive's limit, a controller it
        # cannot design: StartRefusal) and a transition beyond double precision (an extreme value) are refusals, as
        # energy --set refuses them: error; only a run that diverged is unstable
        refused = isinstance(exc, StartRefusal) or isinstance(exc.__context__, (DesignError, TransitionPrecisionError))
        return {"status": "error" if refused else "unstable", "message": exc.summary(SWEEP_OPTIONS), **nan_row}
    except EhspcsError as exc:
        return {"status": "error", "message": exc.summary(SWEEP_OPTIONS), **nan_row}
    except FloatingPointError as exc:  # energy's refusal of a power that overflows or goes non-finite
        return {"status": "error", "message": non_finite_refusal(exc), **nan_row}
    except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:  # numerical breakdown at extreme values
        logger.info("point %s failed: %s", dict(values), exc)
        return {"status": "error", "message": f"{type(exc).__name__}: {exc}"[:500], **nan_row}
    # physics_warnings says "cannot hold" when the load pushes the piston back even at the voltage limit
    infeasible = any("cannot hold" in w for w in trajectory.warnings)
    # the loop-health verdict (its warning is in the message): a limit cycle, a growing oscillation or a swing
    # over a window too short to tell (undetermined) is no ok run
    oscillating = trajectory.health is not None and trajectory.health.oscillation in OSCILLATING
    # and its settling: an error growing away from the command with the drive at its limits is a run that
    # diverged (as the same point run longer ends in a SimulationError: unstable, NaN metrics); one outside the
    # settle band at the end and still changing has not settled
    settling = trajectory.health.settling if trajectory.health is not None else "settled"
    status = "infeasible" if infeasible else "oscillating" if oscillating else \
        {"diverging": "unstable", "unsettled": "unsettled"}.get(settling, "ok")
    notes = [settled_in_band_note(trajectory, metrics["settle_time_s"], note) for note in trajectory.warnings]
    notes += filter(None, [settle_time_note(trajectory)])
    return {"status": status, "message": "; ".join(notes), **(nan_row if status == "unstable" else metrics)}


def evaluate_batch(
    prepared: PreparedModel, names: Sequence[str], values: np.ndarray, first: int, settings: RunSettings
) -> dict[str, list]:
    """The rows of points ``first ... first + len(values) - 1``, column by column (``sample`` numbers them)."""
    columns = (*names, "sample", "status", "message", *metric_columns(prepared.stage_names))
    table: dict[str, list] = {c: [] for c in columns}
    for offset, point in enumerate(np.asarray(values, dtype=float)):
        row = evaluate_point(prepared, dict(zip(names, (float(v) for v in point))), settings)
        for name, value in zip(names, point):
            table[name].append(float(value))
        table["sample"].append(first + offset)
        for column in columns[len(names) + 1 :]:
            table[column].append(row[column])
    return table
