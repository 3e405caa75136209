"""The one C printer: every expression reaches generated C through it.

A strict subclass of sympy's C99 printer: a symbol it was not told how to
name, or a function C99 lacks, is a :class:`~ehspcs_sym.errors.CodegenError`
instead of half-printed code.  :meth:`CPrinter.block` prints a set of
assignments after common-subexpression elimination, with numbered
temporaries, deterministically.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import sympy
from sympy.printing.c import C99CodePrinter
from sympy.printing.codeprinter import PrintMethodNotImplementedError

from ehspcs_sym.errors import CodegenError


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

    def expression(self, expression: sympy.Expr) -> str:
        """One expression as C source."""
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
