"""The run-time validity rules of a model's parameters (``<prefix>_params_check``).

Parameter values are run-time data: the generated C reads them from the
caller's struct, so it must be able to refuse values it cannot evaluate,
and it refuses at least what ``--set`` refuses, by the same rules.  The
rules are derived here, per parameter, from the symbolic system:

- every parameter is 0 or a finite normal double (``--set``'s
  :func:`ehspcs_sym.units.range_problem`: a subnormal capacitance makes
  ``1/C`` overflow);
- every element constant of :func:`ehspcs_sym.model.checks.constant_rules`
  (the list ``--set`` evaluates) is a finite double and: the linear value
  of a C or I element (a capacitance or an inertance, which divides the
  stored quantity in ``e = q/C`` and ``f = p/I``, the paper's eqs. (1)-(2))
  and of an R element positive, an R that sets its bond's effort
  (``e = R*f``) may be 0 (:func:`~ehspcs_sym.model.checks.zero_resistance_problem`),
  a fixed TF or GY modulus non-zero;
- any other expression of parameters that divides somewhere in the
  generated functions is finite and non-zero, one under a fractional power
  finite and not negative, one under a logarithm finite and positive; an
  expression of states and inputs that divides (or sits under a fractional
  power or a logarithm) is so at rest (every state and input 0, the
  operating point at which ``--set`` checks the laws, :mod:`ehspcs_sym.laws`):
  the regularisation ``pcr`` of ``e/(e**2 + pcr**2)**(1/4)`` is non-zero;
- a component's parameter has the sign its type declares (a piston area,
  a displacement, a motor constant positive; a damping, a leakage not
  negative), as :func:`ehspcs_sym.model.checks.sign_problem` requires;
- a drive limit (``i_max``, ``omega_max``) is positive (and finite), as
  :func:`ehspcs_sym.drive_limits.limit_value_problem` requires everywhere;
- every derived coefficient (``<prefix>_params_update``) is finite, computed
  by the check itself, so it does not depend on the struct's coefficients.

A rule on an expression of several parameters is charged to the first of
them in struct order.  The rules are numbered; ``<prefix>_params_rule``
returns the number of the first that fails (``<prefix>_params_rule_text``
says it, the FMU's log and the binding's error quote it) and
``params_check`` the parameter it is charged to.  Every parameter's value
and domain rule (constants, divisors, roots, logarithms) comes before any
slope rule, so a divisor that is 0 is reported as that divisor, never as a
slope that is not finite because of it.  The slopes of every law given as
``effort =``/``flow =``, where they are expressions of parameters, are
``--set``'s passivity and stiffness check at the zero operating point
(:mod:`ehspcs_sym.laws`): the slope at rest is not negative where it is
defined (``b + Fc/vs``: an active ``Fc < 0`` however small ``vs``), and the
slopes just above and below rest are finite and not negative at 1e-40 and
not negative at every nearer offset of :data:`ehspcs_sym.laws.SLOPE_OFFSETS`
(1e-50 down to 1e-300, a loop in C).  A law holding a non-smooth function
of its own variable (``sign``, ``max``, ...) also rises across rest:
``law(o) - law(-o)`` is not negative at those offsets (``-Fc*sign(f)``
gives ``-2*Fc``, a step down whose slopes beside rest are 0); in doubles
its rounding, up to 1e-12 of its terms' sizes, is left alone (the terms
``ks*max(o - x0, 0)`` of an end stop cancel there), the smooth part's rise
being the slope rules'.  C evaluates them in doubles, the
check at 60 digits: where a slope overflows in doubles (an ``exp`` of a
huge argument) C may refuse what ``--set`` takes, never the reverse.  Not checked: denominators and slopes away from rest; the step
functions detect the non-finite results those cause (status -3).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import sympy

from ehspcs_sym.components.base import Sign
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.derivatives import NON_SMOOTH, partial_derivative
from ehspcs_sym.drive_limits import LIMIT_OUTPUTS
from ehspcs_sym.graph import ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.laws import SLOPE_OFFSETS
from ehspcs_sym.model.checks import Requirement, constant_rules


class Relation(str, enum.Enum):
    """What a rule requires of its expression (each but VALUE also a finite double)."""

    VALUE = "0 or a finite normal double"
    FINITE = "finite"
    POSITIVE = "positive"
    NONZERO = "non-zero"
    NONNEGATIVE = "not negative"
    SLOPE = "a finite slope that is not negative"
    SLOPE_NEARER = "not negative where it is a number, at every offset 1e-50, 1e-60, ..., 1e-300"
    SLOPE_AT_REST = "not negative where it is a number"
    SECANT = "not negative beyond 1e-12 of its terms' sizes"
    SECANT_NEARER = "not negative beyond 1e-12 of its terms' sizes, at every offset 1e-50, 1e-60, ..., 1e-300"


OFFSET = sympy.Symbol("offset", positive=True)
"""The offset from rest in a one-sided slope rule (:data:`Relation.SLOPE_NEARER`), each of
:data:`ehspcs_sym.laws.SLOPE_OFFSETS` but the first in turn; not a model symbol (those are ``real``, not ``positive``)."""

_SLOPE_RELATIONS = (Relation.SLOPE, Relation.SLOPE_NEARER, Relation.SLOPE_AT_REST, Relation.SECANT, Relation.SECANT_NEARER)


@dataclass(frozen=True)
class ParameterRule:
    """One condition on parameter values, charged to the parameter ``index``."""

    index: int
    expression: sympy.Expr
    relation: Relation
    reason: str

    def describe(self, parameters: tuple[str, ...]) -> str:
        """One line: ``R_w must be positive (resistance of motor_R, a divisor); charged to R_w``."""
        return f"{self.expression} must be {self.relation.value} ({self.reason}); charged to {parameters[self.index]}"

    @property
    def over_offsets(self) -> bool:
        """True for the one-sided slope rule evaluated at every offset of :data:`~ehspcs_sym.laws.SLOPE_OFFSETS` but 1e-40."""
        return self.relation in (Relation.SLOPE_NEARER, Relation.SECANT_NEARER)


def _expressions(system: SymbolicSystem) -> Iterable[sympy.Expr]:
    yield from system.rhs
    yield from system.outputs
    yield from system.efforts
    yield from system.flows
    yield from system.stored_energy
    yield from system.dissipation


def _preorder(expressions: Iterable[sympy.Expr]) -> Iterable[sympy.Basic]:
    """Every node of the expressions in preorder, a subtree seen before skipped (shared subtrees give nothing new)."""
    seen: set[sympy.Basic] = set()
    for expression in expressions:
        stack = [sympy.sympify(expression)]
        while stack:
            node = stack.pop()
            if node in seen:
                continue
            seen.add(node)
            yield node
            stack.extend(reversed(node.args))


def _constraints(expressions: Iterable[sympy.Expr], parameters: frozenset[sympy.Symbol],
                 rest: Mapping[sympy.Symbol, sympy.Expr]) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """Parameter-only sub-expressions that divide, sit under a fractional power or a logarithm, and those of states
    and inputs that do so, at rest (``rest``: every state and input 0), where they are parameter-only there."""
    for node in _preorder(expressions):
        if node.is_Pow:
            base, exponent = node.args
            if not base.free_symbols or not exponent.is_number:
                continue
            where = ""
            if not base.free_symbols <= parameters:
                base, where = base.xreplace(rest), " at rest"
                if not base.free_symbols or not base.free_symbols <= parameters:
                    continue
            if exponent.is_negative:
                yield base, Relation.NONZERO, f"a divisor{where}"
            if not exponent.is_integer:
                yield base, Relation.NONNEGATIVE, f"under the power {exponent}{where}"
        elif isinstance(node, sympy.log):
            argument, where = node.args[0], ""
            if argument.free_symbols and not argument.free_symbols <= parameters:
                argument, where = argument.xreplace(rest), " at rest"
            if argument.free_symbols and argument.free_symbols <= parameters:
                yield argument, Relation.POSITIVE, f"under a logarithm{where}"


def _constant_requirements(system: SymbolicSystem, symbols: frozenset[sympy.Symbol]) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """The element constants of :func:`~ehspcs_sym.model.checks.constant_rules` (``--set``'s list) that hold parameters."""
    relation = {Requirement.POSITIVE: Relation.POSITIVE, Requirement.NONZERO: Relation.NONZERO, Requirement.FINITE: Relation.FINITE}
    for rule in constant_rules(system.graph):
        if not rule.expression.free_symbols or not rule.expression.free_symbols <= symbols:
            continue
        if rule.kind is ElementKind.R and _sets_effort(system, rule.element):
            yield rule.expression, Relation.NONNEGATIVE, f"resistance of {rule.element}, which sets its effort: 0 allowed"
        else:
            yield rule.expression, relation[rule.requirement], f"{rule.what} of {rule.element}"


def _sign_requirements(system: SymbolicSystem, symbols: frozenset[sympy.Symbol]) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """The components' signed parameters (``--set``'s :func:`~ehspcs_sym.model.checks.sign_problem`) that hold
    parameters: a piston area positive, a damping not negative."""
    for signed in system.graph.signed:
        if not signed.expression.free_symbols or not signed.expression.free_symbols <= symbols:
            continue
        relation = Relation.POSITIVE if Sign(signed.sign) is Sign.POSITIVE else Relation.NONNEGATIVE
        yield signed.expression, relation, f"{signed.doc} of {signed.component_type} {signed.component}"


def _slopes_at_rest(system: SymbolicSystem, symbols: frozenset[sympy.Symbol],
                    rest: Mapping[sympy.Symbol, sympy.Expr]) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """The slope at rest and the slopes just above and just below it of every law given as ``effort =``/``flow =``,
    where they are expressions of parameters, as ``--set``'s law check at the zero operating point requires them
    (:mod:`ehspcs_sym.laws`: an R's passivity, a C's or I's positive stiffness): at rest not negative where defined
    (``b + Fc/vs``), beside it a function of :data:`OFFSET`, finite and not negative at each of its values
    (``cq*f*abs(f)`` gives ``2*cq*offset``, so a negative ``cq`` is refused)."""
    for element in system.graph.elements:
        law = element.law
        if law is None or law.linear_value is not None or element.kind not in _LAW_REASONS:
            continue
        if element.kind.is_storage:
            own, own_at_rest = make_symbol(element.state), sympy.Integer(0)
        else:
            (bond,) = system.graph.bonds_of[element.name]
            by_effort = law.output is LawOutput.EFFORT
            own = flow_symbol(element.name) if by_effort else effort_symbol(element.name)
            own_at_rest = (system.flows if by_effort else system.efforts)[bond.index].xreplace(rest)
        slope = partial_derivative(law.expression, own)
        reason = _LAW_REASONS[element.kind]
        at_rest = slope.xreplace({own: own_at_rest}).xreplace(rest)
        constant = False  # a slope the offset does not change (B*f): the rule at 1e-40 says all
        for side, where in ((1, "just above"), (-1, "just below")):
            beside = slope.xreplace({own: own_at_rest + side * OFFSET}).xreplace(rest)
            if beside.free_symbols - {OFFSET} and beside.free_symbols <= symbols | {OFFSET}:
                why = f"the slope of {element.name}'s law {where} rest: {reason}"
                yield beside.xreplace({OFFSET: SLOPE_OFFSETS[0]}), Relation.SLOPE, why  # the rule before, at 1e-40
                if beside.has(OFFSET) and not beside.has(*_NOT_NUMBERS):
                    yield beside, Relation.SLOPE_NEARER, why
                constant = constant or not beside.has(OFFSET)
        if at_rest.free_symbols and at_rest.free_symbols <= symbols and not at_rest.has(*_NOT_NUMBERS) and not constant:
            yield at_rest, Relation.SLOPE_AT_REST, f"the slope of {element.name}'s law at rest: {reason}"
        yield from _secants(element.name, law.expression, own, own_at_rest, symbols, rest, reason)


def _secants(name: str, law: sympy.Expr, own: sympy.Symbol, own_at_rest: sympy.Expr, symbols: frozenset[sympy.Symbol],
             rest: Mapping[sympy.Symbol, sympy.Expr], reason: str) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """``law(rest + offset) - law(rest - offset)`` of a law holding a non-smooth function of its own variable
    (``-Fc*sign(f)`` gives ``-2*Fc``: a step down, whose slope is 0 beside rest), not negative at 1e-40 and, where
    it depends on the offset, at every nearer offset: :mod:`ehspcs_sym.laws`'s secant rule."""
    if not any(own in function.free_symbols for function in law.atoms(*NON_SMOOTH)):
        return
    secant = (law.xreplace({own: own_at_rest + OFFSET}) - law.xreplace({own: own_at_rest - OFFSET})).xreplace(rest)
    if not secant.free_symbols - {OFFSET} or not secant.free_symbols <= symbols | {OFFSET} or secant.has(*_NOT_NUMBERS):
        return
    why = f"the rise of {name}'s law across rest: {reason}"
    yield secant.xreplace({OFFSET: SLOPE_OFFSETS[0]}), Relation.SECANT, why
    if secant.has(OFFSET):
        yield secant, Relation.SECANT_NEARER, why


_NOT_NUMBERS = (sympy.zoo, sympy.oo, -sympy.oo, sympy.nan)


_LAW_REASONS = {ElementKind.R: "passivity", ElementKind.C: "a positive stiffness", ElementKind.I: "a positive stiffness"}


def _sets_effort(system: SymbolicSystem, name: str) -> bool:
    """True when the resistor ``name`` has resistance causality (``e = R*f``), where a zero resistance divides nothing."""
    (bond,) = system.graph.bonds_of[name]
    return system.causal.effort_setter(bond) == name


def parameter_rules(system: SymbolicSystem) -> tuple[ParameterRule, ...]:
    """Every run-time rule on the parameters of ``system``: the value and domain rules by the parameter charged,
    then the slope rules by the parameter charged (a slope is only meaningful where its divisors are not 0).

    Within one parameter, the value's own rule comes first, so a NaN is reported as such.
    """
    order = {make_symbol(name): k for k, name in enumerate(system.parameters)}
    symbols = frozenset(order)
    rest = {s: sympy.Integer(0) for s in (*system.state_symbols, *system.input_symbols)}
    found: dict[tuple[sympy.Expr, Relation], str] = {}
    for sub, relation, reason in _constraints(_expressions(system), symbols, rest):
        found.setdefault((sub, relation), reason)
    for expression, relation, reason in _slopes_at_rest(system, symbols, rest):
        found.setdefault((expression, relation), reason)
    for expression, relation, reason in _constant_requirements(system, symbols):
        if relation is Relation.POSITIVE:
            found.pop((expression, Relation.NONZERO), None)  # positive says it
        found[(expression, relation)] = reason
    for expression, relation, reason in _sign_requirements(system, symbols):
        if expression.is_Pow and expression.exp == -1 and (expression.base, Relation.POSITIVE) in found:
            continue  # 1/R_c of a resistance R_c already positive
        if relation is Relation.POSITIVE:
            found.pop((expression, Relation.NONZERO), None)  # positive says it
        found.setdefault((expression, relation), reason)
    for name in LIMIT_OUTPUTS:  # the drive limits' rule (ehspcs_sym.drive_limits.limit_value_problem)
        if make_symbol(name) in order:
            found[(make_symbol(name), Relation.POSITIVE)] = "a drive limit"
    rules = [ParameterRule(k, make_symbol(name), Relation.VALUE, "every parameter") for k, name in enumerate(system.parameters)]
    for (expression, relation), reason in found.items():
        if (expression, Relation.POSITIVE) in found and relation in (Relation.NONZERO, Relation.NONNEGATIVE):
            continue  # implied by the positive rule on the same expression
        first = min(order[s] for s in expression.free_symbols if s in order)
        rules.append(ParameterRule(first, expression, relation, reason))
    rank = {Relation.VALUE: 0, Relation.FINITE: 1, Relation.POSITIVE: 2, Relation.NONZERO: 3, Relation.NONNEGATIVE: 4,
            Relation.SLOPE_AT_REST: 5, Relation.SLOPE: 6, Relation.SLOPE_NEARER: 7, Relation.SECANT: 8,
            Relation.SECANT_NEARER: 9}
    return tuple(sorted(rules, key=lambda r: (r.relation in _SLOPE_RELATIONS, r.index, rank[r.relation],
                                              sympy.default_sort_key(r.expression))))


def invalid_parameter_message(system: SymbolicSystem, rule: int, text: str, values: Mapping[str, float]) -> str:
    """One line for values that ``<prefix>_params_rule`` refused with rule number ``rule`` (its ``text``, from
    ``<prefix>_params_rule_text``): the values set that the rule holds (all of them for a derived coefficient's
    rule), and the rule: ``parameter 'vs' = 0.0 is not usable: vs must be non-zero (a divisor); charged to vs``."""
    rules = parameter_rules(system)
    held = {s.name for s in rules[rule].expression.free_symbols} if 0 <= rule < len(rules) else set(values)
    named = {name: value for name, value in values.items() if name in held} or dict(values)
    shown = ", ".join(f"{name!r} = {value!r}" for name, value in named.items()) or "the values"
    together = " are not usable together" if len(named) > 1 else " is not usable"
    return f"parameter{'s' * (len(named) > 1)} {shown}{together}: {text} (no value of the call was taken)"
