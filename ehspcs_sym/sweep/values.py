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
modulus non-zero, every number finite, with a margin of 1e-300 to 1e300 so
that no rounding at the ends of the double range can decide).  Anything else,
a constant that is not a monomial, a value near or beyond a rule, an unknown
name, goes through ``override_parameters`` itself, so a refusal and its message
are exactly those of ``ehspcs-gen energy --set``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import sympy

from ehspcs_sym.graph import BondGraph, ElementKind, make_symbol
from ehspcs_sym.model.checks import override_parameters

SAFE_RANGE = (1e-300, 1e300)
"""Magnitudes the fast path accepts; outside it the exact check decides."""
POSITIVE, NONZERO, FINITE = "positive", "non-zero", "finite"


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
        I or R constant), :data:`NONZERO` (a fixed TF or GY modulus) or
        :data:`FINITE` (any other element's value).
    function
        ``function(*values) -> tuple`` of the constants, or None when some
        constant is not a monomial (every point then takes the exact check).
    """

    graph: BondGraph
    names: tuple[str, ...]
    rules: tuple[str, ...]
    function: Callable[..., tuple] | None

    def accepts(self, values: Mapping[str, float]) -> bool:
        """True when the fast path proves the values pass every rule of ``override_parameters``."""
        if self.function is None:
            return False
        merged = dict(self.graph.parameter_values)
        for name, value in values.items():
            if name not in merged:
                return False
            merged[name] = float(value)
        numbers = list(merged.values())
        if not all(math.isfinite(v) for v in numbers):
            return False
        try:
            constants = self.function(*(merged[n] for n in self.names))
        except (ArithmeticError, ValueError, TypeError):
            return False
        low, high = SAFE_RANGE
        for rule, constant in zip(self.rules, constants, strict=True):
            if not math.isfinite(constant):
                return False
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
        return override_parameters(self.graph, values)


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
    (modulated ones are skipped there too).
    """
    names = tuple(p.name for p in graph.parameters)
    symbols = [make_symbol(n) for n in names]
    rules, constants = [], []
    for element in graph.elements:
        expression = element.law.linear_value if element.law is not None else element.value
        if expression is None or element.kind in (ElementKind.MTF, ElementKind.MGY):
            continue
        if element.kind in (ElementKind.C, ElementKind.I, ElementKind.R):
            rules.append(POSITIVE)
        else:
            rules.append(NONZERO if element.kind.is_two_port else FINITE)
        constants.append(sympy.sympify(expression))
    if not all(_is_monomial(c, set(symbols)) for c in constants):
        return ValueCheck(graph, names, (), None)
    body = sympy.lambdify(symbols, constants, "math")

    def function(*values: float) -> tuple:
        return tuple(float(v) for v in body(*values))  # a complex root of a negative value: TypeError

    return ValueCheck(graph, names, tuple(rules), function)
