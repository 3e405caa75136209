"""sympy's ``lambdify`` without the docstring it writes for every function it makes.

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
"""

from __future__ import annotations

from collections.abc import Callable

import sympy

__all__ = ["lambdified"]


def lambdified(arguments, expression, modules) -> Callable:
    """``sympy.lambdify(arguments, expression, modules)``, the same function, without printing ``expression``
    a second time for its docstring."""
    return sympy.lambdify(arguments, expression, modules, docstring_limit=0)
