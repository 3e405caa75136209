"""Models whose decimal literals meet a merged storage, and the constant pi: compiled C = numpy = hand.

A load inertia behind a gear (or a screw) of a decimal ratio is merged into
the motor inertia; sympy's exact arithmetic then carries integers such as
152415787526596567801 (``1.2345678901**2 * 10**20``), which the generated C
once printed bare and gcc truncated.  Each model is checked three ways: the
generated C (Radau step, powers of the energy balance), the numpy exact
zero-order hold, and the two-state model written by hand (motor current i,
motor speed w; inertia and friction of the load referred to the motor by
the square of the ratio n):

    L di/dt = U - R i - K w,    (Jm + n**2 JL) dw/dt = K i - (bm + n**2 bL) w - n T_load.
"""

from __future__ import annotations

import math
import re
import subprocess

import numpy as np
import pytest
import scipy.linalg
import sympy

from ehspcs_sym.codegen.build import build_library, compiler
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.casadi_functions import casadi_functions
from ehspcs_sym.model.expressions import ExpressionError, Scope, parse_expression
from ehspcs_sym.power_balance import balance_powers
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_signal
from tests.conftest import compile_text

GEAR = """
format = "ehspcs-bondgraph/1"
name = "gear_literal"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> gy", "gy -> jm", "jm -> Jm", "jm -> bm", "jm -> tf",
         "tf -> jl", "jl -> JL", "jl -> bl"]
[parameters]
R = 1.2
L = 3.5e-3
K = 0.08
Jm = 2.5e-4
bm = 1e-4
r = 0.1
JL = 0.05
bL = 0.02
[inputs]
U = { unit = "V" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R" }
La = { kind = "I", value = "L", state = "lam" }
gy = { kind = "GY", value = "K" }
jm = { kind = "1" }
Jm = { kind = "I", value = "Jm", state = "pm" }
bm = { kind = "R", value = "bm" }
tf = { kind = "TF", value = "r*1.2345678901" }
jl = { kind = "1" }
JL = { kind = "I", value = "JL", state = "pl" }
bl = { kind = "R", value = "bL" }
[outputs]
i = "f(La)"
wm = "f(Jm)"
"""

SCREW = """
format = "ehspcs-bondgraph/1"
name = "screw_literal"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> gy", "gy -> jm", "jm -> Jm", "jm -> bm", "jm -> sc",
         "sc -> jl", "jl -> ml", "jl -> bl", "jl -> SF", "jl -> Sg"]
[parameters]
R = 0.8
L = 2e-3
K = 0.12
Jm = 3e-4
bm = 2e-4
lead = 5e-3
M = 20
bL = 500
g0 = 9.81
[inputs]
U = { unit = "V" }
F = { unit = "N" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R" }
La = { kind = "I", value = "L", state = "lam" }
gy = { kind = "GY", value = "K" }
jm = { kind = "1" }
Jm = { kind = "I", value = "Jm", state = "pm" }
bm = { kind = "R", value = "bm" }
sc = { kind = "TF", value = "RATIO" }
jl = { kind = "1" }
ml = { kind = "I", value = "M", state = "pl" }
bl = { kind = "R", value = "bL" }
SF = { kind = "Se", input = "F" }
Sg = { kind = "Se", value = "M*g0" }
[outputs]
v = "f(ml)"
i = "f(La)"
[stages]
elec = "e(SU)*f(SU)"
"""


def _hand_step(A: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """x(t) from rest under the constant input rate b: the exact integral, from expm([[A, b], [0, 0]] t)."""
    block = np.zeros((3, 3))
    block[:2, :2], block[:2, 2] = A, b
    return scipy.linalg.expm(block * t)[:2, 2]


def _numpy(expressions, system):
    """The expressions as a numpy function of (x, u) at the file's parameter values (sympy.lambdify)."""
    values = {sympy.Symbol(n, real=True): v for n, v in system.graph.parameter_values.items()}
    symbols = [*system.state_symbols, *(sympy.Symbol(n, real=True) for n in system.inputs)]
    return sympy.lambdify(symbols, [sympy.sympify(e).xreplace(values) for e in expressions], "numpy")


def test_gear_with_a_decimal_ratio_compiled_c_equals_numpy_and_the_hand_model():
    """U = 10 V from rest for 50 ms: i and w from the generated Radau step, the numpy exact hold and
    the hand model agree to 1e-7 (the Radau step at h = 1e-4 s); the truncated constants gave i wrong by 60 %."""
    system = compile_text(GEAR)
    assert any(abs(n) > 2**64 for e in system.rhs for n in sympy.sympify(e).atoms(sympy.Rational) for n in (n.p, n.q))
    signal = {"U": parse_signal("step(0, 10)")}
    runs = {name: simulate_open_loop(system, signal, system.graph.parameter_values, OpenLoopOptions(0.05, 1e-4, name))
            for name in ("zoh", "radau")}
    R, L, K, Jm, bm, JL, bL, n = 1.2, 3.5e-3, 0.08, 2.5e-4, 1e-4, 0.05, 0.02, 0.1 * 1.2345678901
    Je, be = Jm + n**2 * JL, bm + n**2 * bL
    i, w = _hand_step(np.array([[-R / L, -K / L], [K / Je, -be / Je]]), np.array([10 / L, 0.0]), 0.05)
    for name, run in runs.items():
        assert run.integrator == name
        assert run.output("i")[-1] == pytest.approx(i, rel=1e-7), name
        assert run.output("wm")[-1] == pytest.approx(w, rel=1e-7), name


@pytest.mark.parametrize("ratio", ["lead/(2*3.141592653589793)", "lead/(2*pi)", "lead/(8*atan(1))"])
def test_screw_holding_a_weight_draws_the_hand_current_and_power(ratio):
    """A vertical screw (lead 5 mm) holding M g + F = 396.2 N at rest needs i = (F + M g) lead/(2 pi)/K
    = 2.627 A; under U = R i the motor stands still and draws U i = 5.52 W (11.05 J in 2 s, the
    tester's hand value; the truncated constants gave 25.44 J).  The generated C's state after 0.3 s
    of Radau, its powers of the energy balance and the numpy ones agree with that."""
    system = compile_text(SCREW.replace("RATIO", ratio))
    holding = (200 + 20 * 9.81) * 5e-3 / (2 * math.pi) / 0.12
    voltage = 0.8 * holding
    signals = {"U": parse_signal(repr(voltage)), "F": parse_signal("200")}
    for name in ("zoh", "radau"):
        run = simulate_open_loop(system, signals, system.graph.parameter_values, OpenLoopOptions(0.3, 1e-3, name))
        assert run.output("i")[-1] == pytest.approx(holding, rel=1e-6), name
        assert abs(run.output("v")[-1]) < 1e-8, name
    compiled = build_library(system)
    state, inputs = run.states[-1], np.array([voltage, 200.0])
    powers = compiled.balance_powers(state, inputs)
    expected = np.array(_numpy(balance_powers(system), system)(*state, *inputs), dtype=float)
    np.testing.assert_allclose(powers, expected, rtol=1e-12, atol=1e-12)
    stage = 2 + len(system.resistors)  # the stages follow the sources' sums and the resistors; each source's power last
    assert powers[stage] == pytest.approx(voltage * holding, rel=1e-6)  # the stage elec = e(SU) f(SU)
    point = np.array([0.01, -2e-4])
    np.testing.assert_allclose(compiled.rhs(point, inputs), _numpy(system.rhs, system)(*point, *inputs), rtol=1e-12)


def test_the_gear_models_c_compiles_with_every_warning_an_error(tmp_path):
    """The model's own C (where the printer's numbers are) under -Wall -Wextra -Werror -std=c99 -pedantic."""
    system = compile_text(GEAR)
    files = render_library(system, CLibraryOptions("gear", "test"))
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    code = re.sub(r'"(?:\\.|[^"\\])*"', '""', re.sub(r"/\*.*?\*/", "", files["gear.c"], flags=re.S))
    assert "152415787526596567801" not in code  # no integer literal of it (a rule's text may quote the divisor)
    strict = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", "gear.c"]
    result = subprocess.run([*compiler(), *strict], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[:2000]


RC = """
format = "ehspcs-bondgraph/1"
name = "rc_constant"
bonds = ["E -> j", "j -> R1", "j -> C1"]
[parameters]
R = 1.0
C = 1e-3
[inputs]
E = { unit = "V" }
[elements]
E = { kind = "Se", input = "E" }
j = { kind = "1" }
R1 = { kind = "R", value = "VALUE" }
C1 = { kind = "C", value = "C", state = "q_C" }
[outputs]
vc = "e(C1)"
"""


@pytest.mark.parametrize("value", ["R*atan(1)", "R*pi/4"])
def test_rc_with_pi_in_a_value_charges_as_by_hand(value):
    """R1 = pi/4 ohm, C = 1 mF, E = 1 V from rest: vc(1 ms) = 1 - exp(-t/(R1 C)) = 0.720077 on the numpy
    hold and the generated Radau step; CasADi translates the constant too (it once could not)."""
    system = compile_text(RC.replace("VALUE", value))
    expected = 1 - math.exp(-1e-3 / (math.pi / 4 * 1e-3))
    assert expected == pytest.approx(0.720077, abs=1e-6)
    for name in ("zoh", "radau"):
        run = simulate_open_loop(system, {"E": parse_signal("step(0, 1)")}, system.graph.parameter_values,
                                 OpenLoopOptions(1e-3, 1e-5, name))
        assert run.output("vc")[-1] == pytest.approx(expected, rel=1e-9), name
    rhs = next(f for f in casadi_functions(system, "rc") if f.name() == "rc_casadi_rhs")
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    assert float(rhs(2e-4, 1.0, parameters)) == pytest.approx((1 - 2e-4 / 1e-3) / (math.pi / 4), rel=1e-14)


def test_pi_is_a_constant_unless_the_model_names_it():
    """``pi`` is the exact constant; a parameter, input or state named ``pi`` is what the name means in that model."""
    lead = sympy.Symbol("lead", real=True)
    assert parse_expression("lead/(2*pi)", Scope({"lead": lead})) == lead / (2 * sympy.pi)
    own = sympy.Symbol("pi", real=True)
    assert parse_expression("2*pi", Scope({"pi": own})) == 2 * own
    with pytest.raises(ExpressionError, match="unknown name 'tau'.*pi"):
        parse_expression("tau", Scope({"lead": lead}))
