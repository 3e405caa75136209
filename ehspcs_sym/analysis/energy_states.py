"""Energy integrals on the Radau path: every power integrated by the Radau step's own quadrature.

For a nonlinear plant the closed loop advances ``dx/dt = f(x, u)`` by the
generated Radau IIA step (3 stages, order 5).  Sampled powers integrated by
the trapezoidal rule miss what happens inside a sample (an impact on an end
stop lasts microseconds), so the balance would not close.  Instead every
power is integrated with the step's own quadrature on its own stage values,
over the ``m`` equal sub-steps the loop's error-controlled ``<prefix>_advance``
kept for each sample:

    E_j += h_s sum_i b_i P_j(x + Z_i),    b = (16 - sqrt 6, 16 + sqrt 6, 2)/36,

which is exactly what the step would give a quadrature state ``dE_j/dt =
P_j`` appended to the system (its stage increments are explicit), without
making the Newton system larger.  What remains in the balance is the step's
own error: ``H(x_k+1) - H(x_k)`` against the quadrature of ``dH/dt``.

The loop does this as it goes (``<prefix>_advance_energy``, the powers of
:func:`~ehspcs_sym.power_balance.balance_powers` by the generated
``<prefix>_balance_powers``), so :func:`logged_energies` only sums its log.
:func:`radau_energies` is the independent second way, kept as its check:
each sample interval is advanced again from the recorded state ``x_k`` under
the recorded input ``u_k`` by the same steps (``<prefix>_replay``, which
refuses steps that do not end exactly at the logged ``x_k+1``), and the
powers are evaluated by ``sympy.lambdify`` on the replayed stages.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.lambdified import lambdified

RADAU_WEIGHTS = np.array([(16 - 6**0.5) / 36, (16 + 6**0.5) / 36, 1 / 9])


def logged_energies(system: SymbolicSystem, trajectory, count: int) -> np.ndarray | None:
    """The integral of each power over the run from what the loop integrated as it went, or None without it.

    The generated ``<prefix>_advance_energy`` applies the quadrature above to every
    power of :func:`~ehspcs_sym.power_balance.balance_powers` on the stages of the
    steps it keeps, sample by sample (:class:`~ehspcs_sym.simulate.run.IntervalEnergies`);
    the sum over the samples is what :func:`radau_energies` finds by replaying them, to
    rounding.  None when the trajectory has no such log, or was run under other
    parameter values than ``system``'s (then the replay decides, and refuses a log
    that is not the loop's).
    """
    values = logged_interval_energies(system, trajectory, count)
    return None if values is None else values.sum(axis=0)


def logged_interval_energies(system: SymbolicSystem, trajectory, count: int) -> np.ndarray | None:
    """The loop's log itself: row ``k`` the integral of each power over ``[t_k, t_k+1)``, shape ``(samples - 1,
    count)``; None as :func:`logged_energies` (whose totals are its column sums)."""
    logged = getattr(trajectory, "interval_energies", None)
    if logged is None or logged.parameters != tuple(sorted(system.graph.parameter_values.items())):
        return None
    values = np.asarray(logged.values, dtype=float)
    if values.shape != (len(trajectory.states) - 1, count):
        raise EhspcsError(f"the loop's energy log has shape {values.shape}, expected {(len(trajectory.states) - 1, count)}")
    return values


def radau_energies(system: SymbolicSystem, trajectory, powers: Sequence[sympy.Expr | Callable], compiled=None,
                   per_sample: bool = False) -> np.ndarray:
    """The integral of each power over the run, by the Radau step's quadrature on every sample interval.

    Each power is an expression or its numpy function of ``(z columns,
    parameter vector)`` (:attr:`~ehspcs_sym.analysis.energy.EnergyTerms.power_functions`,
    lambdified once per structure); ``compiled`` is a library of this
    structure (loaded here if None), set to ``system``'s values here.
    ``per_sample``: the integral over each sample interval instead, shape
    ``(samples - 1, len(powers))``, the same stages and weights.
    """
    if compiled is None:
        from ehspcs_sym.codegen.build import build_library

        compiled = build_library(system)
    compiled.set_parameters(**system.graph.parameter_values)
    stages, sizes = replay_stages(compiled, len(system.states), trajectory)
    nu = len(system.inputs)
    inputs = np.asarray(trajectory.inputs, dtype=np.float64).reshape(-1, nu)
    repeats = np.repeat(np.arange(len(trajectory.states) - 1), _steps_per_sample(sizes, trajectory.scenario.h))
    rows = np.hstack([stages.reshape(-1, len(system.states)), np.repeat(inputs[repeats], 3, axis=0)])
    weight = (sizes[:, None] * RADAU_WEIGHTS[None, :]).ravel()
    variables = [*system.state_symbols, *system.input_symbols]
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    totals = []
    for power in powers:
        function = lambdified([variables, system.parameter_symbols], power, "numpy") if isinstance(power, sympy.Basic) else power
        values = np.broadcast_to(np.asarray(function(rows.T, parameters), dtype=float), (rows.shape[0],))
        if per_sample:
            totals.append(np.bincount(np.repeat(repeats, 3), weights=weight * values, minlength=len(trajectory.states) - 1))
        else:
            totals.append(float(weight @ values))
    return np.array(totals).T if per_sample else np.array(totals)


def _steps_per_sample(sizes: np.ndarray, h: float) -> np.ndarray:
    """How many steps each sample took, from the step sizes in order (sample k took m equal steps of h/m).

    Every step of a sample has the sample's ``m``, so a maximal run of ``L``
    steps with one ``m`` is ``L / m`` whole samples of ``m`` steps each.
    """
    if not len(sizes):
        return np.zeros(0, dtype=np.int64)
    counts = np.rint(h / np.asarray(sizes, dtype=float)).astype(np.int64)
    edges = np.flatnonzero(np.diff(counts)) + 1
    starts = np.concatenate([[0], edges])
    lengths = np.diff(np.concatenate([starts, [len(counts)]]))
    per_run = counts[starts]
    if np.any(per_run < 1) or np.any(lengths % per_run):
        raise EhspcsError("the replayed Radau steps do not split into whole samples")
    return np.repeat(per_run, lengths // per_run)


def replay_stages(compiled, nx: int, trajectory) -> tuple[np.ndarray, np.ndarray]:
    """``(stages, sizes)``: every Radau step of the logged run again, by the generated ``<prefix>_replay``.

    ``stages[j]`` holds the three stage states of step ``j`` (shape ``(steps, 3, nx)``),
    ``sizes[j]`` its size; sample ``k`` took the ``m`` equal steps the loop's
    ``<prefix>_advance`` took, and the C checks that they end exactly at the
    logged state ``x_{k+1}``, so stages that are not the loop's are an error.
    """
    h = trajectory.scenario.h
    x_log = np.ascontiguousarray(trajectory.states, dtype=np.float64)
    u_log = np.ascontiguousarray(trajectory.inputs, dtype=np.float64)
    n = len(x_log) - 1
    size = compiled._call("workspace_size", [], ctypes.c_size_t)()
    init = compiled._call("step_init", [ctypes.c_void_p, ctypes.c_double], ctypes.c_int)
    pointer = ctypes.POINTER(ctypes.c_double)
    replay = compiled._call(
        "replay", [ctypes.c_void_p, ctypes.c_void_p, pointer, pointer, ctypes.c_long, ctypes.c_long, ctypes.c_long,
                   pointer, pointer, ctypes.POINTER(ctypes.c_long)], ctypes.c_long)
    workspace = (ctypes.c_char * size)()
    if init(workspace, h) != 0:
        raise EhspcsError(f"the generated step refuses a step of {h:g} s")
    if getattr(trajectory, "min_substeps", 1) > 1:  # the samples started from that count (--min-substeps): so do these
        compiled._call("advance_min_substeps", [ctypes.c_void_p, ctypes.c_long], ctypes.c_long)(workspace, trajectory.min_substeps)
    capacity = max(4 * n, 4096)
    chunks, first = [], 0
    while first < n:
        stages = np.empty((capacity, 3, max(nx, 1)))
        sizes = np.empty(capacity)
        taken = ctypes.c_long(0)
        result = replay(workspace, ctypes.byref(compiled.params), x_log.ctypes.data_as(pointer), u_log.ctypes.data_as(pointer),
                        first, n, capacity, stages.ctypes.data_as(pointer), sizes.ctypes.data_as(pointer), ctypes.byref(taken))
        if result < 0:
            k = -result - 1
            raise EhspcsError(f"the replayed Radau steps of sample {k} (t = {k * h:g} s) fail or do not end where the loop's did")
        if result == first:
            raise EhspcsError(f"sample {first} takes more than {capacity} Radau steps in the energy replay")
        chunks.append((stages[: taken.value, :, :nx], sizes[: taken.value]))
        first = result
    return np.concatenate([c[0] for c in chunks]), np.concatenate([c[1] for c in chunks])
