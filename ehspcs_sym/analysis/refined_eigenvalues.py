"""Ill-conditioned eigenvalues recomputed at 60 and 90 digits, so that the digits printed are right.

An eigenvalue ``lambda_i`` of the balanced ``A_b`` computed in doubles is off by
up to about ``kappa_i eps ||A_b||_2`` (``kappa_i = |w_i| |v_i| / |w_i v_i|``, its
condition number, ``v_i`` and ``w_i`` its right and left eigenvectors): a
small, ill-conditioned eigenvalue beside fast modes loses digits.  The paper's
model with ``k_ep = 3e-18`` has a slow mode of -9.42211e-06 that LAPACK gives
as -9.42198e-06 (relative error 1.4e-5: two of the six printed digits wrong).

Where that bound exceeds :data:`REFINE_RELATIVE` of the smallest non-zero part
of an eigenvalue and the model has at most
:data:`~ehspcs_sym.analysis.precise_gains.RESOLVE_MAX_STATES` states, the
eigenvalues are found again from the exact matrix entries (rationals, or the
sympy entries at 60 and 90 digits for laws that are not rational) by mpmath at
both precisions, balanced by the doubles' powers of two; each part is taken
where the two precisions agree to 20 digits
(:func:`~ehspcs_sym.analysis.precise_gains.decide`) and rounded once to a double.
An eigenvalue that cannot be refined keeps its doubles and its bound, which the
analyses report (:func:`error_bounds`).
"""

from __future__ import annotations

import numpy as np

REFINE_RELATIVE = 1e-9
"""Relative error bound of a part of an eigenvalue above which the eigenvalues are recomputed at high precision
(the text prints 6 digits; the bound, first order, is pessimistic: 1.1e-6 for the paper's -1.97 whose doubles are
off by 7e-12)."""

_EPS = float(np.finfo(float).eps)


def error_bounds(balanced, values: np.ndarray) -> np.ndarray:
    """``kappa_i eps ||A_b||_2`` for each of ``values`` (eigenvalues of ``balanced.A`` in doubles, any order): the
    first-order bound of the error of a double eigenvalue; 0 for an eigenvalue that is exactly 0 (decided by the
    exact multiplicity or the checked nullity), inf for one without an eigenvector basis to measure it by."""
    raw, right = np.linalg.eig(balanced.A)
    if not np.linalg.cond(right) < 1e14:
        return np.array([0.0 if v == 0 else np.inf for v in values])
    left = np.linalg.inv(right)
    kappa = np.linalg.norm(left, axis=1) * np.linalg.norm(right, axis=0)
    scale = _EPS * balanced.norm_2
    bounds = np.empty(len(values))
    for i, value in enumerate(values):
        bounds[i] = 0.0 if value == 0 else kappa[int(np.argmin(np.abs(raw - value)))] * scale
    return bounds


def smallest_part(value: complex) -> float:
    """The smaller of ``|Re|`` and ``|Im|`` among the non-zero parts of ``value`` (``|value|`` for 0)."""
    parts = [abs(p) for p in (value.real, value.imag) if p != 0]
    return min(parts) if parts else abs(value)


def unresolved(values: np.ndarray, bounds: np.ndarray) -> list[int]:
    """The indices of the eigenvalues whose bound exceeds :data:`REFINE_RELATIVE` of their smallest part."""
    return [i for i, (v, b) in enumerate(zip(values, bounds)) if v != 0 and b > REFINE_RELATIVE * smallest_part(complex(v))]


def refine(values: np.ndarray, bounds: np.ndarray, exact, scaling) -> tuple[np.ndarray, np.ndarray]:
    """``(values, bounds)`` with the eigenvalues :func:`unresolved` recomputed at 60 and 90 digits from ``exact``
    (:class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices` or
    :class:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices`), their bounds then the rounding of their
    smaller part (``eps min(|Re|, |Im|)``, each part rounded once to a double); unchanged where there are no such matrices, the model is larger than
    :data:`~ehspcs_sym.analysis.precise_gains.RESOLVE_MAX_STATES`, the eigenvalue is repeated at high precision,
    or the precisions do not agree."""
    suspects = unresolved(values, bounds)
    if not suspects:
        return values, bounds
    import mpmath

    from ehspcs_sym.analysis.precise_gains import HIGH, LOW, decide, high_precision_eigenvalues

    levels = [high_precision_eigenvalues(exact, digits, scaling) for digits in (LOW, HIGH)]
    if any(level is None for level in levels):
        return values, bounds
    values, bounds = values.copy(), bounds.copy()
    with mpmath.workdps(HIGH):
        for i in suspects:
            target = mpmath.mpc(complex(values[i]))
            low, high = (min(level, key=lambda z: abs(z - target)) for level in levels)
            modulus = abs(high)
            if modulus == 0 or any(abs(other - high) <= mpmath.mpf(10) ** -20 * modulus
                                   for other in levels[1] if other is not high):
                continue  # a repeated eigenvalue: the doubles stand
            real, imag = decide(low.real, high.real, modulus), decide(low.imag, high.imag, modulus)
            if real is None or imag is None:
                continue
            refined = complex(float(real), float(imag))
            if abs(refined - complex(values[i])) > max(10 * bounds[i], 1e-12 * abs(refined)):
                continue  # (not the double's eigenvalue: a match across a cluster)
            if not np.iscomplexobj(values):
                if refined.imag != 0:
                    continue
                refined = refined.real  # (numpy's real eigenvalues stay a real array)
            values[i] = refined
            bounds[i] = _EPS * smallest_part(complex(refined))  # (each part rounded once, to its own ulp)
    return values, bounds
