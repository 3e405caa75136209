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

A numerical nullity that differs from the exact one is refused in one line
(naming the values given by ``--at`` and ``--set``): the modes cannot be told
apart from 0 in double precision at these values, unless the eigenvalues
within the tolerance of 0 are exactly A's zero eigenvalues
(:func:`exact_zero_multiplicity`: a chain of integrators counts each of its
zeros, where the nullity counts its one eigenvector), or the eigenvalues at 60
and 90 digits show that the doubles resolve every mode: a small eigenvalue
that the doubles' rule would call 0 is then given, not refused.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import sympy

from ehspcs_sym.statespace import NumericStateSpace, StateSpace, make_symbol

if TYPE_CHECKING:
    from ehspcs_sym.analysis.exact_response import ExactTransfer

EXACT_MAX_STATES = 400
"""Largest model whose nullity is found exactly when the quick structural count does not settle it."""

EXACT_GAIN_STATES = 100
"""Largest model whose DC gains are solved in exact arithmetic (above it: in doubles)."""

EXACT_POLYNOMIAL_STATES = 100
"""Largest model whose characteristic polynomials are computed over the rationals (a uniform line of 140 states,
a cost estimate within the budget: 13.6 s CPU in ``analyse``, 1.8 s above the bound; 200 states: 58 s), within
:data:`EXACT_POLYNOMIAL_BUDGET` too."""

EXACT_POLYNOMIAL_BUDGET = 1e10
"""Largest :attr:`ExactMatrices.polynomial_cost` (``n^4 d^2``, ``d`` the distinct non-zero entries of ``A``) for
which the characteristic polynomials over the rationals are computed (Berkowitz; measured 1.3e-10 s a unit on lines
of their own random values: 40 states 3.2 s, 60 states 41 s; a uniform line of 100 states 1.2 s).  Above it
the multiplicity of 0 and the order of a pole at 0 are decided in double precision, as above
:data:`EXACT_MAX_STATES` states (with the same checks: :func:`check_zero_modes`, the exact rank up to that
size and 60 digits for irrational entries), and the analysis says so (:meth:`ExactMatrices.numeric_note`)."""

_DIGITS = 60


def numerical_nullity(A_b: np.ndarray, tolerance: float) -> int:
    """How many singular values of the balanced ``A_b`` are at most ``tolerance`` (the rule of
    :func:`ehspcs_sym.analysis.linear.eigen`)."""
    return int(np.sum(np.linalg.svd(A_b, compute_uv=False) <= tolerance)) if A_b.size else 0


SMALL_PATTERN_STATES = 200
"""Largest ``A`` whose structural rank :func:`structural_nullity` finds by :func:`matching_size` in Python;
above it by scipy's sparse ``structural_rank``."""


def structural_nullity(A: np.ndarray) -> int:
    """``n - structural_rank`` of the pattern of non-zero values of ``A`` (at most the exact nullity).

    The structural rank is the size of a maximum matching of rows to columns through non-zero entries.
    Up to :data:`SMALL_PATTERN_STATES` states it is found by :func:`matching_size` (for the report's models
    a fraction of a millisecond, where importing ``scipy.sparse`` and its graph routines for the one call
    took 0.04 s of the report's CPU); above, by ``scipy.sparse.csgraph.structural_rank``.
    """
    if not A.size:
        return 0
    pattern = A != 0
    if A.shape[0] <= SMALL_PATTERN_STATES:
        return A.shape[0] - matching_size(pattern)
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import structural_rank

    return A.shape[0] - int(structural_rank(csr_array(pattern.astype(np.int8))))


def matching_size(pattern: np.ndarray) -> int:
    """The size of a maximum matching of the rows of the boolean ``pattern`` to its columns through its true
    entries (its structural rank): Kuhn's augmenting paths, each row offered once, a column taken from the
    row that holds it when that row can move to another free column (Berge: a matching without an
    augmenting path is maximum).  The recursion is at most as deep as there are rows."""
    columns_of = [np.flatnonzero(row).tolist() for row in pattern]
    row_of_column: dict[int, int] = {}

    def augment(row: int, seen: set[int]) -> bool:
        for column in columns_of[row]:
            if column not in seen:
                seen.add(column)
                if column not in row_of_column or augment(row_of_column[column], seen):
                    row_of_column[column] = row
                    return True
        return False

    return sum(augment(row, set()) for row in range(len(columns_of)))


@dataclass(frozen=True)
class ExactMatrices:
    """A, B, C, D over the rationals at the parameter values, for the facts about ``s = 0`` that
    double precision cannot settle: is it a zero of a pair, is the pole at 0 seen by a pair.

    Built only when every entry is rational at the values (a linear model;
    every double is a rational) and the model has at most
    :data:`EXACT_MAX_STATES` states: see :meth:`of`.
    """

    A: object  # DomainMatrix over QQ
    B: object
    C: object
    D: object

    @classmethod
    def of(cls, space: StateSpace, values: Mapping[str, float]) -> "ExactMatrices | None":
        """The exact matrices, or None when an entry is not rational or the model is too large."""
        if len(space.states) > EXACT_MAX_STATES:
            return None
        point = _exact_point(space, values)
        matrices = {}
        for name in ("A", "B", "C", "D"):
            entries = {key: _rational(at_values(entry, point)) for key, entry in space.decision_entries[name].items()}
            if any(e is None for e in entries.values()):
                return None
            matrices[name] = _domain_matrix(entries, space.shape(name))
        return cls(**matrices)

    def _column(self, j: int):
        return self.B.extract(list(range(self.B.shape[0])), [j])

    def _row(self, k: int):
        return self.C.extract([k], list(range(self.C.shape[1])))

    def origin_is_zero(self, j: int, k: int) -> bool:
        """True when ``s = 0`` is an invariant zero of input ``j`` -> output ``k``: the Rosenbrock matrix
        ``[[A, b], [c, d]]`` (square, one input and one output) is singular there."""
        rosenbrock = self.A.hstack(self._column(j)).vstack(self._row(k).hstack(self.D.extract([k], [j])))
        return rosenbrock.rank() < rosenbrock.shape[0]

    def transfer_is_zero(self, j: int, k: int) -> bool:
        """True when ``G_kj(s) = d + c (sI - A)^-1 b`` is identically 0: ``d`` and every Markov parameter
        ``c A^i b`` (i < n) are 0 (two equal branches seen through their difference).  Over
        :data:`EXACT_POLYNOMIAL_BUDGET` (the Markov parameters' rationals grow as the polynomial's: 35 s on a
        102-state line of random values) only structurally: True when no state ``b`` reaches is read by ``c``
        along the pattern of ``A``."""
        if self.D.extract([k], [j]).to_Matrix()[0, 0] != 0:
            return False
        row, vector = self._row(k), self._column(j)
        if not self.polynomial_affordable:
            return not self._structurally_reaches(vector, row)
        for _ in range(self.A.shape[0]):
            if (row * vector).to_Matrix()[0, 0] != 0:
                return False
            vector = self.A * vector
        return True

    def _structurally_reaches(self, column, row) -> bool:
        """Whether a state the non-zero entries of ``column`` excite is read by a non-zero entry of ``row`` along
        the non-zero entries of ``A`` (entry ``(r, c)``: state ``c`` drives state ``r``)."""
        targets = set(row.to_sdm().get(0, {}))
        frontier = [r for r, entries in column.to_sdm().items() if entries]
        driven: dict[int, list[int]] = {}
        for r, entries in self.A.to_sdm().items():
            for c in entries:
                driven.setdefault(c, []).append(r)
        seen = set(frontier)
        while frontier:
            state = frontier.pop()
            if state in targets:
                return True
            for nxt in driven.get(state, ()):
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append(nxt)
        return False

    @cached_property
    def _projector(self):
        """``P = R (L R)^-1 L``, the spectral projector on the null space of A (R: columns with A r = 0,
        L: rows with l A = 0); 0 when A is regular, None for a defective zero eigenvalue (L R singular).
        Found once for every pair asked about."""
        right = self.A.nullspace().transpose()
        if right.shape[1] == 0:
            return 0
        left = self.A.transpose().nullspace()
        coupling = left * right
        if coupling.rank() < coupling.shape[0]:
            return None
        return right * coupling.inv() * left

    @cached_property
    def _characteristic(self) -> list:
        return list(self.A.charpoly())

    @cached_property
    def polynomial_cost(self) -> float:
        """The cost estimate ``n^4 d^2`` of an exact characteristic polynomial (``d``: the distinct non-zero
        entries of ``A``; the coefficients grow with them, measured n^6 on lines of random values)."""
        distinct = {v for row in self.A.to_sdm().values() for v in row.values()}
        return float(self.A.shape[0]) ** 4 * float(max(len(distinct), 1)) ** 2

    @property
    def polynomial_affordable(self) -> bool:
        """Whether the model has at most :data:`EXACT_POLYNOMIAL_STATES` states and :attr:`polynomial_cost` is within
        :data:`EXACT_POLYNOMIAL_BUDGET`."""
        return self.A.shape[0] <= EXACT_POLYNOMIAL_STATES and self.polynomial_cost <= EXACT_POLYNOMIAL_BUDGET

    def numeric_note(self) -> str | None:
        """Which path decided ``s = 0``, when it is not the exact polynomial (None: it is)."""
        if self.polynomial_affordable:
            return None
        return (f"the zero eigenvalues and the order of a pole at s = 0 were decided in double precision (and whether "
                f"the pair's transfer is identically 0 by its pattern): the exact "
                f"characteristic polynomial of this {self.A.shape[0]}-state A is over the budget (at most "
                f"{EXACT_POLYNOMIAL_STATES} states and a cost estimate of {EXACT_POLYNOMIAL_BUDGET:g}; here "
                f"{self.polynomial_cost:.3g})")

    def characteristic_polynomial(self) -> list | None:
        """The coefficients of ``det(s I - A)``, highest power first, over the rationals; None when its cost is over
        :data:`EXACT_POLYNOMIAL_BUDGET`."""
        return self._characteristic if self.polynomial_affordable else None

    @cached_property
    def _transfers(self) -> dict:
        return {}  # (j, k) -> ExactTransfer, filled by transfer()

    def transfer(self, j: int, k: int) -> "ExactTransfer | None":
        """``G_kj = N / D`` over the rationals (:class:`~ehspcs_sym.analysis.exact_response.ExactTransfer`),
        found once per pair; None above :data:`EXACT_GAIN_STATES` states (two characteristic polynomials)."""
        from ehspcs_sym.analysis.exact_response import ExactTransfer

        if self.A.shape[0] > EXACT_GAIN_STATES or not self.polynomial_affordable:
            return None
        if (j, k) not in self._transfers:
            b, c, d = self._column(j), self._row(k), self.D.extract([k], [j]).to_Matrix()[0, 0]
            self._transfers[(j, k)] = ExactTransfer.of(self._characteristic, list((self.A - b * c).charpoly()), d)
        return self._transfers[(j, k)]

    def origin_order(self, j: int, k: int) -> tuple[int, sympy.Rational] | None:
        """``(m, g)`` with ``G_kj(s) = g s^-m (1 + O(s))`` near ``s = 0``: ``m > 0`` a pole at 0 of order
        ``m``, ``m = 0`` a finite DC gain ``g``, ``m < 0`` a DC gain of 0 (``(0, 0)`` when ``G = 0``); None
        when the polynomials are over :data:`EXACT_POLYNOMIAL_BUDGET`.

        ``G = N / D`` with ``D(s) = det(s I - A)`` and, since ``det(s I - A + b c) = D(s) (1 + c (s I - A)^-1 b)``,
        ``N = d D + det(s I - (A - b c)) - D``: exact at any multiplicity of 0 (a chain of integrators too)."""
        from ehspcs_sym.analysis.exact_response import ExactTransfer

        if not self.polynomial_affordable:
            return None
        b, c, d = self._column(j), self._row(k), self.D.extract([k], [j]).to_Matrix()[0, 0]
        transfer = self.transfer(j, k) or ExactTransfer.of(self._characteristic, list((self.A - b * c).charpoly()), d)
        low_n = transfer.origin_zeros
        if low_n is None:
            return 0, sympy.Integer(0)
        low_d = transfer.origin_poles
        ratio = transfer.numerator[low_n] / transfer.denominator[low_d]
        return low_d - low_n, sympy.Rational(ratio.numerator, ratio.denominator)

    def origin_pole_seen(self, j: int, k: int) -> bool | None:
        """True when the pole at 0 reaches output ``k`` from input ``j`` (an infinite DC gain): the
        residue ``c P b`` is not 0; False when it is or A is regular; None for a defective zero
        eigenvalue (a chain of integrators)."""
        if self._projector is None:
            return None
        if isinstance(self._projector, int):
            return False
        return (self._row(k) * self._projector * self._column(j)).to_Matrix()[0, 0] != 0

    def dc_gain(self, j: int, k: int) -> float | None:
        """``G_kj(0) = d - c A^D b`` in exact arithmetic, rounded once to a double (``A^D`` the inverse or,
        for a semisimple zero eigenvalue the pair does not see, ``(A + P)^-1 - P``); None when it is
        infinite, the zero eigenvalue is defective, or the model is larger than :data:`EXACT_GAIN_STATES`."""
        if self.A.shape[0] > EXACT_GAIN_STATES or self.origin_pole_seen(j, k) is not False:
            return None
        b, projector = self._column(j), self._projector
        if isinstance(projector, int):  # A regular
            solved = self.A.lu_solve(b)
        else:
            solved = (self.A + projector).lu_solve(b) - projector * b
        gain = (self.D.extract([k], [j]) - self._row(k) * solved).to_Matrix()[0, 0]
        return float(sympy.Rational(gain))


    def origin_gain_derivative(self, change: "ExactMatrices", j: int, k: int, parameter: str) -> sympy.Rational:
        """``d G_kj(0) / d theta`` of a pair with a finite DC gain, ``change`` the exact ``d(A, B, C, D)/d theta``:
        from the polynomials of :meth:`origin_order` on the tangent matrices ``A + e dA`` (and ``b``, ``c``, ``d``),
        over ``QQ[e]``, to first order in ``e``.  Exact at any multiplicity of 0, so it serves the pairs that do not
        see a defective zero eigenvalue (a chain of integrators beside them), where the group inverse does not exist.

        With ``D(s) = sum D_i s^i`` of lowest index ``m`` at ``e = 0`` and ``N`` likewise, ``G(0) = N_m / D_m`` and
        its derivative ``(N_m' D_m - N_m D_m') / D_m^2``; refused (:class:`~ehspcs_sym.analysis.precise_gains.RankChange`,
        or an :class:`~ehspcs_sym.analysis.linear.AnalysisError`) when ``theta`` moves a zero eigenvalue off 0
        (``D_i' != 0`` for ``i < m``) or makes the pole at 0 seen (``N_i' != 0`` for ``i < m``), and above
        :data:`EXACT_TANGENT_STATES` states."""
        from sympy.polys.domains import QQ

        from ehspcs_sym.analysis.linear import AnalysisError
        from ehspcs_sym.analysis.precise_gains import RankChange, UndecidedGain

        if self.A.shape[0] > EXACT_TANGENT_STATES:
            raise UndecidedGain(f"the DC gain's derivative by {parameter} is not given: the zero eigenvalue of A is "
                                f"defective (a chain of integrators) and its exact polynomials are found up to "
                                f"{EXACT_TANGENT_STATES} states")
        ring = QQ[sympy.Symbol("e")]
        e = ring.gens[0]

        def tangent(value, slope):
            return value.convert_to(ring) + slope.convert_to(ring) * e

        A, B, C, D = (tangent(getattr(self, n), getattr(change, n)) for n in ("A", "B", "C", "D"))
        b, c = B.extract(list(range(B.shape[0])), [j]), C.extract([k], list(range(C.shape[1])))
        d = D.extract([k], [j]).to_Matrix()[0, 0]
        d = ring.from_sympy(d)
        denominator = A.charpoly()[::-1]  # lowest power first
        closed = (A - b * c).charpoly()[::-1]
        numerator = [d * p + q - p for p, q in zip(denominator, closed)]

        def part(p, order):
            return QQ(dict(p).get((order,), 0)) if p else QQ(0)

        m = next(i for i, p in enumerate(denominator) if part(p, 0) != 0)
        if any(part(p, 1) != 0 for p in denominator[:m]):
            raise RankChange(f"{parameter} moves a zero eigenvalue of A off 0 (the rank of A changes with it): the DC "
                             "gain's derivative is not given")
        if any(part(p, 0) != 0 or part(p, 1) != 0 for p in numerator[:m]):
            raise AnalysisError(f"the DC gain's derivative by {parameter} is undefined here: the pole at s = 0 is seen "
                                "from the pair at nearby values")
        n0, n1, d0, d1 = part(numerator[m], 0), part(numerator[m], 1), part(denominator[m], 0), part(denominator[m], 1)
        value = (n1 * d0 - n0 * d1) / (d0 * d0)
        return sympy.Rational(int(value.numerator), int(value.denominator))


EXACT_TANGENT_STATES = 30
"""Largest model whose DC-gain derivatives beside a defective zero eigenvalue are found from exact polynomials over ``QQ[e]``."""


class _RealPower(sympy.Function):
    """``base**exponent`` for an exponent that is not an integer, kept unevaluated at exact values and computed by
    ``evalf`` alone: with the exponent a double's rational (a polytropic n = 1.3 is 5854679515581645/2^52), sympy
    looked for an exact root of order 2^52 of the base and took minutes (an accumulator at ``--at Va=-1e4``)."""

    def _eval_evalf(self, prec):
        base, exponent = (argument._evalf(prec) for argument in self.args)
        return sympy.Pow(base, exponent)._evalf(prec)


def at_values(entry: sympy.Expr, point: Mapping) -> sympy.Expr:
    """``entry`` at the exact ``point`` (:func:`_exact_point`): rational where its powers are integers, else with
    each other power a :class:`_RealPower` (not rational: the callers evaluate it at 60 digits and more)."""
    if any(not power.exp.is_Integer for power in entry.atoms(sympy.Pow)):
        entry = entry.replace(lambda e: e.is_Pow and not e.exp.is_Integer, lambda e: _RealPower(*e.args))
    return entry.xreplace(point)


def _exact_point(space: StateSpace, values: Mapping[str, float]) -> dict:
    point = {make_symbol(k): sympy.Rational(float(v)) for k, v in values.items()}
    point.update({make_symbol(k): sympy.Rational(float(v)) for k, v in space.operating_point.items()})
    return point


def _domain_matrix(entries: Mapping[tuple[int, int], sympy.Rational], shape: tuple[int, int]):
    from sympy.polys.domains import QQ
    from sympy.polys.matrices import DomainMatrix

    rows: dict[int, dict[int, object]] = {}
    for (r, c), e in entries.items():
        if e != 0:
            rows.setdefault(r, {})[c] = QQ(e.p, e.q)
    return DomainMatrix(rows, shape, QQ)


def exact_nullity(space: StateSpace, values: Mapping[str, float]) -> int | None:
    """The nullity of ``A`` at ``values`` in exact arithmetic (60 digits for irrational entries);
    None when the model is larger than :data:`EXACT_MAX_STATES`."""
    n = len(space.states)
    if n > EXACT_MAX_STATES:
        return None
    point = _exact_point(space, values)
    entries = {key: _rational(at_values(entry, point)) for key, entry in space.decision_entries["A"].items()}
    if all(e is not None for e in entries.values()):
        return n - _domain_matrix(entries, (n, n)).rank()
    import mpmath

    with mpmath.workdps(_DIGITS):
        matrix = mpmath.zeros(n, n)
        for (r, c), entry in space.decision_entries["A"].items():
            matrix[r, c] = mpmath.mpmathify(sympy.N(at_values(entry, point), _DIGITS))
        singular = mpmath.svd_r(matrix, compute_uv=False) if n else []
        largest = max((abs(s) for s in singular), default=0)
        return sum(1 for s in singular if abs(s) <= mpmath.mpf(10) ** (20 - _DIGITS) * largest)


def exact_zero_multiplicity(space: StateSpace, values: Mapping[str, float]) -> int | None:
    """The algebraic multiplicity of the eigenvalue 0 of ``A`` at ``values``, in exact arithmetic: ``n - rank(A^k)``
    once the ranks of the powers ``A, A^2, ...`` stop falling (a chain of ``k`` integrators is one eigenvector of
    ``k`` zero eigenvalues, so it counts ``k`` where :func:`exact_nullity` counts 1).  None when an entry is not
    rational at the values (a linearised ``tanh`` law) or the model is larger than :data:`EXACT_MAX_STATES`."""
    n = len(space.states)
    if n > EXACT_MAX_STATES:
        return None
    point = _exact_point(space, values)
    entries = {key: _rational(at_values(entry, point)) for key, entry in space.decision_entries["A"].items()}
    if any(e is None for e in entries.values()):
        return None
    A = _domain_matrix(entries, (n, n))
    power, rank = A, A.rank()
    while 0 < rank:
        power = power * A
        lower = power.rank()
        if lower == rank:
            break
        rank = lower
    return n - rank


def _rational(value: sympy.Expr) -> sympy.Rational | None:
    if value.is_Rational:
        return value
    if value.is_Float:
        return sympy.Rational(value)
    return None


def check_zero_modes(space: StateSpace, numeric: NumericStateSpace, values: Mapping[str, float],
                     given: Mapping[str, Mapping[str, float]] | None = None) -> None:
    """Refuse values at which the analyses would call an eigenvalue 0 that is not (or the reverse).

    Where the doubles' count of eigenvalues near 0 differs from the exact nullity, the eigenvalues are
    found at 60 and 90 digits (:func:`resolved_at_high_precision`): the values pass when those give the exact
    count of zeros and every double eigenvalue is its high-precision value to 1e-6 (a slow mode of 1e-14 beside
    one of 362: the analyses then give it, not 0).  ``given``: the values the user gave, ``{"--set": {...},
    "--at": {...}}``, which the refusal names as what to look at.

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
        found = int(np.sum(balanced.singular_values <= balanced.rank_tolerance)) if np.isfinite(balanced.A).all() else -1
    if found == structural_nullity(numeric.A):
        return
    exact = exact_nullity(space, values)
    if exact is not None and found == exact:
        return
    near = near_zero_eigenvalues(balanced.A, balanced.rank_tolerance) if found >= 0 else -1
    zeros = exact_zero_multiplicity(space, values) if exact is not None else None  # a chain counts each of its zeros
    if exact is not None and found > exact and near == (exact if zeros is None else zeros):
        return  # a small singular value of a stiff A whose eigenvalues stand off 0 (1e-3 beside 1e9): the modes are resolved
    if exact is not None and near >= 0 and resolved_at_high_precision(space, values, balanced, exact):
        return  # the doubles resolve the modes; the analyses take the exact count of zeros (zero_multiplicity)
    largest = float(np.abs(numeric.A).max())
    if exact is None:
        exactly = f"which cannot be confirmed above {EXACT_MAX_STATES} states"
    elif zeros is None:
        exactly = f"where the null space of A has dimension {exact} exactly"
    elif zeros > exact:
        exactly = (f"where A has {zeros} zero eigenvalues exactly (defective: a chain of integrators, "
                   f"{exact} eigenvector{'s' if exact != 1 else ''})")
    else:
        exactly = f"where A has {zeros} zero eigenvalue{'s' if zeros != 1 else ''} exactly"
    counted = (f"{near} eigenvalue{'s' if near != 1 else ''} of the balanced A fall{'s' if near == 1 else ''} within "
               f"{balanced.rank_tolerance:.3g} 1/s of 0 ({found} of its singular values)") if near >= 0 else \
        "the balanced A is not finite"
    raise AnalysisError(
        f"the modes span more than double precision resolves at these values: {counted} beside entries of A up to "
        f"{largest:.3g}, {exactly}; {_where_to_look(given)}"
    )


def _where_to_look(given: Mapping[str, Mapping[str, float]] | None) -> str:
    """The refusal's hint: the values the user gave (``--at`` first, then ``--set``), or the model's parameters."""
    named = [f"{option} {', '.join(f'{k}={v:g}' for k, v in entries.items())}"
             for option in ("--at", "--set") if (entries := (given or {}).get(option))]
    if named:
        return f"look for an extreme value among those given ({'; '.join(named)}) or the model's parameters"
    return "look for a parameter with an extreme value"


def resolved_at_high_precision(space: StateSpace, values: Mapping[str, float], balanced, exact: int) -> bool:
    """Whether the eigenvalues of the balanced ``A`` at 60 and 90 digits (from its sympy entries at ``values``)
    have ``exact`` zeros (both precisions far below ``||A_b||``; a chain of integrators, whose zeros outnumber
    the nullity ``exact``, is so refused: the analyses beside it are not checked there) and every other eigenvalue in doubles is its
    high-precision value to 1e-6 relative; False above
    :data:`~ehspcs_sym.analysis.precise_gains.RESOLVE_MAX_STATES` states."""
    import mpmath

    from ehspcs_sym.analysis.precise_gains import HIGH, LOW, RESOLVE_MAX_STATES, decide, high_precision_eigenvalues, \
        precise_matrices

    if balanced.A.shape[0] > RESOLVE_MAX_STATES or not np.isfinite(balanced.A).all():
        return False
    precise = precise_matrices(space, values, exact)
    levels = [high_precision_eigenvalues(precise, digits, balanced.scaling) for digits in (LOW, HIGH)]
    if precise is None or any(level is None for level in levels):
        return False
    doubles = np.linalg.eigvals(balanced.A)
    scale = float(np.abs(balanced.A).max())
    zeros = 0
    with mpmath.workdps(HIGH):
        for low, high in zip(*(sorted(level, key=lambda z: (float(abs(z)), float(mpmath.im(z)))) for level in levels)):
            if decide(abs(low), abs(high), scale) == 0:
                zeros += 1
                continue
            nearest = min(doubles, key=lambda z: abs(mpmath.mpc(complex(z)) - high))
            if abs(mpmath.mpc(complex(nearest)) - high) > mpmath.mpf(1e-6) * abs(high):
                return False
    return zeros == exact


def near_zero_eigenvalues(A_b: np.ndarray, tolerance: float) -> int:
    """How many eigenvalues of the balanced ``A_b`` (numpy) are within ``tolerance`` of 0: those the analyses'
    rule (:func:`~ehspcs_sym.analysis.linear.eigen`) could set to 0."""
    return int(np.sum(np.abs(np.linalg.eigvals(A_b)) <= tolerance)) if A_b.size else 0
