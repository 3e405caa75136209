"""Laws at a kink or a step at the operating point of a linearisation.

:func:`ehspcs_sym.statespace.linearise` refuses a Jacobian entry whose one-sided
derivatives differ where the entry's kink argument is exactly 0.  Two cases
passed that test with a wrong number:

- a step (``F_c*sign(f) + 3*f`` at ``f = 0``): the derivative of ``sign`` is 0
  on both sides, so the entry read 3, a frictionless mass, though the law
  jumps by ``2 F_c`` there and has no derivative (a Coulomb friction sticks);
- a kink reached by an operating point typed in decimal (the crack of the
  deadband orifice ``max(e - p_cr, 0)`` at ``--at V=2.5e-7``): its kink
  argument is 4e-12 of ``p_cr`` off 0 in doubles, so both one-sided slopes
  were taken on one side.

:func:`law_kink` looks at each non-smooth law in its own variable instead: a
kink argument within :data:`AT_KINK` of its terms' size is at the kink, which
is located exactly (Newton steps at :data:`DIGITS` digits), and the law's
value and slope on each side of it decide.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import sympy

from ehspcs_sym.causality import StorageCausality
from ehspcs_sym.derivatives import NON_SMOOTH, partial_derivative
from ehspcs_sym.graph import Element, ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol

__all__ = ["AT_KINK", "law_kink"]

AT_KINK = 1e-12
"""A kink argument (``e - p_cr``) smaller than this fraction of its largest term at the operating point is at the
kink: a point typed in decimal lands within a few units of the double's last place of it (4e-12 of ``p_cr``
beside the deadband orifice's crack in a tester's model), and the model's doubles cannot tell the two apart."""

DIGITS = 80
"""Significant digits of the evaluations beside a kink."""

AGREE = 1e-6
"""Relative difference of two one-sided slopes beside a kink above which they differ (:func:`_sides`)."""


def law_kink(system, numbers: Mapping[sympy.Symbol, sympy.Expr]) -> str | None:
    """The line refusing a linearisation at ``numbers`` (parameters, states and inputs by symbol), or None.

    Each C, I or R law holding a non-smooth function (:data:`~ehspcs_sym.derivatives.NON_SMOOTH`) is taken
    in its own variable ``v`` (a state, or the resistor's port variable where that moves with a state or
    input).  Where one of its kink arguments is 0 at ``v`` (within :data:`AT_KINK`), the law is looked at
    offsets ``h`` on each side of the kink ``v*`` (``1e-40`` and ``1e-50`` at 0, else ``1e-30 |v*|`` and
    ``1e-40 |v*|``): a step, an infinite slope on a side or two different one-sided slopes is refused
    (:func:`_sides`), naming the element, the point and both sides.
    """
    movers = {*system.state_symbols, *system.input_symbols}
    for element in system.graph.elements:
        law = element.law
        if law is None or element.kind not in (ElementKind.R, ElementKind.C, ElementKind.I):
            continue
        if not law.expression.has(*NON_SMOOTH):
            continue
        own = _own_variable(system, element, movers)
        if own is None:
            continue
        symbol, value = own[0], _number(own[1], numbers)
        if value is None:
            continue
        fixed = {s: numbers[s] for s in law.expression.free_symbols - {symbol} if s in numbers}
        if law.expression.free_symbols - {symbol} - fixed.keys():
            continue
        line = _at_kink(system.graph.source, element, fixed, symbol, value)
        if line is not None:
            return line
    return None


def _own_variable(system, element: Element, movers) -> tuple[sympy.Symbol, sympy.Expr] | None:
    """The law's own variable and its expression in states and inputs, or None where the linearisation does not
    move it (a storage in derivative causality, a port variable free of every state and input)."""
    if element.kind.is_storage:
        if system.causal.storage_causality(element.name) is StorageCausality.DERIVATIVE:
            return None
        symbol = make_symbol(element.state)
        return symbol, symbol
    (bond,) = system.graph.bonds_of[element.name]
    if element.law.output is LawOutput.EFFORT:
        symbol, port = flow_symbol(element.name), system.flows[bond.index]
    else:
        symbol, port = effort_symbol(element.name), system.efforts[bond.index]
    return (symbol, port) if port.free_symbols & movers else None


def _at_kink(source: str, element: Element, fixed: Mapping[sympy.Symbol, sympy.Expr], own: sympy.Symbol,
             value: sympy.Expr) -> str | None:
    """The line for ``element``'s law at a kink of one of its arguments (the other symbols at ``fixed``), or None."""
    from ehspcs_sym.statespace import _kink_arguments

    law = element.law.expression.xreplace(fixed)
    for written in _kink_arguments(element.law.expression):
        if not written.has_free(own):
            continue
        written = -written if written.could_extract_minus_sign() else written  # max(0, e - p_cr): e - p_cr
        argument = written.xreplace(fixed)
        kink = _kink_near(argument, own, value)
        if kink is None:
            continue
        verdict = _sides(law, own, kink)
        if verdict is None:
            continue
        output = "e" if element.law.output is LawOutput.EFFORT else "f"
        where = f"{own} = {float(kink):.6g}" + ("" if kink.is_zero else f", where {written} = 0")
        head = f"{source}: the law of {element.name!r} has no derivative at the operating point ({where})"
        return f"{head}: {verdict.format(output=output, own=own)}"
    return None


def _kink_near(argument: sympy.Expr, own: sympy.Symbol, value: sympy.Expr) -> sympy.Expr | None:
    """The kink ``v*`` (``argument(v*) = 0``) when ``value`` is at it within :data:`AT_KINK`, else None."""
    at = _number(argument, {own: value})
    if at is None:
        return None
    if at.is_zero:
        return sympy.Float(value, DIGITS)
    terms = [_number(term, {own: value}) for term in sympy.Add.make_args(argument)]
    if any(term is None for term in terms) or abs(at) > AT_KINK * max(abs(term) for term in terms):
        return None
    slope = sympy.diff(argument, own)
    kink = sympy.Float(value, DIGITS)
    for _ in range(8):  # Newton steps: one for an argument linear in v
        residual, derivative = _number(argument, {own: kink}), _number(slope, {own: kink})
        if residual is None or derivative is None or derivative == 0:
            return kink
        if residual.is_zero:
            break
        kink = kink - residual / derivative
    return kink


def _sides(law: sympy.Expr, own: sympy.Symbol, kink: sympy.Expr) -> str | None:
    """What is wrong with ``law`` at ``kink`` (a template with ``{output}`` and ``{own}``), or None.

    At two offsets ``h`` and ``h' = h / 10**10`` on each side: a step is a difference of the law's two values
    far above ``h`` times its slopes that does not shrink with ``h``; an infinite slope on a side one that grows
    more than a thousandfold from ``h`` to ``h'``; a kink two one-sided slopes at ``h'`` that differ by more
    than :data:`AGREE` of the larger and no less than half their difference at ``h`` (a smooth law's differ by
    about ``2 h`` times its curvature: ``c f |f|`` at 0, ``2 c h`` and ``-2 c h``... of one sign, ``f**2``'s)."""
    wide = sympy.Rational(1, 10**40) if kink.is_zero else abs(kink) * sympy.Rational(1, 10**30)
    slope = partial_derivative(law, own)
    found = []
    for offset in (wide, wide / 10**10):
        values = [_number(law, {own: kink + side * offset}) for side in (1, -1)]
        slopes = [_number(slope, {own: kink + side * offset}) for side in (1, -1)]
        if None in values or None in slopes:
            return None  # not a number beside it: the law checks and the Jacobian's own test speak for it
        found.append((offset, values, slopes))
    (h, (above, below), wide_slopes), (_, (near_above, near_below), near_slopes) = found
    tiny = sympy.Float(1e-300)
    step = abs(above - below)
    if step > 1e3 * h * max(*map(abs, wide_slopes), tiny) and abs(near_above - near_below) >= step / 2:
        return (f"it steps there, from {{output}} = {float(below):.6g} below to {float(above):.6g} above "
                f"(a jump has no slope: the small-signal behaviour there is not linear)")
    infinite = [abs(n) > 1e3 * abs(w) and abs(n) > tiny for n, w in zip(near_slopes, wide_slopes)]
    (slope_above, slope_below) = near_slopes
    gap = abs(slope_above - slope_below)
    kinked = gap > AGREE * max(abs(slope_above), abs(slope_below)) and gap >= abs(wide_slopes[0] - wide_slopes[1]) / 2
    if any(infinite) or kinked:
        shown = ["not finite" if wrong else f"{float(s):.6g}" for wrong, s in zip(infinite, near_slopes)]
        return f"its slope d{{output}}/d{{own}} is {shown[1]} below and {shown[0]} above"
    return None


def _number(expression: sympy.Expr, values: Mapping[sympy.Symbol, sympy.Expr]) -> sympy.Float | None:
    """``expression`` at ``values`` as a real Float of :data:`DIGITS` digits, or None where it is not a finite real."""
    try:
        number = sympy.sympify(expression).xreplace(values).evalf(DIGITS)
    except (TypeError, ValueError, ZeroDivisionError):
        return None
    if not number.is_number or number.has(sympy.zoo, sympy.oo, -sympy.oo, sympy.nan):
        return None
    real, imaginary = number.as_real_imag()
    if imaginary != 0 and abs(imaginary) > 1e-40 * max(abs(real), 1e-300):
        return None
    if not real.is_Float and not real.is_Rational:
        return None
    return sympy.Float(real, DIGITS) if math.isfinite(float(real)) else None
