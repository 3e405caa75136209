"""Fitting the leakage and friction parameters to the paper's Table 2 (CasADi ``nlpsol``, IPOPT).

Table 2 gives the stage powers of the steady-state position holding at 70,
140 and 210 kN.  At a steady hold the piston is still (``v = 0``, ``x`` at
its command) and every other state derivative vanishes, so the stage powers
are functions of the parameters alone: the steady state solves the derived
linear model ``A(theta) x + B(theta) u = 0`` with the voltage as an unknown,
plus the conserved quantities of ``A`` (here the total oil volume) at their
initial values.  IPOPT minimises the squared logarithmic misfit of the stage
powers, ``ln(|P_model| / P_table)``, over the chosen parameters, from the same symbolic system the rest
of the tool uses.  The result is reported as a separate, labelled parameter
set; the default model is never changed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import casadi
import numpy as np

from ehspcs_sym.codegen.casadi_functions import to_casadi
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.simulate.controllers import plant_indices
from ehspcs_sym.statespace import linearise

FITTED = {"R_p": None, "R_c": None, "B_m": 1e-3, "B_p": 1e-3, "k_ep": 1e-11}
"""The leakage and friction parameters the fit may change, with the scale to start from when the default is
zero (None: the default).  Each may move a factor e^10 either way of its scale."""
SPAN = 10.0


@dataclass(frozen=True)
class FitResult:
    values: dict[str, float]          # the fitted parameters
    misfit: float                      # root-mean-square of ln(|P_model| / P_table) over stages and loads
    powers: dict[float, dict[str, float]]  # steady-hold stage powers with the fitted values, by load
    start_powers: dict[float, dict[str, float]]  # the same with the default values
    status: str


def _steady_hold(system: SymbolicSystem, theta: casadi.SX, load: casadi.SX):
    """Symbolic steady hold: states and voltage with A x + B u = 0, v = 0, x = 0, conserved quantities 0.

    Linear in the load, so it is built once with the load as a symbol.
    """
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
    numeric = space.numeric(system.graph.parameter_values)
    unknown = casadi.SX.sym("z", nx + 1)  # states and the voltage
    x, voltage = unknown[:nx], unknown[nx]
    u = casadi.SX.zeros(nu)
    u[u_index] = voltage
    if f_index >= 0:
        u[f_index] = load
    residual = A @ x + B @ u
    # candidate equations with their numeric coefficient rows (at the model's values) in (x, U)
    gain = numeric.B[:, [u_index]]
    # conserved quantities: left null vectors of [A B_u] (the total oil volume here), held at their initial zero
    _, singular, vt = np.linalg.svd(np.hstack([numeric.A, gain]).T)
    left_null = vt[np.sum(singular > 1e-9 * singular.max()):]
    candidates = [(residual[r], np.hstack([numeric.A[r], gain[r]])) for r in range(nx)]
    candidates += [(C[v_out, :] @ x, np.hstack([numeric.C[v_out], 0.0])), (C[x_out, :] @ x, np.hstack([numeric.C[x_out], 0.0]))]
    candidates += [(casadi.dot(casadi.DM(vector), x), np.hstack([vector, 0.0])) for vector in left_null]
    coefficients = np.array([row for _, row in candidates])
    coefficients = coefficients / np.maximum(np.abs(coefficients).max(axis=0), 1e-300)  # equilibrate columns,
    coefficients = coefficients / np.maximum(np.abs(coefficients).max(axis=1), 1e-300)[:, None]  # then rows
    rows = _independent_rows(coefficients)
    if len(rows) != nx + 1:
        raise EhspcsError(f"{system.graph.source}: the steady hold is not determined ({len(rows)} equations for {nx + 1} unknowns)")
    equations = [candidates[r][0] for r in rows]
    jacobian = casadi.jacobian(casadi.vertcat(*equations), unknown)
    constant = casadi.substitute(casadi.vertcat(*equations), unknown, casadi.SX.zeros(nx + 1))
    solution = casadi.solve(jacobian, -constant)
    return solution[:nx], solution[nx]


def _independent_rows(matrix: np.ndarray) -> list[int]:
    """Indices of a maximal set of linearly independent rows, first come first kept."""
    rows: list[int] = []
    for r in range(matrix.shape[0]):
        if np.linalg.matrix_rank(matrix[rows + [r]], tol=1e-9) == len(rows) + 1:
            rows.append(r)
    return rows


def steady_hold_powers(system: SymbolicSystem, loads: Sequence[float]):
    """A CasADi function ``theta -> stage powers at a steady hold``, one row per load."""
    theta = casadi.SX.sym("theta", len(system.parameters))
    load = casadi.SX.sym("F")
    x, voltage = _steady_hold(system, theta, load)
    u_index, f_index, _, _ = plant_indices(system)
    table = {make_symbol(n): theta[i] for i, n in enumerate(system.parameters)}
    table.update({s.symbol: x[i] for i, s in enumerate(system.states)})
    table[make_symbol(system.inputs[u_index])] = voltage
    if f_index >= 0:
        table[make_symbol(system.inputs[f_index])] = load
    at_load = casadi.Function("hold", [theta, load], [casadi.horzcat(*(to_casadi(p, table) for p in system.stage_powers))])
    return casadi.Function("steady_hold_powers", [theta], [casadi.vertcat(*(at_load(theta, f) for f in loads))])


def fit_table2(system: SymbolicSystem, table2: Mapping[float, Mapping[str, float]], names: Mapping[str, float | None] = FITTED) -> FitResult:
    """Fit ``names`` so the steady-hold stage powers match ``table2`` (relative least squares, IPOPT)."""
    missing = [n for n in names if n not in system.parameters] + [s for s in next(iter(table2.values())) if s not in system.stage_names and s != "efficiency"]
    if missing:
        raise EhspcsError(f"{system.graph.source}: cannot fit Table 2: the model lacks {', '.join(missing)}")
    loads = sorted(table2)
    powers = steady_hold_powers(system, loads)
    defaults = np.array([system.graph.parameter_values[n] for n in system.parameters])
    # positive parameters: fitted in log space around their defaults (or around a small scale if zero)
    scales = np.array([names[n] or defaults[system.parameters.index(n)] for n in names])
    w = casadi.SX.sym("w", len(names))
    theta = casadi.SX(defaults)
    for k, name in enumerate(names):
        theta[system.parameters.index(name)] = scales[k] * casadi.exp(w[k])
    start = np.log([defaults[system.parameters.index(n)] / scale if defaults[system.parameters.index(n)] else 1.0 for n, scale in zip(names, scales)])
    model = powers(theta)
    misfit = []  # on a log scale: the model is off by orders of magnitude, and some stage powers change sign
    for row, load in enumerate(loads):
        for column, stage in enumerate(system.stage_names):
            target = table2[load][stage]
            size = casadi.sqrt(model[row, column] ** 2 + 1e-6)
            misfit.append(casadi.log(size / target))
    objective = casadi.sumsqr(casadi.vertcat(*misfit))
    solver = casadi.nlpsol("fit", "ipopt", {"x": w, "f": objective}, {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "ipopt.max_iter": 300})
    result = solver(x0=start, lbx=-SPAN, ubx=SPAN)
    fitted = np.array(result["x"]).ravel()
    values = {n: float(scales[k] * np.exp(fitted[k])) for k, n in enumerate(names)}
    final = np.array(casadi.Function("theta", [w], [theta])(fitted)).ravel()

    def by_load(vector: np.ndarray) -> dict[float, dict[str, float]]:
        rows = np.array(powers(vector))
        return {load: dict(zip(system.stage_names, rows[i].tolist())) for i, load in enumerate(loads)}

    return FitResult(
        values=values,
        misfit=float(np.sqrt(float(result["f"]) / len(misfit))),
        powers=by_load(final),
        start_powers=by_load(defaults),
        status=solver.stats()["return_status"],
    )
