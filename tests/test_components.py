"""Components of eqs. (1)-(14): their two-port matrices, their assembly, and bad component input."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.components import default_library
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.statespace import linearise
from ehspcs_sym.two_ports import chain, paper_two_ports, shaft_two_ports
from tests.conftest import assert_matrix_equal, symbols

RIGID = Path(__file__).parent / "data" / "models" / "rigid_ehspcs.toml"
s, K_e, p = symbols("s K_e p")
R_s, L_q, K_t, J_m, B_m = symbols("R_s L_q K_t J_m B_m")
D_p, J_p, B_p, k_ip, k_ep, p_b, p_0 = symbols("D_p J_p B_p k_ip k_ep p_b p_0")
A, k_c, M, B, p_2 = symbols("A k_c M B p_2")
T_L = symbols("T_L")


def test_pmsm_two_port_is_eq12():
    """Eq. (12), typed from the paper; K_t = K_e p."""
    port = paper_two_ports()["pmsm"]
    Kp = K_e * p
    printed = sympy.Matrix([[(B_m + J_m * s) / Kp, -(B_m + J_m * s) * (L_q * s + R_s) / Kp], [1 / Kp, -(L_q * s + R_s) / Kp]])
    assert_matrix_equal(port.matrix.xreplace({K_t: Kp}), printed)
    assert_matrix_equal(port.offset, [[T_L], [0]])


def test_pump_two_port_is_eq13():
    port = paper_two_ports()["pump"]
    k = k_ip + k_ep
    printed = sympy.Matrix([[1 / D_p, -(B_p + J_p * s) / D_p], [-k / D_p, D_p + k * (B_p + J_p * s) / D_p]])
    assert_matrix_equal(port.matrix, printed)
    assert_matrix_equal(port.offset, [[p_b], [k_ep * (p_0 - p_b)]])


def test_cylinder_two_port_is_eq14():
    port = paper_two_ports()["cylinder"]
    top = A + k_c * (B + M * s) / A
    printed = sympy.Matrix([[top, -(B + M * s) / A], [-k_c / A, 1 / A]])
    assert_matrix_equal(port.matrix, printed)
    assert_matrix_equal(port.offset, [[-p_2 * top], [k_c * p_2 / A]])


def test_chained_two_ports_equal_the_assembled_rigid_model():
    """Under (12)-(14)'s assumptions (rigid shaft, no line resistance, incompressible oil, k_ep = 0) the
    chain [U I] -> [T_L w] -> [dp Q] -> [F v] must hold for the transfer functions of the state-space
    model assembled from the same components: F = M11 U + M12 I and v = M21 U + M22 I, for every U, F."""
    ports = shaft_two_ports()
    pump = replace(ports["pump"], matrix=ports["pump"].matrix.xreplace({k_ep: 0}))
    total = chain([ports["pmsm"], pump, ports["cylinder"]])
    system = compile_model(RIGID)
    space = linearise(system)
    n = len(system.states)
    transfer = (space.C * (s * sympy.eye(n) - space.A).inv() * space.B + space.D).xreplace({symbols("pump_k_ep"): 0})
    (G_IU, G_IF), (G_vU, G_vF) = transfer.tolist()  # outputs (i, v), inputs (U, F)
    for residual in [
        total[0, 0] + total[0, 1] * G_IU,        # no load force from U alone
        total[0, 1] * G_IF - 1,                  # F reproduced through the current it causes
        total[1, 0] + total[1, 1] * G_IU - G_vU,  # velocity from U
        total[1, 1] * G_IF - G_vF,               # velocity from F
    ]:
        assert sympy.cancel(sympy.together(residual)) == 0


def test_inspect_two_ports_prints_eqs_12_to_14(capsys):
    assert main(["inspect", "--two-ports"]) == 0
    out = capsys.readouterr().out
    assert "eq. (12)" in out and "eq. (13)" in out and "eq. (14)" in out


def test_library_lists_the_paper_components():
    paper = {"pmsm", "fixed_displacement_pump", "hydraulic_cylinder", "hydraulic_line", "compliant_shaft"}
    machine = {"relief_valve", "check_valve", "orifice", "end_stop", "seal_friction", "accumulator", "pole_piece",
               "constant_force", "gravity"}
    assert set(default_library().names) == paper | machine


BASE = """\
format = "ehspcs-bondgraph/1"
name = "drive"
bonds = ["Se1 -> motor.electric", "motor.shaft -> load"]
[parameters]
R = { value = 1.0, unit = "ohm" }
[inputs]
U = { unit = "V" }
[elements]
Se1 = { kind = "Se", input = "U" }
load = { kind = "R", value = "0.1" }
[components]
motor = { type = "pmsm", R_s = "R", L_q = 0.002, K_t = 0.2, J_m = 0.01 }
"""

def test_the_base_component_model_is_good(tmp_path, capsys):
    path = tmp_path / "drive.toml"
    path.write_text(BASE)
    assert main(["inspect", str(path), "--json"]) == 0
