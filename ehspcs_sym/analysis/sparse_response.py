"""``G(j w) = c (j w I - A)^-1 b + d`` at many frequencies by sparse LU: O(non-zeros and fill) a frequency.

The phase walk (:func:`~ehspcs_sym.analysis.linear.phase_along`) evaluates ``G`` at up to four points per
pole and zero, only to take the branch of its angle, and the printed response at every grid point (400 by
default: the 500-lump line's report spent 67 of its 139 s there).  A dense solve of ``j w I - A`` at each is O(n^3): the
500-lump line (1370 points) spent 63 of its 70 s there, the 1000-lump line over 120 s.  A model's ``A`` is
sparse (a line is tridiagonal): its sparse LU with partial pivoting (SuperLU) is O(n) a point there.  (A
Schur form, ``O(n^2)`` a point, was tried and refused: far along a line ``G`` is ``1e-48`` of the states'
size, and the unitary basis change cancels it away; the walk then took branches 14 turns off.)

A point where the factorisation fails or is not clearly regular (its estimated 1-norm reciprocal condition
below 10 times the dense test's ``eps``; the 1-norm of the inverse estimated as LAPACK's ``xGECON`` does,
:func:`inverse_norm_estimate`), or where ``G`` cancels within a factor 10 of where the dense
evaluation looks for the exact value, or is not finite, is handed to the dense evaluation, which decides it
as before (the exact transfer function, the value on a pole, the refusal of an unresolved one).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

_MARGIN = 10.0  # the sparse value is used only this far inside the dense evaluation's own thresholds
DENSITY = 0.1
"""The sparse solve is used for an ``A`` with at most this fraction of non-zero entries ..."""
STATES = 100
"""... and at least this many states (a smaller model keeps the dense solve, and its printed values, bit for bit)."""


def is_sparse(a: np.ndarray) -> bool:
    """Whether ``A`` is large and sparse enough for the sparse solve (:data:`STATES`, :data:`DENSITY`)."""
    return a.shape[0] >= STATES and np.count_nonzero(a) <= DENSITY * a.size and bool(np.all(np.isfinite(a)))


class SparseResponse:
    """``G`` of the pair ``(b, c, d)`` of ``A`` at one frequency at a time, ``dense(f)`` where the sparse solve
    cannot decide the value as the dense one would.

    Parameters
    ----------
    a, b, c, d
        The (balanced) state matrix, the input column, the output row and the feedthrough.
    dense
        The dense evaluation at ``f`` Hz, for the points this one hands over.
    cancelled
        The relative rounding above which the dense evaluation looks for the exact value.
    """

    def __init__(self, a: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, dense: Callable[[float], complex],
                 cancelled: float):
        n = a.shape[0]
        self.minus_a = scipy.sparse.csc_matrix(-np.asarray(a, dtype=float)).astype(complex)
        self.identity = scipy.sparse.identity(n, dtype=complex, format="csc")
        self.b, self.c, self.abs_c, self.d = np.asarray(b, dtype=complex), np.asarray(c), np.abs(c), d
        self.dense, self.cancelled = dense, cancelled

    def __call__(self, f: float) -> complex:
        """``G`` at ``f`` Hz (``w = 2 pi f`` as the dense evaluation takes it)."""
        with np.errstate(all="ignore"):  # anything not finite is the dense evaluation's to decide (or refuse)
            value = self._solved(2 * math.pi * f)
        return self.dense(f) if value is None else value

    def _solved(self, omega: float) -> complex | None:
        """The sparse solve's ``G`` at ``w``, None where the dense evaluation is to decide."""
        matrix = (self.minus_a + (1j * omega) * self.identity).tocsc()
        try:
            lu = scipy.sparse.linalg.splu(matrix)
        except RuntimeError:  # exactly singular
            return None
        norm = float(abs(matrix).sum(axis=0).max())
        inverse_norm = inverse_norm_estimate(lu)
        if not (math.isfinite(norm) and math.isfinite(inverse_norm) and norm * inverse_norm > 0) or not (
                1.0 / (norm * inverse_norm) >= _MARGIN * float(np.finfo(float).eps)):
            return None
        state = lu.solve(self.b)
        value = complex(self.c @ state + self.d)
        rounding = float(np.finfo(float).eps) * (abs(self.d) + float(self.abs_c @ np.abs(state)))
        if not (math.isfinite(value.real) and math.isfinite(value.imag) and math.isfinite(rounding)) or (
                _MARGIN * rounding > self.cancelled * abs(value)):
            return None
        return value

def inverse_norm_estimate(lu, steps: int = 5) -> float:
    """A lower estimate of ``||M^-1||_1`` from a factorisation of ``M`` (``lu.solve``): Hager's method with
    Higham's alternating vector, as LAPACK's ``xLACN2`` behind ``xGECON`` (usually within a factor 3)."""
    n = lu.shape[0]
    x = np.full(n, 1.0 / n, dtype=complex)
    estimate, last = 0.0, -1
    for _ in range(steps):
        y = lu.solve(x)
        estimate = max(estimate, float(np.abs(y).sum()))
        if not math.isfinite(estimate):
            return math.inf
        with np.errstate(invalid="ignore", divide="ignore"):
            signs = np.where(y != 0, y / np.abs(y), 1.0)
        z = lu.solve(signs, "H")
        k = int(np.argmax(np.abs(z)))
        if k == last or np.abs(z[k]) <= (z.conj() @ x).real:
            break
        x, last = np.zeros(n, dtype=complex), k
        x[k] = 1.0
    alternating = (1 + np.arange(n) / max(n - 1, 1)) * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    return max(estimate, 2 * float(np.abs(lu.solve(alternating.astype(complex))).sum()) / (3 * n))
