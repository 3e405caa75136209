"""Per-sample energies: each stage's and each component's loss over every sample interval ``[t_k, t_k+1)``.

The columns ``P_<stage>`` and ``P_loss_<component>`` of ``energy --csv`` are
powers at the samples: row ``k`` is ``P(x_k, u_k)``, the state at ``t_k`` with
the input the controller holds over the following interval (the right limit
at an input jump), so the samples' trapezoid does not give the run's energies
(on the built-in step it made the electric input 759.727 J and the motor's loss
760.224 J, where the exact integrals are 760.713 J and 760.204 J).  This module
gives the pieces the run's energies are summed from, by the method
:func:`~ehspcs_sym.analysis.energy.analyse` integrates each power with:

- exact hold: ``sum(Q * X_k)``, ``X_k`` the share of interval ``k`` in the
  run's :func:`~ehspcs_sym.analysis.energy.interval_gramian` (the integral of
  ``z z^T`` over the interval, Van Loan's block exponential); a power that is
  not a quadratic form by the same Gauss-Legendre nodes as its total;
- Radau step: the loop's own log (``<prefix>_advance_energy``), or the replay's
  quadrature on the same stages where the run has none;
- neither (the fallback): the trapezoid of each interval's two samples.

So each column sums to the report's total to rounding.
"""

from __future__ import annotations

import numpy as np

from ehspcs_sym.analysis.energy import EnergyTerms, _evaluate, _gauss_energies, held_forms, interval_gramian
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.simulate.run import Trajectory


CHUNK_ROWS = 65536
"""Intervals whose products ``z_ki z_kj`` :func:`_held_quadratic_energies` forms at once."""


def interval_energies(system: SymbolicSystem, trajectory: Trajectory, numeric, terms: EnergyTerms,
                      indices: list[int], compiled=None) -> np.ndarray:
    """Row ``k``, column ``j``: the integral of power ``indices[j]`` of ``terms`` over ``[t_k, t_k+1)``.

    Shape ``(samples - 1, len(indices))``; the method is the one
    :func:`~ehspcs_sym.analysis.energy.analyse` takes for that power (module
    docstring); ``numeric`` is the run's numeric state space (the exact hold's
    generator), ``compiled`` a library of this structure for the Radau replay.
    """
    h = trajectory.scenario.h
    if trajectory.integrator == "zoh":
        forms, z, generator = held_forms(system, trajectory, numeric, terms)
        values = np.empty((len(z), len(indices)))
        quadratic = [j for j, k in enumerate(indices) if forms[k] is not None]
        if quadratic:
            values[:, quadratic] = _held_quadratic_energies(generator, z, [forms[indices[j]] for j in quadratic], h)
        others = [j for j, k in enumerate(indices) if forms[k] is None]
        if others:
            functions = [terms.power_functions[indices[j]] for j in others]
            values[:, others] = _gauss_energies(system, z, generator, functions, h, per_sample=True)
        return values
    if trajectory.integrator == "radau":
        from ehspcs_sym.analysis.energy_states import logged_interval_energies, radau_energies

        logged = logged_interval_energies(system, trajectory, len(terms.powers))
        if logged is None:
            logged = radau_energies(system, trajectory, terms.power_functions, compiled, per_sample=True)
        return logged[:, indices]
    variables = [*system.state_symbols, *system.input_symbols]
    rows = np.hstack([trajectory.states, trajectory.inputs])
    samples = np.column_stack([_evaluate(terms.powers[k], variables, system, rows) for k in indices])
    return h * (samples[1:] + samples[:-1]) / 2


def _held_quadratic_energies(generator: np.ndarray, z: np.ndarray, forms: list[np.ndarray], h: float) -> np.ndarray:
    """``sum(Q * X_k)`` for every form ``Q`` and interval ``k``, ``X_k`` the interval's share of the run's
    :func:`~ehspcs_sym.analysis.energy.interval_gramian` (``X`` of ``G_k = z_k z_k^T``; the run's ``G`` is their sum).

    ``X`` is linear in ``G``, so ``X_k = sum_b g_kb X(E_b)`` on the symmetric basis ``E_b = e_i e_j^T + e_j e_i^T``
    (``i <= j``, ``g_kb = z_ki z_kj``, halved on the diagonal): one stack of block exponentials for every interval
    and form.  (The primal :func:`~ehspcs_sym.analysis.energy.interval_weights`, ``z_k^T W z_k``, is the same
    integral, but on the built-in step its sum left the report's total of the line_lp loss by 7e-10 relative,
    this one by 2e-13.)
    """
    n = z.shape[1]
    rows, cols = np.triu_indices(n)
    basis = np.zeros((len(rows), n, n))
    basis[np.arange(len(rows)), rows, cols] += 1
    basis[np.arange(len(rows)), cols, rows] += 1
    pieces = interval_gramian(generator, basis, h)  # X(E_b), shape (b, n, n)
    weights = np.stack([np.einsum("ij,bij->b", q, pieces) for q in forms], axis=1)  # sum(Q * X(E_b)), (b, forms)
    half = np.where(rows == cols, 0.5, 1.0)
    values = np.empty((len(z), len(forms)))
    for start in range(0, len(z), CHUNK_ROWS):  # g_kb a chunk at a time: its (rows, b) never all in memory
        part = z[start : start + CHUNK_ROWS]
        values[start : start + CHUNK_ROWS] = (part[:, rows] * part[:, cols] * half) @ weights
    return values


def energy_columns(system: SymbolicSystem, trajectory: Trajectory, numeric, terms: EnergyTerms,
                   compiled=None) -> dict[str, np.ndarray]:
    """``E_<stage>`` for every stage and ``E_loss_<component>`` for every component with a resistor, per sample.

    Row ``k`` (``k < samples - 1``) holds the energy over ``[t_k, t_k+1)``; the
    last row (``t_end``) begins no interval and holds 0, so every column sums to
    the run's total (the JSON's ``stages[].energy_J`` and ``losses``).  The
    columns follow the order of the ``P_`` columns of
    :func:`~ehspcs_sym.analysis.energy.power_samples`.
    """
    resistors = system.resistors
    first = 2 + len(resistors)
    indices = list(range(2, first + len(system.stage_names)))  # every R, then every stage (balance_powers' order)
    values = np.vstack([interval_energies(system, trajectory, numeric, terms, indices, compiled),
                        np.zeros((1, len(indices)))])
    columns = {f"E_{name}": values[:, len(resistors) + k] for k, name in enumerate(system.stage_names)}
    components = {e.name: e.component or "other" for e in system.graph.elements}
    for component in dict.fromkeys(components[r] for r in resistors):
        chosen = [k for k, r in enumerate(resistors) if components[r] == component]
        columns[f"E_loss_{component}"] = values[:, chosen].sum(axis=1)
    return columns
