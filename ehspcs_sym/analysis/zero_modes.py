"""Are the eigenvalues the analyses call 0 really 0?  A check against the exact matrix.

The linear analyses (:mod:`ehspcs_sym.analysis.linear`) report an eigenvalue
of ``A`` as exactly 0 when it lies in the numerical null space of the balanced
``A_b`` (singular values below ``1e3 n eps |A_b|``).  That rule is right when
the null space is real, e.g. the paper's model (eq. (15)): the position ``x``
is a pure integrator and, with no external leakage, the total oil volume
``V2 + V3 + V4 + V5`` is conserved, so ``A`` has two zero eigenvalues.  It is
silently wrong when the modes span more than double precision resolves: a
compliance of 1e-300 gives an eigenvalue near -1e293 beside which every other
mode falls below the tolerance and would be shown as 0.

So the number of eigenvalues the rule sets to 0 (the numerical nullity) is
checked against an independent count before any analysis uses it:

* the structural nullity, from the pattern of non-zero values alone
  (``n - structural_rank``), a lower bound of the exact nullity: when the two
  agree there is nothing to confirm;
* otherwise the exact nullity: the rank of ``A`` over the rationals, its
  entries evaluated exactly at the parameter values (each a double, hence a
  rational); for entries that are not rational (a linearised ``tanh`` law) the
  singular values at 60 digits.

A numerical nullity that differs from the exact one is refused in one line:
the modes cannot be told apart from 0 in double precision at these values.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import sympy

from ehspcs_sym.statespace import NumericStateSpace, StateSpace, make_symbol

EXACT_MAX_STATES = 400
"""Largest model whose nullity is found exactly when the quick structural count does not settle it."""

_DIGITS = 60


def numerical_nullity(A_b: np.ndarray, tolerance: float) -> int:
    """How many singular values of the balanced ``A_b`` are at most ``tolerance`` (the rule of
    :func:`ehspcs_sym.analysis.linear.eigen`)."""
    return int(np.sum(np.linalg.svd(A_b, compute_uv=False) <= tolerance)) if A_b.size else 0


def structural_nullity(A: np.ndarray) -> int:
    """``n - structural_rank`` of the pattern of non-zero values of ``A`` (at most the exact nullity)."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import structural_rank

    return A.shape[0] - int(structural_rank(csr_array((A != 0).astype(np.int8)))) if A.size else 0


def exact_nullity(space: StateSpace, values: Mapping[str, float]) -> int | None:
    """The nullity of ``A`` at ``values`` in exact arithmetic (60 digits for irrational entries);
    None when the model is larger than :data:`EXACT_MAX_STATES`."""
    n = len(space.states)
    if n > EXACT_MAX_STATES:
        return None
    point = {make_symbol(k): sympy.Rational(float(v)) for k, v in values.items()}
    point.update({make_symbol(k): sympy.Rational(float(v)) for k, v in space.operating_point.items()})
    entries = {key: _rational(entry.xreplace(point)) for key, entry in space.entries["A"].items()}
    if all(e is not None for e in entries.values()):
        from sympy.polys.domains import QQ
        from sympy.polys.matrices import DomainMatrix

        rows: dict[int, dict[int, object]] = {}
        for (r, c), e in entries.items():
            if e != 0:
                rows.setdefault(r, {})[c] = QQ(e.p, e.q)
        return n - DomainMatrix(rows, (n, n), QQ).rank()
    import mpmath

    with mpmath.workdps(_DIGITS):
        matrix = mpmath.zeros(n, n)
        for (r, c), entry in space.entries["A"].items():
            matrix[r, c] = mpmath.mpmathify(sympy.N(entry.xreplace(point), _DIGITS))
        singular = mpmath.svd_r(matrix, compute_uv=False) if n else []
        largest = max((abs(s) for s in singular), default=0)
        return sum(1 for s in singular if abs(s) <= mpmath.mpf(10) ** (20 - _DIGITS) * largest)


def _rational(value: sympy.Expr) -> sympy.Rational | None:
    if value.is_Rational:
        return value
    if value.is_Float:
        return sympy.Rational(value)
    return None


def check_zero_modes(space: StateSpace, numeric: NumericStateSpace, values: Mapping[str, float]) -> None:
    """Refuse values at which the analyses would call an eigenvalue 0 that is not (or the reverse).

    Raises
    ------
    AnalysisError
        When the numerical nullity of the balanced ``A`` differs from the
        exact one, or cannot be confirmed for a model above
        :data:`EXACT_MAX_STATES` states.
    """
    from ehspcs_sym.analysis.linear import AnalysisError, BalancedSystem

    if numeric.A.shape[0] == 0:
        return
    balanced = BalancedSystem.of(numeric)
    with np.errstate(all="ignore"):
        found = numerical_nullity(balanced.A, balanced.rank_tolerance) if np.isfinite(balanced.A).all() else -1
    if found == structural_nullity(numeric.A):
        return
    exact = exact_nullity(space, values)
    if exact is not None and found == exact:
        return
    largest = float(np.abs(numeric.A).max())
    exactly = f"where A has {exact} exactly" if exact is not None else f"which cannot be confirmed above {EXACT_MAX_STATES} states"
    raise AnalysisError(
        f"the modes span more than double precision resolves at these values: {max(found, 0)} eigenvalues fall within "
        f"{balanced.rank_tolerance:.3g} 1/s of 0 beside entries of A up to {largest:.3g}, {exactly}; "
        "look for a parameter with an extreme value"
    )
