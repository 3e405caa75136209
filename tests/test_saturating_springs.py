"""Saturating (tanh-type) spring laws through code generation and the energy paths (tester's nlc model).

a. Every function a derived energy can contain translates to CasADi (checked against sympy's value),
   and one that cannot names the model file and the element.
"""

from __future__ import annotations

import math
from pathlib import Path

import casadi
import pytest
import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.codegen import casadi_functions
from ehspcs_sym.codegen.casadi_functions import to_casadi

NLC = """\
format = "ehspcs-bondgraph/1"
name = "nlc"
bonds = ["F -> v", "v -> mass", "v -> spring", "v -> damper"]
[parameters]
m = 1.0
k = 100.0
x0 = 0.1
b = 1.0
[inputs]
F = { unit = "N" }
[elements]
F = { kind = "Se", input = "F" }
v = { kind = "1" }
mass = { kind = "I", value = "m", state = "p" }
spring = { kind = "C", effort = "k*tanh(xs/x0)", state = "xs" }
damper = { kind = "R", value = "b" }
[outputs]
pos = "xs"
"""

X = sympy.Symbol("x", real=True)


def _model(tmp_path: Path, effort: str = "k*tanh(xs/x0)", extra: str = "", **values: str) -> Path:
    text = NLC.replace('effort = "k*tanh(xs/x0)"', f'effort = "{effort}"{extra}')
    for name, value in values.items():
        text = text.replace(f"\n{name} = ", f"\n{name} = {value} #", 1)
    path = tmp_path / "nlc.toml"
    path.write_text(text)
    return path


# (function, points inside its real domain)
FUNCTIONS = [
    (sympy.sinh(X), (-3.0, 0.2, 5.0)), (sympy.cosh(X), (-3.0, 0.2, 5.0)), (sympy.tanh(X), (-3.0, 0.2, 5.0)),
    (sympy.asinh(X), (-3.0, 0.2, 5.0)), (sympy.acosh(X), (1.0, 1.5, 40.0)), (sympy.atanh(X), (-0.9, 0.2, 0.5)),
    (sympy.log(X), (0.3, 1.0, 7.0)), (sympy.exp(X), (-3.0, 0.2, 5.0)), (sympy.sqrt(X), (0.3, 2.0, 9.0)),
    (sympy.atan(X), (-3.0, 0.2, 5.0)), (sympy.sin(X), (-3.0, 0.2, 5.0)), (sympy.cos(X), (-3.0, 0.2, 5.0)),
    (sympy.tan(X), (-1.0, 0.2, 1.3)), (sympy.asin(X), (-0.9, 0.2, 0.5)), (sympy.acos(X), (-0.9, 0.2, 0.5)),
    (sympy.erf(X), (-2.0, 0.2, 1.0)), (sympy.Abs(X), (-2.0, 0.2, 1.0)), (sympy.sign(X), (-2.0, 0.2, 1.0)),
    (sympy.Min(X, 1), (-2.0, 0.2, 3.0)), (sympy.Max(X, 1), (-2.0, 0.2, 3.0)), (X**sympy.Rational(3, 2), (0.3, 2.0)),
    (sympy.Piecewise((X**2, X < 0), (sympy.log(1 + X), X <= 1), (X, True)), (-2.0, 0.5, 3.0)),
    (sympy.Piecewise((1, (X > 0) & (X < 1)), (0, True)), (-2.0, 0.5, 3.0)),
]


@pytest.mark.parametrize("expression, points", FUNCTIONS, ids=[str(f) for f, _ in FUNCTIONS])
def test_every_function_of_a_derived_energy_translates_to_casadi_with_sympys_value(expression, points):
    x = casadi.SX.sym("x")
    function = casadi.Function("f", [x], [to_casadi(expression, {X: x})])
    for point in points:
        expected = float(expression.subs(X, point).evalf(30))
        assert math.isclose(float(function(point)), expected, rel_tol=1e-14, abs_tol=1e-300), (expression, point)


def test_the_log_cosh_energy_of_a_tanh_spring_generates(tmp_path, capsys):
    assert main(["generate", str(_model(tmp_path)), "--out", str(tmp_path / "g")]) == 0
    assert (tmp_path / "g" / "nlc_casadi.c").exists()


def test_an_untranslatable_function_names_the_file_and_the_element(tmp_path, capsys, monkeypatch):
    monkeypatch.delitem(casadi_functions._FUNCTIONS, sympy.cosh)
    assert main(["generate", str(_model(tmp_path)), "--out", str(tmp_path / "g")]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "nlc.toml: element 'spring'" in message and "cosh" in message, message
