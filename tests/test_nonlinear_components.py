"""The nonlinear components (valves, orifice, end stop, friction, accumulator, loads), each against an analytic case.

Each test builds the smallest model that uses the component, derives it, and
compares the derived right-hand side, its exact Jacobian or its linearisation
with a formula written out here independently of the component's own text.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis.energy import energy_identity
from ehspcs_sym.errors import ModelError
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise

HEADER = 'format = "ehspcs-bondgraph/1"\nname = "t"\n'


def derive(text: str):
    return compile_graph(parse_model(HEADER + text))


def evaluate(system, state: dict, inputs: dict | None = None) -> dict:
    """The state derivatives at a point, by name (parameters at their file values)."""
    values = {sympy.Symbol(k, real=True): v for k, v in system.graph.parameter_values.items()}
    values.update({s.symbol: state.get(s.name, 0.0) for s in system.states})
    values.update({sympy.Symbol(k, real=True): (inputs or {}).get(k, 0.0) for k in system.inputs})
    return {s.name: float(f.xreplace(values)) for s, f in zip(system.states, system.rhs)}


def eigenvalues(system, at: dict) -> np.ndarray:
    return np.linalg.eigvals(linearise(system, at).numeric(system.graph.parameter_values).A)


NODE_TO_TANK = """
bonds = ["node -> C1", "node -> valve.a", "valve.b -> tank", "Q -> node"]
[parameters]
C = {{ value = 1e-13, unit = "m^3/Pa" }}
[inputs]
Qin = {{ unit = "m^3/s" }}
[elements]
C1 = {{ kind = "C", value = "C", state = "V" }}
node = {{ kind = "0" }}
tank = {{ kind = "Se", value = 0 }}
Q = {{ kind = "Sf", input = "Qin" }}
[components]
valve = {{ {valve} }}
"""


def test_orifice_is_turbulent_far_from_zero_and_laminar_at_zero():
    """Q = Cd A sqrt(2/rho) dp/(dp^2 + p_cr^2)^(1/4): ~ Cd A sqrt(2 dp/rho) for dp >> p_cr; slope at 0 sets -G0/C."""
    system = derive(NODE_TO_TANK.format(valve='type = "orifice", A_o = 1e-6, p_cr = 1e4'))
    cd_a = 0.61 * 1e-6
    for p in (1e7, 3e7):  # dV/dt = Qin - Q(p), p = V/C
        expected = -cd_a * math.sqrt(2 * p / 870.0)  # the regularisation changes it by (p_cr/p)^2/4 at most
        assert evaluate(system, {"V": p * 1e-13})["V"] == pytest.approx(expected, rel=(1e4 / p) ** 2 / 4 * 1.01)
    g0 = cd_a * math.sqrt(2 / 870.0) / math.sqrt(1e4)
    (eigenvalue,) = eigenvalues(system, {})
    assert eigenvalue == pytest.approx(-g0 / 1e-13, rel=1e-12)


@pytest.mark.parametrize("kind, setting", [("relief_valve", "p_set"), ("check_valve", "p_crack")])
def test_valve_holds_its_setting_plus_the_override(kind, setting):
    """Fed with Q0, a valve to tank settles where Q0 = K (dp - p_set) (band << override): dV/dt = 0 there."""
    valve = f'type = "{kind}", {setting} = 2e7, K_open = 1e-9, band = 1e3, G_leak = 0.0'
    system = derive(NODE_TO_TANK.format(valve=valve))
    q0 = 1e-3
    p = 2e7 + q0 / 1e-9
    rate = evaluate(system, {"V": p * 1e-13}, {"Qin": q0})["V"]
    assert abs(rate) < 1e-9 * 1e3**2 / (4 * (p - 2e7)) * 1.01  # the band's w^2/(4 z) rounding only
    closed = evaluate(system, {"V": 1e7 * 1e-13}, {"Qin": 0.0})["V"]  # half the setting: only the w^2 tail leaks
    assert -1e-9 * 1e3**2 / (4 * 1e7) * 1.01 < closed <= 0.0
    # flow follows the pressure drop: passive, to the rounding of the seat (its tight_ramp's tail, 1e-20
    # at 3e7 below the setting, is below the ulp of the terms it is the difference of: K ulp(3e7) = 3.7e-18)
    assert evaluate(system, {"V": -1e7 * 1e-13})["V"] >= -4e-9 * math.ulp(3e7)


MASS_ON = """
bonds = ["piston -> m", "F -> piston", "piston -> part.rod"]
[parameters]
M = {{ value = 150.0, unit = "kg" }}
[inputs]
Fin = {{ unit = "N" }}
[elements]
m = {{ kind = "I", value = "M", state = "p" }}
piston = {{ kind = "1" }}
F = {{ kind = "Se", input = "Fin" }}
[components]
part = {{ {part} }}
"""


def test_end_stop_deep_in_contact_is_a_spring_damper():
    """Beyond +stroke/2 by z >> w: force k z (stored k z^2/2) and damping c; eigenvalues of m s^2 + c s + k."""
    system = derive(MASS_ON.format(part='type = "end_stop", stroke = 0.1, k_stop = 1e9, c_stop = 1e5, w = 1e-6, states = { position = "x" }'))
    z = 1e-3
    assert evaluate(system, {"x": 0.05 + z})["p"] == pytest.approx(-1e9 * z, rel=1e-6)
    assert evaluate(system, {"x": -0.05 - z})["p"] == pytest.approx(1e9 * z, rel=1e-6)
    assert abs(evaluate(system, {"x": 0.0})["p"]) < 1e-6  # free between the stops
    assert float(system.hamiltonian.xreplace({sympy.Symbol("x", real=True): 0.05 + z, sympy.Symbol("p", real=True): 0.0}).xreplace(
        {sympy.Symbol(k, real=True): v for k, v in system.graph.parameter_values.items()})) == pytest.approx(1e9 * z**2 / 2, rel=1e-5)
    expected = np.roots([150.0, 1e5, 1e9])
    got = eigenvalues(system, {"x": 0.05 + z})
    assert sorted(got, key=lambda c: c.imag) == pytest.approx(sorted(expected, key=lambda c: c.imag), rel=1e-6)


def test_seal_friction_reaches_break_away_at_the_stribeck_peak():
    """At v = v_St/sqrt(2) the Stribeck term is (F_brk - F_C); slope at rest sets -slope/m."""
    part = 'type = "seal_friction", F_brk = 300.0, F_C = 200.0, v_St = 0.01, v_C = 1e-4, f_v = 50.0'
    system = derive(MASS_ON.format(part=part))
    v = 0.01 / math.sqrt(2)
    expected = 100.0 + 200.0 * math.tanh(v / 1e-4) + 50.0 * v
    assert -evaluate(system, {"p": 150.0 * v})["p"] == pytest.approx(expected, rel=1e-12)
    slope = math.sqrt(2 * math.e) * 100.0 / 0.01 + 200.0 / 1e-4 + 50.0
    (eigenvalue,) = eigenvalues(system, {})
    assert eigenvalue == pytest.approx(-slope / 150.0, rel=1e-12)


def test_pole_piece_pushes_back_with_preload_and_stiffness_in_contact():
    part = 'type = "pole_piece", x_c = 0.01, F_pre = 500.0, k = 1e5, c = 10.0, w = 1e-6, states = { position = "x" }'
    system = derive(MASS_ON.format(part=part))
    assert evaluate(system, {"x": 0.012})["p"] == pytest.approx(-(500.0 + 1e5 * 0.002), rel=1e-6)
    assert abs(evaluate(system, {"x": 0.0})["p"]) < 500.0 * 1e-12 / (4 * 0.01**2) * 1.01  # out of contact: the w^2/(4 z^2) tail


def test_constant_force_and_gravity_oppose_extension():
    assert evaluate(derive(MASS_ON.format(part='type = "constant_force", F_0 = 123.0')), {})["p"] == pytest.approx(-123.0)
    assert evaluate(derive(MASS_ON.format(part='type = "gravity", M = 10.0')), {})["p"] == pytest.approx(-98.0665)


def test_accumulator_is_polytropic():
    """p = p_0 (V_0/(V_0 - V))^n: half the gas volume gives 2^n p_0; an Sf fills it at that pressure."""
    text = """
bonds = ["Q -> acc.port"]
[inputs]
Qin = { unit = "m^3/s" }
[elements]
Q = { kind = "Sf", input = "Qin" }
[components]
acc = { type = "accumulator", p_0 = 1e6, V_0 = 1e-3, n = 1.4, states = { volume = "V" } }
"""
    system = derive(text)
    values = {sympy.Symbol(k, real=True): v for k, v in system.graph.parameter_values.items()}
    V = sympy.Symbol("V", real=True)
    energy = float(system.hamiltonian.xreplace(values).xreplace({V: 0.5e-3}))
    assert energy == pytest.approx(1e6 * 1e-3 / 0.4 * (2**0.4 - 1), rel=1e-12)  # the work p dV on the gas
    (pressure,) = [float(e.xreplace(values).xreplace({V: 0.5e-3})) for e in system.efforts if e.has(V)][:1]
    assert pressure == pytest.approx(1e6 * 2**1.4, rel=1e-12)


def test_rig_power_identity_holds_with_every_nonlinear_element():
    """dH/dt = P_sources - P_R at random states: the stops' and pole piece's springs are storages."""
    from ehspcs_sym.pipeline import compile_model

    system = compile_model("ehspcs_rig")
    identity = energy_identity(system)
    values = {sympy.Symbol(k, real=True): v for k, v in system.graph.parameter_values.items()}
    rng = np.random.default_rng(3)
    scale = {"x": 0.06, "x_pole": 0.06, "P4": 300.0, "P1": 1.0, "P2": 10.0, "P3": 3.0, "V1": 1e-8}
    for _ in range(5):
        point = dict(values)
        for s in system.states:
            point[s.symbol] = float(rng.normal() * scale.get(s.name, 1e-7))
        point.update({sympy.Symbol("U", real=True): 200.0, sympy.Symbol("F", real=True): 5e3})
        power = float(sum(abs(t.xreplace(point)) for t in sympy.Add.make_args(identity)))
        assert abs(float(identity.xreplace(point))) <= 1e-9 * power


def test_a_stated_energy_that_is_not_the_integral_of_the_law_is_refused():
    text = """
bonds = ["F -> j", "j -> C1"]
[parameters]
k = { value = 2.0, unit = "N/m" }
[inputs]
vin = { unit = "m/s" }
[elements]
F = { kind = "Sf", input = "vin" }
j = { kind = "1" }
C1 = { kind = "C", state = "q", effort = "k*q**3", energy = "k*q**4/2" }
"""
    with pytest.raises(ModelError, match="C1.*energy: its derivative"):
        derive(text)
    assert derive(text.replace("k*q**4/2", "k*q**4/4")).hamiltonian.has(sympy.Symbol("q", real=True))


def test_inspect_reports_the_regularisations_and_warns_when_one_is_too_fast(capsys):
    """At rest the checks are open (chambers below the charge pressure): K_check is their slope; a K_check of
    1e-2 on C_c1 = 8.97e-14 puts an eigenvalue near -1.1e11 1/s, beyond 1e7, which inspect warns about."""
    from ehspcs_sym.cli import main

    assert main(["inspect", "ehspcs_rig"]) == 0
    out, err = capsys.readouterr()
    assert "nonlinear check_1_valve: conductance d flow/d effort = 1e-09" in out and "warning" not in err
    assert "nonlinear seal_friction" in out and "nonlinear pump_internal_leakage" not in out
    assert main(["inspect", "ehspcs_rig", "--set", "K_check=1e-2"]) == 0
    assert "an eigenvalue of -1.11e+11 1/s" in capsys.readouterr().err
    assert main(["inspect"]) == 0
    assert "nonlinear" not in capsys.readouterr().out  # the paper's model has no regularised law


def test_inspect_attributes_each_regularisation_its_eigenvalue(capsys):
    """The seal's slope at rest by hand, F_C/v_C + sqrt(2e)(F_brk - F_C)/v_St = 2.233e5 N s/m, on the 150 kg piston:
    -1489 1/s, next to the linearisation's -1497 1/s; a 1 nm/s Coulomb rounding makes it 1.3e9 1/s, warned by name."""
    import re

    from ehspcs_sym.cli import main

    slope = 200.0 / 1e-3 + math.sqrt(2 * math.e) * 100.0 / 0.01
    assert main(["inspect", "ehspcs_rig"]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if l.strip().startswith("seal_friction: its eigenvalue"))
    nearest, local = (float(v) for v in re.findall(r"(-[\d.e+]+)(?:\+0j)? 1/s", line)[:2])
    assert local == pytest.approx(-slope / 150.0, rel=1e-3)
    assert nearest == pytest.approx(local, rel=0.02)
    assert main(["inspect", "ehspcs_rig", "--set", "v_coul=1e-9"]) == 0
    err = capsys.readouterr().err
    assert "the regularisation of seal_friction introduces an eigenvalue of -1.33e+09 1/s" in err
