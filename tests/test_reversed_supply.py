"""A supply bond written into its source (``je -> SU``, allowed) reverses the gain ``U -> v``: every controller is
refused naming that sign and the bond, not with a sliding-mode damping message (the tester's PI run was refused
with 'no damped third-order fit (1/b = -0.0001) ... cannot design the sliding-mode controller').

The oracle: the gear drive's steady speed by hand, ``v = n K_t U / (K_t^2 + R_a B_eq)`` with ``n = r1 r2`` and
``B_eq = B1 + n^2 B3``, which the reversed bond makes negative.
"""

from __future__ import annotations

import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.simulate.run import SimulateOptions, SimulationError, simulate
from ehspcs_sym.simulate.scenarios import scenario
from tests.conftest import compile_text

GEAR = """
format = "ehspcs-bondgraph/1"
name = "gear_gy"
bonds = ["{supply}", "je -> Ra", "je -> La", "je -> K", "K -> j1", "j1 -> J1", "j1 -> B1", "j1 -> G1", "G1 -> j2",
         "j2 -> J2", "j2 -> G2", "G2 -> j3", "j3 -> J3", "j3 -> B3", "j3 -> SF"]
[parameters]
R_a = {{ value = 0.8, unit = "ohm" }}
L_a = {{ value = 2.0, unit = "mH" }}
K_t = {{ value = 0.3, unit = "N*m/A" }}
J1 = {{ value = 5.0, unit = "kg*cm^2" }}
B1 = {{ value = 1e-4, unit = "N*m*s/rad" }}
r1 = 0.25
J2 = {{ value = 20.0, unit = "kg*cm^2" }}
r2 = 0.2
J3 = {{ value = 0.05, unit = "kg*m^2" }}
B3 = {{ value = 0.02, unit = "N*m*s/rad" }}
[inputs]
U = {{ unit = "V" }}
F = {{ unit = "N*m" }}
[elements]
SU = {{ kind = "Se", input = "U" }}
je = {{ kind = "1" }}
Ra = {{ kind = "R", value = "R_a" }}
La = {{ kind = "I", value = "L_a", state = "lam" }}
K = {{ kind = "GY", value = "K_t" }}
j1 = {{ kind = "1" }}
J1 = {{ kind = "I", value = "J1", state = "h1" }}
B1 = {{ kind = "R", value = "B1" }}
G1 = {{ kind = "TF", value = "r1" }}
j2 = {{ kind = "1" }}
J2 = {{ kind = "I", value = "J2", state = "h2" }}
G2 = {{ kind = "TF", value = "r2" }}
j3 = {{ kind = "1" }}
J3 = {{ kind = "I", value = "J3", state = "h3" }}
B3 = {{ kind = "R", value = "B3" }}
SF = {{ kind = "Se", input = "F" }}
[integrators]
x = "f(j3)"
[outputs]
x = "x"
v = "f(j3)"
i = "f(je)"
"""
R_A, K_T, B1, B3, N = 0.8, 0.3, 1e-4, 0.02, 0.25 * 0.2
HAND_SPEED = N * K_T * 380.0 / (K_T**2 + R_A * (B1 + N**2 * B3))  # 63.249 rad/s at 380 V


@pytest.mark.parametrize("controller", ["smc", "pi"])
def test_a_supply_bond_into_its_source_is_refused_naming_the_sign_and_the_bond(controller):
    system = compile_text(GEAR.format(supply="je -> SU"))
    assert capability(system, points=3).free_speed_m_s == pytest.approx(-HAND_SPEED, rel=1e-9)  # the reversed gain
    with pytest.raises(SimulationError) as caught:
        simulate(system, scenario("step").with_options(t_end=0.01), SimulateOptions(controller=controller))
    said = str(caught.value)
    assert "has the wrong sign (a positive U drives the piston backward" in said
    assert "the supply bond 'je -> SU' points into its source" in said and "write 'SU -> je'" in said
    assert "sliding-mode" not in said and "damped" not in said


def test_the_supply_bond_out_of_its_source_runs():
    system = compile_text(GEAR.format(supply="SU -> je"))
    assert capability(system, points=3).free_speed_m_s == pytest.approx(HAND_SPEED, rel=1e-9)
    trajectory = simulate(system, scenario("step").with_options(t_end=0.01), SimulateOptions(controller="pi"))
    assert trajectory.design.b > 0
