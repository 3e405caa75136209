"""The sparse Jacobians equal sympy's dense ``Matrix.jacobian`` on every test model."""

from __future__ import annotations

import pytest
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.statespace import linearise, partial_derivative
from tests import test_textbook as textbook

MODELS = {
    "rlc": textbook.RLC,
    "quarter_car": textbook.QUARTER_CAR,
    "dc_motor": textbook.DC_MOTOR,
    "rc_loop": textbook.RC_LOOP,
    "geared": textbook.GEARED_INERTIAS,
    "orifice": textbook.ORIFICE,
    "line_5": lumped_line_model(5),
}


@pytest.mark.parametrize("name", sorted(MODELS) + ["ehspcs"])
def test_sparse_jacobian_equals_dense_jacobian(name):
    system = compile_model() if name == "ehspcs" else compile_graph(parse_model(MODELS[name], f"{name}.toml"))
    space = linearise(system)
    x, u = sympy.Matrix(system.state_symbols), sympy.Matrix(system.input_symbols)
    rhs, out = sympy.Matrix(system.rhs), sympy.Matrix(system.outputs)
    point = {s: 0 for s in [*x, *u]}
    for derived, expected in [
        (space.A, rhs.jacobian(x)),
        (space.B, rhs.jacobian(u) if u else sympy.zeros(len(x), 0)),
        (space.C, out.jacobian(x) if out else sympy.zeros(0, len(x))),
        (space.D, out.jacobian(u) if out and u else sympy.zeros(len(out), len(u))),
    ]:
        difference = sympy.simplify(sympy.Matrix(derived) - expected.xreplace(point))
        assert difference.is_zero_matrix, difference


@pytest.mark.parametrize(
    "expression",
    ["a*b*x", "x", "a + b", "(a - x)/b", "x**2*a", "sin(x)*x", "a*(x + b*(x - a))", "exp(a*x)/(1 + x)"],
)
def test_partial_derivative_equals_diff(expression):
    a, b, x = sympy.symbols("a b x", real=True)
    expr = sympy.sympify(expression, locals={"a": a, "b": b, "x": x})
    assert sympy.simplify(partial_derivative(expr, x) - expr.diff(x)) == 0


def test_numeric_matrices_refuse_non_finite_entries():
    system = compile_model()
    space = linearise(system)
    values = dict(system.graph.parameter_values, I_w=0.0)
    with pytest.raises(Exception, match="not a finite real number|does not evaluate|divides by zero|is undefined|is infinite"):
        space.numeric(values)


def test_the_exact_entries_are_the_point_as_rationals_put_in_when_read():
    """Linearised away from zero, the exact entries are the Jacobian's with the point's doubles as exact
    rationals; each matrix's are substituted when it is first read (a run that decides nothing exactly, as the
    rig's four, reads none), the same entries either way."""
    system = compile_graph(parse_model(MODELS["orifice"], "orifice.toml"))
    at = {state.name: 0.3 + 0.1 * k for k, state in enumerate(system.states)}
    space = linearise(system, at=at)
    assert space.exact_entries is not None and not space.exact_entries._substituted  # nothing substituted yet
    x, u = sympy.Matrix(system.state_symbols), sympy.Matrix(system.input_symbols)
    rational = {s: sympy.Rational(at.get(s.name, 0.0)) for s in (*system.state_symbols, *system.input_symbols)}
    dense = {"A": sympy.Matrix(system.rhs).jacobian(x), "B": sympy.Matrix(system.rhs).jacobian(u)}
    for name, matrix in dense.items():
        exact = space.exact_entries[name]
        assert list(space.exact_entries._substituted) == [*list(dense)[: list(dense).index(name) + 1]]
        for (row, col), entry in exact.items():
            assert sympy.simplify(entry - matrix[row, col].xreplace(rational)) == 0
    assert sorted(space.exact_entries) == ["A", "B", "C", "D"]
