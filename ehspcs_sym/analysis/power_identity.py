"""Whether the derived model's power identity ``dH/dt = P_supplied - P_absorbed - P_R`` holds, for ``inspect --energy``.

The residual ``r = dH/dt - (P_supplied - P_absorbed - P_R)`` (the bond graph's
power balance, the paper's eqs. (12)-(14) summed over the stages) is zero for a
correct derivation.  It is decided in three steps, never claiming more than
was shown:

1. ``simplify(r)`` with every symbol real, as derived: ``0`` is a proof.
2. The same with each parameter of the sign of its value (the assumption
   :func:`ehspcs_sym.derivatives.signed_symbol` makes for the parameter
   derivatives): ``0`` is a proof for parameters of those signs.  A law such
   as a saturating spring ``k max(-x0, min(x, x0))`` with its energy
   ``k (min(|x|, x0)^2/2 + x0 max(|x| - x0, 0))`` needs ``x0 > 0``.
3. Otherwise (sympy cannot combine the ``Heaviside`` of one branch with the
   ``Min`` of another) ``r`` is evaluated at random points in 50-digit
   arithmetic: states and inputs of random sign and magnitude, parameters
   their values scaled by random factors of 1/10 to 10 (so of the sign of their
   values).  ``|r|`` is compared with the size of the powers it balances, the
   sum of the magnitudes of its terms.  The verdict says that the identity
   was not shown, and either holds at the N points where ``r`` is real to
   1e-12 (all :data:`RANDOM_POINTS`, or "N of 200 random points (not a real
   number at the other 200 - N)": a square root of a flow of random sign) or
   fails at a point it names.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy

from ehspcs_sym.budget import bounded_simplify
from ehspcs_sym.derivatives import signed_symbol
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.power_balance import source_powers

RELATIVE_TOLERANCE = 1e-12
"""How small ``|r|`` must be against the sum of the magnitudes of its terms at every point."""
RANDOM_POINTS = 200
DIGITS = 50
"""Working precision of the numerical check (a true identity leaves about 1e-50 of the powers' size)."""
SEED = 20261214
"""A fixed seed: the same model prints the same verdict (``inspect``'s output is cached)."""


@dataclass(frozen=True)
class IdentityVerdict:
    """What is known about the power identity of one model.

    ``residual`` is the simplified ``r``; ``shown`` says it is exactly 0, ``signs`` lists the sign
    assumptions the proof needed (``("x0 > 0",)``), ``points`` how many random points evaluated to a
    real number (of the ``tried`` drawn), ``failure`` the first point where ``|r|`` exceeds the tolerance
    (names to values) and ``relative`` its ``|r|`` over the powers' size there.
    """

    residual: sympy.Expr
    shown: bool
    signs: tuple[str, ...] = ()
    points: int = 0
    failure: tuple[tuple[str, float], ...] = ()
    relative: float = 0.0
    tried: int = RANDOM_POINTS

    def text(self) -> str:
        """One line, after ``dH/dt - (P_supplied - P_absorbed - P_dissipated)``."""
        if self.shown:
            return "simplifies to 0" + (f" (with {', '.join(self.signs)}, the signs of their values)" if self.signs else "")
        if self.failure:
            where = ", ".join(f"{name} = {value:.6g}" for name, value in self.failure)
            return (f"FAILS at {where}: |residual| is {self.relative:.3g} of the powers' size (tolerance "
                    f"{RELATIVE_TOLERANCE:g}); the residual simplifies to {self.residual}")
        if self.points == 0:
            return (f"is not shown 0 symbolically, and is not real at any of {self.tried} random points, so it "
                    f"is not checked; the residual simplifies to {self.residual}")
        where = (f"{self.points} points" if self.points == self.tried else  # the others are not real: say so
                 f"{self.points} of {self.tried} random points (not a real number at the other {self.tried - self.points})")
        return (f"is not shown 0 symbolically; holds numerically at {where} to {RELATIVE_TOLERANCE:g} "
                f"(random states and inputs, parameters of the signs of their values)")


def identity_terms(system: SymbolicSystem) -> tuple[sympy.Expr, ...]:
    """The signed powers whose sum is the residual ``r``: every storage's ``dH/dx_i dx_i/dt``, minus every
    supplying source's power, plus every absorbing source's and every R's (:mod:`ehspcs_sym.power_balance`)."""
    supplied, absorbed = source_powers(system)
    rates = [system.hamiltonian.diff(s.symbol) * f for s, f in zip(system.states, system.rhs)]
    return (*rates, *(-power for power in supplied), *absorbed, *system.dissipation)


def identity_verdict(system: SymbolicSystem, points: int = RANDOM_POINTS) -> IdentityVerdict:
    """Decide the power identity of ``system``: shown 0, holding at ``points`` random points, or failing at one.

    Parameters
    ----------
    system
        The derived system (its parameter values give the signs and scales).
    points
        Random points of the numerical check.
    """
    terms = [term for power in identity_terms(system) for term in sympy.Add.make_args(sympy.expand(power))]
    residual = sympy.Add(*terms)
    simplified = bounded_simplify(residual)
    if simplified == 0:
        return IdentityVerdict(simplified, True)
    values = system.graph.parameter_values
    signed = {s: signed_symbol(s, values.get(s.name)) for s in residual.free_symbols if s.name in values}
    if bounded_simplify(residual.xreplace(signed)) == 0:
        used = sorted(s.name for s in signed if values[s.name] != 0)
        return IdentityVerdict(sympy.Integer(0), True, tuple(f"{n} {'>' if values[n] > 0 else '<'} 0" for n in used))
    return _numerical_verdict(simplified, terms, values, points)


def _numerical_verdict(simplified: sympy.Expr, terms: list[sympy.Expr], values, points: int) -> IdentityVerdict:
    """Evaluate ``terms`` (each power expanded on its own, so none cancels another before it is measured) at
    random points, :data:`DIGITS` digits: ``|sum|`` against ``sum |term|``."""
    import mpmath

    symbols = sorted(set().union(*(t.free_symbols for t in terms)), key=lambda s: s.name)
    evaluate = lambdified(symbols, terms, "mpmath")
    random = np.random.default_rng(SEED)
    real = 0
    with mpmath.workdps(DIGITS):
        for _ in range(points):
            point = {s.name: _random_value(s.name, values, random) for s in symbols}
            try:
                parts = [mpmath.mpmathify(p) for p in evaluate(*(mpmath.mpf(point[s.name]) for s in symbols))]
            except (ArithmeticError, ValueError, TypeError):
                continue
            if not all(mpmath.im(p) == 0 and mpmath.isfinite(p) for p in parts):
                continue
            real += 1
            parts = [mpmath.re(p) for p in parts]
            size, total = sum(abs(p) for p in parts), abs(sum(parts))
            if total > RELATIVE_TOLERANCE * size:
                return IdentityVerdict(simplified, False, (), real, tuple(point.items()), float(total / size), points)
    return IdentityVerdict(simplified, False, (), real, tried=points)


def _random_value(name: str, values, random: np.random.Generator) -> float:
    """A parameter: its value times 10**U(-1, 1); a state or input: a random sign times 10**U(-4, 4)."""
    if name in values:
        return float(values[name] * 10.0 ** random.uniform(-1.0, 1.0))
    return float(random.choice((-1.0, 1.0)) * 10.0 ** random.uniform(-4.0, 4.0))
