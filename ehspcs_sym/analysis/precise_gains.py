"""DC gains and their derivatives decided at two high precisions, for entries that are not rational.

A model whose laws are regularised (the rig's relief and check valves, seal
friction, end stops: ``sqrt``, ``exp``, ``tanh`` terms) linearises to entries
that are not rational at the parameter values, so
:class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices` cannot decide its
DC gains over the rationals.  In doubles a gain ``D - C A^-1 B`` that is 0
exactly (the rig's ``U -> v``: at rest the piston does not move) comes out
as rounding noise, 1e-20 to 1e-22, and a normalised sensitivity of that
noise means nothing.

Here every entry is evaluated from its sympy expression at the parameter
values (each double an exact rational) to ``LOW`` and to ``HIGH`` digits
(60 and 90), and each quantity ``q`` (a gain, the residue ``c P b`` of the
pole at 0, a derivative) is computed at both, with the scale ``S`` of the
terms that cancel in it (``|d| + sum |c_i x_i|`` for ``d - c x``):

* **a number** when the two agree to 20 digits (the rounding of an exact 0
  does not repeat at another precision): it is rounded once to a double;
* **0** otherwise, when it is far below the scale at both
  (``|q_90| <= 1e-60 S`` and ``|q_60| <= 1e-30 S``): rounding of an exact 0;
* **undecided** otherwise (:class:`UndecidedGain`): never printed as a number.

The pole at ``s = 0`` and the Drazin inverse ``(A + P)^-1 - P`` use the null
spaces of ``A`` from its singular value decomposition at each precision
(the nullity the analyses trust, already checked by
:func:`~ehspcs_sym.analysis.zero_modes.check_zero_modes`), for models of at
most :data:`PRECISE_MAX_STATES` states; a singular ``A`` above it is left to
the doubles.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property

import sympy

from ehspcs_sym.analysis.linear import AnalysisError
from ehspcs_sym.statespace import MATRIX_NAMES, StateSpace

LOW, HIGH = 60, 90
"""The two precisions (decimal digits) every decision is computed at."""

PRECISE_MAX_STATES = 30
"""Largest model with a singular ``A`` whose null spaces are found at high precision (an SVD in mpmath)."""

PRECISE_MAX_REGULAR = 100
"""Largest model with a regular ``A`` whose DC gains are solved at high precision (LU in mpmath)."""

_ZERO_HIGH, _ZERO_LOW, _AGREE = 60, 30, 20


DEFECTIVE = "defective"
"""The projector of a zero eigenvalue that is defective (``L R`` singular: a chain of integrators)."""


class UndecidedGain(AnalysisError):
    """A DC gain (or its derivative) that two precisions cannot tell from 0 nor agree on."""


class RankChange(UndecidedGain):
    """A DC gain's derivative by a parameter that moves a zero eigenvalue of A off 0.

    The rank of A then changes with the parameter and the group inverse is not
    differentiable there: ``dA^#`` of the formula does not exist, and the gain's
    one-sided limits need the regular inverse at nearby values.  (The paper
    model at k_ep = 0: the leakage turns the oil-volume zero mode into a decay;
    the formula gave -45351 for d(U -> v)/d k_ep, whose exact value is 0.)
    """


def decide(low, high, scale):
    """``0``, the value (an ``mpf`` at the high precision) or None (undecided) of one quantity; see the module."""
    import mpmath

    with mpmath.workdps(HIGH):
        low, high, scale = mpmath.mpf(low), mpmath.mpf(high), abs(mpmath.mpf(scale))
        if high != 0 and abs(low - high) <= mpmath.mpf(10) ** -_AGREE * abs(high):
            return high  # (the rounding of an exact 0 does not repeat to 20 digits at another precision)
        if abs(high) <= scale * mpmath.mpf(10) ** -_ZERO_HIGH and abs(low) <= scale * mpmath.mpf(10) ** -_ZERO_LOW:
            return 0
        return None


@dataclass(frozen=True)
class _Matrices:
    """A, B, C, D (and the null-space data of A) at one precision."""

    digits: int
    A: object  # mpmath.matrix
    B: object
    C: object
    D: object


@dataclass(frozen=True)
class _Solved:
    """At one precision: ``x = A^D b``, the projector ``P`` (None: A regular) and ``A^D`` applied to a vector."""

    matrices: _Matrices
    projector: object


class PreciseMatrices:
    """The matrices of a linearisation at :data:`LOW` and :data:`HIGH` digits; decides the DC gains of
    :class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`'s interface for entries that are not rational.

    ``nullity``: the number of zero eigenvalues of ``A`` (checked by the caller).
    """

    def __init__(self, space: StateSpace, point: Mapping, nullity: int):
        self.space, self.point, self.nullity = space, point, nullity

    @classmethod
    def of(cls, space: StateSpace, point: Mapping, nullity: int) -> "PreciseMatrices | None":
        """The precise matrices, or None when the model is above the size limits."""
        n = len(space.states)
        if n > (PRECISE_MAX_STATES if nullity else PRECISE_MAX_REGULAR):
            return None
        return cls(space, point, nullity)

    def _evaluate(self, entries: Mapping[str, Mapping], digits: int) -> _Matrices:
        import mpmath

        from ehspcs_sym.analysis.zero_modes import at_values

        with mpmath.workdps(digits):
            arrays = {}
            for name in MATRIX_NAMES:
                matrix = mpmath.zeros(*self.space.shape(name))
                for (r, c), entry in entries[name].items():
                    matrix[r, c] = mpmath.mpmathify(sympy.N(at_values(entry, self.point), digits + 10))
                arrays[name] = matrix
        return _Matrices(digits, **arrays)

    @cached_property
    def _levels(self) -> tuple[_Solved, _Solved]:
        return tuple(_Solved(m, self._projector(m)) for m in (self._evaluate(self.space.decision_entries, d) for d in (LOW, HIGH)))

    def _projector(self, m: _Matrices):
        """``P = R (L R)^-1 L`` on the null space of A (None when A is regular; "defective" when L R is singular)."""
        import mpmath

        if not self.nullity:
            return None
        with mpmath.workdps(m.digits):
            U, S, V = mpmath.svd_r(m.A)
            n = m.A.rows
            order = sorted(range(n), key=lambda i: abs(S[i]))[: self.nullity]
            right = mpmath.matrix([[V[i, c] for i in order] for c in range(n)])
            left = mpmath.matrix([[U[r, i] for r in range(n)] for i in order])
            coupling = left * right
            if min(abs(s) for s in mpmath.svd_r(coupling, compute_uv=False)) <= mpmath.mpf(10) ** (-m.digits // 3):
                return DEFECTIVE
            return right * mpmath.inverse(coupling) * left

    @staticmethod
    def _drazin_solve(level: _Solved, vector):
        """``A^D v``: ``A^-1 v``, or ``(A + P)^-1 v - P v``."""
        import mpmath

        m = level.matrices
        with mpmath.workdps(m.digits):
            if level.projector is None:
                return mpmath.lu_solve(m.A, vector)
            return mpmath.lu_solve(m.A + level.projector, vector) - level.projector * vector

    def _column(self, matrix, j):
        return matrix[:, j]

    def _row(self, matrix, k):
        return matrix[k, :]

    @staticmethod
    def _decided(low, high, scale, what: str) -> float:
        """0.0, the double of the high-precision value, or :class:`UndecidedGain` naming ``what``."""
        result = decide(low, high, scale)
        if result is None:
            raise UndecidedGain(f"{what} cannot be decided: it is {_shown(high)} at {HIGH} digits and "
                                f"{_shown(low)} at {LOW} (terms of {_shown(scale)} cancel in it)")
        return 0.0 if result == 0 else float(result)

    def _at_both(self, compute, what: str) -> float:
        """``compute(level) -> (value, scale)`` at both precisions, decided."""
        (low, _), (high, scale) = (compute(level) for level in self._levels)
        return self._decided(low, high, scale, what)

    def _pair(self, j: int, k: int) -> str:
        return f"the DC gain {self.space.inputs[j]} -> {self.space.outputs[k]}"

    # -- the interface of ExactMatrices ------------------------------------------------
    def origin_pole_seen(self, j: int, k: int) -> bool | None:
        """True when the pole at 0 reaches output ``k`` from input ``j`` (``c P b`` not 0), False when it does
        not or A is regular, None for a defective zero eigenvalue; :class:`UndecidedGain` when undecided."""
        if not self.nullity:
            return False
        if any(level.projector is DEFECTIVE for level in self._levels):
            return None

        def residue(level):
            import mpmath

            m = level.matrices
            with mpmath.workdps(m.digits):
                b, c, P = self._column(m.B, j), self._row(m.C, k), level.projector
                return (c * P * b)[0, 0], _norm(c) * _norm(P) * _norm(b)

        return self._at_both(residue, f"whether the pole at s = 0 is seen in {self._pair(j, k)}") != 0

    def origin_is_zero(self, j: int, k: int) -> bool:
        """True when ``s = 0`` is a zero of the pair: the Rosenbrock matrix ``[[A, b], [c, d]]`` is singular
        (for a regular A: ``det A (d - c A^-1 b)``, the DC gain is 0).  False when it is not or the
        decision cannot be made (the zeros are then not rounded)."""
        import mpmath

        try:
            if not self.nullity:
                return self.dc_gain(j, k) == 0
            smallest = []
            for level in self._levels:
                m = level.matrices
                with mpmath.workdps(m.digits):
                    top = mpmath.matrix(m.A.rows + 1, m.A.cols + 1)
                    for r in range(m.A.rows):
                        top[r, m.A.cols] = m.B[r, j]
                        for c in range(m.A.cols):
                            top[r, c] = m.A[r, c]
                    for c in range(m.A.cols):
                        top[m.A.rows, c] = m.C[k, c]
                    top[m.A.rows, m.A.cols] = m.D[k, j]
                    values = mpmath.svd_r(top, compute_uv=False)
                    smallest.append((min(abs(v) for v in values), max(abs(v) for v in values)))
            return self._decided(smallest[0][0], smallest[1][0], smallest[1][1], "s = 0 as a zero") == 0
        except UndecidedGain:
            return False

    def dc_gain(self, j: int, k: int) -> float | None:
        """``G_kj(0) = d - c A^D b`` decided at two precisions: exactly 0.0, a double, or None when it is
        infinite or the zero eigenvalue is defective; :class:`UndecidedGain` when undecided."""
        if self.origin_pole_seen(j, k) is not False:
            return None

        def gain(level):
            import mpmath

            m = level.matrices
            with mpmath.workdps(m.digits):
                x = self._drazin_solve(level, self._column(m.B, j))
                c, d = self._row(m.C, k), m.D[k, j]
                return d - (c * x)[0, 0], abs(d) + _norm(c) * _norm(x)

        return self._at_both(gain, self._pair(j, k))

    def gain_derivative(self, derivative: StateSpace, parameter: str, j: int, k: int) -> float:
        """``dG_kj(0)/d theta`` decided at two precisions.

        For a regular A: ``dd - dc x - w db + w dA x`` with ``x = A^-1 b``, ``w = c A^-1``.  With a
        semisimple zero eigenvalue (``A^# = (A + P)^-1 - P``, the group inverse, whose rank does not
        change with theta): ``dG = dd - dc A^# b - c A^# db - c dA^# b`` with
        ``dA^# = -A^# dA A^# + (A^#)^2 dA P + P dA (A^#)^2``; the pole at 0 must stay unseen at nearby
        values (``d(c P b)/d theta = 0``, ``dP = -(dA A^# + A dA^#)``), else the derivative is refused.
        """
        what = f"the derivative of {self._pair(j, k)} by {parameter}"
        if self.nullity and any(level.projector is DEFECTIVE for level in self._levels):
            raise AnalysisError(f"{what} is undefined: the zero eigenvalue of A is defective (a chain of integrators)")
        changes = {d: self._evaluate(derivative.decision_entries, d) for d in (LOW, HIGH)}
        if self.nullity:
            moved = [self._moved_zero(level, changes[level.matrices.digits]) for level in self._levels]
            (low, _), (high, scale) = moved
            if decide(low, high, scale) != 0:
                raise RankChange(f"{what} is not given: {parameter} moves a zero eigenvalue of A off 0 (the rank of A "
                                 "changes with it, so the group inverse has no derivative there)")
        parts = [self._derivative_parts(level, changes[level.matrices.digits], j, k) for level in self._levels]
        if self.nullity:
            (_, (low, _)), (_, (high, scale)) = parts
            if decide(low, high, scale) != 0:
                raise AnalysisError(f"{what} is undefined here: the pole at s = 0 is seen from the pair at nearby values")
        ((low, _), _), ((high, scale), _) = parts
        return self._decided(low, high, scale, what)

    @staticmethod
    def _moved_zero(level: _Solved, dm: _Matrices):
        """``(|P dA P|, its scale)`` at one precision: the first-order motion of the zero eigenvalues
        (their perturbation is the spectrum of ``P dA P`` on the null space), 0 when the rank of A stays."""
        import mpmath

        with mpmath.workdps(level.matrices.digits):
            P = level.projector
            return _norm(P * dm.A * P), _norm(P) ** 2 * _norm(dm.A)

    def _derivative_parts(self, level: _Solved, dm: _Matrices, j: int, k: int):
        """``((dG, scale), (d(c P b), scale))`` at one precision (the second 0 for a regular A)."""
        import mpmath

        m = level.matrices
        with mpmath.workdps(m.digits):
            b, c, d = self._column(m.B, j), self._row(m.C, k), m.D[k, j]
            db, dc, dd, dA = self._column(dm.B, j), self._row(dm.C, k), dm.D[k, j], dm.A
            if level.projector is None:
                x, w = mpmath.lu_solve(m.A, b), mpmath.lu_solve(m.A.T, c.T).T
                terms = [dd, -(dc * x)[0, 0], -(w * db)[0, 0], (w * dA * x)[0, 0]]
                scale = abs(dd) + _norm(dc) * _norm(x) + _norm(w) * _norm(db) + _norm(w) * _norm(dA) * _norm(x)
                return (sum(terms), scale), (0, 0)
            P = level.projector
            group = mpmath.inverse(m.A + P) - P
            square = group * group
            d_group = -group * dA * group + square * dA * P + P * dA * square
            terms = [dd, -(dc * group * b)[0, 0], -(c * group * db)[0, 0], -(c * d_group * b)[0, 0]]
            size = _norm(group) + _norm(square) + 1
            scale = abs(dd) + (_norm(dc) * _norm(b) + _norm(c) * _norm(db) + _norm(c) * _norm(dA) * _norm(b) * size) * size
            d_projector = -(dA * group + m.A * d_group)
            seen = (dc * P * b + c * d_projector * b + c * P * db)[0, 0]
            d_group_scale = _norm(dA) * (_norm(group) ** 2 + 2 * _norm(square) * _norm(P))  # (never the noise of dA^#)
            seen_scale = (_norm(P) * (_norm(dc) * _norm(b) + _norm(c) * _norm(db))
                          + _norm(c) * _norm(b) * (_norm(dA) * _norm(group) + _norm(m.A) * d_group_scale))
            return (sum(terms), scale), (seen, seen_scale)

def _norm(matrix) -> object:
    """The Frobenius norm at the working precision: with the norms of the factors it bounds the terms that
    cancel in a product (the scale a rounding error of the product is measured against)."""
    import mpmath

    return mpmath.mnorm(matrix, "f")


def _shown(value) -> str:
    import mpmath

    return mpmath.nstr(value, 4)


def precise_matrices(space: StateSpace, values: Mapping[str, float], nullity: int) -> PreciseMatrices | None:
    """:class:`PreciseMatrices` at the parameter ``values`` (exact rationals of the doubles) and the operating point."""
    from ehspcs_sym.analysis.zero_modes import _exact_point

    return PreciseMatrices.of(space, _exact_point(space, values), nullity)


RESOLVE_MAX_STATES = 30
"""Largest model whose eigenvalues are found at high precision when double precision cannot resolve a damping."""


def high_precision_eigenvalues(exact, digits: int, scaling) -> list | None:
    """The eigenvalues of ``A`` at ``digits`` digits (mpmath), from the exact matrices
    (:class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`) or the precise ones, balanced by the
    powers of two ``scaling`` of the doubles (exact; mpmath's QR misses the modes of an unbalanced
    ``[[-20, -1e300], [2, 0]]``); None above :data:`RESOLVE_MAX_STATES` states or without either."""
    import mpmath

    if isinstance(exact, PreciseMatrices):
        matrix = next(level.matrices.A for level in exact._levels if level.matrices.digits == digits)
    elif exact is not None and hasattr(exact, "A"):
        n = exact.A.shape[0]
        with mpmath.workdps(digits):
            matrix = mpmath.zeros(n, n)
            for (r, c), value in exact.A.to_Matrix().todok().items():
                matrix[r, c] = mpmath.mpf(int(value.p)) / int(value.q)
    else:
        return None
    if matrix.rows > RESOLVE_MAX_STATES:
        return None
    with mpmath.workdps(digits):
        t = [mpmath.mpf(float(v)) for v in scaling]
        balanced = mpmath.matrix(matrix.rows, matrix.cols)
        for r in range(matrix.rows):
            for c in range(matrix.cols):
                balanced[r, c] = matrix[r, c] * t[c] / t[r]
        return list(mpmath.eig(balanced, left=False, right=False))


def resolve_dampings(values, suspects: list[int], exact, scaling) -> dict[int, complex] | None:
    """Eigenvalues of complex pairs whose real part double precision cannot resolve (``suspects``), each
    decided at 60 and 90 digits (the nearest eigenvalue at each; a real part 0 when it falls with the
    precision); None when there are no exact matrices or the model is too large, and
    :class:`UndecidedGain` when the two precisions disagree."""
    import mpmath

    levels = [high_precision_eigenvalues(exact, digits, scaling) for digits in (LOW, HIGH)]
    if any(level is None for level in levels):
        return None
    resolved = {}
    for i in suspects:
        value = complex(values[i])
        with mpmath.workdps(HIGH):
            near = [min(level, key=lambda z: abs(z - mpmath.mpc(value))) for level in levels]
            scale = abs(near[1])
            real = decide(near[0].real, near[1].real, scale)
            imag = decide(near[0].imag, near[1].imag, scale)
        if real is None or imag is None:
            raise UndecidedGain(f"the real part of the eigenvalue {value:.6g} cannot be decided at {LOW} and {HIGH} digits")
        resolved[i] = complex(float(real), float(imag))
    return resolved
