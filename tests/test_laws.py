"""Constitutive laws are checked for the values they run with, and non-smooth laws linearise or are reported.

Oracles: slopes and matrix entries computed by hand from the laws, and
central differences of the lambdified right-hand side.
"""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.errors import ModelError
from ehspcs_sym.laws import law_problems
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import NonSmoothError, linearise, partial_derivative
from tests.test_bad_models import GOOD

TANK = """\
format = "ehspcs-bondgraph/1"
name = "tank"
bonds = ["Q -> j0", "j0 -> C1", "j0 -> R1"]
[parameters]
C = { value = 1e-9, unit = "m^3/Pa" }
G = { value = 1e-5, unit = "m^3/s/Pa^(1/2)" }
p_cr = { value = 1e4, unit = "Pa" }
[inputs]
Q = { unit = "m^3/s" }
[elements]
Q  = { kind = "Sf", input = "Q" }
j0 = { kind = "0" }
C1 = { kind = "C", value = "C", state = "V" }
R1 = { kind = "R", flow = "LAW" }
[outputs]
p = "e(C1)"
"""
ORIFICE = "G*sign(e(R1))*sqrt(abs(e(R1)))"
REGULARISED = "G*e(R1)/(e(R1)**2 + p_cr**2)**(1/4)"


def tank(law: str):
    return compile_graph(parse_model(TANK.replace("LAW", law), source="tank.toml"))


def law_model(effort: str, r_value: float):
    text = GOOD.replace('R1 = { kind = "R", value = "R" }', f'R1 = {{ kind = "R", effort = "{effort}" }}')
    return parse_model(text.replace("R = 10.0", f"R = {r_value!r}"), source="rlc.toml")


def test_a_resistor_law_with_a_negative_slope_is_refused_like_a_negative_value():
    with pytest.raises(ModelError, match=r"element 'R1': the slope de/df\(R1\) of its law is -10 .*passivity"):
        compile_graph(law_model("R*f(R1)", -10.0))
    system = compile_graph(law_model("R*f(R1)", 10.0))
    # A[p_L, p_L] = -R/L by hand
    assert linearise(system).numeric(system.graph.parameter_values).A[0, 0] == pytest.approx(-10.0 / 0.5)


def test_the_check_takes_any_parameter_set():
    system = compile_graph(law_model("R*f(R1) + R**3*f(R1)**3", 2.0))
    assert law_problems(system) == []
    assert law_problems(system, {"R": 3.0}) == []
    # slope at f = 0 is R: negative for R = -1, whatever the cubic term does
    assert any("slope" in p and "is -1 " in p for p in law_problems(system, {"R": -1.0}))
    assert any("not finite" in p for p in law_problems(system, {"R": math.inf}))
    assert "'nope' is not a parameter" in law_problems(system, {"nope": 1.0})[0]


def test_the_slope_is_taken_at_the_operating_point(tmp_path, capsys):
    """e = R*f - R*f**3/3 is passive near 0 (slope R) and not at f = 2 (slope R*(1 - 4) < 0)."""
    model = tmp_path / "soft.toml"
    text = GOOD.replace('R1 = { kind = "R", value = "R" }', 'R1 = { kind = "R", effort = "R*f(R1) - R*f(R1)**3/3" }')
    model.write_text(text)
    assert main(["inspect", str(model)]) == 0
    capsys.readouterr()
    # f(R1) = p_L/L, so p_L = 1 gives f = 2
    assert main(["inspect", str(model), "--at", "p_L=1"]) == 2
    err = capsys.readouterr().err
    assert "slope de/df(R1) of its law is -30 at the operating point (f(R1) = 2)" in err
    assert main(["inspect", str(model), "--at", "p_L=0.25"]) == 0


@pytest.mark.parametrize("effort, side", [("R*f(R1)**2", "just below"), ("-R*f(R1)**2", "just above"), ("-R*f(R1)**3", "on both sides of")])
def test_a_slope_of_zero_at_the_point_is_named_with_the_side_that_falls(effort, side):
    """e = R f^2 at f = 0: slope 0 there, negative just below it. The message gave the one-sided slope's value,
    -2e-39, which is only the size of the step it is taken at; it says the slope at the point and the side."""
    with pytest.raises(ModelError) as refused:
        compile_graph(law_model(effort, 10.0))
    message = str(refused.value)
    assert (f"the slope de/df(R1) of its law is 0 at the operating point (f(R1) = 0) and negative {side} it: "
            "a resistor must not generate power (passivity)") in message
    assert "e-" not in message


def test_set_is_checked_as_strictly_as_the_file(tmp_path, capsys):
    model = tmp_path / "law.toml"
    model.write_text(GOOD.replace('R1 = { kind = "R", value = "R" }', 'R1 = { kind = "R", flow = "e(R1)/R" }'))
    assert main(["inspect", str(model)]) == 0
    capsys.readouterr()
    assert main(["inspect", str(model), "--set", "R=0"]) == 2
    assert "its law divides by zero: R is 0" in capsys.readouterr().err
    assert main(["generate", str(model), "--set", "R=-1", "--out", str(tmp_path / "out")]) == 2
    assert "passivity" in capsys.readouterr().err and not (tmp_path / "out").exists()


def test_negative_damping_of_the_paper_model_is_refused_before_simulating(tmp_path, capsys):
    assert main(["simulate", "--set", "B_m=-50", "--t-end", "0.01", "--csv", str(tmp_path / "out.csv")]) == 2
    assert "parameter 'B_m' (pmsm 'motor': viscous damping of the rotor) must not be negative" in capsys.readouterr().err
    assert not (tmp_path / "out.csv").exists()


def test_a_solved_division_that_cancels_is_not_refused():
    """The rigid EHSPCS solves the external leakage (k_ep = 0) for its effort, but the division cancels."""
    from pathlib import Path

    from ehspcs_sym.model.format import load_model

    system = compile_graph(load_model(Path(__file__).parent / "data" / "models" / "rigid_ehspcs.toml"))
    assert not any(expr.has(sympy.Symbol("pump_k_ep", real=True)) for expr in system.rhs)


def test_the_turbulent_orifice_linearises_away_from_zero_and_is_reported_at_zero():
    system = tank(ORIFICE)
    with pytest.raises(NonSmoothError, match=r"tank.toml: A\[V, V\] .*'R1' has no derivative there .*not finite"):
        linearise(system)
    C, G = 1e-9, 1e-5
    for volume in (1e-9, -4e-9):  # p = V/C = 1 Pa and -4 Pa
        A = linearise(system, {"V": volume}).numeric(system.graph.parameter_values).A
        p = volume / C
        assert A[0, 0] == pytest.approx(-G / (2 * C * math.sqrt(abs(p))), rel=1e-12)  # d/dV of -G sign(p) sqrt|p|


def test_the_regularised_orifice_linearises_at_zero():
    system = tank(REGULARISED)
    A = linearise(system).numeric(system.graph.parameter_values).A
    assert A[0, 0] == pytest.approx(-1e-5 / (1e-9 * math.sqrt(1e4)), rel=1e-12)  # -G/(C sqrt(p_cr))


def test_a_kink_is_reported_and_the_one_sided_slopes_named(capsys):
    system = tank("G*max(e(R1), 0) + 1e-3*G*min(e(R1), 0)")
    with pytest.raises(NonSmoothError, match="-10 on one side and -10000 on the other"):
        linearise(system)
    assert linearise(system, {"V": 1e-12}).numeric(system.graph.parameter_values).A[0, 0] == pytest.approx(-1e4)
    assert linearise(system, {"V": -1e-12}).numeric(system.graph.parameter_values).A[0, 0] == pytest.approx(-10.0)


def test_the_orifice_generates_c_that_compiles(tmp_path):
    import subprocess

    model = tmp_path / "tank.toml"
    model.write_text(TANK.replace("LAW", ORIFICE))
    assert main(["generate", str(model), "--out", str(tmp_path / "gen")]) == 0
    source = (tmp_path / "gen" / "tank.c").read_text()
    assert "Derivative" not in source and "DiracDelta" not in source
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-pedantic", "-c", "tank.c"], cwd=tmp_path / "gen", check=True)


x, y, c = sympy.symbols("x y c", real=True)


@pytest.mark.parametrize(
    "expression",
    [
        sympy.sign(x / c) * sympy.sqrt(sympy.Abs(x / c)),
        sympy.Max(x, y) * x,
        sympy.Min(x, 2 * x, y),
        sympy.Abs(x * y) ** 3,
        x**y + sympy.exp(x**2) * sympy.tanh(x),
        sympy.atan(x) / (x**2 + 1) ** sympy.Rational(1, 4),
    ],
)
def test_partial_derivative_matches_central_differences_away_from_kinks(expression):
    derivative = partial_derivative(expression, x)
    assert not derivative.has(sympy.Derivative, sympy.DiracDelta)
    f = sympy.lambdify((x, y, c), expression, "math")
    df = sympy.lambdify((x, y, c), derivative, "math")
    for point in ((0.7, 0.3, 2.0), (-0.4, 1.3, 0.5), (1.9, -0.8, 3.0)):
        h = 1e-6
        central = (f(point[0] + h, *point[1:]) - f(point[0] - h, *point[1:])) / (2 * h)
        assert df(*point) == pytest.approx(central, rel=1e-6, abs=1e-9)


def test_a_falling_friction_branch_is_warned_of_as_incrementally_active_not_as_generating(caplog):
    """The rig's Stribeck seal friction at v = 0.02 m/s (P4 = 3) falls with the speed (slope -2989 N s/m), but its
    power F v stays positive: the message said the resistor 'must not generate power', which this law does not.
    At a chosen --at the linearisation there is legitimate (locally active): one warning line, not a refusal."""
    with caplog.at_level(logging.WARNING):
        assert main(["inspect", "ehspcs_rig", "--json", "--at", "P4=3"]) == 0
    err = "".join(f"{record.getMessage()}\n" for record in caplog.records if record.levelno >= logging.WARNING)
    assert "locally active" in err and "element 'seal_friction': the slope de/df(seal_friction) of its law is -2989" in err
    assert "a negative incremental resistance" in err and "must not generate power" not in err and err.count("\n") == 1
