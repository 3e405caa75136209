"""Derived coefficients (``<prefix>_params_update``): computed once per parameter change, never stale.

The physics checked: after the library has been used with one set of values,
pushing new values gives every function (right-hand side, Jacobians, bond
powers, stored energy, dissipation, the Radau step and the closed loop)
exactly the numbers of a library loaded with those values from the start,
and the right-hand side still equals ``A x + B u`` of the numeric state
space at the new values (eq. (16), evaluated without the C).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.codegen.c_functions import model_functions
from ehspcs_sym.codegen.coefficients import CoefficientTable, hoist
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.simulate.controllers import design_controller
from ehspcs_sym.simulate.integrators import zero_order_hold
from ehspcs_sym.statespace import linearise

NEW = {"R_w": 2.5, "I_c": 40.0, "R_p": 7e8, "C_k": 2e-9, "A": 1.5e-3}


def _everything(compiled, x, u) -> dict[str, np.ndarray]:
    return {
        "rhs": compiled.rhs(x, u), "outputs": compiled.outputs(x, u),
        "jacobian_x": compiled.jacobian_x(x, u), "jacobian_x_csc": compiled.jacobian_x_csc(x, u).toarray(),
        "jacobian_u_csc": compiled.jacobian_u_csc(x, u).toarray(),
        "bond_power": compiled.bond_power(x, u), "storage_energy": compiled.storage_energy(x),
        "stored_energy": np.array([compiled.stored_energy(x)]), "dissipation": compiled.dissipation(x, u),
        "step": compiled.step(x, u, 1e-4),
    }


def _closed_loop(compiled, system) -> np.ndarray:
    numeric = linearise(system).numeric(system.graph.parameter_values)
    design = design_controller(system, numeric, "smc", 1e-4, linear=True)
    loop = compiled.closed_loop(design)  # on the generated Radau step, which reads the struct
    x = np.zeros(len(system.states))
    states, _, _, failed = loop.run(x, np.full(50, 1e-3), np.zeros(50))
    assert failed is None
    return states


def test_changed_parameters_give_exactly_the_numbers_of_a_library_loaded_with_them():
    system = compile_model()
    changed = with_parameter_values(system, NEW)
    rng = np.random.default_rng(11)
    x, u = rng.normal(size=10) * 1e-3, np.array([120.0, 3e3])
    used = build_library(system)
    before = _everything(used, x, u)
    loop_before = _closed_loop(used, system)
    used.set_parameters(**NEW)
    after = _everything(used, x, u)
    fresh = _everything(build_library(changed), x, u)
    for name in before:
        np.testing.assert_array_equal(after[name], fresh[name], err_msg=name)
        if name not in ("jacobian_u_csc",):  # df/du of this model holds no parameter
            assert not np.array_equal(after[name], before[name]), name
    np.testing.assert_array_equal(_closed_loop(used, changed), _closed_loop(build_library(changed), changed))
    assert not np.array_equal(_closed_loop(used, changed), loop_before)
    numeric = linearise(changed).numeric(changed.graph.parameter_values)
    expected = numeric.A @ x + numeric.B @ u
    np.testing.assert_allclose(after["rhs"], expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    np.testing.assert_allclose(after["jacobian_x_csc"], numeric.A, rtol=1e-13)


def test_a_refused_value_leaves_the_derived_coefficients_of_the_old_ones():
    system = compile_model()
    compiled = build_library(system)
    x, u = np.linspace(1, 2, 10) * 1e-3, np.array([10.0, 1.0])
    reference = compiled.rhs(x, u)
    with pytest.raises(Exception, match="C_k"):
        compiled.set_parameters(C_k=-1.0)
    np.testing.assert_array_equal(compiled.rhs(x, u), reference)


def test_the_generated_rhs_of_the_paper_model_divides_nowhere():
    """Every quotient of parameters (1/C_a, R_w/I_w, ...) is a derived coefficient: the RHS is products and sums."""
    generated = model_functions(compile_model(), "ehspcs")
    rhs = next(f for f in generated.functions if f.signature.startswith("void ehspcs_rhs("))
    assert rhs.body and not any("/" in line for line in rhs.body)
    assert any("/" in line for line in generated.params_update)


def test_hoisting_splits_products_and_sums_into_parameter_and_state_parts():
    a, b, c, x, y = sympy.symbols("a b c x y")
    table = CoefficientTable(frozenset({a, b, c}))
    hoisted = hoist([-x * a / b + y * c + a * b, sympy.sin(x / c), x * a], table)
    assert set(table.expressions) == {-a / b, a * b, 1 / c}  # y*c and x*a keep their single parameter
    values = {a: 1.5, b: -4.0, c: 0.3, x: 0.7, y: -2.0}
    derived = {symbol: expression.subs(values) for expression, symbol in table.symbols.items()}
    original = [-x * a / b + y * c + a * b, sympy.sin(x / c), x * a]
    for before, after in zip(original, hoisted):
        assert abs(float(before.subs(values)) - float(after.subs(derived).subs(values))) < 1e-12
