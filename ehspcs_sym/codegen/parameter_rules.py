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
- every derived coefficient (``<prefix>_params_update``) is finite, computed
  by the check itself, so it does not depend on the struct's coefficients.

A rule on an expression of several parameters is charged to the first of
them in struct order, so ``params_check`` returns the index of the first
parameter whose value breaks a rule.  The slopes of every law given as
``effort =``/``flow =`` just above and below rest (at the offset ``--set``'s
law check takes, :data:`ehspcs_sym.laws.ONE_SIDED_STEP`), where they are
expressions of parameters, are finite and not negative (its passivity and
stiffness check at the zero operating point; C evaluates them in doubles,
the check at 60 digits).  Not checked: denominators and slopes away from
rest; the step functions detect the non-finite results those cause
(status -3).
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.derivatives import partial_derivative
from ehspcs_sym.graph import ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.laws import ONE_SIDED_STEP
from ehspcs_sym.model.checks import Requirement, constant_rules


class Relation(str, enum.Enum):
    """What a rule requires of its expression (each but VALUE also a finite double)."""

    VALUE = "0 or a finite normal double"
    FINITE = "finite"
    POSITIVE = "positive"
    NONZERO = "non-zero"
    NONNEGATIVE = "not negative"
    SLOPE = "a finite slope that is not negative"


@dataclass(frozen=True)
class ParameterRule:
    """One condition on parameter values, charged to the parameter ``index``."""

    index: int
    expression: sympy.Expr
    relation: Relation
    reason: str

    def describe(self, parameters: tuple[str, ...]) -> str:
        """One line: ``R_w must be positive (resistance of motor_R, a divisor)``."""
        return f"{self.expression} must be {self.relation.value} ({self.reason}); charged to {parameters[self.index]}"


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


def _slopes_at_rest(system: SymbolicSystem, symbols: frozenset[sympy.Symbol],
                    rest: Mapping[sympy.Symbol, sympy.Expr]) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """The slopes just above and just below rest of every law given as ``effort =``/``flow =``, where they are
    expressions of parameters: finite and not negative, as ``--set``'s law check at the zero operating point
    requires them (:mod:`ehspcs_sym.laws`, its one-sided slopes at the same offset: an R's passivity, a C's or
    I's positive stiffness); ``cq*f*abs(f)`` gives ``2e-40*cq``, so a negative ``cq`` is refused."""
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
        for side, where in ((1, "just above"), (-1, "just below")):
            beside = slope.xreplace({own: own_at_rest + side * ONE_SIDED_STEP}).xreplace(rest)
            if beside.free_symbols and beside.free_symbols <= symbols:
                yield beside, Relation.SLOPE, f"the slope of {element.name}'s law {where} rest: {_LAW_REASONS[element.kind]}"


_LAW_REASONS = {ElementKind.R: "passivity", ElementKind.C: "a positive stiffness", ElementKind.I: "a positive stiffness"}


def _sets_effort(system: SymbolicSystem, name: str) -> bool:
    """True when the resistor ``name`` has resistance causality (``e = R*f``), where a zero resistance divides nothing."""
    (bond,) = system.graph.bonds_of[name]
    return system.causal.effort_setter(bond) == name


def parameter_rules(system: SymbolicSystem) -> tuple[ParameterRule, ...]:
    """Every run-time rule on the parameters of ``system``, sorted by the parameter charged.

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
    rules = [ParameterRule(k, make_symbol(name), Relation.VALUE, "every parameter") for k, name in enumerate(system.parameters)]
    for (expression, relation), reason in found.items():
        if (expression, Relation.POSITIVE) in found and relation in (Relation.NONZERO, Relation.NONNEGATIVE):
            continue  # implied by the positive rule on the same expression
        first = min(order[s] for s in expression.free_symbols)
        rules.append(ParameterRule(first, expression, relation, reason))
    rank = {Relation.VALUE: 0, Relation.FINITE: 1, Relation.POSITIVE: 2, Relation.NONZERO: 3, Relation.NONNEGATIVE: 4, Relation.SLOPE: 5}
    return tuple(sorted(rules, key=lambda r: (r.index, rank[r.relation], sympy.default_sort_key(r.expression))))


def invalid_parameter_message(system: SymbolicSystem, index: int, value: float) -> str:
    """One line for a value that ``params_check`` refused: the parameter, its value and its rules."""
    name = system.parameters[index]
    rules = [r for r in parameter_rules(system) if r.index == index and r.relation is not Relation.VALUE]
    what = "; ".join(f"{r.expression} must be {r.relation.value} ({r.reason})" for r in rules)
    return f"parameter {name!r} = {value!r} is not usable: {what or 'it must be 0 or a finite normal double'}"
