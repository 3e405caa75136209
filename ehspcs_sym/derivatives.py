"""Partial derivatives of derived equations, non-smooth laws included.

Used for the Jacobians of :mod:`ehspcs_sym.statespace` and the generated C,
and for the slopes of :mod:`ehspcs_sym.laws`.
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy

from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.sech_squared import sech_squared

__all__ = ["NON_SMOOTH", "NoParameterDerivative", "function_slope", "parameter_derivative", "partial_derivative",
           "stable_diff"]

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
    ``tanh(a)' = sech_squared(a) a'`` (:func:`function_slope`), not sympy's
    ``1 - tanh(a)**2``, which cancels in doubles.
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
        if _singular_of_extremum(base, exponent):
            return partial_derivative(_folded(expression), symbol)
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
        return function_slope(expression) * partial_derivative(argument, symbol)
    return stable_diff(expression, symbol)


def function_slope(function: sympy.Function) -> sympy.Expr:
    """``f'(a)`` of a function ``f(a)`` of one argument, written without cancellation.

    sympy's ``fdiff``, but for ``tanh``: :class:`~ehspcs_sym.sech_squared.sech_squared` instead of
    ``1 - tanh(a)**2``, which loses every digit in doubles as ``tanh(a)`` nears 1 (4.3 % off at
    ``a = 18``, exactly 0 from 19.1 on).  Of the other functions a model may call
    (:data:`ehspcs_sym.model.expressions.FUNCTIONS`) none has a cancelling derivative: ``exp``,
    ``1/a``, ``1/(2 sqrt(a))``, ``cos``, ``-sin``, ``1/(1 + a**2)``.
    """
    if isinstance(function, sympy.tanh):
        return sech_squared(function.args[0])
    return function.fdiff(1)


class _StableTanh(sympy.tanh):
    """``tanh`` differentiated into :class:`~ehspcs_sym.sech_squared.sech_squared`: what ``tanh`` is in :func:`stable_diff`."""

    def fdiff(self, argindex=1):
        return sech_squared(self.args[0])


def stable_diff(expression: sympy.Expr, *variables) -> sympy.Expr:
    """``expression.diff(*variables)`` with ``tanh' = sech_squared`` (:func:`function_slope`) at every order.

    Every ``tanh`` is a :class:`_StableTanh` while sympy differentiates, and a ``tanh`` again after.
    """
    if not expression.has(sympy.tanh):
        return expression.diff(*variables)
    return expression.replace(sympy.tanh, _StableTanh).diff(*variables).replace(_StableTanh, sympy.tanh)


def _singular_of_extremum(base: sympy.Expr, exponent: sympy.Expr) -> bool:
    """True for a power below 1 of a ``max``/``min`` (``sqrt(max(dp - p_cr, 0))``, a deadband or one-way orifice):
    its chain-rule derivative is ``0 * inf`` (not a number) wherever the extremum takes a constant 0 branch."""
    return exponent.is_number and exponent.is_real and bool(exponent < 1) and base.has(sympy.Max, sympy.Min)


def _folded(expression: sympy.Expr) -> sympy.Expr:
    """``expression`` with every ``max``/``min`` written as a piecewise function and the branches taken outermost
    (``sqrt(max(a, 0))`` is ``sqrt(a)`` where ``a >= 0`` and ``0`` elsewhere), so that each branch is differentiated
    on its own: 0 where the branch is a constant, not ``0 * inf``.  The branch conditions are those of
    :func:`_extremum_derivative` (the first largest argument, for ``max``)."""
    def piecewise(extremum: sympy.Expr) -> sympy.Expr:
        arguments = list(extremum.args)
        branches = []
        for k, argument in enumerate(arguments[:-1]):
            others = arguments[:k] + arguments[k + 1:]
            if isinstance(extremum, sympy.Max):
                branches.append((argument, sympy.And(*(argument >= other for other in others))))
            else:
                branches.append((argument, sympy.And(*(argument <= other for other in others))))
        return sympy.Piecewise(*branches, (arguments[-1], True))

    return sympy.piecewise_fold(expression.replace(lambda e: isinstance(e, (sympy.Max, sympy.Min)), piecewise))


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


class NoParameterDerivative(EhspcsError):
    """A derivative by a parameter that does not exist at its value or cannot be evaluated."""


def signed_symbol(symbol: sympy.Symbol, value: float | None) -> sympy.Dummy:
    """A real symbol of the sign of ``value`` (only real when it is 0 or not given)."""
    if value is not None and value > 0:
        return sympy.Dummy(symbol.name, positive=True)
    if value is not None and value < 0:
        return sympy.Dummy(symbol.name, negative=True)
    return sympy.Dummy(symbol.name, real=True)


def parameter_derivative(expression: sympy.Expr, parameter: sympy.Symbol, values: Mapping[str, float],
                         where: str) -> sympy.Expr:
    """``d expression / d parameter``, valid at the parameter ``values`` (on the side of 0 each lies).

    Every symbol is taken real, and each parameter of the sign of its value, before
    differentiating: sympy differentiates ``Abs(m)`` or ``sign(1/m)`` of a symbol of unknown
    sign into an unevaluated ``Derivative``, but ``Abs(m) = m`` and ``sign(1/m) = 1`` for a
    positive ``m``.  A ``DiracDelta`` left by a ``sign`` or ``Heaviside`` is 0 where its argument
    is not (the derivative of the step away from its kink); a ``DiracDelta``, ``sign`` or
    ``Heaviside`` of an argument 0 at the values is a kink (``|c - 3|'`` at ``c = 3`` would
    read ``sign(0) = 0``, the mean of two one-sided slopes): refused.

    Raises
    ------
    NoParameterDerivative
        Naming ``where`` (the entry) and the parameter, when the derivative does not exist at
        the values (a kink: a ``DiracDelta`` of an argument 0 there) or is left unevaluated.
    """
    if not expression.has(parameter):
        return sympy.Integer(0)
    real = {s: signed_symbol(s, values.get(s.name)) for s in expression.free_symbols}
    derivative = stable_diff(expression.xreplace(real), real[parameter])
    back = {d: s for s, d in real.items()}
    deltas = {}
    for step in derivative.atoms(sympy.DiracDelta, sympy.sign, sympy.Heaviside):
        kink = step.args[0].xreplace(back)
        argument = kink.xreplace({s: sympy.Float(values[s.name]) for s in kink.free_symbols if s.name in values})
        at_kink = argument.is_number and argument == 0
        if at_kink or (isinstance(step, sympy.DiracDelta) and not argument.is_number):
            raise NoParameterDerivative(f"{where}: no derivative by {parameter} at {parameter} = {values.get(parameter.name)!r}: "
                                        f"the entry has a kink where {kink} = 0")
        if isinstance(step, sympy.DiracDelta):
            deltas[step] = sympy.Integer(0)
    derivative = derivative.xreplace(deltas).xreplace(back)
    if derivative.has(sympy.Derivative, sympy.Subs):
        raise NoParameterDerivative(f"{where}: the derivative by {parameter} cannot be evaluated ({expression})")
    return derivative

