"""Partial derivatives of derived equations, non-smooth laws included.

Used for the Jacobians of :mod:`ehspcs_sym.statespace` and the generated C,
and for the slopes of :mod:`ehspcs_sym.laws`.
"""

from __future__ import annotations

import sympy

__all__ = ["NON_SMOOTH", "partial_derivative"]

NON_SMOOTH = (sympy.sign, sympy.Abs, sympy.Min, sympy.Max, sympy.Heaviside, sympy.Piecewise)
"""Functions whose derivative does not exist everywhere (at their kinks)."""


def partial_derivative(expression: sympy.Expr, symbol: sympy.Symbol) -> sympy.Expr:
    """``d expression / d symbol``, with the sum and product rules taken directly.

    Derived equations are sums of products in which a state appears in one
    factor; for those the sum rule and the product rule with one dependent
    factor give the derivative without sympy's ``Derivative`` machinery,
    which costs about a hundred times more per call.

    Non-smooth functions get their derivative where it exists, which is
    everywhere but at their kinks: ``sign' = 0``, ``|a|' = sign(a) a'``,
    ``max(a, b)' = a'`` where ``a > b`` and ``b'`` elsewhere (``min`` the
    dual), ``Heaviside' = 0``, a piecewise law branch by branch.  The value
    at a kink is one of the one-sided derivatives (or not finite, as for
    ``sqrt(|a|)`` at ``a = 0``); :func:`linearise` reports a kink at its
    operating point instead of using it.  The result never holds a
    ``DiracDelta`` or an unevaluated ``Derivative``, so it can be printed as C.
    """
    if expression == symbol:
        return sympy.Integer(1)
    if not expression.has_free(symbol):
        return sympy.Integer(0)
    if expression.is_Add:
        return sympy.Add(*(partial_derivative(term, symbol) for term in expression.args))
    if expression.is_Mul:
        factors = expression.args
        terms = []
        for k, factor in enumerate(factors):
            if factor.has_free(symbol):
                terms.append(sympy.Mul(*factors[:k], *factors[k + 1:]) * partial_derivative(factor, symbol))
        return sympy.Add(*terms)
    if expression.is_Pow:
        base, exponent = expression.args
        if not exponent.has_free(symbol):
            return exponent * base ** (exponent - 1) * partial_derivative(base, symbol)
        return expression * (partial_derivative(exponent, symbol) * sympy.log(base)
                             + exponent * partial_derivative(base, symbol) / base)
    if isinstance(expression, (sympy.sign, sympy.Heaviside)):
        return sympy.Integer(0)
    if isinstance(expression, sympy.Abs):
        (argument,) = expression.args
        return sympy.sign(argument) * partial_derivative(argument, symbol)
    if isinstance(expression, (sympy.Min, sympy.Max)):
        return _extremum_derivative(expression, symbol)
    if isinstance(expression, sympy.Piecewise):
        return sympy.Piecewise(*((partial_derivative(e, symbol), c) for e, c in expression.args))
    if isinstance(expression, sympy.Function) and len(expression.args) == 1:
        (argument,) = expression.args
        return expression.fdiff(1) * partial_derivative(argument, symbol)
    return expression.diff(symbol)


def _extremum_derivative(expression: sympy.Expr, symbol: sympy.Symbol) -> sympy.Expr:
    """``max(a_1, ..., a_n)' = a_k'`` for the first ``a_k`` that is largest (``min``: smallest)."""
    arguments = list(expression.args)
    branches = []
    for k, argument in enumerate(arguments[:-1]):
        others = arguments[:k] + arguments[k + 1:]
        if isinstance(expression, sympy.Max):
            condition = sympy.And(*(argument >= other for other in others))
        else:
            condition = sympy.And(*(argument <= other for other in others))
        branches.append((partial_derivative(argument, symbol), condition))
    branches.append((partial_derivative(arguments[-1], symbol), True))
    return sympy.Piecewise(*branches)
