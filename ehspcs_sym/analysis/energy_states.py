"""Energy integrals on the Radau path: every power integrated by the Radau step's own quadrature.

For a nonlinear plant the closed loop advances ``dx/dt = f(x, u)`` by the
generated Radau IIA step (3 stages, order 5).  Sampled powers integrated by
the trapezoidal rule miss what happens inside a sample (an impact on an end
stop lasts microseconds), so the balance would not close.  Instead each
sample interval is advanced again from the recorded state ``x_k`` under the
recorded input ``u_k`` by the same steps (the ``m`` equal sub-steps the
loop's error-controlled ``<prefix>_advance`` chose), and every power is integrated
with the step's own quadrature on its own stage values:

    E_j += h_s sum_i b_i P_j(x + Z_i),    b = (16 - sqrt 6, 16 + sqrt 6, 2)/36,

which is exactly what the step would give a quadrature state ``dE_j/dt =
P_j`` appended to the system (its stage increments are explicit), without
making the Newton system larger.  The last stage is the step's end point
(``c_3 = 1``), which is checked against the step's result.  What remains in
the balance is the step's own error: ``H(x_k+1) - H(x_k)`` against the
quadrature of ``dH/dt``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError

RADAU_WEIGHTS = np.array([(16 - 6**0.5) / 36, (16 + 6**0.5) / 36, 1 / 9])


def radau_energies(system: SymbolicSystem, trajectory, powers: Sequence[sympy.Expr]) -> np.ndarray:
    """The integral of each power over the run, by the Radau step's quadrature on every sample interval."""
    from ehspcs_sym.codegen.build import build_library

    compiled = build_library(system)
    compiled.set_parameters(**system.graph.parameter_values)
    stepper = _Stepper(compiled, len(system.states))
    h = trajectory.scenario.h
    points, inputs, weights = [], [], []
    for x, u, after in zip(trajectory.states[:-1], trajectory.inputs[:-1], trajectory.states[1:]):
        for stages, size in stepper.interval(np.array(x, dtype=np.float64), np.ascontiguousarray(u, dtype=np.float64), h, after):
            points.append(stages)
            inputs.append(np.broadcast_to(u, (3, len(u))))
            weights.append(size * RADAU_WEIGHTS)
    rows = np.hstack([np.vstack(points), np.vstack(inputs)])
    weight = np.concatenate(weights)
    variables = [*system.state_symbols, *system.input_symbols]
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    totals = []
    for power in powers:
        function = sympy.lambdify([variables, system.parameter_symbols], power, "numpy")
        values = np.broadcast_to(np.asarray(function(rows.T, parameters), dtype=float), (rows.shape[0],))
        totals.append(float(weight @ values))
    return np.array(totals)


class _Stepper:
    """The generated step called directly, reading its stage increments through ``<prefix>_step_stages``.

    Every step checks that its last stage is the state it returned, so stages
    that are not the step's are an error, not a wrong number.
    """

    def __init__(self, compiled, nx: int):
        self.nx = nx
        self.compiled = compiled
        self.size = compiled._call("workspace_size", [], ctypes.c_size_t)()
        self.stages_of = compiled._call("step_stages", [ctypes.c_void_p], ctypes.POINTER(ctypes.c_double))
        self.init = compiled._call("step_init", [ctypes.c_void_p, ctypes.c_double], ctypes.c_int)
        self.step = compiled._step
        self.advance = compiled._call("advance", [ctypes.c_void_p] * 4, ctypes.c_long)
        self.workspaces: dict[float, ctypes.Array] = {}

    def _workspace(self, h: float):
        if h not in self.workspaces:
            buffer = (ctypes.c_char * self.size)()
            self.init(buffer, h)
            self.workspaces[h] = buffer
        return self.workspaces[h]

    def _stages(self, workspace, x_before: np.ndarray, x_after: np.ndarray) -> np.ndarray:
        increments = np.ctypeslib.as_array(self.stages_of(workspace), shape=(3 * max(self.nx, 1),))[: 3 * self.nx].reshape(3, self.nx)
        stages = x_before[None, :] + increments
        if not np.allclose(stages[2], x_after, rtol=1e-12, atol=1e-300):
            raise EhspcsError("the generated step's last stage is not its end point: the workspace layout changed")
        return stages

    def interval(self, z: np.ndarray, u: np.ndarray, h: float, expected: np.ndarray | None = None) -> list[tuple[np.ndarray, float]]:
        """Stage values and step sizes over ``h`` from ``z``: the ``m`` equal steps the loop's error-controlled
        ``<prefix>_advance`` takes (asked of it on a copy), replayed one by one."""
        params = ctypes.byref(self.compiled.params)
        start = z.copy()
        if expected is not None:  # the loop's usual choice, two steps, when they end where the loop's state is
            taken = self._replay(start, z, u, h, 2, params)
            if taken is not None and np.array_equal(z, expected):
                return taken
        probe = start.copy()
        m = self.advance(self._workspace(h), params, probe.ctypes.data, u.ctypes.data)
        if m <= 0:
            raise EhspcsError(f"the Radau step fails on an interval of {h:g} s even in 4096 sub-steps")
        taken = self._replay(start, z, u, h, m, params)
        if taken is None or not np.array_equal(z, probe):
            raise EhspcsError("the replayed Radau steps do not end where the loop's did")
        return taken

    def _replay(self, start, z, u, h: float, m: int, params) -> list[tuple[np.ndarray, float]] | None:
        """``m`` equal steps from ``start`` (``z`` holds the result); None if one fails."""
        workspace, z[:], taken = self._workspace(h / m), start, []
        for _ in range(m):
            before = z.copy()
            if self.step(workspace, params, z.ctypes.data, u.ctypes.data) != 0:
                return None
            taken.append((self._stages(workspace, before, z), h / m))
        return taken
