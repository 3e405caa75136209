"""The shortcuts of the fast derivation give exactly what the general path gives.

- the Jacobian of a row linear in the variables is read off its terms
  (:func:`ehspcs_sym.statespace.sparse_jacobian`); the oracle is
  :func:`~ehspcs_sym.derivatives.partial_derivative` of every row by every
  variable, compared structurally (the same sympy expression, not just an
  equal value), on linear, nonlinear, merged and looped models;
- the garbage collector paused during a stage is restored, also when the
  stage raises.
"""

from __future__ import annotations

import gc

import pytest
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.derivatives import partial_derivative
from ehspcs_sym.errors import ModelError
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.statespace import sparse_jacobian
from tests import test_textbook as textbook

MODELS = {
    "orifice": textbook.ORIFICE,
    "rc_loop": textbook.RC_LOOP,
    "geared": textbook.GEARED_INERTIAS,
    "dc_motor": textbook.DC_MOTOR,
    "line_3": lumped_line_model(3),
}


def _by_partial_derivatives(expressions, variables):
    entries = {}
    for i, expression in enumerate(expressions):
        for j, variable in enumerate(variables):
            derivative = partial_derivative(expression, variable)
            if derivative != 0:
                entries[(i, j)] = derivative
    return entries


@pytest.mark.parametrize("name", sorted(MODELS) + ["ehspcs", "ehspcs_rig"])
def test_jacobian_shortcut_is_the_partial_derivative(name):
    system = compile_model(name) if name.startswith("ehspcs") else compile_graph(parse_model(MODELS[name], f"{name}.toml"))
    for expressions in (system.rhs, system.outputs):
        for variables in (system.state_symbols, system.input_symbols):
            fast = sparse_jacobian(expressions, variables)
            assert fast == _by_partial_derivatives(expressions, variables)
            assert all(type(fast[k]) is type(v) for k, v in _by_partial_derivatives(expressions, variables).items())


def test_jacobian_shortcut_declines_what_is_not_linear():
    """Powers, products of two variables and functions of a variable go to the general path."""
    a, b, x, y = sympy.symbols("a b x y", real=True)
    rows = [a * x + b * x - y / a, x**2 * a, x * y, sympy.sin(x) * b + y, a * (x + b * (x - a)), 3 + a]
    assert sparse_jacobian(rows, [x, y]) == {
        (0, 0): a + b, (0, 1): -1 / a,
        (1, 0): 2 * a * x,
        (2, 0): y, (2, 1): x,
        (3, 0): b * sympy.cos(x), (3, 1): sympy.Integer(1),
        (4, 0): a * (1 + b),
    }


def test_paused_collection_restores_the_collector():
    assert gc.isenabled()
    with paused_collection():
        assert not gc.isenabled()
        with paused_collection():
            assert not gc.isenabled()
        assert not gc.isenabled()  # the inner block does not re-enable it
    assert gc.isenabled()
    with pytest.raises(ModelError):
        compile_graph(parse_model(lumped_line_model(2).replace("R_l = 1e8", "R_l = -1e8"), "bad.toml"))
    assert gc.isenabled()
    gc.disable()
    try:
        compile_model()
        assert not gc.isenabled()  # a collector disabled by the caller stays disabled
    finally:
        gc.enable()
