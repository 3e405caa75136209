"""The one C printer: every expression reaches generated C through it.

A strict subclass of sympy's C99 printer: a symbol it was not told how to
name, or a function C99 lacks, is a :class:`~ehspcs_sym.errors.CodegenError`
instead of half-printed code.  :meth:`CPrinter.block` prints a set of
assignments after common-subexpression elimination, with numbered
temporaries, deterministically.

Numbers are printed so that C reads the value sympy means.  An integer of
at most :data:`EXACT_INTEGER` in magnitude is printed as it is (every C99
integer type it lands in holds it, and a double holds it exactly); a larger
one (decimal literals and a merged storage give integers like
``152415787526596567801``) is printed as the double nearest to it, with 17
significant digits, never as a C integer constant, which gcc would truncate
to 64 bits with only a warning.  A rational with both parts within
:data:`EXACT_INTEGER` is ``p.0/q.0`` (two exact doubles, one correctly
rounded division); any other is the nearest double to ``p/q``.  ``pi``,
``E`` and the other number symbols sympy folds constants to (``atan(1)`` is
``pi/4``) are printed as 17-digit literals inline.  A number beyond the
range of a double is a :class:`~ehspcs_sym.errors.CodegenError`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from fractions import Fraction

import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from ehspcs_sym.errors import CodegenError
from ehspcs_sym.log_cosh import c_source
from ehspcs_sym.sech_squared import c_source as sech_squared_source

EXACT_INTEGER = 2**53
"""The largest integer magnitude printed as a C integer constant: beyond it a double is not exact."""


def double_literal(value: sympy.Expr | Fraction | int) -> str:
    """The C double literal (17 significant digits) nearest to the exact real ``value``.

    ``value`` is a rational (``int``, :class:`~fractions.Fraction`, sympy
    ``Rational``) or a sympy number symbol (``pi``, ``E``, ...).  Python's
    ``int/int`` and ``Fraction`` to ``float`` round correctly; a number
    symbol is evaluated to 30 digits first.

    Raises
    ------
    CodegenError
        When the value is beyond the range of a double, or a non-zero value
        that would be written as 0.
    """
    if isinstance(value, sympy.Rational):
        value = Fraction(int(value.p), int(value.q))
    try:
        number = float(value) if isinstance(value, (int, Fraction)) else float(sympy.N(value, 30))
    except OverflowError:
        number = float("inf")
    if not math.isfinite(number) or (number == 0.0 and value != 0):
        raise CodegenError(f"the number {value} is beyond the range of a double; rescale the model's units")
    text = f"{number:.17g}"
    return text if any(mark in text for mark in ".en") else f"{text}.0"


class CPrinter(C99CodePrinter):
    """C99 printer that maps model symbols to C lvalues and refuses anything unknown.

    Parameters
    ----------
    names
        ``{symbol: C expression}``, e.g. ``{P1: "x[0]", R_w: "p->R_w"}``.
    """

    def __init__(self, names: Mapping[sympy.Symbol, str]):
        # M_SQRT2 etc. are not C99; terms in sympy's own argument order (sorting them costs half the printing)
        super().__init__({"strict": True, "contract": False, "math_macros": {}, "order": "none"})
        self.names = dict(names)

    def _print_Symbol(self, symbol: sympy.Symbol) -> str:
        try:
            return self.names[symbol]
        except KeyError:
            raise CodegenError(f"symbol {symbol.name!r} has no C name in this function") from None

    _print_Dummy = _print_Symbol  # derived coefficients (ehspcs_sym.codegen.coefficients)

    def _print_Integer(self, number: sympy.Integer) -> str:
        value = int(number.p)
        return str(value) if abs(value) <= EXACT_INTEGER else double_literal(value)

    def _print_Rational(self, number: sympy.Rational) -> str:
        p, q = int(number.p), int(number.q)
        if q == 1:
            return self._print_Integer(number)
        if abs(p) <= EXACT_INTEGER and q <= EXACT_INTEGER:
            return f"{p}.0/{q}.0"
        return double_literal(Fraction(p, q))

    def _print_Mul(self, product: sympy.Mul, **kwargs) -> str:
        # an unevaluated product of numbers would be C integer arithmetic (3/2 is 1, 65536*65536
        # overflows): sympy folds it exactly first, as it does for every evaluated product
        numbers = [f for f in product.args if f.is_Number or (f.is_Pow and f.base.is_Number and f.exp.is_Number)]
        if len(numbers) > 1 or any(f.is_Pow and f.exp.is_negative for f in numbers):
            folded = sympy.Mul(*product.args)
            if folded != product or not isinstance(folded, sympy.Mul):
                return self._print(folded)
        return super()._print_Mul(product, **kwargs)

    def _print_Pow(self, power: sympy.Pow, **kwargs) -> str:
        # b**(n/2), |n| >= 3 (a smooth law's derivatives: the check valve's S**-3 and S**-5): pow(b, k)*sqrt(b),
        # a square root and a product, not a pow of a fractional exponent (several times the cost)
        exponent = power.exp
        if exponent.is_Rational and exponent.q == 2 and abs(exponent.p) >= 3:
            base, whole = self._print(power.base), (abs(int(exponent.p)) - 1) // 2
            text = f"({base})*sqrt({base})" if whole == 1 else f"pow({base}, {whole})*sqrt({base})"
            return f"({text})" if exponent > 0 else f"(1.0/({text}))"
        return super()._print_Pow(power, **kwargs)

    def _print_Float(self, number: sympy.Float) -> str:
        if not math.isfinite(float(number)):
            raise CodegenError(f"the number {number} is beyond the range of a double; rescale the model's units")
        return super()._print_Float(number)

    def _print_NumberSymbol(self, number: sympy.NumberSymbol) -> str:
        # sympy's own prints a name and a 'const double pi = ...;' line before the statement
        return double_literal(number)

    _print_Pi = _print_Exp1 = _print_EulerGamma = _print_GoldenRatio = _print_NumberSymbol
    _print_Catalan = _print_TribonacciConstant = _print_NumberSymbol

    def _print_log_cosh(self, function: sympy.Expr) -> str:
        return c_source(self._print(function.args[0]))

    def _print_sech_squared(self, function: sympy.Expr) -> str:
        return sech_squared_source(self._print(function.args[0]))

    def _print_ImaginaryUnit(self, unit: sympy.Expr) -> str:
        raise CodegenError("cannot print sympy's imaginary unit I as C: the generated C is real")

    def expression(self, expression: sympy.Expr) -> str:
        """One expression as C source.

        Raises
        ------
        CodegenError
            For an expression C99 cannot print, or a complex one (sympy's
            ``I``, which would reach the compiler as an undeclared name).
        """
        if expression.has(sympy.I):
            text = str(expression)
            text = text if len(text) <= 200 else f"{text[:200]}..."
            raise CodegenError(f"cannot print {text} as C: it is complex (holds sympy's I) and the generated C is real")
        try:
            return self.doprint(expression)
        except PrintMethodNotImplementedError as exc:
            reason = str(exc).splitlines()[0]
            raise CodegenError(f"cannot print {expression} as C: {reason}") from None

    def block(self, assignments: Sequence[tuple[str, sympy.Expr]], temporary: str = "t") -> list[str]:
        """C statements computing ``target = expression`` for each pair, sharing subexpressions.

        Temporaries are ``const double t0, t1, ...``, numbered in order of use.
        """
        if not assignments:
            return []
        targets = [target for target, _ in assignments]
        temporaries = sympy.numbered_symbols(f"_{temporary}", real=True)
        replacements, reduced = sympy.cse([expr for _, expr in assignments], symbols=temporaries, order="none")
        lines = []
        for index, (symbol, value) in enumerate(replacements):
            name = f"{temporary}{index}"
            lines.append(f"const double {name} = {self.expression(value)};")
            self.names[symbol] = name
        lines += [f"{target} = {self.expression(value)};" for target, value in zip(targets, reduced)]
        return lines
