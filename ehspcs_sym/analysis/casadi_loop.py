"""The closed loop of ``simulate`` (linear plant, exact zero-order hold) as one CasADi expression.

What the generated C loop does sample by sample (``templates/closed_loop.c.j2``
with ``runtime/ehspcs_rt_control.c``, in Python :class:`~ehspcs_sym.simulate.controllers.PythonController`),
written in CasADi so that it can be differentiated:

* the plant: ``x_(k+1) = Phi x_k + Gamma u_k`` with ``[[Phi, Gamma], [0, I]] =
  expm([[A, B], [0, 0]] h)`` (an affine model's constant ``c`` one more input held
  at 1, ``+ c_h`` from ``expm([[A, B, c], [0, 0, 0]] h)``, its run from the rest
  state the C loop starts from: :class:`StartState`), ``A, B`` the model's symbolic entries translated
  to CasADi (``codegen.casadi_functions.to_casadi``), the exponential by a
  degree-18 Taylor polynomial of the LAPACK-balanced generator scaled by
  ``2**-k``, then ``k`` squarings (the plan of
  :func:`~ehspcs_sym.simulate.integrators.zero_order_hold`);
* the measurements ``y_k = C x_k + D u_(k-1)`` (the outputs with the input
  still held), the controller's law on them (:func:`_law`: the observer of
  the acceleration, the sliding surface, the fuzzy gain, the current and
  speed window, the voltage limit; or the PI law with its anti-windup), and
  ``u_k`` = (voltage, load);
* ``mapaccum`` over the samples.

The controller's numbers are the fields of the
:class:`~ehspcs_sym.simulate.controllers.ControllerDesign`: every finite
float field (and each entry of the observer's matrices) is an input of the
CasADi function, so the loop is differentiated with respect to them too;
integer fields and infinite limits are structure (a limit that is off).

Every non-smooth operation of the law reports which branch it took at
each sample (:data:`BRANCHES` rows of the ``branches`` output): two runs whose
branches agree sample for sample lie on one smooth piece of the closed loop.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import casadi
import numpy as np

from ehspcs_sym.analysis.linear import AnalysisError
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.simulate.controllers import ControllerDesign
from ehspcs_sym.statespace import StateSpace

TAYLOR_DEGREE = 18
STRUCTURE_FIELDS = ("kind", "input_u", "input_load", "output_x", "output_v", "output_i", "output_omega")
BRANCHES = ("voltage limit", "current window", "speed taper (high)", "speed taper (low)",
            "boundary layer |s| >= phi", "fuzzy rule ramp", "anti-windup")
"""The switches of the law.  ``|s|`` itself is none: it enters only through
``large(|s|) * sat(s/phi)``, which is ``f(|s|) s / phi`` inside the layer and so
has a derivative at ``s = 0``."""
_CARRIED = 7  # z (3), s_prev, integral, u_prev, load_prev
LOAD = "load"
"""The name that stands for the scenario's load force [N] among the variables (unless the model has such a parameter)."""


@dataclass(frozen=True)
class DesignVector:
    """The design's numbers that are inputs of the CasADi loop: ``names[k]`` is ``field`` or ``field[i]``."""

    names: tuple[str, ...]
    values: np.ndarray

    @staticmethod
    def of(design: ControllerDesign) -> "DesignVector":
        names, values = [], []
        for item in fields(design):
            value = getattr(design, item.name)
            if item.name in STRUCTURE_FIELDS:
                continue
            if isinstance(value, tuple):
                names += [f"{item.name}[{i}]" for i in range(len(value))]
                values += [float(v) for v in value]
            elif isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value):
                names.append(item.name)
                values.append(float(value))
        return DesignVector(tuple(names), np.array(values))


def taylor_expm(matrix: casadi.MX, size: int, doublings: int) -> casadi.MX:
    """``expm(matrix * 2**doublings)`` for ``|matrix| <= 1/2``: a Taylor polynomial, then squarings."""
    term = casadi.MX.eye(size)
    total = casadi.MX.eye(size)
    for order in range(1, TAYLOR_DEGREE + 1):
        term = casadi.mtimes(term, matrix) / order
        total = total + term
    for _ in range(doublings):
        total = casadi.mtimes(total, total)
    return total


def symbolic_matrices(space: StateSpace, table: Mapping) -> dict[str, casadi.SX]:
    """``A, B, C, D`` with the model's entries in CasADi (``table``: parameter symbol -> SX)."""
    from ehspcs_sym.codegen.casadi_functions import to_casadi

    result = {}
    for name in ("A", "B", "C", "D"):
        rows, cols = space.shape(name)
        matrix = casadi.SX(rows, cols)
        for (i, j), entry in space.entries[name].items():
            matrix[i, j] = to_casadi(entry, table)
        result[name] = matrix
    return result


class _Design:
    """The design's fields inside the CasADi law: symbols for the vector's entries, the rest as numbers."""

    def __init__(self, design: ControllerDesign, vector: DesignVector, symbols: casadi.SX):
        self.design = design
        self._index = {name: k for k, name in enumerate(vector.names)}
        self._symbols = symbols

    def __getattr__(self, name: str):
        index = self.__dict__["_index"]
        if name in index:
            return self._symbols[index[name]]
        return getattr(self.__dict__["design"], name)

    def matrix(self, name: str, rows: int, cols: int) -> casadi.SX:
        entries = [self._symbols[self._index[f"{name}[{i}]"]] for i in range(rows * cols)]
        return casadi.reshape(casadi.vertcat(*entries), cols, rows).T  # row-major


def _clamp(value, low, high):
    """The C runtime's ``value > high ? high : (value < low ? low : value)``, and which branch it took."""
    return (casadi.if_else(value > high, high, casadi.if_else(value < low, low, value)),
            casadi.if_else(value > high, 1, casadi.if_else(value < low, -1, 0)))


def _law(d: _Design, carried: casadi.SX, first: casadi.SX, measured: dict):
    """One sample of the controller: ``(voltage, carried state after it, branch codes)``.

    ``measured``: ``e, x, v, i, omega, load``; ``carried``: the observer's
    ``z``, ``s_prev``, the PI integral, the previous voltage and load.
    """
    z, s_prev, integral, u_prev, load_prev = carried[0:3], carried[3], carried[4], carried[5], carried[6]
    e, v = measured["e"], measured["v"]
    codes = [casadi.SX(0)] * len(BRANCHES)

    def limit(u):
        if d.output_i >= 0:
            emf = d.current_emf * measured["omega"]
            i_high, i_low = d.i_max, -d.i_max
            if math.isfinite(d.design.omega_max):  # structure: a speed limit is given
                high_ramp, codes[2] = _clamp((d.omega_max - measured["omega"]) / d.speed_band, 0.0, 1.0)
                low_ramp, codes[3] = _clamp((d.omega_max + measured["omega"]) / d.speed_band, 0.0, 1.0)
                i_high, i_low = i_high * high_ramp, i_low * low_ramp
            high = (i_high - d.current_alpha * measured["i"]) / d.current_gain + emf
            low = (i_low - d.current_alpha * measured["i"]) / d.current_gain + emf
            u, codes[1] = _clamp(u, low, high)
        u, codes[0] = _clamp(u, -d.u_max, d.u_max)
        return u

    if d.kind == "pi":
        raw = d.u_rest + d.kp * e + d.ki * integral
        u = limit(raw)
        integrate = casadi.logic_or(raw == u, (raw - u) * e < 0)
        codes[6] = integrate
        integral = casadi.if_else(integrate, integral + e * d.h, integral)
        s = s_prev
    else:
        inputs = casadi.vertcat(u_prev - d.u_rest, load_prev, measured["x"] - d.x_rest, v)
        observed = casadi.mtimes(d.matrix("observer_phi", 3, 3), z) + casadi.mtimes(d.matrix("observer_gamma", 3, 4), inputs)
        z = casadi.if_else(first, casadi.vertcat(v, 0, 0), observed)
        a = z[1]
        s = -a - 2.0 * d.lam * v + d.lam * d.lam * e
        s_rate = casadi.if_else(first, 0, (s - s_prev) / d.h)
        large, codes[4] = _clamp(casadi.fabs(s) / d.phi, 0.0, 1.0)
        leaving, codes[5] = _clamp(0.5 + s * s_rate / (d.phi * d.phi * d.rate_scale), 0.0, 1.0)
        weights = (large * leaving, large * (1 - leaving), (1 - large) * leaving, (1 - large) * (1 - leaving))
        gains = (d.gain_big, d.gain_medium, d.gain_medium, d.gain_small)
        gain = d.k0 * sum(w * g for w, g in zip(weights, gains)) / sum(weights)
        switching, _ = _clamp(s / d.phi, -1.0, 1.0)
        u = d.u_rest + ((d.a2 - 2.0 * d.lam) * a + (d.a1 - d.lam * d.lam) * v + d.a0 * (measured["x"] - d.x_rest)
                        - d.b_load * measured["load"] - z[2] + gain * switching) / d.b
        u = limit(u)
    carried = casadi.vertcat(z, s, integral, u, measured["load"])
    return u, carried, casadi.vertcat(*codes)


@dataclass(frozen=True)
class StartState:
    """Where the run starts, to first order in ``theta``: ``x_0(theta) = x0 + slopes (theta - theta0)``.

    An affine model's run starts held at its rest state (``capability.rest_state``, solved numerically per
    value set); ``slopes`` are its derivatives (central differences), so the derivatives at ``theta0`` are
    exact to those differences' error and the value there is the run's own.
    """

    x0: np.ndarray
    slopes: np.ndarray
    theta0: np.ndarray


@dataclass(frozen=True)
class ClosedLoopGraph:
    """The closed loop as CasADi MX expressions of ``theta`` (the parameters ``wrt``) and ``design``, with
    the balancing plan of its transition (``h = tau * 2**doublings``).

    Attributes
    ----------
    theta, design
        The MX inputs (``design`` in the order of ``vector.names``).
    z
        ``(x_k; u_k)`` of every sample as columns (the state at ``t_k``, the input held over ``[t_k, t_k+1)``).
    branches
        One row per :data:`BRANCHES` entry, one column per sample: -1, 0 or 1.
    balanced
        ``D^-1 [[A, B], [0, 0]] D tau``, the balanced generator over the first
        of ``doublings`` halvings of ``h`` (``scaling`` is ``D``).
    """

    theta: casadi.MX
    design: casadi.MX
    z: casadi.MX
    branches: casadi.MX
    balanced: casadi.MX
    scaling: np.ndarray
    tau: float
    doublings: int
    vector: DesignVector
    wrt: tuple[str, ...]
    states: int
    inputs: int
    held_one: int = 0  # 1 for an affine model: the generator is that of z = [x; u; 1]

    def function(self) -> casadi.Function:
        """``(theta, design) -> (z, branches)``."""
        return casadi.Function("closed_loop_run", [self.theta, self.design], [self.z, self.branches],
                               ["theta", "design"], ["z", "branches"])


def closed_loop_graph(system: SymbolicSystem, space: StateSpace, values: Mapping[str, float], wrt: Sequence[str],
                      design: ControllerDesign, scenario, transition: tuple[np.ndarray, ...] | None = None,
                      start: StartState | None = None) -> ClosedLoopGraph:
    """The closed loop of ``scenario`` from rest, in CasADi, as a function of the parameters ``wrt`` and the design.

    ``wrt`` may name :data:`LOAD`, the scenario's constant load force.

    ``transition``: fixed ``(Phi, Gamma)`` (an affine model's ``(Phi, Gamma, c_h)``) instead of the CasADi
    exponential (to compare the law alone with the C loop's, on the same matrices).  ``start``: the state the
    run starts from (default the zero state).
    """
    from ehspcs_sym.simulate.integrators import augmented_generator, balance, squaring_plan

    if not space.linear:
        raise AnalysisError("closed-loop scenario sensitivities need a linear model (the exact zero-order hold)")
    from ehspcs_sym.simulate.affine import constant_terms

    terms = constant_terms(system)
    n, m = len(system.states), len(system.inputs)
    one = int(terms.affine)  # the held 1 of an affine model's z = [x; u; 1]
    vector = DesignVector.of(design)
    theta = casadi.SX.sym("theta", len(wrt))
    design_symbols = casadi.SX.sym("design", len(vector.names))
    table = {make_symbol(p): (theta[list(wrt).index(p)] if p in wrt else casadi.SX(values[p])) for p in system.parameters}
    matrices = symbolic_matrices(space, table)
    matrices.update(_constant_vectors(system, terms, table))
    generator = casadi.blockcat([[matrices["A"], matrices["B"], matrices["c"][:, :one]],
                                 [casadi.SX(m + one, n), casadi.SX(m + one, m), casadi.SX(m + one, one)]])
    numeric = space.numeric({p: values[p] for p in system.parameters})
    rates = terms.at(system, {p: values[p] for p in system.parameters}).rates if one else None
    nominal = augmented_generator(numeric, rates)
    _, scaling = balance(nominal)
    tau, doublings = squaring_plan(nominal * scaling[None, :] / scaling[:, None], scenario.h)
    balanced_of = casadi.Function("balanced", [theta], [generator * casadi.DM(scaling[None, :] / scaling[:, None]) * tau])
    theta_mx = casadi.MX.sym("theta", len(wrt))
    design_mx = casadi.MX.sym("design", len(vector.names))
    balanced = balanced_of(theta_mx)
    if transition is None:
        exponential = taylor_expm(balanced, n + m + one, doublings) * casadi.DM(scaling[:, None] / scaling[None, :])
        phi, gamma = exponential[:n, :n], exponential[:n, n:n + m]
        offset = exponential[:n, n + m] if one else casadi.MX(casadi.DM.zeros(n))
    else:
        phi, gamma = casadi.DM(transition[0]), casadi.DM(transition[1])
        offset = casadi.DM(transition[2]) if len(transition) == 3 else casadi.DM.zeros(n)
    step = _step_function(matrices, theta, design_symbols, _Design(design, vector, design_symbols), n, m)
    samples = scenario.samples
    data = casadi.MX(casadi.DM(np.vstack([scenario.command(), scenario.loads(), (np.arange(samples) == 0).astype(float)])))
    if LOAD in wrt and LOAD not in system.parameters:  # the scenario's load force as a variable
        data = casadi.vertcat(data[0, :], theta_mx[list(wrt).index(LOAD)] * casadi.DM.ones(1, samples), data[2, :])
    run = step.mapaccum("closed_loop", samples)
    first = casadi.MX(casadi.DM.zeros(n))
    if start is not None:  # the rest state, to first order in theta (exact at theta0 with its derivatives)
        first = casadi.DM(start.x0) + casadi.mtimes(casadi.DM(start.slopes), theta_mx - casadi.DM(start.theta0))
    carry = casadi.vertcat(first, casadi.DM.zeros(m + _CARRIED))
    _, z, branches = run(carry, data, phi, gamma, offset, theta_mx, design_mx)
    return ClosedLoopGraph(theta_mx, design_mx, z, branches, balanced, scaling, tau, doublings, vector, tuple(wrt), n, m, one)


def _constant_vectors(system: SymbolicSystem, terms, table: Mapping) -> dict[str, casadi.SX]:
    """``c`` and ``d`` of an affine model (:mod:`~ehspcs_sym.simulate.affine`) in CasADi (zeros when there are none)."""
    from ehspcs_sym.codegen.casadi_functions import to_casadi

    result = {}
    for name, names, constants in (("c", [s.name for s in system.states], terms.rates),
                                   ("d", list(system.output_names), terms.outputs)):
        vector = casadi.SX(len(names), 1)
        for target, term in constants:
            vector[names.index(target)] = to_casadi(term, table)
        result[name] = vector
    return result


def _step_function(matrices, theta, design_symbols, d: _Design, n: int, m: int) -> casadi.Function:
    """``(carry, data, Phi, Gamma, c_h, theta, design) -> (carry', z_k, branches_k)`` for one sample
    (``c_h``: an affine model's offset of the transition, else zeros; its outputs add ``d``)."""
    carry = casadi.SX.sym("carry", n + m + _CARRIED)
    data = casadi.SX.sym("data", 3)  # x_ref, load, first sample
    phi, gamma, offset = casadi.SX.sym("Phi", n, n), casadi.SX.sym("Gamma", n, m), casadi.SX.sym("c_h", n)
    x, held, carried = carry[:n], carry[n : n + m], carry[n + m :]
    y = casadi.mtimes(matrices["C"], x) + casadi.mtimes(matrices["D"], held) + matrices["d"]
    x_ref, load, first = data[0], data[1], data[2]
    measured = {
        "e": x_ref - y[d.output_x], "x": y[d.output_x], "v": y[d.output_v], "load": load,
        "i": y[d.output_i] if d.output_i >= 0 else casadi.SX(0), "omega": y[d.output_omega] if d.output_omega >= 0 else casadi.SX(0),
    }
    voltage, carried, codes = _law(d, carried, first, measured)
    applied = [casadi.SX(0)] * m
    applied[d.input_u] = voltage
    if d.input_load >= 0:
        applied[d.input_load] = load
    applied = casadi.vertcat(*applied)
    following = casadi.mtimes(phi, x) + casadi.mtimes(gamma, applied) + offset
    return casadi.Function("sample", [carry, data, phi, gamma, offset, theta, design_symbols],
                           [casadi.vertcat(following, applied, carried), casadi.vertcat(x, applied), codes])
