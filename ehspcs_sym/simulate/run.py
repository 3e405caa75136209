"""Run a scenario in the generated C and collect the trajectory.

:func:`simulate` compiles the model (once per content hash), designs the
controller from the derived model, and runs the closed loop in C in chunks
(a progress bar on a terminal); the plant advances by the exact
zero-order-hold transition when it is linear, with the constant terms of an
affine one (:mod:`~ehspcs_sym.simulate.affine`: ``x+ = Phi x + Gamma u + c_h``),
else by the generated Radau IIA step (``SimulateOptions.min_substeps``: the least count of equal steps a
sample starts from).  :func:`physics_warnings` says plainly when the drive cannot do what the scenario asks;
on the Radau step a fast, hardly damped mode that its samples damp out is said once
(:mod:`~ehspcs_sym.simulate.fast_modes`).
"""

from __future__ import annotations

import csv
import io
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from ehspcs_sym.analysis.capability import Capability, CapabilityError, SteadyEquations, capability, rest_state
from ehspcs_sym.codegen.build import CompiledModel, build_library
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError, did_you_mean
from ehspcs_sym.power_balance import power_count
from ehspcs_sym.simulate.affine import ConstantTerms, ConstantVectors, constant_terms, plant_integrator
from ehspcs_sym.simulate.budget import check_run_memory, logged_columns
from ehspcs_sym.simulate.controllers import ControllerDesign, design_controller, plant_indices
from ehspcs_sym.simulate.health import LoopHealth, health_warnings, loop_health
from ehspcs_sym.simulate.events import force_text, machine_events
from ehspcs_sym.simulate.machine_parts import MachineParts, machine_parts
from ehspcs_sym.simulate.fast_modes import UnfollowedMode, unfollowed_mode
from ehspcs_sym.simulate.integrators import affine_hold, zero_order_hold
from ehspcs_sym.simulate.reduced import DesignError
from ehspcs_sym.simulate.scenarios import Scenario
from ehspcs_sym.simulate.substeps import UnmetSubsteps, unmet_substeps
from ehspcs_sym.statespace import NumericStateSpace, StateSpace, linearise

INTEGRATORS = ("auto", "zoh", "radau")


class SimulationError(EhspcsError):
    """The run diverged or the integrator failed."""


class StartRefusal(SimulationError):
    """A run refused before its first sample: nothing was simulated (no rest state at the command, a rest held
    beyond the drive's limit, a controller that cannot be designed).  ``energy --set`` refuses it as it refuses
    invalid values, and a sweep's row is an ``error``, not ``unstable`` (a run that diverged)."""


@dataclass(frozen=True)
class SimulateOptions:
    controller: str = "smc"
    u_max: float = 380.0
    integrator: str = "auto"
    progress: bool = False
    min_substeps: int = 1  # the least count of equal Radau steps a sample starts from (<prefix>_advance_min_substeps)


@dataclass(frozen=True)
class IntervalEnergies:
    """What the closed loop integrated on the Radau stages it took (``<prefix>_advance_energy``).

    ``values[k, j]``: the integral over ``[t_k, t_k+1)`` of power ``j`` of the energy balance
    (:func:`~ehspcs_sym.power_balance.balance_powers` order), one row per interval of the
    trajectory; ``parameters``: the sorted parameter values of the run, which an analysis of
    the trajectory under other values must not use them for.
    """

    values: np.ndarray
    parameters: tuple


@dataclass(frozen=True)
class Trajectory:
    """One row per controller sample: the state at ``t_k``, the input held over ``[t_k, t_k+1)``."""

    scenario: Scenario
    design: ControllerDesign
    integrator: str
    t: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    x_ref: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    warnings: tuple[str, ...] = field(default=())
    health: LoopHealth | None = None
    interval_energies: IntervalEnergies | None = None
    constants: ConstantVectors | None = None  # c and d of an affine plant on the exact hold, at the run's values
    unmet: UnmetSubsteps | None = None  # the Radau samples that ended at h/4096 short of the tolerance (substeps.py)
    unfollowed: UnfollowedMode | None = None  # a fast, hardly damped mode the Radau samples damp out (fast_modes.py)
    min_substeps: int = 1  # the least count of equal Radau steps its samples started from (the replay takes the same)
    position_unit: str = "m"  # the unit of the output x and of every position in the summary ("rad": an angle)

    def output(self, name: str) -> np.ndarray:
        return self.outputs[:, self.output_names.index(name)]

    def input(self, name: str) -> np.ndarray:
        return self.inputs[:, self.input_names.index(name)]

    def summary(self) -> dict:
        """``simulate --json``: the final error, the largest voltage, the loop's health and the warnings.

        ``final_position_error_m`` (and the health's ``final_error_m``, ``oscillation_amplitude_m`` and
        ``oscillation_centre_m``) keep their names for the tools that read them, and are in ``position_unit``:
        ``"m"``, or ``"rad"`` for a rotary model's angle (as ``capability --json`` gives ``load_unit``)."""
        return {
            "scenario": self.scenario.name, "controller": self.design.kind, "integrator": self.integrator,
            "samples": len(self.t), "final_position_error_m": float(self.x_ref[-1] - self.output("x")[-1]),
            "position_unit": self.position_unit,
            "max_abs_voltage_V": float(np.abs(self.inputs[:, self.design.input_u]).max()),
            "health": self.health.as_json() if self.health else None, "warnings": list(self.warnings),
            "unmet_substeps": self.unmet.as_json() if self.unmet else None,
            "unfollowed_mode": self.unfollowed.as_json() if self.unfollowed else None,
        }

    def csv(self) -> str:
        """Header ``t, states..., inputs..., outputs..., x_ref``; one row per sample.

        An output that is a state of the same name (the built-in model's ``x``)
        appears once, as that state's column.
        """
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        kept = [k for k, name in enumerate(self.output_names) if name not in self.state_names]
        writer.writerow(["t", *self.state_names, *self.input_names, *(self.output_names[k] for k in kept), "x_ref"])
        table = np.column_stack([self.t, self.states, self.inputs, self.outputs[:, kept], self.x_ref])
        writer.writerows([[repr(float(v)) for v in row] for row in table])
        return buffer.getvalue()


def _progress(done: int, total: int) -> None:
    width = 30
    filled = int(width * done / total)
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {100 * done // total:3d}%")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


@dataclass(frozen=True)
class Plant:
    """What every run of one model structure shares, whatever its parameter values.

    The symbolic state space and the compiled C library, whose parameter
    struct each run fills with its own values (a sweep prepares this once
    per worker and runs many points on it).  ``memo`` keeps, by parameter
    values, the steady-state equations, the rest states found, the numeric
    matrices and the drive's capability (:meth:`steady_equations`,
    :meth:`rest_state`, :meth:`numeric`, :meth:`capability`).
    """

    space: StateSpace
    library: CompiledModel
    memo: dict = field(default_factory=dict, compare=False, repr=False)

    def steady_equations(self, system: SymbolicSystem) -> SteadyEquations:
        """The equations of the rest state and the capability check, lambdified once.

        A linear plant's serve every value set (the parameters are
        arguments); a nonlinear plant, whose runs start from its rest state,
        has one per value set with the values substituted, so that the rest
        state rounds to the last bit as it always has.

        Raises
        ------
        CapabilityError
            When the model lacks U or v.
        """
        key = ("steady",) if self.space.linear else ("steady", _values_key(system))
        if key not in self.memo:
            self.memo[key] = SteadyEquations(system, substituted=not self.space.linear)
        return self.memo[key]

    def constant_terms(self, system: SymbolicSystem) -> ConstantTerms:
        """:func:`~ehspcs_sym.simulate.affine.constant_terms` of the structure, found once."""
        if "constant_terms" not in self.memo:
            self.memo["constant_terms"] = constant_terms(system)
        return self.memo["constant_terms"]

    def constant_vectors(self, system: SymbolicSystem) -> ConstantVectors | None:
        """The constant terms at ``system``'s values (:meth:`ConstantTerms.at`), once per value set; None without any."""
        key = ("constants", _values_key(system))
        if key not in self.memo:
            terms = self.constant_terms(system)
            self.memo[key] = terms.at(system, system.graph.parameter_values) if terms.affine else None
        return self.memo[key]

    def rest_state(self, system: SymbolicSystem, position: float) -> dict[str, float]:
        """:func:`~ehspcs_sym.analysis.capability.rest_state` of ``system`` at ``position``, solved once per value set."""
        key = ("rest", _values_key(system), position)
        if key not in self.memo:
            self.memo[key] = rest_state(system, position, self.steady_equations(system))
        return dict(self.memo[key])

    def capability(self, system: SymbolicSystem, u_max: float, position: float = 0.0) -> Capability | None:
        """:func:`~ehspcs_sym.analysis.capability.capability` of ``system`` at ``u_max`` held at ``position``, its
        holds only (``trace=False``: what the runs' "cannot hold" warnings compare; None where the model has no
        steady state at a drive limit), once per value set, ``u_max`` and position: the holds of one value set at
        several loads share it (it does not depend on the load)."""
        key = ("capability", _values_key(system), u_max, position)
        if key not in self.memo:
            try:
                self.memo[key] = capability(system, u_max, equations=self.steady_equations(system), position=position,
                                            trace=False)
            except CapabilityError:
                self.memo[key] = None
        return self.memo[key]

    def machine_parts(self, system: SymbolicSystem) -> MachineParts:
        """:func:`~ehspcs_sym.simulate.machine_parts.machine_parts` of the structure (its stops and valves, their
        efforts lambdified with the parameters as arguments), found once."""
        if "machine_parts" not in self.memo:
            self.memo["machine_parts"] = machine_parts(system)
        return self.memo["machine_parts"]

    def numeric(self, system: SymbolicSystem, point: Mapping[str, float] | None = None) -> NumericStateSpace:
        """The matrices at ``system``'s values (at ``point`` through :meth:`linearised_at`, for a nonlinear plant),
        evaluated once per value set and point and shared by the runs: their arrays are read-only."""
        key = ("numeric", _values_key(system), None if point is None else tuple(sorted(point.items())))
        if key not in self.memo:
            space = self.space if point is None else self.linearised_at(system, point)
            numeric = space.numeric(system.graph.parameter_values)
            for array in (numeric.A, numeric.B, numeric.C, numeric.D):
                array.setflags(write=False)
            self.memo[key] = numeric
        return self.memo[key]

    def exact_matrices(self, system: SymbolicSystem, point: Mapping[str, float] | None, space: StateSpace,
                       numeric: NumericStateSpace):
        """The exact (or precise) matrices of ``space``, linearised at ``point`` (None: the plant's own) where
        ``numeric`` was, once per value set and point: the holds of one value set at several loads decide their
        creep on the same matrices (the 60 and 90 digit SVDs of a nonlinear model cost a tenth of a second each)."""
        key = ("exact", _values_key(system), None if point is None else tuple(sorted(point.items())))
        if key not in self.memo:
            self.memo[key] = _exact_matrices(system, space, numeric)
        return self.memo[key]

    def linearised_at(self, system: SymbolicSystem, point: Mapping[str, float]) -> StateSpace:
        """:func:`~ehspcs_sym.statespace.linearise` of ``system`` at ``point`` (its law checks there included),
        once per value set and point: the runs that start from one rest state share its matrices' evaluator."""
        key = ("linearised", _values_key(system), tuple(sorted(point.items())))
        if key not in self.memo:
            self.memo[key] = linearise(system, at=point)
        return self.memo[key]


def _exact_matrices(system: SymbolicSystem, space: StateSpace, numeric: NumericStateSpace):
    """:attr:`~ehspcs_sym.analysis.operating_point.Linearisation.exact` of ``space`` at ``system``'s values."""
    from ehspcs_sym.analysis.operating_point import Linearisation

    return Linearisation(system, space, numeric, system.graph.parameter_values).exact


def _values_key(system: SymbolicSystem) -> tuple:
    return tuple(sorted(system.graph.parameter_values.items()))


def prepare_plant(system: SymbolicSystem, structure: str | None = None) -> Plant:
    """Linearise ``system`` and load its compiled library (built once per content hash; ``structure``: the
    graph's :func:`~ehspcs_sym.codegen.build.structure_digest` where the caller has it)."""
    return Plant(linearise(system), build_library(system, structure=structure))


def check_integrator(integrator: str) -> None:
    """Refuse an ``integrator`` that is not one of :data:`INTEGRATORS` (as :func:`simulate` does first)."""
    if integrator not in INTEGRATORS:
        raise EhspcsError(f"unknown integrator {integrator!r}{did_you_mean(integrator, INTEGRATORS)} (valid: {', '.join(INTEGRATORS)})")


def simulate(
    system: SymbolicSystem, scenario: Scenario, options: SimulateOptions = SimulateOptions(), plant: Plant | None = None
) -> Trajectory:
    """Run ``scenario`` on ``system`` under closed-loop position control, in the generated C.

    ``plant`` (from :func:`prepare_plant` on a system of the same structure)
    saves the per-structure work; the values are always ``system``'s.

    Raises
    ------
    SimulationError
        Naming the time and the state when the run diverges; a :class:`StartRefusal` when it cannot start.
    """
    check_integrator(options.integrator)
    energy_log = 0 if options.integrator == "zoh" else power_count(system)  # the Radau loop's
    check_run_memory(scenario.t_end, scenario.h, logged_columns(system) + energy_log, "simulate")  # (auto: counted always)
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        try:
            return _simulate(system, scenario, options, plant)
        except DesignError as exc:
            raise StartRefusal(design_refusal(system, exc)) from None  # nothing was simulated
        except FloatingPointError as exc:
            raise SimulationError(
                f"simulation failed at t = 0 s: numbers overflow or go non-finite ({exc}) while "
                f"preparing the run; check the parameter values (the largest |A| entry is "
                f"{np.abs(linearise(system).numeric(system.graph.parameter_values).A).max():.3g})"
            ) from None


def design_refusal(system: SymbolicSystem, why: DesignError) -> str:
    """The line that refuses a closed loop whose controller cannot be designed: why, in the model's terms (the
    input's name and unit), and the open-loop path, which needs no controller."""
    unit = next((item.unit for item in system.graph.inputs if item.name == "U"), None)
    return (f"{system.graph.source}: the closed-loop position controller cannot be designed for this model with these "
            f"values: {why}; nothing was simulated. The open loop needs no controller: simulate MODEL --input "
            f"'U=step(0, 1)' (U stepped to 1{f' {unit}' if unit else ''} at t = 0)")


def _simulate(system: SymbolicSystem, scenario: Scenario, options: SimulateOptions, plant: Plant | None) -> Trajectory:
    plant = plant or prepare_plant(system)  # a model the generators refuse (a name CasADi reserves) is refused first
    plant_indices(system)  # what the closed loop needs, named before the rest state asks for it
    space = plant.space
    start = np.zeros(len(system.states))
    rest = (scenario.x_start, 0.0)
    linearised = space  # where ``numeric`` is taken: the rest point of a nonlinear or affine model
    point = _held_start(system, scenario, plant)
    if point is None:
        numeric = plant.numeric(system)
    else:  # start held still at the command, and design the controller there (the matrices at 0 are not needed)
        _check_rest_voltage(point["U"], options.u_max, scenario.x_start)
        start = np.array([point[s.name] for s in system.states])
        linearised = plant.linearised_at(system, point)
        numeric = plant.numeric(system, point)
        rest = (scenario.x_start, point["U"])
    integrator = plant_integrator(options.integrator, space.linear)
    if options.min_substeps > 1 and integrator != "radau":
        raise EhspcsError("--min-substeps does not apply to the exact zero-order hold (it has no substeps): it is for "
                          "the Radau samples (a nonlinear model, or --integrator radau)")
    design = design_controller(system, numeric, options.controller, scenario.h, options.u_max, rest=rest)
    if integrator == "zoh" and not space.linear:
        raise EhspcsError("the exact zero-order-hold transition needs a linear model; use --integrator radau")
    constants = plant.constant_vectors(system) if integrator == "zoh" else None
    transition = None
    if constants is not None and constants.has_rates:  # the constant an input held at 1: x+ = Phi x + Gamma u + c_h
        transition = affine_hold(numeric, constants.rates, scenario.h)
    elif integrator == "zoh":
        transition = zero_order_hold(numeric, scenario.h)
    library = plant.library
    library.set_parameters(**system.graph.parameter_values)
    loop = library.closed_loop(design, transition)
    if options.min_substeps > 1:
        loop.min_substeps(options.min_substeps)
    x = start.copy()
    x_ref, load = scenario.command(), scenario.loads()
    total = scenario.samples
    logs = loop.new_logs(total)  # the chunks write their rows of it: nothing is stacked at the end
    energies = loop.new_energy_log(total) if integrator == "radau" else None  # what the loop integrates on its stages
    chunk = max(total // 50, 1000) if options.progress else total
    for start in range(0, total, chunk):
        stop = min(start + chunk, total)
        *_, failed = loop.run(x, x_ref[start:stop], load[start:stop], [log[start:stop] for log in logs],
                              None if energies is None else energies[start:stop])
        if failed is not None:
            k = start + failed
            bad = next((system.states[i].name for i in range(len(x)) if not abs(x[i]) <= 1e300), None)
            where = f"in state {bad} (no longer finite)" if bad else "(the implicit step did not converge)"
            raise SimulationError(f"simulation diverged at t = {k * scenario.h:.6g} s {where}")
        if options.progress:
            _progress(stop, total)
    states, inputs, outputs = (log[:, :size] for log, size in zip(logs, (len(system.states), len(system.inputs), len(system.outputs))))
    logged = None if energies is None else IntervalEnergies(energies[:-1], _values_key(system))  # the last row: after the end
    record = loop.advance_record() if integrator == "radau" else None
    trajectory = Trajectory(
        scenario, design, integrator, scenario.times(), states, inputs, outputs, x_ref,
        tuple(s.name for s in system.states), system.inputs, system.output_names, interval_energies=logged,
        constants=constants,
        unmet=None if record is None else unmet_substeps(record, scenario.h, tuple(s.name for s in system.states), states),
        unfollowed=None if record is None else unfollowed_mode(numeric, scenario.h, total, record.kept),
        min_substeps=options.min_substeps, position_unit=_position_unit(system),
    )
    health = loop_health(trajectory)
    trajectory = replace(trajectory, health=health)
    parts = plant.machine_parts(system)
    stops = bool(parts.stops)  # end_stop instances: the linear creep estimate ignores the stops, not made for them
    notes = [design.fit_warning] * bool(design.fit_warning)
    notes += health_warnings(health, options.u_max, design.i_max, trajectory.position_unit, scenario.h)
    notes += [] if stops else physics_warnings(  # with stops, machine_events says what happened instead
        trajectory, numeric, system, linearised, None if point is not None else plant.constant_terms(system),
        lambda: plant.exact_matrices(system, point, linearised, numeric))
    notes += [trajectory.unmet.warning()] if trajectory.unmet and trajectory.unmet.matters else []
    notes += [trajectory.unfollowed.warning()] if trajectory.unfollowed else []
    notes += machine_events(system, trajectory, options.u_max, plant.capability, parts)
    return replace(trajectory, warnings=tuple(specific_first(notes)))


def specific_first(notes: list[str]) -> list[str]:
    """``notes`` without "not settled" where "the drive cannot hold" states the final error's cause (whichever
    of :func:`physics_warnings` and :func:`~ehspcs_sym.simulate.events.machine_events` said it, a linear model
    or a nonlinear one)."""
    if any(note.startswith("the drive cannot hold") for note in notes):
        return [note for note in notes if not note.startswith("not settled")]
    return notes


def _position_unit(system: SymbolicSystem) -> str:
    """The unit the warnings give a position error in: the model's (``rad`` for an angle; ``m`` for the paper's)."""
    from ehspcs_sym.analysis.rod_force import drive_units

    return drive_units(system).position


def _check_rest_voltage(u_rest: float, u_max: float, position: float) -> None:
    """Refuse a start held at rest by a voltage beyond the drive's limit: such a state (a weight the drive
    cannot hold, a rotor spinning faster than the limit can keep it) was never reached by the limited drive, and
    the run's energies would spend what the supply never gave.

    Raises
    ------
    StartRefusal
        When ``|u_rest|`` exceeds ``u_max`` beyond rounding.
    """
    if abs(u_rest) > u_max * (1 + 1e-12):
        raise StartRefusal(
            f"the drive cannot hold the model's own constant load still at x = {position:g} m: that needs "
            f"U = {u_rest:.4g} V, beyond the {u_max:g} V limit, so no run can start from that rest",
            advice=[("--u-max", " (raise --u-max or lighten the load)"),
                    ("--grid", f" (lighten the load or change the values that set it, --set or the swept ones: a sweep "
                               f"runs at {u_max:g} V, it has no --u-max)")])


def _held_start(system: SymbolicSystem, scenario: Scenario, plant: Plant) -> dict[str, float] | None:
    """The rest state a run starts from: a nonlinear model's, or an affine one's (a constant source: a weight
    is held from the start), whose zero state is not at rest; None for a linear model without constant rates,
    whose zero state is its rest.  A model without a load input ``F`` has its rest with no load all the same.

    Raises
    ------
    StartRefusal
        Where the model has no rest state at the command: a run never starts silently from another state
        (from the zero state a weight falls before the controller acts).
    """
    if plant.space.linear and not plant.constant_terms(system).rates:
        return None
    try:
        return plant.rest_state(system, scenario.x_start)
    except CapabilityError as exc:
        kind = "nonlinear" if not plant.space.linear else "affine (a constant source)"
        raise StartRefusal(
            f"{exc.problems[0]}; a closed-loop run of a {kind} model starts held still at its rest state "
            f"(v = 0 at x = {scenario.x_start:g} m, no external load), and none was found there") from None


def physics_warnings(trajectory: Trajectory, numeric, system: SymbolicSystem, space: StateSpace,
                     constants: ConstantTerms | None = None, exact: Callable[[], object] | None = None) -> list[str]:
    """A plain statement when the drive cannot hold the load (the saturation is :mod:`~ehspcs_sym.simulate.health`'s):
    :func:`~ehspcs_sym.simulate.holding.pushed_back_speed`, decided on the exact matrices of ``space``
    (linearised where ``numeric`` was) when doubles cannot tell it from rounding; ``constants``: those of a
    linear affine model (its ``f(0, 0)``); ``exact``: gives those matrices (default: made here, for this call only)."""
    from ehspcs_sym.simulate.holding import HoldQuestion, creep_signs, pushed_back_speed

    d = trajectory.design
    notes = []
    load = trajectory.scenario.load
    if load and d.input_load >= 0:
        exact = exact or (lambda: _exact_matrices(system, space, numeric))
        question = HoldQuestion((d.input_u, d.input_load), d.output_v, d.u_max, load, d.u_rest,
                                _constant_rates(system, constants))
        pushed = pushed_back_speed(numeric, question, exact)
        if pushed:
            # no cause is named: whether the leakage, the copper loss or the back-EMF uses up the voltage depends
            # on the values (Table 1's: leakage; the fit to Table 2's: the holding current's copper loss)
            from ehspcs_sym.analysis.rod_force import drive_units

            units = drive_units(system)
            volts, moves = _held_against(trajectory, d, creep_signs(numeric, question))
            notes.append(
                f"the drive cannot hold {force_text(load, 4, units.load)}: even at {volts:g} V the load {moves} the "
                f"{'shaft' if units.rotary else 'piston'} {'back' if moves == 'pushes' else 'forward'} at {pushed:.3g} "
                f"{units.speed} (its steady speed at full voltage under this load); the position error at the end is "
                f"{trajectory.x_ref[-1] - trajectory.output('x')[-1]:.3g} {units.position}"
            )
    return notes


def _held_against(trajectory: Trajectory, design: ControllerDesign, signs: tuple[int, int] | None) -> tuple[float, str]:
    """The limit voltage that opposes the load (``+u_max`` or ``-u_max``) and how the load moves the piston against
    it: ``"pushes"`` (back, to negative speeds) or ``"pulls"`` (forward).  From ``signs``, the model's
    (:func:`~ehspcs_sym.simulate.holding.creep_signs`: speed, voltage); where the doubles cannot tell them, from the
    run: the sign of its last voltage and of the speed over its last tenth."""
    if signs is not None:
        speed, voltage = signs
        return voltage * design.u_max, "pulls" if speed > 0 else "pushes"
    u_end = float(trajectory.inputs[-1, design.input_u])
    tail = float(np.mean(trajectory.outputs[-max(len(trajectory.t) // 10, 1):, design.output_v]))
    forward = tail > 0 if tail != 0 else trajectory.scenario.load < 0
    volts = -design.u_max if (u_end < 0 if u_end != 0 else forward) else design.u_max
    return volts, "pulls" if forward else "pushes"


def _constant_rates(system: SymbolicSystem, constants: ConstantTerms | None) -> tuple[np.ndarray, float] | None:
    """``(c, v0)`` of an affine model at ``system``'s values (None without constant terms)."""
    if constants is None or not constants.affine:
        return None
    vectors = constants.at(system, system.graph.parameter_values)
    return vectors.rates, float(vectors.outputs[system.output_names.index("v")]) if "v" in system.output_names else 0.0
