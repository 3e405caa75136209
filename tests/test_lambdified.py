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


@pytest.mark.parametrize("modules", ["numpy", "math", "mpmath"])
def test_plain_symbols_are_not_sorted_first(modules, monkeypatch):
    """Arguments that are symbols named by identifiers (and lists of them, as ``[states, parameters]``) make the
    function without lambdify's sort of the arguments (``sympy.ordered``: 2.5 ms a call with 60 of them), and the
    same code: its ``return`` line is lambdify's, its values the same bits."""
    from ehspcs_sym.lambdified import _printer

    x, y, p = sympy.symbols("x y p")
    expressions = [sympy.sqrt(x) * p + sympy.exp(-y), x**2 / (1 + p)]
    theirs = sympy.lambdify([[x, y], [p]], expressions, modules, printer=_printer(modules))

    def refused(*arguments, **options):
        raise AssertionError("the arguments were sorted")

    monkeypatch.setattr("sympy.core.sorting.ordered", refused)
    ours = lambdified([[x, y], [p]], expressions, modules)
    assert inspect.getsource(ours).splitlines()[-1] == inspect.getsource(theirs).splitlines()[-1]
    for point in (([0.5, 2.0], [3.0]), ([4.0, -0.25], [1e-9])):
        assert [complex(v) for v in ours(*point)] == [complex(v) for v in theirs(*point)]


def test_other_arguments_go_through_lambdify():
    """A ``Dummy``, or a name that is not an identifier, is renamed by lambdify itself: the same values."""
    x, odd = sympy.Dummy("x"), sympy.Symbol("a.b")
    function = lambdified([x, odd], x * odd + 1, "math")
    assert function(2.0, 3.0) == 7.0


def test_an_implemented_function_and_a_free_symbol():
    """A function with its own ``_imp_`` (``log_cosh``) is called as lambdify calls it; a single expression's
    symbol that is not an argument is bound to the symbol, as in lambdify's namespace."""
    from ehspcs_sym.log_cosh import log_cosh

    x, q = sympy.symbols("x q")
    assert lambdified([x], log_cosh(x), "math")(0.5) == sympy.lambdify([x], log_cosh(x), "math")(0.5)
    assert lambdified([x], x + q, "math")(1.0) == sympy.lambdify([x], x + q, "math")(1.0)


def test_without_sympys_helpers_every_function_goes_through_lambdify(monkeypatch):
    """The written path calls three helpers private to sympy; where a sympy lacks them, lambdify itself is used."""
    import ehspcs_sym.lambdified as module

    x, p = sympy.symbols("x p")
    monkeypatch.setattr(module, "_LAMBDIFY_PARTS", False)
    calls = []
    real = sympy.lambdify
    monkeypatch.setattr(sympy, "lambdify", lambda *a, **k: calls.append(a) or real(*a, **k))
    assert module.lambdified([x, p], x * p + 1, "math")(2.0, 3.0) == 7.0
    assert calls
