"""sympy's ``lambdify`` without the docstring it writes for every function it makes, printing sums in their own order.

``sympy.lambdify`` prints the expression twice: once as the code it
compiles, and once with ``str(expr)`` for the docstring of the function it
returns (cut to one line of 75 characters), unless ``docstring_limit`` says
the expression is too large for one.  The second print is pure overhead:
nothing here reads a lambdified function's ``__doc__``.  Over a report's 39
lambdify calls (steady-state equations and their Jacobian, state-space
entries, stage powers, the stored-energy checks) it was 0.05-0.08 s of the
0.25 s they take.  :func:`lambdified` passes ``docstring_limit=0`` (sympy
1.13 and later): the same generated code, the same function, a docstring
that says the expression was left out.

The code printer is lambdify's own for the module (``NumPyPrinter``,
``MpmathPrinter``, ``PythonCodePrinter`` for ``math``) with its settings and
``order="none"``: the terms of a sum are printed in the order sympy keeps
them (its canonical argument order, the same in every run), not sorted again
into the printing order of polynomials, which was about half of the printing
(0.059 -> 0.031 s for the rig's steady-state equations).  The functions
compute the same sums; only the order in which their terms are added, and so
their rounding, differs from sympy's default print.
"""

from __future__ import annotations

from collections.abc import Callable

import sympy

__all__ = ["lambdified"]


def _printer(modules: str):
    """lambdify's printer for ``modules`` (one of ``numpy``, ``mpmath``, ``math``), sums in sympy's own order."""
    if modules == "numpy":
        from sympy.printing.numpy import NumPyPrinter as Printer
    elif modules == "mpmath":
        from sympy.printing.pycode import MpmathPrinter as Printer
    elif modules == "math":
        from sympy.printing.pycode import PythonCodePrinter as Printer
    else:
        raise ValueError(f"lambdified: no printer for modules {modules!r}")
    return Printer({"fully_qualified_modules": False, "inline": True, "allow_unknown_functions": True,
                    "user_functions": {}, "order": "none"})


def lambdified(arguments, expression, modules: str) -> Callable:
    """``sympy.lambdify(arguments, expression, modules)``, the same function, without printing ``expression``
    a second time for its docstring, and with the terms of each sum in sympy's own order."""
    return sympy.lambdify(arguments, expression, modules, docstring_limit=0, printer=_printer(modules))
