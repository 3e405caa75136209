"""sympy's own first derivative, by its own rules, without a ``Derivative`` object at every node.

``expression.diff(symbol)`` builds a ``Derivative`` for the expression and
for every subexpression it differentiates: each one sympifies its
arguments, sorts its variables, and walks the result it got looking for
unevaluated derivatives to make canonical.  On the rig's steady-state
equations (169 entries, regularised valve and stop laws) that machinery
is most of the 0.2 s their Jacobian takes.  :func:`sympy_diff` applies the
same rules sympy 1.14 applies, in the same order, with the same
constructors, so the result is the very expression ``diff`` gives (the same
tree and the same floating-point constants, hence the same numbers when it
is evaluated):

- a symbol gives 1 by itself and 0 for any expression that does not contain it
  (``Derivative``'s quick exit);
- a sum: ``Add(*(d a for a in args))`` (``Add._eval_derivative``);
- a product: the general Leibniz rule of ``Mul._eval_derivative_n_times`` at
  order 1, ``Add(*(c * Mul(*factors)))`` over sympy's multinomial coefficients;
- a power: ``self * (d exp * log(base) + d base * exp / base)`` (``Pow._eval_derivative``);
- a function of the generic kind: ``Add(*(fdiff(i) * d a_i))`` over the arguments
  whose derivative is not zero (``Function._eval_derivative``).

Anything else (``Abs``, ``Piecewise``, ``Min``, a class with rules of its
own) is handed to ``diff`` itself, and so is a whole expression whose
derivative holds an unevaluated ``Derivative`` (which ``diff`` would make
canonical).  Whether the result is sympy's is tested entry by entry
against ``diff`` on the built-in models and on every kind of node.

One rule is not sympy's: ``tanh(a)' = sech_squared(a) a'``
(:func:`ehspcs_sym.derivatives.function_slope`), where sympy writes
``1 - tanh(a)**2``, which cancels in doubles (4.3 % off at ``a = 18``, 0
from 19.1 on); where ``diff`` itself is called it is
:func:`ehspcs_sym.derivatives.stable_diff`, the same rule.  The oracle of the
tests is ``diff`` with that rule.
"""

from __future__ import annotations

import sympy
from sympy.core.basic import Basic
from sympy.core.function import ArgumentIndexError, Function
from sympy.ntheory.multinomial import multinomial_coefficients_iterator

from ehspcs_sym.derivatives import function_slope, stable_diff

__all__ = ["sympy_diff", "sympy_jacobian"]

_FUNCTION_RULE = Function._eval_derivative
_N_TIMES = Basic._eval_derivative_n_times


def sympy_diff(expression: sympy.Expr, symbol: sympy.Symbol) -> sympy.Expr:
    """``expression.diff(symbol)``, the same expression, for a symbol ``symbol`` (``tanh' = sech_squared``)."""
    result = _derivative(expression, symbol)
    return stable_diff(expression, symbol) if result.has(sympy.Derivative) else result


def sympy_jacobian(expressions, variables) -> list[list[sympy.Expr]]:
    """``Matrix(expressions).jacobian(variables).tolist()``: :func:`sympy_diff` of each entry by each variable."""
    return [[sympy_diff(expression, variable) for variable in variables] for expression in expressions]


def _derivative(expression: sympy.Expr, symbol: sympy.Symbol) -> sympy.Expr:
    if symbol not in expression.free_symbols:
        return sympy.S.Zero
    if expression == symbol:
        return sympy.S.One
    kind = type(expression)
    if kind is sympy.Add:
        return sympy.Add(*[_derivative(term, symbol) for term in expression.args])
    if kind is sympy.Mul:
        return _product(expression, symbol)
    if kind is sympy.Pow:
        base, exponent = expression.args
        result = expression * (_derivative(exponent, symbol) * sympy.log(base)
                               + _derivative(base, symbol) * exponent / base)
    elif isinstance(expression, Function) and kind._eval_derivative is _FUNCTION_RULE \
            and kind._eval_derivative_n_times is _N_TIMES:
        result = _function(expression, symbol)
    else:
        return stable_diff(expression, symbol)
    return result  # Derivative.__new__ returns a zero as it is, and anything else too once canonical


def _product(expression: sympy.Mul, symbol: sympy.Symbol) -> sympy.Expr:
    """``Mul._eval_derivative_n_times(symbol, 1)``: each factor differentiated in turn, the others kept."""
    factors = expression.args
    terms = []
    for orders, coefficient in multinomial_coefficients_iterator(len(factors), 1):
        product = sympy.Mul(*[_derivative(factor, symbol) if order else factor for order, factor in zip(orders, factors)])
        terms.append(coefficient * product)
    return sympy.Add(*terms)


def _function(expression: Function, symbol: sympy.Symbol) -> sympy.Expr:
    """``Function._eval_derivative``: the chain rule over the arguments (``tanh' = sech_squared``)."""
    terms = []
    for index, argument in enumerate(expression.args, start=1):
        inner = _derivative(argument, symbol)
        if inner.is_zero:
            continue
        try:
            outer = function_slope(expression) if isinstance(expression, sympy.tanh) else expression.fdiff(index)
        except ArgumentIndexError:
            outer = Function.fdiff(expression, index)
        terms.append(outer * inner)
    return sympy.Add(*terms)
