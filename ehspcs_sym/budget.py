"""Budgets for the sympy work that can explode: sizes counted before and after, never a timer.

sympy has no time limit of its own, and stopping it from outside (a signal,
a killed thread) can leave its caches half-updated, so every step that can
blow up is bounded by counting instead, deterministically and without
threads:

- *size*: :func:`node_count` walks an expression tree and stops counting at
  the limit, so measuring a huge expression is itself cheap;
- *expansion*: :func:`expanded_terms` bounds, without expanding, how many
  terms ``expand``/``cancel`` would produce (a power ``(a_1 + ... + a_k)**n``
  has ``C(n + k - 1, n)`` terms), so ``cancel`` runs only where the result
  stays small; elsewhere the exact, unsimplified expression is kept;
- *integration*: stored energies are integrated by sympy's rule-based
  ``manualintegrate`` (bounded by the integrand's size) or, for a rational
  law, by its rational-function algorithm; the Risch search, which can run
  for hours, is never started.

Going over a budget that cannot be side-stepped is a :class:`BudgetError`:
one line naming the element.
"""

from __future__ import annotations

import math

import sympy

from ehspcs_sym.errors import ModelError

MAX_DERIVED_NODES = 50_000
"""Nodes of one derived equation (a state derivative, an output, a bond variable)."""
MAX_EXPANDED_TERMS = 2_000
"""Terms ``cancel`` may produce; above it the expression is kept as it is."""
MAX_INTEGRAND_NODES = 400
"""Nodes of a storage law that is integrated for its energy."""
MAX_TORN_VARIABLES = 16
"""Unknowns of one algebraic loop solved symbolically."""


class BudgetError(ModelError):
    """A derivation step would exceed its budget; the message names the element."""


def node_count(expression: sympy.Basic, limit: int) -> int:
    """Nodes of ``expression``'s tree, counting at most ``limit + 1``."""
    count = 0
    for _ in sympy.preorder_traversal(expression):
        count += 1
        if count > limit:
            break
    return count


def expanded_terms(expression: sympy.Basic, limit: int = MAX_EXPANDED_TERMS) -> int:
    """An upper bound (saturating above ``limit``) on the terms of ``expression`` expanded."""
    if expression.is_Atom:
        return 1
    if expression.is_Add:
        return min(sum(expanded_terms(a, limit) for a in expression.args), limit + 1)
    if expression.is_Mul:
        total = 1
        for factor in expression.args:
            total = min(total * expanded_terms(factor, limit), limit + 1)
        return total
    if expression.is_Pow and expression.exp.is_Integer:
        terms = expanded_terms(expression.base, limit)
        n = abs(int(expression.exp))
        if terms == 1:
            return 1
        if n > 4 * limit or terms > limit:
            return limit + 1
        return min(math.comb(n + terms - 1, n), limit + 1)
    return 1  # a function or a symbolic power: one opaque term


def bounded_cancel(expression: sympy.Expr) -> sympy.Expr:
    """``sympy.cancel(expression)`` when its expansion stays within budget, else ``expression``.

    Only the rational structure is cancelled: every function of the expression (``exp``,
    ``tanh``, ...) and every root is held as an opaque factor (:func:`_opaque_parts`).
    ``cancel`` alone writes ``exp(-a)`` as ``1/exp(a)`` and multiplies the fraction through by
    ``exp(a)``, so a seal friction's ``exp(-(v/v_St)**2)`` became ``exp(+(v/v_St)**2)`` on both
    sides of the fraction, which overflows to inf/inf above ``v = 26.6 v_St``; and it
    rationalises roots, so the end stop's ``z/sqrt(z**2 + w**2)`` became a polynomial over
    ``(z+**2 + w**2)(z-**2 + w**2)``: thousands of terms of kilonewtons that sum to millinewtons.
    """
    if expanded_terms(expression) > MAX_EXPANDED_TERMS:
        return expression
    opaque = _opaque_parts(expression)
    if not opaque:
        return sympy.cancel(expression)
    return sympy.cancel(expression.xreplace(opaque)).xreplace({d: e for e, d in opaque.items()})


def _opaque_parts(expression: sympy.Expr) -> dict[sympy.Expr, sympy.Dummy]:
    """A fresh symbol for each outermost function application or non-integer power in ``expression``."""
    parts: dict[sympy.Expr, sympy.Dummy] = {}

    def visit(node: sympy.Basic) -> None:
        if isinstance(node, sympy.Function) or (node.is_Pow and not node.exp.is_Integer):
            if node.free_symbols:
                parts.setdefault(node, sympy.Dummy("opaque"))
            return
        for argument in node.args:
            visit(argument)

    visit(expression)
    return parts


def bounded_simplify(expression: sympy.Expr) -> sympy.Expr:
    """``sympy.simplify`` on small expressions, ``bounded_cancel`` on larger ones, nothing on huge ones."""
    if node_count(expression, 200) <= 200 and expanded_terms(expression) <= 200:
        return sympy.simplify(expression)
    return bounded_cancel(expression)


def require_size(expression: sympy.Basic, what: str, limit: int = MAX_DERIVED_NODES) -> None:
    """Refuse a derived expression larger than ``limit`` nodes; ``what`` names the element."""
    if node_count(expression, limit) > limit:
        raise BudgetError(f"{what}: the derived expression has more than {limit} nodes (the budget)")
