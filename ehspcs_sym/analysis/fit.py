"""Fitting the leakage parameters to the paper's Table 2 (CasADi ``nlpsol``, IPOPT).

Table 2 gives the stage powers of the steady-state position holding at 70,
140 and 210 kN.  At a steady hold the piston is still (``v = 0``, ``x`` at
its command) and every other state derivative vanishes, so the stage powers
are functions of the parameters alone: the steady state solves the derived
linear model ``A(theta) x + B(theta) u = 0`` with the voltage as an unknown
(no voltage limit: it is the voltage the still hold needs), plus the
conserved quantities of ``[A B_u]`` (the total oil volume of eq. (15) while
the pump has no external leakage) at their initial values.  The conserved
quantities are found in exact arithmetic (in doubles eq. (15)'s singular
values run down to 1e-5 before the true 0), the equations are solved
equilibrated and refined (the flows of a still hold are differences of
pressures 1e-8 apart), and the equations left out are checked at the values
evaluated (:data:`STEADY_TOLERANCE`), so equations chosen where a quantity
was conserved are refused where it is not.

What a still hold determines, read from eqs. (2), (3), (6), (7), (9), (10) at
``v = 0`` (``dp = F/A``, ``Q_c = dp/R_c``, line drops neglected): the pump
output is ``dp Q_c = dp^2/R_c`` and the PMSM output the shaft torque ``D_p dp``
times the speed ``(Q_c + dp/R_p)/D_p``, i.e. ``dp^2 (1/R_c + 1/R_p)``; the
electric input is the copper loss of the holding current ``D_p dp/K_t`` plus
the PMSM output; the cylinder output ``F v`` is 0.  So Table 2 determines
``R_c`` (pump column) and ``R_p`` (PMSM column) and nothing else: see
:data:`NOT_DETERMINED`.  IPOPT minimises the squared logarithmic misfit of the
stage powers, ``ln(|P_model| / P_table)``, over those, from the same symbolic
system the rest of the tool uses.  The result is reported as a separate,
labelled parameter set; the default model is never changed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.simulate.controllers import plant_indices
from ehspcs_sym.statespace import linearise

FITTED = {"R_p": None, "R_c": None}
"""The leakage parameters the fit changes, with the scale to start from when the default is zero (None: the
default).  Each may move a factor e^SPAN either way of its scale."""
SPAN = 25.0
"""Half-width of the log-space box: wide enough that the minimum Table 2 asks for (R_p about 4e7 and R_c about
2e3 times Table 1's) lies inside it; a value on the box is reported as such (:attr:`FitResult.at_bound`)."""

NOT_DETERMINED = {
    "k_ep": "with any external leakage the steady hold has p_a = 0 (the pump's outlet drains to the case until no "
            "more leaks), so k_ep p_a = 0 and no stage power depends on k_ep; the low-pressure side then carries the "
            "whole load as suction, -F/A gauge, which no oil does (the caveat below)",
    "B_p": "the pump's friction torque B_p w adds B_p w^2 to the PMSM output, and w is proportional to F as the "
           "leakage is, so it scales with F^2 exactly as 1/R_p does: only one combination of the two is determined",
    "B_m": "the motor's friction torque B_m w only adds its loss B_m w^2 and, through the current it takes, "
           "2 B_m w / (m i) of the copper loss; the still holds turn the shaft too slowly (the leakage's speed) for "
           "either to bring the electric input down to Table 2",
}
"""Leakage and friction parameters Table 2's still holds do not determine, with the reason (kept at the model's values)."""

STEADY_TOLERANCE = 1e-9
"""Largest residual of an equation of ``A x + B u = 0`` left out of a steady hold's solve (one a conserved
quantity stands in for), relative to the size of its terms (``|A| |x| + |B| |u|``, row by row); the rows
solved hold to rounding by construction.  Those terms are the lines' flows at the full pressure (about
3 m^3/s at 70 kN), so an external leakage below about 1e-9 of the lines' conductance (k_ep below about
1e-16 m^3/(s Pa)) would pass: the equations are therefore chosen at a point of the family evaluated (a fit's
start, each fitted parameter off 0), never at values where a fitted leakage is 0."""
REFINEMENTS = 2
"""Steps of iterative refinement of a steady hold's solve."""
UNDETERMINED = 1e-6
"""A direction of ``ln(values)`` along which the misfit terms change less than this share of the most sensitive
direction's change is not determined by Table 2; a parameter with a weight above 0.1 in it is named."""
ZERO_STAGE = 1e-12
"""A stage power below this share of the largest stage at every still hold is zero there (the cylinder's F v
with v = 0): it is not fitted, whatever the parameters."""


@dataclass(frozen=True)
class SteadyHold:
    """The still holds of one parameter set, by load [N]: stage powers [W] and the voltage each needs [V]."""

    powers: dict[float, dict[str, float]]
    voltages: dict[float, float]


@dataclass(frozen=True)
class FitResult:
    values: dict[str, float]          # the fitted parameters
    misfit: float                      # root-mean-square of ln(|P_model| / P_table) over the fitted stages and loads
    fitted: SteadyHold                 # the steady holds with the fitted values
    start: SteadyHold                  # the same where the fit starts (the defaults; a zero default at its scale)
    status: str                        # IPOPT's return status
    stage_misfit: dict[str, float]     # rms of ln(|P_model| / P_table) over the loads, by fitted stage
    unfitted_stages: tuple[str, ...]   # stages that are 0 at every still hold (not in the misfit)
    at_bound: tuple[str, ...]          # fitted parameters on the edge of their box (the box, not Table 2, sets them)
    sensitivity: tuple[float, ...] = ()  # singular values of d(misfit terms)/d(ln values) at the result, largest first
    undetermined: tuple[str, ...] = ()   # fitted parameters along which the misfit does not change (UNDETERMINED)

    @property
    def powers(self) -> dict[float, dict[str, float]]:
        """Steady-hold stage powers with the fitted values, by load."""
        return self.fitted.powers


def _steady_hold(system: SymbolicSystem, theta: casadi.SX, load: casadi.SX, at: Mapping[str, float]):
    """Symbolic steady hold: states and voltage with A x + B u = 0, v = 0, x = 0, conserved quantities 0.

    The equations are chosen (and the conserved quantities found) at the values ``at``; the third result is
    the largest residual of the equations of ``A x + B u = 0`` left out, relative to their terms, which is
    rounding wherever that choice holds (and not where, say, an external leakage ends a conservation).  Linear in the load, so it is built once with the load as a symbol.
    """
    import casadi

    from ehspcs_sym.codegen.casadi_functions import to_casadi

    u_index, f_index, x_out, v_out = plant_indices(system)
    space = linearise(system)
    table = {make_symbol(n): theta[i] for i, n in enumerate(system.parameters)}
    nx, nu = len(system.states), len(system.inputs)
    A = casadi.SX(nx, nx)
    B = casadi.SX(nx, nu)
    C = casadi.SX(len(system.outputs), nx)
    for (r, c), entry in space.entries["A"].items():
        A[r, c] = to_casadi(entry, table)
    for (r, c), entry in space.entries["B"].items():
        B[r, c] = to_casadi(entry, table)
    for (r, c), entry in space.entries["C"].items():
        C[r, c] = to_casadi(entry, table)
    numeric = space.numeric(at)
    unknown = casadi.SX.sym("z", nx + 1)  # states and the voltage
    x, voltage = unknown[:nx], unknown[nx]
    u = casadi.SX.zeros(nu)
    u[u_index] = voltage
    if f_index >= 0:
        u[f_index] = load
    residual = A @ x + B @ u
    # candidate equations with their numeric coefficient rows (at the values `at`) in (x, U)
    gain = numeric.B[:, [u_index]]
    # conserved quantities: left null vectors of [A B_u] (the total oil volume here), held at their initial zero
    left_null = _left_null(space, numeric, at, u_index)
    candidates = [(residual[r], np.hstack([numeric.A[r], gain[r]])) for r in range(nx)]
    candidates += [(C[v_out, :] @ x, np.hstack([numeric.C[v_out], 0.0])), (C[x_out, :] @ x, np.hstack([numeric.C[x_out], 0.0]))]
    candidates += [(casadi.dot(casadi.DM(vector), x), np.hstack([vector, 0.0])) for vector in left_null]
    coefficients = np.array([row for _, row in candidates])
    coefficients = coefficients / np.maximum(np.abs(coefficients).max(axis=0), 1e-300)  # equilibrate columns,
    coefficients = coefficients / np.maximum(np.abs(coefficients).max(axis=1), 1e-300)[:, None]  # then rows
    rows = _independent_rows(coefficients)
    if len(rows) != nx + 1:
        raise EhspcsError(f"{system.graph.source}: the steady hold is not determined in double precision at these values "
                          f"({len(rows)} independent equations for {nx + 1} unknowns)")
    equations = [candidates[r][0] for r in rows]
    jacobian = casadi.jacobian(casadi.vertcat(*equations), unknown)
    constant = casadi.substitute(casadi.vertcat(*equations), unknown, casadi.SX.zeros(nx + 1))
    # solved equilibrated (rows and columns scaled by their largest coefficient at `at`) and refined: the flows of
    # a still hold are differences of pressures 1e-8 apart, which the unpivoted solve alone gets to 1e-4
    chosen = np.array([candidates[r][1] for r in rows])
    columns = 1.0 / np.maximum(np.abs(chosen).max(axis=0), 1e-300)
    rows_scale = 1.0 / np.maximum(np.abs(chosen * columns).max(axis=1), 1e-300)
    scaled = casadi.diag(casadi.DM(rows_scale)) @ jacobian @ casadi.diag(casadi.DM(columns))
    right = -casadi.diag(casadi.DM(rows_scale)) @ constant
    solution = casadi.solve(scaled, right)
    for _ in range(REFINEMENTS):  # CasADi's symbolic QR does not pivot: refined on its own residual
        solution = solution + casadi.solve(scaled, right - scaled @ solution)
    solution = casadi.diag(casadi.DM(columns)) @ solution
    # the equations left out hold wherever the choice made at `at` holds: their residual, relative to their terms
    dropped = [r for r in range(nx) if r not in rows]
    worst = casadi.SX(0.0)
    if dropped:
        held = casadi.substitute(casadi.vertcat(*(residual[r] for r in dropped)), unknown, solution)
        terms = casadi.vertcat(*((casadi.fabs(A[r, :]) @ casadi.fabs(x) + casadi.fabs(B[r, :]) @ casadi.fabs(u)) for r in dropped))
        worst = casadi.mmax(casadi.fabs(held) / (casadi.substitute(terms, unknown, solution) + 1e-300))
    return solution[:nx], solution[nx], worst


def _left_null(space, numeric, at: Mapping[str, float], u_index: int) -> np.ndarray:
    """The rows ``n`` with ``n^T [A B_u] = 0`` at ``at``, one per conserved quantity, largest entry 1.

    Exact where the entries are rational at the values (every double is: the null space over the rationals,
    :class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`): in doubles eq. (15)'s singular values run from
    1e10 down to 1e-5 before the true 0, and no threshold tells them apart.  Otherwise the singular vectors
    of the equilibrated matrix below 1e-9 of the largest.
    """
    from ehspcs_sym.analysis.zero_modes import ExactMatrices

    exact = ExactMatrices.of(space, at)
    if exact is not None:
        matrix = exact.A.hstack(exact.B.extract(list(range(exact.B.shape[0])), [u_index]))
        null = np.array(matrix.transpose().nullspace().to_Matrix().tolist(), dtype=float).reshape(-1, matrix.shape[0])
    else:
        dense = np.hstack([numeric.A, numeric.B[:, [u_index]]])
        rows = 1.0 / np.maximum(np.abs(dense).max(axis=1), 1e-300)
        columns = 1.0 / np.maximum(np.abs(dense * rows[:, None]).max(axis=0), 1e-300)
        _, singular, vt = np.linalg.svd((dense * rows[:, None] * columns).T)
        null = vt[np.sum(singular > 1e-9 * singular.max()):] * rows  # w^T (D_r M D_c) = 0  ->  (D_r w)^T M = 0
    return null / np.abs(null).max(axis=1, keepdims=True) if len(null) else null


def _independent_rows(matrix: np.ndarray) -> list[int]:
    """Indices of a maximal set of linearly independent rows, first come first kept."""
    rows: list[int] = []
    for r in range(matrix.shape[0]):
        if np.linalg.matrix_rank(matrix[rows + [r]], tol=1e-9) == len(rows) + 1:
            rows.append(r)
    return rows


def steady_hold_function(system: SymbolicSystem, loads: Sequence[float], at: Mapping[str, float] | None = None) -> casadi.Function:
    """A CasADi function ``theta -> (stage powers, voltages, residuals)`` of the still holds, one row per load.

    ``theta``: every parameter in ``system.parameters`` order; the equations are chosen at ``at`` (default
    the model's values): pass a point of the family the function will be evaluated on (a fit's start, every
    fitted parameter off 0).  The residuals are
    the largest relative residual of ``A x + B u = 0`` at each load (see :data:`STEADY_TOLERANCE`).
    """
    import casadi

    from ehspcs_sym.codegen.casadi_functions import to_casadi

    theta = casadi.SX.sym("theta", len(system.parameters))
    load = casadi.SX.sym("F")
    x, voltage, worst = _steady_hold(system, theta, load, system.graph.parameter_values if at is None else at)
    u_index, f_index, _, _ = plant_indices(system)
    table = {make_symbol(n): theta[i] for i, n in enumerate(system.parameters)}
    table.update({s.symbol: x[i] for i, s in enumerate(system.states)})
    table[make_symbol(system.inputs[u_index])] = voltage
    if f_index >= 0:
        table[make_symbol(system.inputs[f_index])] = load
    powers = casadi.horzcat(*(to_casadi(p, table) for p in system.stage_powers))
    at_load = casadi.Function("hold", [theta, load], [powers, voltage, worst])
    rows = [at_load(theta, f) for f in loads]
    return casadi.Function("steady_hold", [theta], [casadi.vertcat(*(r[0] for r in rows)),
                                                    casadi.vertcat(*(r[1] for r in rows)), casadi.vertcat(*(r[2] for r in rows))])


def steady_holds(system: SymbolicSystem, loads: Sequence[float], values: Mapping[str, float] | None = None) -> SteadyHold:
    """The still holds at ``loads`` with ``values`` (default the model's), every equation checked.

    Raises
    ------
    EhspcsError
        If the result is not a steady state of the derived model at those values.
    """
    values = dict(system.graph.parameter_values) if values is None else {**system.graph.parameter_values, **values}
    return evaluate_holds(system, steady_hold_function(system, loads, values), sorted(loads), values)


def evaluate_holds(system: SymbolicSystem, function: casadi.Function, loads: Sequence[float], values: Mapping[str, float]) -> SteadyHold:
    """:func:`steady_hold_function` ``function`` (built for ``loads``) at ``values`` (every parameter), checked.

    Raises
    ------
    EhspcsError
        If a stage power is not finite, or an equation left out of the solve is off by more than
        :data:`STEADY_TOLERANCE` (the equations were chosen where a quantity was conserved that is not here).
    """
    powers, voltages, worst = (np.array(out) for out in function(np.array([values[n] for n in system.parameters])))
    if not np.all(np.isfinite(powers)) or not np.all(worst <= STEADY_TOLERANCE):
        raise EhspcsError(f"{system.graph.source}: the steady hold at these values is not a steady state of the derived model "
                          f"(relative residual {np.nanmax(worst):.1e}, limit {STEADY_TOLERANCE:g})")
    return SteadyHold({load: dict(zip(system.stage_names, powers[i].tolist())) for i, load in enumerate(loads)},
                      {load: float(voltages[i, 0]) for i, load in enumerate(loads)})


def fit_table2(system: SymbolicSystem, table2: Mapping[float, Mapping[str, float]], names: Mapping[str, float | None] = FITTED) -> FitResult:
    """Fit ``names`` so the steady-hold stage powers match ``table2`` (relative least squares, IPOPT).

    Stages that are 0 at every still hold (below :data:`ZERO_STAGE` of the largest: the cylinder's F v) are
    left out of the misfit and listed in :attr:`FitResult.unfitted_stages`.
    """
    import casadi  # here, not with the module: the report's rig worker, forked after its imports, never fits

    missing = [n for n in names if n not in system.parameters] + [s for s in next(iter(table2.values())) if s not in system.stage_names and s != "efficiency"]
    if missing:
        raise EhspcsError(f"{system.graph.source}: cannot fit Table 2: the model lacks {', '.join(missing)}")
    loads = sorted(table2)
    defaults = np.array([system.graph.parameter_values[n] for n in system.parameters])
    # positive parameters: fitted in log space around their defaults (or around a small scale if zero)
    scales = np.array([names[n] or defaults[system.parameters.index(n)] for n in names])
    start_values = {**system.graph.parameter_values, **{n: float(scale) for n, scale in zip(names, scales)}}
    holds = steady_hold_function(system, loads, start_values)  # equations chosen where the fit starts, checked where it ends
    w = casadi.SX.sym("w", len(names))
    theta = casadi.SX(defaults)
    for k, name in enumerate(names):
        theta[system.parameters.index(name)] = scales[k] * casadi.exp(w[k])
    start = np.log([defaults[system.parameters.index(n)] / scale if defaults[system.parameters.index(n)] else 1.0 for n, scale in zip(names, scales)])
    initial = evaluate_holds(system, holds, loads, start_values)
    largest = {load: max(abs(p) for p in initial.powers[load].values()) for load in loads}
    unfitted = tuple(stage for stage in system.stage_names
                     if all(abs(initial.powers[load][stage]) <= ZERO_STAGE * largest[load] for load in loads))
    fitted_stages = [s for s in system.stage_names if s not in unfitted]
    model = holds(theta)[0]
    misfit = []  # on a log scale: the model is off by orders of magnitude
    for row, load in enumerate(loads):
        for stage in fitted_stages:
            size = casadi.sqrt(model[row, system.stage_names.index(stage)] ** 2 + 1e-6)
            misfit.append(casadi.log(size / table2[load][stage]))
    objective = casadi.sumsqr(casadi.vertcat(*misfit))
    solver = casadi.nlpsol("fit", "ipopt", {"x": w, "f": objective}, {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.max_iter": 300})
    result = solver(x0=start, lbx=-SPAN, ubx=SPAN)
    fitted = np.array(result["x"]).ravel()
    values = {n: float(scales[k] * np.exp(fitted[k])) for k, n in enumerate(names)}
    final = evaluate_holds(system, holds, loads, {**system.graph.parameter_values, **values})
    logs = {stage: [np.log(abs(final.powers[load][stage]) / table2[load][stage]) for load in loads] for stage in fitted_stages}
    sensitivity, undetermined = _identifiability(casadi.Function("slopes", [w], [casadi.jacobian(casadi.vertcat(*misfit), w)])(fitted), list(names))
    return FitResult(
        values=values,
        misfit=float(np.sqrt(np.mean(np.square([v for per in logs.values() for v in per])))),
        fitted=final,
        start=initial,
        status=solver.stats()["return_status"],
        stage_misfit={stage: float(np.sqrt(np.mean(np.square(per)))) for stage, per in logs.items()},
        unfitted_stages=unfitted,
        at_bound=tuple(n for k, n in enumerate(names) if abs(fitted[k]) >= SPAN - 1e-4),
        sensitivity=sensitivity,
        undetermined=undetermined,
    )


def _identifiability(slopes, names: Sequence[str]) -> tuple[tuple[float, ...], tuple[str, ...]]:
    """The singular values of the misfit terms' slopes in ``ln(values)`` (one column per name), and the names
    with a weight above 0.1 in a direction below :data:`UNDETERMINED` of the largest (or in none at all, with
    fewer terms than names)."""
    matrix = np.array(slopes, dtype=float).reshape(-1, len(names))
    _, singular, vt = np.linalg.svd(matrix)
    flat = [vt[i] for i in range(len(names)) if i >= len(singular) or singular[i] < UNDETERMINED * singular[0]]
    return tuple(float(v) for v in singular), tuple(n for k, n in enumerate(names) if any(abs(v[k]) > 0.1 for v in flat))
