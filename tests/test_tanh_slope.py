"""The slope of a saturated ``tanh`` law keeps its digits: ``d tanh(u)/du = sech(u)**2``, not ``1 - tanh(u)**2``.

A mass of 1 kg against the friction ``F_c*tanh(v/v_s)`` (``F_c = 100 N``, ``v_s = 1 um/s``,
``tests/data/models/friction_mass.toml``) sliding at ``p/m = u v_s``: ``A[p, p] = -F_c/(m v_s) sech(u)**2``.
With ``1 - tanh(u)**2`` evaluated in doubles the eigenvalue at ``u = 18`` was -8.88178e-08 where it is
-9.27809e-08 (4.3 % off), and 0 from ``u = 19.1`` on.  Oracle: mpmath at 50 digits.
"""

from __future__ import annotations

import json
from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.derivatives import parameter_derivative, partial_derivative
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.sech_squared import sech_squared
from ehspcs_sym.statespace import linearise

MODEL = Path(__file__).parent / "data" / "models" / "friction_mass.toml"
F_C, M, V_S = 100, 1, mpmath.mpf("1e-6")


def _eigenvalue(p: float) -> mpmath.mpf:
    """``-F_c/(m v_s) sech(p/(m v_s))**2`` of the point ``p`` (a double), at 50 digits."""
    with mpmath.workdps(50):
        return -F_C / (M * V_S) * mpmath.sech(mpmath.mpf(p) / (M * V_S)) ** 2


def _json(capsys, *arguments) -> dict:
    assert main([*arguments, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize("p", [1.5e-5, 1.8e-5, 2.5e-5])
def test_the_eigenvalue_of_a_sliding_friction_is_its_slope_to_the_last_digits(capsys, p):
    """-3.74305e-05 (was -3.74367e-05), -9.27809e-08 (was -8.88178e-08), -7.715e-14 (was 0)."""
    modes = _json(capsys, "analyse", str(MODEL), "--at", f"p={p}", "--output", "v")["modes"]
    moving = [m["eigenvalue_re"] for m in modes if m["eigenvalue_re"] != 0]
    assert len(moving) == 1
    assert moving[0] == pytest.approx(float(_eigenvalue(p)), rel=1e-12)


def test_the_frequency_response_of_a_sliding_friction_is_its_first_order_lag(capsys):
    """F -> v is ``(1/m)/(j w - a)``: |G| at the first frequency 1.0725e7 (was 1.12e7, from a 4.3 % wrong a)."""
    response = _json(capsys, "analyse", str(MODEL), "--at", "p=1.8e-5", "--output", "v")["frequency_response"]
    a = _eigenvalue(1.8e-5)
    for f, magnitude in zip(response["frequency_Hz"], response["magnitude"]):
        with mpmath.workdps(50):
            expected = abs(1 / (M * (2j * mpmath.pi * f - a)))
        assert magnitude == pytest.approx(float(expected), rel=1e-12)


def test_the_normalised_sensitivity_of_a_slope_proportional_to_f_c_is_one(capsys):
    """lambda is proportional to F_c: (F_c/|lambda|) d|lambda|/dF_c = 1 (was 1.045), dlambda/dF_c = lambda/F_c."""
    modes = _json(capsys, "sensitivity", str(MODEL), "--wrt", "F_c", "--at", "p=1.8e-5")["modes"]
    (moving,) = [m for m in modes if m["eigenvalue_re"] != 0]
    assert moving["eigenvalue_re"] == pytest.approx(float(_eigenvalue(1.8e-5)), rel=1e-12)
    assert moving["normalised"]["F_c"] == pytest.approx(1.0, abs=1e-12)
    assert moving["d_re"]["F_c"] == pytest.approx(float(_eigenvalue(1.8e-5) / F_C), rel=1e-12)


def test_the_generated_c_jacobian_of_a_saturated_tanh_keeps_its_digits():
    """jacobian_x of the C library at u = 18, 25, 300 (below 1e-250) and 1000 (below every double: 0, not NaN)."""
    from ehspcs_sym.codegen.build import build_library

    system = compile_model(MODEL)
    compiled = build_library(system)
    column = [s.name for s in system.states].index("p")
    for u in (18.0, 25.0, 300.0, 1000.0):
        p = u * 1e-6
        x = np.zeros(len(system.states))
        x[column] = p
        jacobian = compiled.jacobian_x(x, np.zeros(len(system.inputs)))
        assert np.all(np.isfinite(jacobian))
        assert jacobian[column, column] == pytest.approx(float(_eigenvalue(p)), rel=1e-12, abs=0.0)


def test_the_casadi_jacobian_of_a_saturated_tanh_keeps_its_digits():
    """CasADi's own derivative of its ``tanh`` is ``1 - sq(tanh)``: the library's CasADi functions write
    ``tanh`` so that CasADi differentiates it into ``sech**2`` (:func:`ehspcs_sym.sech_squared.casadi_tanh`)."""
    from ehspcs_sym.codegen.casadi_functions import casadi_functions

    system = compile_model(MODEL)
    functions = {f.name().rsplit("_casadi_", 1)[1]: f for f in casadi_functions(system, "coulomb")}
    column = [s.name for s in system.states].index("p")
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    for u in (0.0, 1e-9, 0.5, 18.0, -18.0, 25.0, 300.0, 1000.0, -1000.0):
        x = np.zeros(len(system.states))
        x[column] = u * 1e-6
        rate = float(np.array(functions["rhs"](x, np.zeros(len(system.inputs)), parameters)).ravel()[column])
        jacobian = np.array(functions["jacobian_x"](x, np.zeros(len(system.inputs)), parameters))
        with mpmath.workdps(50):
            assert rate == pytest.approx(float(-F_C * mpmath.tanh(mpmath.mpf(x[column]) / V_S)), rel=4e-16, abs=0.0)
        assert jacobian[column, column] == pytest.approx(float(_eigenvalue(x[column])), rel=1e-12, abs=0.0)


def test_every_derivative_of_tanh_is_sech_squared():
    """partial_derivative, parameter_derivative and their second derivatives: no 1 - tanh**2 anywhere."""
    v, v_s = sympy.symbols("v v_s", positive=True)
    law = 100 * sympy.tanh(v / v_s)
    slope = partial_derivative(law, v)
    assert slope == 100 * sech_squared(v / v_s) / v_s
    by_width = parameter_derivative(law, v_s, {"v": 1.8e-5, "v_s": 1e-6}, "law")
    assert not slope.has(sympy.tanh) and not by_width.has(sympy.tanh)
    assert partial_derivative(slope, v) == -200 * sympy.tanh(v / v_s) * sech_squared(v / v_s) / v_s**2
    with mpmath.workdps(50):
        expected = 100 * mpmath.mpf("1.8e-5") / mpmath.mpf("1e-6") ** 2 * -mpmath.sech(18) ** 2
    assert float(by_width.subs({v: 1.8e-5, v_s: 1e-6})) == pytest.approx(float(expected), rel=1e-12)


@pytest.mark.parametrize("z", [0.0, 1e-300, 1e-8, 0.7, -3.0, 18.0, 19.5, -40.0, 350.0, 800.0, -1e300])
def test_sech_squared_in_doubles_is_mpmaths(z):
    """lambdify (numpy, math) and the sympy value: a few units in the last place, the limit 0 below every double."""
    from ehspcs_sym.lambdified import lambdified

    with mpmath.workdps(50):
        expected = float(mpmath.sech(mpmath.mpf(z)) ** 2)
    symbol = sympy.Symbol("z", real=True)
    for modules in ("numpy", "math"):
        assert lambdified([symbol], sech_squared(symbol), modules)(z) == pytest.approx(expected, rel=1e-15, abs=0.0)
    if abs(z) < 700:
        assert float(sech_squared(sympy.Float(z))) == pytest.approx(expected, rel=1e-15, abs=0.0)


def test_a_slope_below_every_double_is_linearised_as_zero_not_refused():
    """At u = 1000 the slope is -1.03e-860: the entry is 0 (its scale F_c/(m v_s) = 1e8 is a double), not an underflow
    refusal; ``1/(R*C)`` underflowing by the model's scales is still refused (tests/test_statespace*)."""
    system = compile_model(MODEL)
    numeric = linearise(system, {"p": 1e-3}).numeric(system.graph.parameter_values)
    column = [s.name for s in system.states].index("p")
    assert numeric.A[column, column] == 0.0
