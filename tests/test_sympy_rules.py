"""sympy's derivative by its own rules (``ehspcs_sym/analysis/sympy_rules.py``) is sympy's ``diff``, tree for tree.

Oracle: ``expression.diff(symbol)`` itself, compared by ``srepr`` (class,
argument order and every floating-point constant with its precision: what
``lambdify`` prints, so the same numbers), on every kind of node and on the
steady-state equations of both built-in models, with and without their
values substituted (the rig's regularised valve, stop and friction laws).
One rule is the project's, not sympy's: ``tanh' = sech_squared`` (sympy's
``1 - tanh**2`` cancels in doubles); the oracle is ``diff`` with a ``tanh``
whose ``fdiff`` is that (:func:`_diff`).
"""

from __future__ import annotations

import pytest
import sympy

from ehspcs_sym.analysis.capability import SteadyEquations
from ehspcs_sym.analysis.sympy_rules import sympy_diff, sympy_jacobian
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.sech_squared import sech_squared

x, y, z = sympy.symbols("x y z", real=True)
f = sympy.Function("f")

NODES = [
    sympy.Integer(3), sympy.Float(2.5), y, x,
    3 * x + 2.5 * y * x - 7,  # numbers distributed over sums by the product rule
    2.5e-10 * (2.4e26 * x - 1.04e19) / sympy.sqrt((470000.0 - 1.1e13 * x) ** 2 + 4e8),  # the rig's check valve
    x ** y, x ** 3, x ** sympy.Rational(3, 2), y ** x, sympy.exp(-(x / 0.01) ** 2) * x,
    sympy.tanh(x / 1e-3) * (x - y), sympy.tanh(sympy.tanh(x) * y) + sympy.Abs(sympy.tanh(x)), sympy.log(x ** 2 + 1), sympy.sin(x) * sympy.cos(x * y),
    sympy.atan2(y, x), sympy.Abs(x - y) * x, sympy.sign(x) * x, sympy.Max(x, y, 0.5), sympy.Min(x, 2 * x),
    sympy.Piecewise((x ** 2, x > 0), (-x, True)), f(x) * x, f(x ** 2) + y,
    (x * y * z) ** 2 / (x + z), -(x - 0.05) * (2 * x - 0.1) / (2 * ((x - 0.05) ** 2 + 1e-10) ** sympy.Rational(3, 2)),
]


class _Tanh(sympy.tanh):
    def fdiff(self, argindex=1):
        return sech_squared(self.args[0])


def _diff(expression: sympy.Expr, symbol: sympy.Symbol) -> sympy.Expr:
    """sympy's ``diff`` with ``tanh' = sech_squared``."""
    return expression.replace(sympy.tanh, _Tanh).diff(symbol).replace(_Tanh, sympy.tanh)


@pytest.mark.parametrize("expression", NODES, ids=[str(n) for n in range(len(NODES))])
def test_every_kind_of_node_gives_sympys_own_derivative(expression):
    for symbol in (x, y, z):
        assert sympy.srepr(sympy_diff(expression, symbol)) == sympy.srepr(_diff(expression, symbol))


def _steady_matrix(system, substituted: bool) -> tuple[sympy.Matrix, list]:
    """The matrix :class:`SteadyEquations` differentiates, and its variables."""
    equations = SteadyEquations(system)
    outputs = dict(zip(system.output_names, system.outputs))
    quantities = [*(system.rhs[k] for k in equations.free), outputs["v"], *(outputs[n] for n in ("i", "omega", "F_rod") if n in outputs)]
    matrix = sympy.Matrix(quantities)
    if substituted:
        matrix = matrix.xreplace({make_symbol(k): v for k, v in system.graph.parameter_values.items()})
    return matrix, [*system.state_symbols, *system.input_symbols]


@pytest.mark.parametrize("model", [None, "ehspcs_rig"])
def test_the_steady_equations_jacobian_is_sympys(model):
    system = compile_model(model)
    for substituted in (False, True):
        matrix, variables = _steady_matrix(system, substituted)
        ours = sympy_jacobian(matrix, variables)
        theirs = [[_diff(e, v) for v in variables] for e in matrix]
        assert [[sympy.srepr(e) for e in row] for row in ours] == [[sympy.srepr(e) for e in row] for row in theirs]
        assert any(e != 0 for row in ours for e in row)
