"""Eigenvalue derivatives decided at 60 and 90 digits, where the doubles give rounding noise of an exact 0.

The rig's load side is hydraulically held at its operating point (valves
closed, piston on its stops): its modes do not depend on the motor's winding
resistance ``R_w`` at all, but ``w^T dA v`` in doubles gives normalised
sensitivities of 1e-31 to 1e-36 for them, noise printed as numbers.  Here, for
models of at most :data:`~ehspcs_sym.analysis.precise_gains.RESOLVE_MAX_STATES`
states, ``A`` and ``dA/d theta`` are evaluated from their sympy entries at each
precision, balanced by the doubles' powers of two, and

    d lambda_i = (w_i dA v_i) / (w_i v_i)

with the left and right eigenvectors of mpmath; the real and imaginary parts
are decided by :func:`~ehspcs_sym.analysis.precise_gains.decide` against the
scale ``|dA| |w_i| |v_i| / |w_i v_i|`` (a number when the precisions agree, 0
when both are far below it).  So is ``d|lambda_i| = Re(conj(lambda_i) d lambda_i) /
|lambda_i|``, against the same scale, as for a repeated eigenvalue
(:func:`precise_cluster_derivatives`): in doubles it is the difference of two
nearly equal products (a damper of a mass on a spring, ``|lambda|^2 = k/m``:
-4.163e-20 for its 0).  Eigenvalues that are repeated (closer than
1e-20 of their modulus at 90 digits) are left to the doubles' group rule.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import sympy

from ehspcs_sym.analysis.linear import AnalysisError
from ehspcs_sym.analysis.precise_gains import HIGH, LOW, RESOLVE_MAX_STATES, decide
from ehspcs_sym.statespace import StateSpace


def _balanced_matrix(entries: Mapping, n: int, point: Mapping, digits: int, scaling):
    import mpmath

    from ehspcs_sym.analysis.zero_modes import at_values

    with mpmath.workdps(digits):
        t = [mpmath.mpf(float(v)) for v in scaling]
        matrix = mpmath.zeros(n, n)
        for (r, c), entry in entries.items():
            matrix[r, c] = mpmath.mpmathify(sympy.N(at_values(entry, point), digits + 10)) * t[c] / t[r]
        return matrix


def precise_eigenvalue_derivatives(space: StateSpace, derivative: StateSpace, values: Mapping[str, float],
                                   eigenvalues: np.ndarray, scaling: np.ndarray, parameter: str
                                   ) -> dict[int, tuple[complex, float | None]] | None:
    """``{index: (d lambda / d theta, d|lambda| / d theta)}`` for the simple eigenvalues among ``eigenvalues``
    (the doubles' order), decided at two precisions; None above the size limit.  ``d|lambda|`` is None for a
    zero eigenvalue and where it is undecided (its doubles then stand).

    Raises
    ------
    AnalysisError
        When a derivative can be neither told from 0 nor agreed on at the two precisions.
    """
    import mpmath

    from ehspcs_sym.analysis.zero_modes import _exact_point

    n = len(space.states)
    if n == 0 or n > RESOLVE_MAX_STATES:
        return None
    point = _exact_point(space, values)
    levels = []
    for digits in (LOW, HIGH):
        A = _balanced_matrix(space.decision_entries["A"], n, point, digits, scaling)
        dA = _balanced_matrix(derivative.decision_entries["A"], n, point, digits, scaling)
        with mpmath.workdps(digits):
            E, left, right = mpmath.eig(A, left=True, right=True)
            found = []
            for i in range(n):
                w, v = left[i, :], right[:, i]
                inner = (w * v)[0, 0]
                change = (w * dA * v)[0, 0] / inner
                scale = mpmath.mnorm(dA, "f") * mpmath.mnorm(w, "f") * mpmath.mnorm(v, "f") / abs(inner)
                modulus = abs(E[i])
                radial = (E[i].real * change.real + E[i].imag * change.imag) / modulus if modulus else None
                found.append((E[i], change, scale, radial))
        levels.append(found)
    return _matched(levels, eigenvalues, parameter)


def _matched(levels, eigenvalues: np.ndarray, parameter: str) -> dict[int, tuple[complex, float | None]]:
    import mpmath

    from ehspcs_sym.analysis.refined_eigenvalues import matched

    result = {}
    high_values = [found[0] for found in levels[1]]
    pairs = matched(eigenvalues, [found[0] for found in levels[0]], high_values)  # (one to one, across precisions too)
    with mpmath.workdps(HIGH):
        for index, value in enumerate(eigenvalues):
            near = pairs[index]
            modulus = max(abs(high_values[near[1]]), mpmath.mpf(10) ** -300)
            if any(abs(other - high_values[near[1]]) <= mpmath.mpf(10) ** -20 * modulus
                   for i, other in enumerate(high_values) if i != near[1]):
                continue  # a repeated eigenvalue: the doubles' group rule
            (_, low, _, radial_low), (_, high, scale, radial_high) = levels[0][near[0]], levels[1][near[1]]
            parts = [decide(low.real, high.real, scale), decide(low.imag, high.imag, scale)]
            if any(part is None for part in parts):
                raise AnalysisError(f"the derivative of the eigenvalue {complex(value):.6g} by {parameter} cannot be decided at "
                                    f"{LOW} and {HIGH} digits (it is {mpmath.nstr(high, 4)} and {mpmath.nstr(low, 4)})")
            radial = None if radial_high is None or radial_low is None else decide(radial_low, radial_high, scale)
            result[index] = (complex(float(parts[0]), float(parts[1])), None if radial is None else float(radial))
    return result


def precise_cluster_derivatives(space: StateSpace, derivative: StateSpace, values: Mapping[str, float],
                                clusters: list[complex], sizes: list[int], scaling: np.ndarray
                                ) -> list[list[tuple[complex, float]] | None] | None:
    """Per repeated eigenvalue (``clusters``: its value in doubles, ``sizes``: its multiplicity) the derivatives of
    its copies by one parameter, decided at 60 and 90 digits: ``[(d lambda, d|lambda|), ...]`` (each part a number
    where the two precisions agree to 20 digits, 0 where both are far below the scale of the terms, as
    :func:`~ehspcs_sym.analysis.precise_gains.decide`), or None for a cluster some part of which is undecided (its
    doubles then stand); None above the size limit.

    The copies' derivatives are the eigenvalues of the projected derivative ``(W V)^-1 W dA V`` on the
    eigenvectors ``V``, ``W`` of the copies at each precision, and ``d|lambda| = Re(conj(lambda) d lambda) / |lambda|``
    is decided itself (in doubles it is the difference of two equal products: ``|lambda|^2 = k/m`` exactly gave
    -8.3e-20 for a damper's 0).
    """
    import mpmath

    from ehspcs_sym.analysis.zero_modes import _exact_point

    n = len(space.states)
    if n == 0 or n > RESOLVE_MAX_STATES or not clusters:
        return None
    point = _exact_point(space, values)
    levels = []
    for digits in (LOW, HIGH):
        A = _balanced_matrix(space.decision_entries["A"], n, point, digits, scaling)
        dA = _balanced_matrix(derivative.decision_entries["A"], n, point, digits, scaling)
        with mpmath.workdps(digits):
            E, left, right = mpmath.eig(A, left=True, right=True)
            found = []
            for value, size in zip(clusters, sizes):
                target = mpmath.mpc(complex(value))
                copies = sorted(range(n), key=lambda i: abs(E[i] - target))[:size]
                W = mpmath.matrix([[left[i, c] for c in range(n)] for i in copies])
                V = mpmath.matrix([[right[r, i] for i in copies] for r in range(n)])
                inner = mpmath.inverse(W * V)
                block = inner * W * dA * V
                scale = mpmath.mnorm(dA, "f") * mpmath.mnorm(W, "f") * mpmath.mnorm(V, "f") * mpmath.mnorm(inner, "f")
                eigenvalue = sum(E[i] for i in copies) / size
                changes = mpmath.eig(block, left=False, right=False)
                modulus = abs(eigenvalue) if value != 0 else 0  # (a zero eigenvalue has no d|lambda| to normalise)
                found.append([(d, (eigenvalue.real * d.real + eigenvalue.imag * d.imag) / modulus if modulus else None, scale)
                              for d in changes])
        levels.append(found)
    result = []
    with mpmath.workdps(HIGH):
        for low_set, high_set in zip(*levels):
            decided = []
            for d_high, radial_high, scale in high_set:
                d_low, radial_low, _ = min(low_set, key=lambda item: abs(item[0] - d_high))
                parts = [decide(d_low.real, d_high.real, scale), decide(d_low.imag, d_high.imag, scale),
                         None if radial_high is None else decide(radial_low, radial_high, scale)]
                if parts[0] is None or parts[1] is None or (radial_high is not None and parts[2] is None):
                    decided = None
                    break
                decided.append((complex(float(parts[0]), float(parts[1])), None if radial_high is None else float(parts[2])))
            result.append(decided)
    return result
