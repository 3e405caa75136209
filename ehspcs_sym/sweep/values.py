"""The value checks of ``--set``, compiled once per structure for the points of a sweep.

:func:`~ehspcs_sym.model.checks.override_parameters` substitutes the values
into every element's constant with sympy (about half a millisecond a point).
A sweep asks the same question at thousands of points of one structure, so
:func:`compile_value_check` turns the element constants into one
floating-point function, once, and :meth:`ValueCheck.apply` evaluates it per
point.

The fast path only *accepts*.  It is taken when every checked constant is a
monomial ``c * p1**k1 * p2**k2 ...`` of parameters (its sign and finiteness
are then exact in floating point: no cancellation) and every value at the
point is safely inside the rules (a C, I or R constant positive, a fixed
modulus non-zero, a component's signed parameter of its sign, every number
finite, with a margin of 1e-300 to 1e300 so that no rounding at the ends of
the double range can decide; a parameter declared not negative may also be
exactly 0, where a factor is 0), and no value at the point enters a stated
stored energy (``energy = "..."`` beside a C's or I's law, whose agreement
with the law's integral :func:`~ehspcs_sym.model.checks.stated_energy_problems`
checks for the values).  Anything else, a constant that is not a monomial, a
value near or beyond a rule, an unknown name, a swept parameter of a stated
energy, goes through ``override_parameters`` itself, so a refusal and its
message are exactly those of ``ehspcs-gen energy --set``, but for where the
values came from (:data:`POINT`, not ``--set``).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import sympy

from ehspcs_sym.components.base import Sign
from ehspcs_sym.derivatives import stable_diff
from ehspcs_sym.drive_limits import LIMIT_OUTPUTS, limit_value_problem
from ehspcs_sym.graph import BondGraph, ElementKind, make_symbol
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.model.checks import Requirement, constant_rules, override_parameters

SAFE_RANGE = (1e-300, 1e300)
"""Magnitudes the fast path accepts; outside it the exact check decides."""
POSITIVE, NONZERO, FINITE, NONNEGATIVE = "positive", "non-zero", "finite", "nonnegative"
POINT = "this point's --grid/--sample values"
"""Where a refused point's values came from, in its row's message (the fixed ones are ``--set``'s)."""


@dataclass(frozen=True)
class ValueCheck:
    """The element constants of one structure as a floating-point function of the parameters.

    Attributes
    ----------
    graph
        The graph whose values a point overrides (the sweep's fixed values).
    names
        The parameters, in the order of ``function``'s arguments.
    rules
        The rule of each of ``function``'s results: :data:`POSITIVE` (a C,
        I or R constant, or a component parameter declared positive),
        :data:`NONZERO` (a fixed TF or GY modulus), :data:`FINITE` (any
        other element's value) or :data:`NONNEGATIVE` (a component parameter
        declared so: a damping, a leakage).
    function
        ``function(*values) -> tuple`` of the constants, or None when some
        constant is not a monomial (every point then takes the exact check).
    held
        For each result, the indices in ``names`` of the parameters it holds: a
        :data:`NONNEGATIVE` result of 0 is exactly 0 only where one of them is 0
        (otherwise it may be a negative product that underflowed).
    stated
        The parameters of the elements with a stated energy (in the law or
        the energy): a point that sets one takes the exact check, which runs
        ``stated_energy_problems`` on exactly those elements.
    """

    graph: BondGraph
    names: tuple[str, ...]
    rules: tuple[str, ...]
    function: Callable[..., tuple] | None
    held: tuple[tuple[int, ...], ...] = ()
    stated: frozenset[str] = frozenset()

    def accepts(self, values: Mapping[str, float]) -> bool:
        """True when the fast path proves the values pass every rule of ``override_parameters``."""
        if self.function is None:
            return False
        if not self.stated.isdisjoint(values):
            return False  # a stated energy that a value enters: stated_energy_problems decides (override_parameters)
        merged = dict(self.graph.parameter_values)
        for name, value in values.items():
            if name not in merged:
                return False
            merged[name] = float(value)
        numbers = list(merged.values())
        if not all(math.isfinite(v) and (v == 0 or abs(v) >= sys.float_info.min) for v in numbers):
            return False  # a subnormal value is refused by override_parameters (units.range_problem)
        if any(limit_value_problem(name, merged[name]) is not None for name in LIMIT_OUTPUTS if name in merged):
            return False  # a drive limit that is not positive: override_parameters refuses it
        try:
            constants = self.function(*(merged[n] for n in self.names))
        except (ArithmeticError, ValueError, TypeError):
            return False
        low, high = SAFE_RANGE
        for k, (rule, constant) in enumerate(zip(self.rules, constants, strict=True)):
            if not math.isfinite(constant):
                return False
            if rule == NONNEGATIVE:
                if constant == 0 and any(merged[self.names[j]] == 0 for j in self.held[k]):
                    continue  # a monomial with a factor exactly 0 (a zero divisor raised above): exactly 0
                rule = POSITIVE  # else it must be safely positive, as a positive one
            size = constant if rule == POSITIVE else abs(constant)
            if not (low < size < high or (rule == FINITE and size < high)):
                return False
        return True

    def apply(self, values: Mapping[str, float]) -> BondGraph:
        """The graph with ``values``, as ``override_parameters(graph, values)`` returns it.

        Raises
        ------
        ModelError
            Exactly as ``override_parameters`` (it decides every case the fast path does not accept).
        """
        if self.accepts(values):
            return self.graph.with_parameter_values({n: float(v) for n, v in values.items()})
        return override_parameters(self.graph, values, given=POINT)


def _is_monomial(expression: sympy.Expr, parameters: set) -> bool:
    """``c * p1**k1 * ...`` with a finite real ``c``, parameters ``p`` and rational ``k``."""
    if expression.is_Symbol:
        return expression in parameters
    if expression.is_Number:
        return bool(expression.is_real and expression.is_finite)
    if expression.is_Pow:
        return expression.base in parameters and expression.exp.is_Rational
    if expression.is_Mul:
        return all(_is_monomial(factor, parameters) for factor in expression.args)
    return False


def compile_value_check(graph: BondGraph) -> ValueCheck:
    """The constants :func:`~ehspcs_sym.model.checks.parameter_problems` checks, lambdified once.

    The same constants in the same way: the law's linear value (else the
    element's value) of every C, I and R element and of every fixed TF and GY
    (modulated ones are skipped there too), and the components' signed
    parameters (:func:`~ehspcs_sym.model.checks.sign_problem`'s rule).
    """
    names = tuple(p.name for p in graph.parameters)
    symbols = [make_symbol(n) for n in names]
    stated = stated_energy_parameters(graph)
    shared = constant_rules(graph)  # the rule list of --set and of the generated params_check
    rules = [{Requirement.POSITIVE: POSITIVE, Requirement.NONZERO: NONZERO, Requirement.FINITE: FINITE}[r.requirement] for r in shared]
    constants = [r.expression for r in shared]
    for signed in graph.signed:  # the components' sign rule (a piston area positive, a damping not negative)
        rules.append(POSITIVE if Sign(signed.sign) is Sign.POSITIVE else NONNEGATIVE)
        constants.append(signed.expression)
    if not all(_is_monomial(c, set(symbols)) for c in constants):
        return ValueCheck(graph, names, (), None, stated=stated)
    body = lambdified(symbols, constants, "math")
    index = {s: k for k, s in enumerate(symbols)}
    held = tuple(tuple(sorted(index[s] for s in sympy.sympify(c).free_symbols)) for c in constants)

    def function(*values: float) -> tuple:
        return tuple(float(v) for v in body(*values))  # a complex root of a negative value: TypeError

    return ValueCheck(graph, names, tuple(rules), function, held, stated)


def stated_energy_parameters(graph: BondGraph) -> frozenset[str]:
    """The parameters that :func:`~ehspcs_sym.model.checks.stated_energy_problems` looks at when they change:
    those in the law or the stated energy of an element that states one (empty for a model that states none)."""
    found = set()
    for element in graph.elements:
        law = element.law
        if law is not None and law.energy is not None:
            found |= {s.name for s in law.energy.free_symbols | law.expression.free_symbols}
    return frozenset(found & {p.name for p in graph.parameters})


@dataclass(frozen=True)
class Monomial:
    """``coefficient * prod(values[k] ** power)`` over ``factors = ((k, power), ...)``, integer powers."""

    coefficient: float
    factors: tuple[tuple[int, int], ...]

    def sign_and_size(self, values: list[float]) -> tuple[int, float] | None:
        """``(sign, |value|)`` when floating point decides them exactly, else None.

        Exactly zero when a factor with a positive power is exactly zero (a
        zero in a denominator is a division by zero: None); otherwise the
        magnitude must lie in :data:`SAFE_RANGE`, where the rounding of a
        product cannot change the sign or the finiteness.
        """
        if self.coefficient == 0:
            return 0, 0.0
        if any(values[k] == 0 and power < 0 for k, power in self.factors):
            return None
        if any(values[k] == 0 for k, power in self.factors):
            return 0, 0.0
        try:
            value = self.coefficient * math.prod(values[k] ** power for k, power in self.factors)
        except (ArithmeticError, ValueError):
            return None
        low, high = SAFE_RANGE
        if not low < abs(value) < high:
            return None
        return (1 if value > 0 else -1), abs(value)


def _monomial(expression: sympy.Expr, index: Mapping[sympy.Symbol, int]) -> Monomial | None:
    """``expression`` as a :class:`Monomial` of the parameters, or None if it is not one."""
    coefficient, factors = sympy.Integer(1), []
    for factor in sympy.Mul.make_args(expression):
        if factor.is_Number:
            coefficient *= factor
        elif factor.is_Symbol and factor in index:
            factors.append((index[factor], 1))
        elif factor.is_Pow and factor.base in index and factor.exp.is_Integer:
            factors.append((index[factor.base], int(factor.exp)))
        else:
            return None
    if not (coefficient.is_real and coefficient.is_finite):
        return None
    return Monomial(float(coefficient), tuple(factors))


def _is_rational(expression: sympy.Expr) -> bool:
    """Only sums, products, integer powers, symbols and finite numbers: the only singularities are denominators."""
    for node in sympy.preorder_traversal(expression):
        if node.is_Symbol or node.is_Add or node.is_Mul:
            continue
        if node.is_Number:
            if not (node.is_real and node.is_finite):
                return False
        elif not (node.is_Pow and node.exp.is_Integer):
            return False
    return True


def _denominator_bases(expression: sympy.Expr) -> set:
    return {node.base for node in sympy.preorder_traversal(expression) if node.is_Pow and node.exp.is_negative}


class _Unsupported(Exception):
    """A law check that only the exact sympy evaluation can decide."""


@dataclass(frozen=True)
class LawCheck:
    """:func:`~ehspcs_sym.laws.check_laws` at the zero operating point, compiled once per structure.

    Where every expression that ``law_problems`` evaluates (each law, its
    slope, each stored energy, each parameter denominator of the derived
    equations) is a rational function whose value at the zero point is a
    monomial of the parameters, the check reduces to signs: every
    denominator non-zero, every slope of a law given as ``effort =`` /
    ``flow =`` at least zero, every value finite.  :meth:`accepts` decides
    these in floating point when it can do so exactly; :meth:`check` runs
    ``check_laws`` itself otherwise, so a refusal is word for word the CLI's.

    Attributes
    ----------
    system
        The derived system (its values are the sweep's fixed ones).
    names
        The parameters, in the order of the monomials' factor indices.
    nonzero, nonnegative, finite
        Monomials that must be non-zero (denominators), at least zero
        (slopes) and finite (values); None when the fast path does not apply.
    """

    system: object
    names: tuple[str, ...]
    nonzero: tuple[Monomial, ...] | None
    nonnegative: tuple[Monomial, ...] = ()
    finite: tuple[Monomial, ...] = ()

    def accepts(self, values: Mapping[str, float]) -> bool:
        """True when the fast path proves that ``check_laws`` passes with ``values`` (already ``--set``-checked)."""
        if self.nonzero is None:
            return False
        merged = {**self.system.graph.parameter_values, **values}
        numbers = [float(merged[name]) for name in self.names]
        for monomial in self.nonzero:
            decided = monomial.sign_and_size(numbers)
            if decided is None or decided[0] == 0:
                return False
        for group, lowest in ((self.nonnegative, 0), (self.finite, -1)):
            for monomial in group:
                decided = monomial.sign_and_size(numbers)
                if decided is None or decided[0] < lowest:
                    return False
        return True

    def check(self, values: Mapping[str, float]) -> None:
        """Raise ModelError exactly as ``check_laws`` on the system with ``values``."""
        if not self.accepts(values):
            from ehspcs_sym.laws import check_laws

            check_laws(self.system, dict(values))


def compile_law_check(system) -> LawCheck:
    """Analyse the laws of ``system`` once; see :class:`LawCheck`."""
    from ehspcs_sym.graph import LawOutput, effort_symbol, flow_symbol
    from ehspcs_sym.laws import own_divisions

    names = tuple(system.parameters)
    if own_divisions(system.graph):  # check_laws then checks every derived denominator, stages and integrators
        return LawCheck(system, names, None)  # included, at the point: check_laws itself decides each point
    index = {make_symbol(n): k for k, n in enumerate(names)}
    zero = {s: sympy.Integer(0) for s in (*system.state_symbols, *system.input_symbols)}
    nonzero, nonnegative, finite = set(), set(), set()

    def monomial(expression) -> Monomial:
        found = _monomial(sympy.sympify(expression), index)
        if found is None:
            raise _Unsupported(expression)
        return found

    def values_at_zero(expression, own=None) -> None:
        """``expression`` rational, its denominators monomials; its value at the zero point a monomial."""
        if not _is_rational(expression):
            raise _Unsupported(expression)
        nonzero.update(monomial(base) for base in _denominator_bases(expression) if not base.is_Number)
        at = dict(zero) if own is None else {**zero, own: sympy.Integer(0)}
        finite.add(monomial(expression.xreplace(at)))

    try:
        for element in system.graph.elements:
            if element.law is None:
                continue
            law = element.law
            if element.kind.is_storage:
                if not element.state:
                    raise _Unsupported(element.name)
                own = make_symbol(element.state)
            else:
                own = flow_symbol(element.name) if law.output is LawOutput.EFFORT else effort_symbol(element.name)
                (bond,) = system.graph.bonds_of[element.name]
                variable = (system.flows if own == flow_symbol(element.name) else system.efforts)[bond.index]
                if sympy.sympify(variable).xreplace(zero) != 0:  # the law's own variable is not zero at the zero point
                    raise _Unsupported(variable)
            if law.expression.free_symbols - set(index) - set(zero) - {own}:
                raise _Unsupported(law.expression)
            values_at_zero(law.expression, own)
            if law.linear_value is None:
                slope = stable_diff(law.expression, own)
                if own in slope.free_symbols:  # not linear in its own variable: the slope depends on where
                    raise _Unsupported(slope)
                values_at_zero(slope, own)
                nonnegative.add(monomial(slope.xreplace(zero)))
        for energy in system.stored_energy:
            if energy.has(sympy.oo, -sympy.oo, sympy.zoo, sympy.nan):
                raise _Unsupported(energy)
            values_at_zero(energy)
        modulated = any(e.kind in (ElementKind.MTF, ElementKind.MGY) for e in system.graph.elements)
        if system.algebraic_loops or system.merged or modulated or _solves_a_law(system):
            rows = (*system.efforts, *system.flows, *system.rhs, *system.outputs)
            for row in rows:
                for base in _denominator_bases(sympy.sympify(row)):
                    if base.free_symbols <= set(index) and not base.is_Number:
                        nonzero.add(monomial(base))
    except _Unsupported:
        return LawCheck(system, names, None)
    return LawCheck(system, names, tuple(nonzero), tuple(nonnegative), tuple(finite))


def _solves_a_law(system) -> bool:
    """Whether causality solved an R law given as ``effort =``/``flow =`` for its other variable."""
    from ehspcs_sym.graph import LawOutput

    causal = system.causal
    for element in system.graph.elements:
        if element.kind is not ElementKind.R or element.law is None or element.law.linear_value is not None:
            continue
        (bond,) = causal.graph.bonds_of[element.name]
        if (causal.effort_setter(bond) == element.name) != (element.law.output is LawOutput.EFFORT):
            return True
    return False
