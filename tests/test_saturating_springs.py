"""Saturating (tanh-type) spring laws through code generation and the energy paths (tester's nlc model).

a. Every function a derived energy can contain translates to CasADi (checked against sympy's value),
   and one that cannot names the model file and the element.
b. The derived energy of ``k*x0*tanh(xs/x0)**3`` is real (sympy's has ``log(tanh**2 - 1) + I*pi``), 0 at 0,
   with the law as its derivative; a complex integral without a real form is refused naming the element,
   and sympy's ``I`` never reaches C or CasADi.
c. The energy check does not lose to cancellation at small states (the exact energy of the tanh^3 law is
   accepted) and prints numbers that differ when it refuses.
d. The derived ``log(cosh(z))`` is evaluated without overflow by numpy, the C printer and CasADi (checked at
   z = 1e4 and at small z against mpmath), and ``energy`` of a screw axis with x0 = 1e-6 runs.
e. A linear R of value 0 is accepted in resistance causality (e = R*f: an undamped oscillator, the same
   run as the law b*f(damper) at b = 0) and refused in conductance causality (f = e/R), naming the element.
"""

from __future__ import annotations

import ctypes
import math
import re
import subprocess
from pathlib import Path

import casadi
import mpmath
import numpy as np
import pytest
import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.codegen import casadi_functions
from ehspcs_sym.codegen.build import compiler
from ehspcs_sym.codegen.casadi_functions import to_casadi
from ehspcs_sym.codegen.printer import CPrinter
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.log_cosh import log_cosh
from ehspcs_sym.pipeline import compile_model

NLC = (Path(__file__).parent / "data" / "nlc.toml").read_text()
"""A mass on a saturating spring with a damper (the tester's model), read by tests/test_energy_scan.py too."""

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
    monkeypatch.delitem(casadi_functions._FUNCTIONS, sympy.cosh)  # a stated energy is taken as written
    path = _model(tmp_path, extra=', energy = "k*x0*log(cosh(xs/x0))"')
    assert main(["generate", str(path), "--out", str(tmp_path / "g")]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "nlc.toml: element 'spring'" in message and "cosh" in message, message


CUBE = "k*x0*tanh(xs/x0)**3"


def test_the_derived_energy_of_a_tanh_cubed_spring_is_real_zero_at_zero_and_integrates_the_law(tmp_path):
    system = compile_model(_model(tmp_path, CUBE))
    energy = system.stored_energy[system.storages.index("spring")]
    xs, k, x0 = (make_symbol(n) for n in ("xs", "k", "x0"))
    assert not energy.has(sympy.I), energy
    assert sympy.simplify(sympy.diff(energy, xs) - k * x0 * sympy.tanh(xs / x0) ** 3) == 0
    assert energy.xreplace({xs: 0}) == 0
    evaluate = sympy.lambdify([xs, k, x0], energy, "mpmath")
    for state in (-0.7, -0.05, 1e-4, 0.03, 0.2, 1.5):
        value = evaluate(state, 100.0, 0.1)
        assert isinstance(value, float) or value.imag == 0
        assert math.isfinite(float(value)) and float(value) > 0, (state, value)


@pytest.mark.parametrize("command", [["generate", "--out", "g"], ["simulate", "--input", "F=1", "--t-end", "0.05"]])
def test_a_tanh_cubed_spring_generates_and_simulates(tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    path = _model(tmp_path, CUBE)
    assert main([command[0], str(path), *command[1:]]) == 0, capsys.readouterr().err


def test_a_complex_integral_without_a_real_form_is_refused_naming_the_element(tmp_path, capsys, monkeypatch):
    from ehspcs_sym import energy_law

    monkeypatch.setattr(energy_law, "real_energy", lambda energy, state: None)
    assert main(["inspect", str(_model(tmp_path, CUBE))]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "nlc.toml: element 'spring'" in message and "complex" in message, message
    assert 'energy = "..."' in message


def test_the_c_printer_refuses_a_complex_constant_in_one_line():
    with pytest.raises(CodegenError) as caught:
        CPrinter({X: "x[0]"}).expression(X + sympy.I * sympy.pi / 2)
    assert "\n" not in str(caught.value) and "complex" in str(caught.value)
    with pytest.raises(CodegenError) as caught:
        CPrinter({X: "x[0]"}).block([("y", sympy.log(X) * (1 + sympy.I))])
    assert "complex" in str(caught.value)


def test_casadi_refuses_a_complex_constant_in_one_line():
    with pytest.raises(CodegenError, match="complex"):
        to_casadi(X + sympy.I, {X: casadi.SX.sym("x")})


EXACT_CUBE_ENERGY = ', energy = "k*x0**2*(log((exp(xs/x0) + exp(-xs/x0))/2) - tanh(xs/x0)**2/2)"'


def test_the_exact_energy_of_the_tanh_cubed_law_is_accepted(tmp_path, capsys):
    assert main(["inspect", str(_model(tmp_path, CUBE, EXACT_CUBE_ENERGY))]) == 0, capsys.readouterr().err


@pytest.mark.parametrize("effort, energy", [
    (CUBE, EXACT_CUBE_ENERGY.replace("**2/2)", "**2/2.000001)")),  # wrong by 1e-6 of a term: seen at small xs
    ("k*xs", ', energy = "k*xs**2/2*(1 + 1e-8)"'),  # 1.00000001 against 1: equal at 6 digits
])
def test_a_wrong_energy_is_refused_with_two_numbers_that_differ(tmp_path, capsys, effort, energy):
    assert main(["inspect", str(_model(tmp_path, effort, energy))]) == 2
    message = capsys.readouterr().err.strip()
    found = re.search(r"its derivative (\S+) differs from the law (\S+) at", message)
    assert found and found.group(1) != found.group(2), message


POINTS = (1e4, -1e4, 800.0, 25.0, 20.0, 19.999, 3.0, -0.7, 1e-3, 1e-9, -1e-9, 0.0)


def _exact_log_cosh(z: float) -> float:
    with mpmath.workdps(50):
        return float(mpmath.log(mpmath.cosh(mpmath.mpf(z))))


def _close(computed: float, z: float) -> bool:
    return math.isclose(computed, _exact_log_cosh(z), rel_tol=4e-16, abs_tol=1e-300)


def test_the_tanh_springs_derived_energy_is_written_with_log_cosh(tmp_path):
    system = compile_model(_model(tmp_path))
    xs, k, x0 = (make_symbol(n) for n in ("xs", "k", "x0"))
    assert system.stored_energy[system.storages.index("spring")] == k * x0 * log_cosh(xs / x0)
    assert sympy.diff(log_cosh(X), X) == sympy.tanh(X) and log_cosh(0) == 0


def test_numpy_and_math_evaluate_log_cosh_at_1e4_as_mpmath():
    for module in ("numpy", "math"):
        function = sympy.lambdify([X], 3 * log_cosh(X / 2), module)
        for z in POINTS:
            assert _close(function(2 * z) / 3, z), (module, z)
    array = sympy.lambdify([X], log_cosh(X), "numpy")(np.array(POINTS))
    assert all(_close(value, z) for value, z in zip(array, POINTS))
    with mpmath.workdps(30):
        assert sympy.lambdify([X], log_cosh(X), "mpmath")(mpmath.mpf(10000)) == mpmath.log(mpmath.cosh(mpmath.mpf(10000)))
    assert math.isclose(float(log_cosh(sympy.Float(1e4)).evalf(30)), _exact_log_cosh(1e4), rel_tol=1e-15)


def test_the_c_printer_evaluates_log_cosh_at_1e4_as_mpmath(tmp_path):
    source = f"#include <math.h>\ndouble f(double x);\ndouble f(double x) {{ return {CPrinter({X: 'x'}).expression(log_cosh(X))}; }}\n"
    (tmp_path / "lc.c").write_text(source)
    result = subprocess.run([*compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC", "-shared",
                             "lc.c", "-o", "liblc.so", "-lm"], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    function = ctypes.CDLL(str(tmp_path / "liblc.so")).f
    function.argtypes, function.restype = [ctypes.c_double], ctypes.c_double
    for z in POINTS:
        assert _close(function(z), z), z


def test_casadi_evaluates_log_cosh_at_1e4_as_mpmath():
    x = casadi.SX.sym("x")
    function = casadi.Function("f", [x], [to_casadi(log_cosh(X), {X: x})])
    for z in POINTS:
        assert _close(float(function(z)), z), z


SCREW = Path(__file__).parent / "data" / "models" / "motor_screw_spring.toml"


def test_energy_of_a_screw_axis_with_a_micrometre_saturating_spring_runs(tmp_path, capsys):
    text = SCREW.read_text().replace('k = { value = 100.0, unit = "kN/m" }', 'Fk = { value = 50.0, unit = "N" }\nx0 = { value = 1e-6, unit = "m" }')
    text = text.replace('Ck = { kind = "C", value = "1/k", state = "x" }', 'Ck = { kind = "C", effort = "Fk*tanh(x/x0)", state = "x" }')
    assert "Fk*tanh" in text and "Fk = " in text
    path = tmp_path / "screw.toml"
    path.write_text(text)
    assert main(["energy", str(path), "--json"]) == 0, capsys.readouterr().err


CONDUCTANCE = """\
format = "ehspcs-bondgraph/1"
name = "cond"
bonds = ["S -> j", "j -> c", "j -> r"]
[parameters]
Cv = 1.0
Rv = 2.0
[inputs]
Q = { unit = "m^3/s" }
[elements]
S = { kind = "Sf", input = "Q" }
j = { kind = "0" }
c = { kind = "C", value = "Cv", state = "q" }
r = { kind = "R", value = "Rv" }
[outputs]
P = "q"
"""


def _final_position(capsys, path: Path, *options: str) -> str:
    assert main(["simulate", str(path), "--input", "F=1", "--t-end", "0.5", *options]) == 0, capsys.readouterr().err
    return capsys.readouterr().out.strip().rsplit("pos = ", 1)[1]


def test_a_zero_resistance_in_resistance_causality_runs_as_the_same_law_does(tmp_path, capsys):
    linear = _model(tmp_path)
    (tmp_path / "law").mkdir()
    law = tmp_path / "law" / "nlc.toml"
    law.write_text(linear.read_text().replace('damper = { kind = "R", value = "b" }', 'damper = { kind = "R", effort = "b*f(damper)" }'))
    written = tmp_path / "zero" / "nlc.toml"
    written.parent.mkdir()
    written.write_text(linear.read_text().replace("\nb = 1.0", "\nb = 0"))
    undamped = _final_position(capsys, law, "--set", "b=0")
    assert _final_position(capsys, linear, "--set", "b=0") == undamped
    assert _final_position(capsys, written) == undamped
    assert _final_position(capsys, linear) != undamped


@pytest.mark.parametrize("options", [["--set", "Rv=0"], []])
def test_a_zero_resistance_in_conductance_causality_is_refused_naming_the_element(tmp_path, capsys, options):
    path = tmp_path / "cond.toml"
    path.write_text(CONDUCTANCE if options else CONDUCTANCE.replace("Rv = 2.0", "Rv = 0.0"))
    assert main(["simulate", str(path), "--input", "Q=1", *options]) == 2
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and "element 'r'" in message and "conductance causality (f = e/R)" in message, message


def test_a_negative_resistance_is_still_refused(tmp_path, capsys):
    assert main(["simulate", str(_model(tmp_path)), "--input", "F=1", "--set", "b=-1"]) == 2
    assert "resistance must be not negative (0 allowed: it sets its effort, e = R*f), got -1" in capsys.readouterr().err
