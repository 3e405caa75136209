"""The run-time validity rules of a model's parameters (``<prefix>_params_check``).

Parameter values are run-time data: the generated C reads them from the
caller's struct, so it must be able to refuse values it cannot evaluate.
The rules are derived here, per parameter, from the symbolic system:

- every parameter is finite;
- the linear value of a C or I element (a capacitance or an inertance) is
  positive: it divides the stored quantity in ``e = q/C`` and ``f = p/I``
  (the paper's eqs. (1)-(2)) and its stored energy ``q^2/(2C)`` must not be
  negative; a resistance is positive when it divides (conductance causality,
  ``f = e/R``);
- any other expression of parameters that divides somewhere in the
  generated functions is non-zero, one under a fractional power is not
  negative, and one under a logarithm is positive.

A rule on an expression of several parameters is charged to the first of
them in struct order, so ``params_check`` returns the index of the first
parameter whose value breaks a rule.  Denominators that also hold states or
inputs cannot be checked before a run; the step functions detect the
non-finite results they cause.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable
from dataclasses import dataclass

import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import ElementKind, make_symbol


class Relation(str, enum.Enum):
    """What a rule requires of its expression."""

    FINITE = "finite"
    POSITIVE = "positive"
    NONZERO = "non-zero"
    NONNEGATIVE = "not negative"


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


def _constraints(expressions: Iterable[sympy.Expr], parameters: frozenset[sympy.Symbol]) -> Iterable[tuple[sympy.Expr, Relation, str]]:
    """Parameter-only sub-expressions that divide, sit under a fractional power or a logarithm."""
    for node in _preorder(expressions):
        if node.is_Pow:
            base, exponent = node.args
            if not base.free_symbols or not base.free_symbols <= parameters or not exponent.is_number:
                continue
            if exponent.is_negative:
                yield base, Relation.NONZERO, "a divisor"
            if not exponent.is_integer:
                yield base, Relation.NONNEGATIVE, f"under the power {exponent}"
        elif isinstance(node, sympy.log):
            argument = node.args[0]
            if argument.free_symbols and argument.free_symbols <= parameters:
                yield argument, Relation.POSITIVE, "under a logarithm"


def parameter_rules(system: SymbolicSystem) -> tuple[ParameterRule, ...]:
    """Every run-time rule on the parameters of ``system``, sorted by the parameter charged.

    Within one parameter, finiteness comes first, so a NaN is reported as such.
    """
    order = {make_symbol(name): k for k, name in enumerate(system.parameters)}
    symbols = frozenset(order)
    found: dict[tuple[sympy.Expr, Relation], str] = {}
    divisors: set[sympy.Expr] = set()
    for sub, relation, reason in _constraints(_expressions(system), symbols):
        found.setdefault((sub, relation), reason)
        if relation is Relation.NONZERO:
            divisors.add(sub)
    names = {ElementKind.C: "capacitance", ElementKind.I: "inertance", ElementKind.R: "resistance"}
    for element in system.graph.elements:
        value = element.law.linear_value if element.law is not None else element.value
        if element.kind not in names or value is None or not value.free_symbols or not value.free_symbols <= symbols:
            continue
        if element.kind is ElementKind.R and value not in divisors:
            continue
        found.pop((value, Relation.NONZERO), None)
        found[(value, Relation.POSITIVE)] = f"{names[element.kind]} of {element.name}"
    rules = [ParameterRule(k, make_symbol(name), Relation.FINITE, "every parameter") for k, name in enumerate(system.parameters)]
    for (expression, relation), reason in found.items():
        first = min(order[s] for s in expression.free_symbols)
        rules.append(ParameterRule(first, expression, relation, reason))
    rank = {Relation.FINITE: 0, Relation.POSITIVE: 1, Relation.NONZERO: 2, Relation.NONNEGATIVE: 3}
    return tuple(sorted(rules, key=lambda r: (r.index, rank[r.relation], sympy.default_sort_key(r.expression))))


def invalid_parameter_message(system: SymbolicSystem, index: int, value: float) -> str:
    """One line for a value that ``params_check`` refused: the parameter, its value and its rules."""
    name = system.parameters[index]
    rules = [r for r in parameter_rules(system) if r.index == index and r.relation is not Relation.FINITE]
    what = "; ".join(f"{r.expression} must be {r.relation.value} ({r.reason})" for r in rules)
    return f"parameter {name!r} = {value!r} is not usable: {what or 'it must be finite'}"
