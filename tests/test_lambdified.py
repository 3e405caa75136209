"""``lambdified``: sympy's lambdify, the same function, without printing the expression for its docstring
(``ehspcs_sym/lambdified.py``).

Oracles: a function whose ``str`` printing fails (a lambdify that prints the expression for its docstring
fails on it, :func:`test_sympys_own_lambdify_prints_it`), and sympy's own lambdify for the generated
source and the values.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import sympy

from ehspcs_sym.lambdified import lambdified


class _Twice(sympy.Function):
    """``2 x``, printed as code by every code printer and refused by ``str``."""

    def _code(self, printer):
        return f"(2*{printer._print(self.args[0])})"

    _numpycode = _pythoncode = _mpmathcode = _code

    def _sympystr(self, printer):
        raise AssertionError("the expression was printed for a docstring")


def _expression():
    x, y = sympy.symbols("x y")
    return [x, y], [sympy.sqrt(x) * y + sympy.exp(-x), x**2 / (1 + y)]


def test_sympys_own_lambdify_prints_it():
    x = sympy.Symbol("x")
    with pytest.raises(AssertionError, match="docstring"):
        sympy.lambdify([x], x + _Twice(x), "numpy")


@pytest.mark.parametrize("modules", ["numpy", "math", "mpmath"])
def test_the_expression_is_not_printed_for_a_docstring(modules):
    x, p = sympy.symbols("x p")
    function = lambdified([x, p], x * _Twice(p) + 1, modules)
    assert float(function(2.0, 3.0)) == 13.0


@pytest.mark.parametrize("modules", ["numpy", "math", "mpmath"])
def test_the_same_code_as_sympys_lambdify_but_the_order_of_sums(modules):
    """sympy's code printed with ``order="none"``: the terms of each sum in sympy's own argument order (``1 + y``,
    not the polynomial print order ``y + 1``), the same values to rounding."""
    arguments, expressions = _expression()
    ours, theirs = lambdified(arguments, expressions, modules), sympy.lambdify(arguments, expressions, modules)
    from ehspcs_sym.lambdified import _printer

    same_order = sympy.lambdify(arguments, expressions, modules, printer=_printer(modules))
    assert inspect.getsource(ours).splitlines()[-1] == inspect.getsource(same_order).splitlines()[-1]
    assert "(1 + y)" in inspect.getsource(ours) and "(y + 1)" in inspect.getsource(theirs)
    for point in ((0.5, 2.0), (4.0, -0.25), (1e-9, 3e5)):
        assert np.allclose(np.asarray(ours(*point), dtype=float), np.asarray(theirs(*point), dtype=float), rtol=4e-16, atol=0)
