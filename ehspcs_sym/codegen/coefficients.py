"""Derived coefficients: the parameter-only subexpressions of the generated functions, hoisted.

Parameters change rarely and the generated functions run millions of times,
so every subexpression that depends on parameters alone (reciprocals such as
``1/C_a``, products and quotients such as ``R_w/I_w``, sums of them) is
computed once per parameter change by ``<prefix>_params_update`` into the
``derived_`` array of the parameter struct, and the functions read it.  In
the paper's model (eq. (15)) this removes every division from the
right-hand side: what is left is the sparse product of eq. (15)'s
coefficients with the states, as a hand-written RHS with precomputed
coefficients would have it.

The hoisting is structural and exact in real arithmetic: a product or a sum
is split into its parameter-only factors (or terms) and the rest, and the
parameter-only part becomes one coefficient.  Floating-point results can
differ from the unhoisted expressions in the last bits (the operations are
associated differently), never more.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import sympy


@dataclass
class CoefficientTable:
    """The derived coefficients found so far: ``expression -> symbol``, in order of discovery.

    Built by :func:`hoist` across every generated function, so a coefficient
    shared by the right-hand side and the Jacobian is stored once.
    """

    parameters: frozenset[sympy.Symbol]
    symbols: dict[sympy.Expr, sympy.Symbol] = field(default_factory=dict)
    hoisted: dict[sympy.Basic, sympy.Basic] = field(default_factory=dict)  # subtrees already done (models share many)
    indices: dict[sympy.Expr, int] = field(default_factory=dict)

    def coefficient(self, expression: sympy.Expr) -> sympy.Symbol:
        """The symbol standing for ``expression`` (a new one the first time)."""
        if expression not in self.symbols:
            self.indices[expression] = len(self.symbols)
            self.symbols[expression] = sympy.Dummy(f"derived{len(self.symbols)}", real=True)
        return self.symbols[expression]

    def index(self, expression: sympy.Expr) -> int:
        """``k`` of ``derived_[k]`` for ``expression`` (a parameter expression or a number; new the first time)."""
        self.coefficient(expression)
        return self.indices[expression]

    @property
    def expressions(self) -> tuple[sympy.Expr, ...]:
        """The coefficients' expressions, index k for ``derived_[k]``."""
        return tuple(self.symbols)

    def c_names(self, member: str) -> dict[sympy.Symbol, str]:
        """``{symbol: "p->derived_[k]"}`` for the printer."""
        return {symbol: f"p->{member}[{k}]" for k, symbol in enumerate(self.symbols.values())}


def _parameter_only(expression: sympy.Basic, parameters: frozenset[sympy.Symbol]) -> bool:
    return expression.free_symbols <= parameters


def _hoist(expression: sympy.Basic, table: CoefficientTable) -> sympy.Basic:
    if expression.is_Atom:
        return expression
    done = table.hoisted.get(expression)
    if done is None:
        done = table.hoisted[expression] = _hoist_node(expression, table)
    return done


def _hoist_node(expression: sympy.Basic, table: CoefficientTable) -> sympy.Basic:
    parameters = table.parameters
    if isinstance(expression, sympy.Expr):
        free = expression.free_symbols
        if free and free <= parameters:
            return table.coefficient(expression)
        if not free:
            return expression  # a constant such as sqrt(2): the compiler folds it
        if expression.is_Mul or expression.is_Add:
            fixed = [a for a in expression.args if _parameter_only(a, parameters)]
            rest = [_hoist(a, table) for a in expression.args if not _parameter_only(a, parameters)]
            if len(fixed) > 1 or (len(fixed) == 1 and not fixed[0].is_Atom):
                fixed = [table.coefficient(expression.func(*fixed))] if expression.func(*fixed).free_symbols else fixed
            return expression.func(*fixed, *rest)
    return expression.func(*(_hoist(a, table) for a in expression.args))


def hoist(expressions: Iterable[sympy.Expr], table: CoefficientTable) -> list[sympy.Expr]:
    """``expressions`` with every parameter-only subexpression replaced by a coefficient of ``table``."""
    return [_hoist(sympy.sympify(e), table) for e in expressions]


def hoist_assignments(assignments: Sequence[tuple[str, sympy.Expr]], table: CoefficientTable) -> list[tuple[str, sympy.Expr]]:
    """The same, for ``(target, expression)`` pairs."""
    return list(zip((t for t, _ in assignments), hoist((e for _, e in assignments), table)))
