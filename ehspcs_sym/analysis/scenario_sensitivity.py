"""Closed-loop sensitivities of a scenario's stage energies and efficiencies: CasADi AD of what ``energy`` reports.

``ehspcs-gen energy --set P=theta`` runs the scenario in closed loop (the
controller designed for ``theta``, the plant stepped by its exact
zero-order-hold transition) and integrates every power exactly over each
sample interval (Van Loan's interval Gramian, :func:`~ehspcs_sym.analysis.energy.interval_gramian`).
This module differentiates that very number:

* the closed loop as one CasADi expression (:mod:`ehspcs_sym.analysis.casadi_loop`,
  the law of the generated C written in CasADi and checked against it sample by
  sample), a function of the parameters ``theta`` and of the controller
  design ``d``;
* ``E_q = sum(Q_q(theta) * X)`` with ``X = integral_0^h exp(M t) G exp(M^T t) dt``,
  ``G = sum_k z_k z_k^T`` over the intervals and ``M = [[A, B], [0, 0]]``:
  Van Loan's block exponential of the balanced generator (Taylor, then the
  doublings ``X(2 tau) = X(tau) + Phi X(tau) Phi^T``), ``Q_q`` half the
  Hessian of each power (the powers of a linear model are quadratic forms);
* the design ``d(theta)`` (the reduced model and observer from the model's
  eigen-decomposition, which CasADi cannot express) by central differences
  of :func:`~ehspcs_sym.simulate.controllers.design_controller` at relative
  steps of :data:`DESIGN_STEP` and half of it, Richardson-extrapolated (a
  smooth function: the error is about ``DESIGN_STEP**4``), then ``dE/dtheta = dE/dtheta|_d + dE/dd . dd/dtheta`` by
  forward AD along ``(e_j, dd/dtheta_j)``;
* an affine model (a constant source, ``docs/affine.md``): ``c`` is one more
  column of the generator, held at 1 (``z = [x; u; 1]``, each power a quadratic
  form of it), and its run starts held at its rest state ``x_0(theta)``, whose
  derivatives are central differences of the rest-state solve as the design's
  (:func:`start_state`).

The closed loop is smooth only between switches of the law (the voltage
limit, the current and speed window, the sliding layer, the fuzzy ramps,
the anti-windup).  The derivative is printed only when the loop takes the
same branch at every sample at ``theta_j (1 +- CHECK_STEP)`` as at
``theta_j`` (and when ``--set`` accepts both values); otherwise
:class:`NoDerivative` says which switch moved, and no number is given.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import casadi
import numpy as np

from ehspcs_sym.analysis.casadi_loop import (BRANCHES, LOAD, STRUCTURE_FIELDS, ClosedLoopGraph, DesignVector, StartState,
                                             closed_loop_graph, taylor_expm)
from ehspcs_sym.analysis.linear import AnalysisError
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.statespace import StateSpace

DESIGN_STEP = 1e-3
"""Relative step of the central differences of the controller design (absolute for a parameter at 0)."""
CHECK_STEP = 1e-4
"""Relative step at which the loop must take the same branches for the derivative to be given."""


class NoDerivative(AnalysisError):
    """The closed loop is not differentiable there (a switch of the law moves within the check step)."""


@dataclass(frozen=True)
class StageSensitivity:
    name: str
    energy_J: float
    efficiency: float
    d_energy: dict[str, float]
    d_efficiency: dict[str, float]
    normalised: dict[str, float | None]  # (theta / E) dE/d theta

    def as_json(self) -> dict:
        return {"name": self.name, "energy_J": self.energy_J, "efficiency": self.efficiency,
                "d_energy": self.d_energy, "d_efficiency": self.d_efficiency, "normalised": self.normalised}


@dataclass(frozen=True)
class LoopSettings:
    """What the ``energy`` run is: the scenario and the controller options (as ``simulate``); ``steady``: the
    rest state's equations of an affine model (``capability.SteadyEquations``, value-free: one for every value set)."""

    scenario: object
    controller: str = "smc"
    u_max: float = 380.0
    check_step: float = CHECK_STEP
    steady: object = field(default=None, compare=False, repr=False)


def rest_point(system: SymbolicSystem, values: Mapping[str, float], settings: LoopSettings) -> dict[str, float] | None:
    """The rest state (states and ``U``) ``simulate`` starts a linear affine model from at ``values``; None where it
    starts from the zero state (no constant rate: the zero state is at rest).

    Raises
    ------
    AnalysisError
        Where the model has no rest state at these values (``simulate`` refuses that run too: it never starts
        from the zero state instead).
    """
    from ehspcs_sym.analysis.capability import CapabilityError, SteadyEquations, rest_state
    from ehspcs_sym.simulate.affine import constant_terms

    if settings.steady is None and not constant_terms(system).rates:
        return None
    values = {name: value for name, value in values.items() if name in system.graph.parameter_values}
    try:
        equations = settings.steady or SteadyEquations(system)  # value-free, as simulate's for a linear plant
        return rest_state(replace(system, graph=system.graph.with_parameter_values(values)), settings.scenario.x_start, equations)
    except CapabilityError as exc:
        raise AnalysisError(f"{exc.problems[0]}; the run starts held still at its rest state (v = 0 at x = "
                            f"{settings.scenario.x_start:g} m, no external load), and none was found there") from None


def design_at(system: SymbolicSystem, space: StateSpace, values: Mapping[str, float], settings: LoopSettings):
    """The controller ``simulate`` designs for a linear model with ``values`` (an affine one's with its rest voltage)."""
    from ehspcs_sym.simulate.controllers import design_controller

    point = rest_point(system, values, settings)
    values = {name: value for name, value in values.items() if name in system.graph.parameter_values}
    valued = replace(system, graph=system.graph.with_parameter_values(values))
    s = settings.scenario
    rest = (s.x_start, 0.0 if point is None else point["U"])
    return design_controller(valued, space.numeric(values), settings.controller, s.h, settings.u_max, rest=rest)


def start_state(system: SymbolicSystem, values: Mapping[str, float], wrt: Sequence[str], settings: LoopSettings
                ) -> StartState | None:
    """The rest state the run starts from and its derivatives w.r.t. ``wrt`` (central differences at
    :data:`DESIGN_STEP` and half of it, Richardson-extrapolated, as :func:`design_derivatives`); None for a run
    from the zero state."""
    def state(at: Mapping[str, float]) -> np.ndarray:
        try:
            point = rest_point(system, at, settings)
        except AnalysisError:
            point = None
        if point is None:
            raise NoDerivative("the rest state the run starts from is not found near these values")
        return np.array([point[s.name] for s in system.states])

    if rest_point(system, values, settings) is None:
        return None
    columns = []
    for name in wrt:
        if name not in system.parameters:  # the load: the rest state is the one without it
            columns.append(np.zeros(len(system.states)))
            continue
        step = _step(values[name], DESIGN_STEP)
        coarse, fine = ((state({**values, name: values[name] + size}) - state({**values, name: values[name] - size})) / (2 * size)
                        for size in (step, step / 2))
        columns.append((4 * fine - coarse) / 3)
    slopes = np.column_stack(columns) if columns else np.zeros((len(system.states), 0))
    return StartState(state(values), slopes, np.array([values[p] for p in wrt], dtype=float))


def _step(value: float, relative: float) -> float:
    return relative * (abs(value) if value != 0 else 1.0)


def design_derivatives(system, space, values, wrt, settings, vector: DesignVector) -> np.ndarray:
    """``dd/dtheta`` (one column per parameter): central differences at :data:`DESIGN_STEP` and half of it,
    Richardson-extrapolated (error about ``DESIGN_STEP**4``); the design must keep its structure and the
    two differences agree (a smooth design), else :class:`NoDerivative`."""
    nominal = design_at(system, space, values, settings)
    columns = []
    for name in wrt:
        if name not in system.parameters:  # the load: the design does not see it
            columns.append(np.zeros(len(vector.names)))
            continue
        step = _step(values[name], DESIGN_STEP)
        differences = []
        for size in (step, step / 2):
            sides = []
            for sign in (1, -1):
                side = design_at(system, space, {**values, name: values[name] + sign * size}, settings)
                structure = [f for f in STRUCTURE_FIELDS if getattr(side, f) != getattr(nominal, f)]
                if DesignVector.of(side).names != vector.names or structure:
                    raise NoDerivative(f"no derivative w.r.t. {name}: the controller design changes its structure "
                                       f"within {DESIGN_STEP:g} of {values[name]:g} ({', '.join(structure) or 'its limits'})")
                sides.append(DesignVector.of(side).values)
            differences.append((sides[0] - sides[1]) / (2 * size))
        coarse, fine = differences
        extrapolated = (4 * fine - coarse) / 3
        if np.any(np.abs(coarse - fine) > 1e-3 * np.abs(extrapolated) + 1e-9 * np.abs(vector.values) / step):
            raise NoDerivative(f"no derivative w.r.t. {name}: the controller design is not smooth within "
                               f"{DESIGN_STEP:g} of {values[name]:g}")
        columns.append(extrapolated)
    return np.column_stack(columns) if columns else np.zeros((len(vector.names), 0))


def _power_forms(system: SymbolicSystem, values: Mapping[str, float], wrt: Sequence[str], theta: casadi.SX,
                 held_one: int = 0) -> casadi.Function:
    """``theta -> [Q_1, ..., Q_k]`` (each ``(n+m)^2``, column-major): half the Hessians of the powers ``energy`` integrates.

    ``held_one``: of ``z = [x; u; 1]`` (an affine model's), ``Q = [[H/2, g/2], [g^T/2, P(0)]]`` with ``g`` the
    gradient at ``z = 0``: a constant source's power, linear in ``z``, is a cross term with the 1.
    """
    from ehspcs_sym.analysis.energy import energy_terms
    from ehspcs_sym.codegen.casadi_functions import to_casadi

    terms = energy_terms(system)
    if any(terms.form(k, bool(held_one)).rest != 0 for k in range(len(terms.powers))):
        raise AnalysisError("a power of this model is not a quadratic form of the states and inputs: no exact energies to differentiate")
    variables = [*system.state_symbols, *system.input_symbols]
    z = casadi.SX.sym("z", len(variables))
    table = {make_symbol(p): (theta[list(wrt).index(p)] if p in wrt else casadi.SX(values[p])) for p in system.parameters}
    table.update({v: z[k] for k, v in enumerate(variables)})
    forms = []
    for power in terms.powers:
        expression = to_casadi(power, table)
        hessian, gradient = casadi.hessian(expression, z)
        form = hessian / 2
        if held_one:
            at_zero = casadi.Function("at_zero", [z, theta], [gradient, expression])(casadi.DM.zeros(len(variables)), theta)
            form = casadi.blockcat([[form, at_zero[0] / 2], [at_zero[0].T / 2, at_zero[1]]])
        forms.append(casadi.reshape(form, -1, 1))
    return casadi.Function("power_forms", [theta], [casadi.horzcat(*forms)])


def interval_energies(graph: ClosedLoopGraph, forms: casadi.Function, normaliser: float) -> casadi.MX:
    """``sum(Q_q * X)`` for every power: the exact integrals over the run's intervals (the dual Gramian ``X``)."""
    size = graph.states + graph.inputs + graph.held_one
    samples = graph.z[:, : graph.z.size2() - 1]  # interval k starts at sample k; the last sample starts none
    if graph.held_one:
        samples = casadi.vertcat(samples, casadi.DM.ones(1, samples.size2()))
    outer = np.outer(graph.scaling, graph.scaling)
    gram = casadi.mtimes(samples, samples.T) * casadi.DM(graph.tau / outer / normaliser)
    block = casadi.blockcat([[-graph.balanced, gram], [casadi.MX(size, size), graph.balanced.T]])
    base = taylor_expm(graph.balanced, size, 0)
    x = casadi.mtimes(base, taylor_expm(block, 2 * size, 0)[:size, size:])
    phi = base
    for _ in range(graph.doublings):
        x = x + casadi.mtimes(casadi.mtimes(phi, x), phi.T)
        phi = casadi.mtimes(phi, phi)
    gramian = (x + x.T) / 2 * casadi.DM(outer * normaliser)
    return casadi.mtimes(forms(graph.theta).T, casadi.reshape(gramian, -1, 1))


def _branch_change(run: casadi.Function, reference: np.ndarray, theta, design, h: float) -> str | None:
    branches = np.array(run(theta, design)[1])
    moved = np.argwhere(branches != reference)
    if moved.size == 0:
        return None
    row, sample = moved[0]
    return f"the {BRANCHES[row]} switches at sample {sample} (t = {sample * h:.6g} s)"


def closed_loop_sensitivities(system: SymbolicSystem, space: StateSpace, values: dict[str, float], wrt: Sequence[str],
                              settings: LoopSettings) -> tuple[StageSensitivity, ...]:
    """Stage energies, efficiencies and their closed-loop derivatives w.r.t. ``wrt`` (see the module docstring).

    Raises
    ------
    NoDerivative
        Where a switch of the law moves within :data:`CHECK_STEP`, ``--set``
        refuses a value within it, or the design changes its structure.
    AnalysisError
        For a nonlinear model or one without stages.
    """
    if not system.stage_names:
        raise AnalysisError("the model declares no [stages]: there are no stage energies")
    scenario = settings.scenario
    values = {**values, LOAD: scenario.load} if LOAD in wrt and LOAD not in system.parameters else dict(values)
    settings = _with_steady_equations(system, settings)
    design = design_at(system, space, values, settings)
    graph = closed_loop_graph(system, space, values, wrt, design, scenario, start=start_state(system, values, wrt, settings))
    theta0, design0 = np.array([values[p] for p in wrt], dtype=float), graph.vector.values
    run = graph.function()
    reference_z, reference_branches = (np.array(v) for v in run(theta0, design0))
    _refuse_at_switches(system, space, values, wrt, settings, run, reference_branches)
    slopes = design_derivatives(system, space, values, wrt, settings, graph.vector)
    samples = reference_z[:, :-1]
    if graph.held_one:
        samples = np.vstack([samples, np.ones((1, samples.shape[1]))])
    outer = np.outer(graph.scaling, graph.scaling)
    normaliser = 2 * max(float(np.abs(samples @ samples.T * graph.tau / outer).sum(axis=1).max()), 1e-300)
    forms = _power_forms(system, values, wrt, casadi.SX.sym("theta", len(wrt)), graph.held_one)
    energies = interval_energies(graph, forms, normaliser)
    first = 2 + len(system.resistors)  # the stages follow the sources' sums and the resistors (power_balance.py)
    stages = energies[first : first + len(system.stage_names)]
    efficiencies = stages / stages[0]
    outputs = casadi.Function("stage_energies", [graph.theta, graph.design], [stages, efficiencies])
    w = casadi.MX.sym("w", len(wrt))
    along = casadi.vertcat(*outputs(casadi.DM(theta0) + w, casadi.DM(design0) + casadi.mtimes(casadi.DM(slopes), w)))
    value, slope = (np.array(v) for v in casadi.Function("total", [w], [along, casadi.jacobian(along, w)])(np.zeros(len(wrt))))
    count = len(system.stage_names)
    e, eta, d_e, d_eta = value[:count], value[count:], slope[:count], slope[count:]
    result = []
    for k, name in enumerate(system.stage_names):
        energy = float(e[k, 0])
        d_energy = {p: float(d_e[k, j]) for j, p in enumerate(wrt)}
        result.append(StageSensitivity(
            name, energy, float(eta[k, 0]), d_energy, {p: float(d_eta[k, j]) for j, p in enumerate(wrt)},
            {p: None if energy == 0 else values[p] * d_energy[p] / energy for p in wrt},
        ))
    return tuple(result)


def _with_steady_equations(system: SymbolicSystem, settings: LoopSettings) -> LoopSettings:
    """``settings`` with the rest state's equations of an affine model prepared once (every rest state of the
    derivatives and checks solves them at its own values)."""
    from ehspcs_sym.analysis.capability import CapabilityError, SteadyEquations
    from ehspcs_sym.simulate.affine import constant_terms

    if settings.steady is not None or not constant_terms(system).rates:
        return settings
    try:
        return replace(settings, steady=SteadyEquations(system))
    except CapabilityError:
        return settings


def _refuse_at_switches(system, space, values, wrt, settings, run, reference) -> None:
    """:class:`NoDerivative` unless ``--set`` accepts ``theta_j (1 +- check_step)`` and the loop keeps its branches there."""
    from ehspcs_sym.errors import ModelError
    from ehspcs_sym.laws import check_laws
    from ehspcs_sym.model.checks import override_parameters

    reference_size = run.size1_in(1)
    for name in wrt:
        delta = _step(values[name], settings.check_step)
        for sign in (1, -1):
            moved = {**values, name: values[name] + sign * delta}
            try:
                if name in system.parameters:
                    check_laws(replace(system, graph=override_parameters(system.graph, {name: moved[name]})))
            except ModelError as exc:
                raise NoDerivative(f"no derivative w.r.t. {name}: {name} = {moved[name]:.6g} (within {settings.check_step:g} of "
                                   f"{values[name]:g}) is refused by --set: {exc.summary()}") from None
            design = DesignVector.of(design_at(system, space, moved, settings))
            if len(design.names) != reference_size:
                raise NoDerivative(f"no derivative w.r.t. {name}: the controller design changes its structure within "
                                   f"{settings.check_step:g} of {values[name]:g}")
            theta = [moved[p] for p in wrt]
            change = _branch_change(run, reference, theta, design.values, settings.scenario.h)
            if change is not None:
                raise NoDerivative(f"no derivative w.r.t. {name} at {values[name]:g}: the closed loop is not smooth "
                                   f"within {settings.check_step:g} of it ({change} at {name} = {moved[name]:.9g})")


def run_scenario_sensitivities(system: SymbolicSystem, space: StateSpace, values: dict[str, float], wrt: Sequence[str],
                               scenario_name: str, t_end: float | None = None, load: float | None = None
                               ) -> tuple[StageSensitivity, ...]:
    """The closed-loop sensitivities of ``scenario_name`` (default controller and voltage limit, as ``energy``)."""
    from ehspcs_sym.simulate.scenarios import scenario

    chosen = scenario(scenario_name).with_options(t_end=t_end, load=load)
    return closed_loop_sensitivities(system, space, values, wrt, LoopSettings(chosen))
