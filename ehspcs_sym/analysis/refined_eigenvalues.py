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


CLUSTER_RELATIVE = 1e-6
"""Relative distance of two eigenvalues in doubles below which both are recomputed at high precision, whatever
their first-order bound: a nearly repeated (nearly defective) pair is off by up to ``sqrt(eps ||A||) ~ 1.5e-8`` of
itself, not ``kappa eps ||A||`` (``m = 3e-7, k = 3e6`` and a damper 1e-16 below critical: two real doubles
-3162277.59 and -3162277.73 for the exact -3162277.66017 +- 0.0146j)."""


def clustered(values: np.ndarray) -> list[int]:
    """The indices of the non-zero eigenvalues within :data:`CLUSTER_RELATIVE` of another one (relative to the
    larger modulus): nearly repeated, so that their doubles may be wrong far beyond their first-order bound."""
    result = []
    for i, value in enumerate(values):
        if value == 0:
            continue
        if any(j != i and abs(other - value) <= CLUSTER_RELATIVE * max(abs(other), abs(value))
               for j, other in enumerate(values)):
            result.append(i)
    return result


def matched(doubles, low: list, high: list) -> list[tuple[int, int]]:
    """For each of ``doubles`` (eigenvalues in doubles) the indices ``(l, h)`` of its eigenvalue among ``low`` and
    ``high`` (the same eigenvalues at 60 and 90 digits), one to one: the 60-digit ones matched to the 90-digit ones,
    and the doubles to the 90-digit ones, each nearest pair first (:func:`_one_to_one`; a nearest-neighbour match
    gives one refined value to both modes of a nearly repeated pair, and the conjugate pairing of a pair that is
    real in doubles can differ between the precisions)."""
    import mpmath

    if not len(doubles):
        return []
    with mpmath.workdps(30):
        low_of = {h: l for l, h in _one_to_one([[abs(h - l) for h in high] for l in low]).items()}
        high_of = _one_to_one([[abs(h - mpmath.mpc(complex(d))) for h in high] for d in doubles])
    return [(low_of[high_of[i]], high_of[i]) for i in range(len(doubles))]


def _one_to_one(distances: list[list]) -> dict[int, int]:
    """``{row: column}``, one to one, taking the nearest remaining pair first (rows no more than columns)."""
    order = sorted((d, r, c) for r, row in enumerate(distances) for c, d in enumerate(row))
    taken_rows, taken_columns, result = set(), set(), {}
    for _, r, c in order:
        if r not in taken_rows and c not in taken_columns:
            result[r] = c
            taken_rows.add(r)
            taken_columns.add(c)
    return result


def refine(values: np.ndarray, bounds: np.ndarray, exact, scaling) -> tuple[np.ndarray, np.ndarray]:
    """``(values, bounds)`` with the eigenvalues :func:`unresolved` or :func:`clustered` recomputed at 60 and 90
    digits from ``exact`` (:class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices` or
    :class:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices`), each mode its own eigenvalue (:func:`matched`);
    their bounds then the rounding of their smaller part (``eps min(|Re|, |Im|)``, each part rounded once to a
    double).  A pair real in doubles may come back complex (``values`` is then complex) and an exactly repeated
    eigenvalue is decided as any other (at 60 digits a double root is still right to 30).  Unchanged where there
    are no such matrices, the model is larger than :data:`~ehspcs_sym.analysis.precise_gains.RESOLVE_MAX_STATES`,
    or the precisions do not agree."""
    suspects = sorted(set(unresolved(values, bounds)) | set(clustered(values)))
    if not suspects:
        return values, bounds
    import mpmath

    from ehspcs_sym.analysis.precise_gains import HIGH, LOW, decide, high_precision_eigenvalues

    levels = [high_precision_eigenvalues(exact, digits, scaling) for digits in (LOW, HIGH)]
    if any(level is None for level in levels):
        return values, bounds
    pairs = matched(values, *levels)
    near = set(clustered(values))
    refined_values = {}
    with mpmath.workdps(HIGH):
        for i in suspects:
            low, high = levels[0][pairs[i][0]], levels[1][pairs[i][1]]
            modulus = abs(high)
            if modulus == 0:
                continue
            real, imag = decide(low.real, high.real, modulus), decide(low.imag, high.imag, modulus)
            if real is None or imag is None:
                continue
            refined = complex(float(real), float(imag))
            # (a nearly repeated double is off by up to sqrt(eps) of itself, whatever its first-order bound)
            slack = 1e-6 * abs(refined) if i in near or not np.isfinite(bounds[i]) else 1e-12 * abs(refined)
            if abs(refined - complex(values[i])) > max(10 * bounds[i], slack):
                continue  # (not the double's eigenvalue)
            refined_values[i] = refined
    if not refined_values:
        return values, bounds
    complex_needed = any(z.imag != 0 for z in refined_values.values())
    values = values.astype(complex) if complex_needed else values.copy()
    bounds = bounds.copy()
    for i, refined in refined_values.items():
        values[i] = refined if complex_needed else refined.real  # (numpy's real eigenvalues stay a real array)
        bounds[i] = _EPS * smallest_part(refined)  # (each part rounded once, to its own ulp)
    _conjugates_in_order(values, bounds, sorted(refined_values))
    return values, bounds


def _conjugates_in_order(values: np.ndarray, bounds: np.ndarray, indices: list[int]) -> None:
    """A pair that came back complex from real doubles in the analyses' order (the negative imaginary part first), in
    place: the two positions of the pair exchange their values."""
    for a, i in enumerate(indices):
        for j in indices[a + 1:]:
            if values[i].imag > 0 and values[j] == np.conj(values[i]):
                values[i], values[j] = values[j], values[i]
                bounds[i], bounds[j] = bounds[j], bounds[i]
