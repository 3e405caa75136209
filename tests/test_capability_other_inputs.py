"""capability and the steady solves it shares hold every input but U and F at 0, and report the load's own speed.

Oracles are hand balances.  The screw drive of ``motor_screw_free.toml`` (R_a, K_t, B_m, a screw of lead ``l``
[m/rad], a damper ``c``): held still at ``U`` it draws ``i = U/R_a`` and holds ``F = K_t i / l``; moving steadily
under a load ``F`` its motor turns at ``omega = (K_t U/R_a - l F)/(B_m + l^2 c + K_t^2/R_a)`` and the piston at
``l omega``.  ``motor_screw_torque_input.toml`` is that drive with an unused torque input ``T`` on the shaft: with
``T = 0`` nothing changes (left free, the hold was 119381 N at "380 A" and the free speed 0.101 m/s at 316.6 A).

``pump_two_cylinders.toml``: one pump feeding two cylinders, the load ``F`` on the first and ``F2`` on the second,
each cylinder through a supply and a return line.  With ``F2 = 0`` the second cylinder moves freely at
``v2 = A2 dp2/B2``; the balance is linear (:func:`_two_cylinders`), solved here from its own equations.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis.capability import capability, capability_text, rest_state, steady_at_voltage, steady_motion
from ehspcs_sym.analysis.efficiency_bound import steady_efficiency_bound
from ehspcs_sym.cli import main
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report import capability_plot
from ehspcs_sym.simulate.events import machine_events

DATA = Path(__file__).parent / "data"
FREE = DATA / "models" / "motor_screw_free.toml"
TORQUE_INPUT = DATA / "models" / "motor_screw_torque_input.toml"
TWO = DATA / "models" / "pump_two_cylinders.toml"
ROTARY = DATA / "rotary" / "dc_motor_rotary_limits.toml"
R_A, K_T, B_M, LEAD, C = 1.0, 0.5, 1e-4, 5e-3 / (2 * math.pi), 2000.0
U = 380.0


def _omega(load: float, u: float = U) -> float:
    """The screw drive's steady motor speed under a piston load ``load`` [N]."""
    return (K_T * u / R_A - LEAD * load) / (B_M + LEAD**2 * C + K_T**2 / R_A)


def _current(load: float, omega: float) -> float:
    return (B_M * omega + LEAD * (load + C * LEAD * omega)) / K_T


def test_the_screw_files_differ_by_the_torque_input_only():
    free, extra = FREE.read_text(), TORQUE_INPUT.read_text()
    assert 'T = { unit = "N*m" }' in extra and 'ST = { kind = "Se", input = "T" }' in extra and '"jm -> ST"' in extra
    assert "T =" not in free and compile_model(str(TORQUE_INPUT)).inputs == ("U", "F", "T")


def test_an_unused_torque_input_is_held_at_0_in_the_holds_and_the_envelope():
    result = capability(compile_model(str(TORQUE_INPUT)))
    hold = K_T * (U / R_A) / LEAD
    assert hold == pytest.approx(238761, abs=0.5)
    assert result.held_inputs == ("T",)
    assert result.max_hold_force_N == pytest.approx(hold, rel=1e-9)
    assert result.hold.current_A == pytest.approx(U / R_A, rel=1e-9)
    assert result.max_hold_force_reverse_N == pytest.approx(hold, rel=1e-9)
    assert result.free_speed_m_s == pytest.approx(LEAD * _omega(0.0), rel=1e-9)
    assert result.free_speed_m_s == pytest.approx(0.601501, abs=5e-7)
    assert result.envelope[0].current_A == pytest.approx(_current(0.0, _omega(0.0)), rel=1e-9)
    assert result.envelope[0].current_A == pytest.approx(2.066, abs=5e-4)
    for point in result.envelope:
        assert point.speed_m_s == pytest.approx(LEAD * _omega(point.load_N), rel=1e-9, abs=1e-12)
        assert point.current_A == pytest.approx(_current(point.load_N, _omega(point.load_N)), rel=1e-9)
    reference = capability(compile_model(str(FREE)))
    assert [p.speed_m_s for p in result.envelope] == pytest.approx([p.speed_m_s for p in reference.envelope], rel=1e-12)


def test_the_held_inputs_are_said_in_the_text_the_json_and_the_plot(capsys, monkeypatch):
    assert main(["capability", str(TORQUE_INPUT), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["held_inputs"] == ["T"] and data["max_hold_force_N"] == pytest.approx(238761, abs=0.5)
    result = capability(compile_model(str(TORQUE_INPUT)))
    assert "the input T held at 0 in every steady state above" in capability_text(result)
    assert "held at 0 in every" not in capability_text(capability(compile_model(str(FREE))))
    drawn = {}
    monkeypatch.setattr(capability_plot, "figure_png", lambda figure: drawn.setdefault("figure", figure) and b"")
    capability_plot.capability_png(result, paper_points=False)
    (axis,) = drawn["figure"].axes
    assert "T held at 0" in axis.get_title()


def test_the_steady_solves_beside_capability_hold_the_torque_input_at_0():
    """rest_state, steady_motion, steady_at_voltage and the efficiency bound (report) share the solve."""
    system = compile_model(str(TORQUE_INPUT))
    moving = steady_motion(system, 1e4, 0.2)
    omega = 0.2 / LEAD
    current = (B_M * omega + LEAD * (1e4 + C * 0.2)) / K_T
    assert moving["T"] == 0.0 and moving["U"] == pytest.approx(R_A * current + K_T * omega, rel=1e-9)
    pushed = steady_at_voltage(system, 3e5, U)
    assert pushed["T"] == 0.0 and pushed["v"] == pytest.approx(LEAD * _omega(3e5), rel=1e-9) and pushed["v"] < 0
    rest = rest_state(system)
    assert rest["T"] == 0.0 and rest["U"] == 0.0

    def powers(system):
        values = {make_symbol(k): v for k, v in system.graph.parameter_values.items()}
        outputs = {n: e.xreplace(values) for n, e in zip(system.output_names, system.outputs)}
        speed, current = (sympy.lambdify([*system.state_symbols, *system.input_symbols], outputs[n]) for n in ("v", "i"))

        def rows(states, inputs):  # F v and U i: P_load and P_electric
            z = [*states.T, *inputs.T]
            return {"P_load": inputs[:, 1] * speed(*z), "P_electric": inputs[:, 0] * current(*z)}
        return rows

    bounds = [steady_efficiency_bound(s, powers(s), output_stage="load", input_stage="electric")
              for s in (system, compile_model(str(FREE)))]
    assert bounds[0].efficiency == pytest.approx(bounds[1].efficiency, rel=1e-9)
    assert bounds[0].speed_per_newton == pytest.approx(bounds[1].speed_per_newton, rel=1e-9)


def test_a_run_s_hold_warning_compares_the_hold_with_the_torque_input_at_0():
    """simulate's 'cannot hold' uses the same capability: 250 kN is beyond 238761 N (it said 119 kN)."""
    system = compile_model(str(TORQUE_INPUT))
    for load, warned in ((2.3e5, False), (2.5e5, True)):
        trajectory = SimpleNamespace(output_names=("x", "v", "i"), t=np.array([0.0, 1.0]), x_ref=np.zeros(2),
                                     scenario=SimpleNamespace(load=load))
        notes = machine_events(system, trajectory, U)
        assert any("cannot hold" in note for note in notes) is warned
        if warned:
            assert "at most 239 kN" in notes[0] and "T held at 0" in notes[0]


def _two_cylinders(values: dict, u: float, load: float | None) -> dict[str, float]:
    """The hand balance of ``pump_two_cylinders.toml`` at the voltage ``u``: under the load ``load`` (or held still,
    ``v1 = 0``, where ``load`` is None), with F2 = 0.

    Unknowns: the pump's pressure rise ``dp``, cylinder 1's ``dp1``, ``v1``, flow ``q1``, the pump speed ``w``,
    the current ``i``, the load ``F``.  Cylinder 2 with its lines passes ``q2 = dp / (1/G2 + R3 + R4)``,
    ``G2 = A2^2/B2 + k_c2`` (it moves at ``A2 dp2 / B2`` under no load)."""
    p = values
    g2 = p["A_2"] ** 2 / p["B_2"] + p["k_c2"]
    h2 = 1 / (1 / g2 + p["R_3"] + p["R_4"])
    rows = [  # dp, dp1, v1, q1, w, i, F
        ([1, -1, 0, -(p["R_1"] + p["R_2"]), 0, 0, 0], 0.0),  # dp = dp1 + (R1 + R2) q1
        ([0, -p["k_c1"], -p["A_1"], 1, 0, 0, 0], 0.0),  # q1 = A1 v1 + k_c1 dp1
        ([0, p["A_1"], -p["B_1"], 0, 0, 0, -1], 0.0),  # A1 dp1 = B1 v1 + F
        ([-(p["k_ip"] + h2), 0, 0, -1, p["D_p"], 0, 0], 0.0),  # D_p w = k_ip dp + q1 + q2
        ([p["D_p"], 0, 0, 0, p["B_m"] + p["B_p"], -p["K_t"], 0], 0.0),  # K_t i = (B_m + B_p) w + D_p dp
        ([0, 0, 0, 0, p["K_t"], p["R_s"], 0], u),  # U = R_s i + K_t w
        (([0, 0, 1, 0, 0, 0, 0], 0.0) if load is None else ([0, 0, 0, 0, 0, 0, 1], load)),
    ]
    solution = np.linalg.solve(np.array([r for r, _ in rows], dtype=float), np.array([b for _, b in rows]))
    return dict(zip(("dp", "dp1", "v1", "q1", "w", "i", "F"), map(float, solution)))


def test_two_cylinders_hold_and_move_with_the_second_load_at_0():
    """18328.1 N held at 24.06 A, free at 0.302256 m/s and 9.486 A; with F2 solved for it was 303464 N at 380 A
    and 13.79 m/s."""
    system = compile_model(str(TWO))
    values = system.graph.parameter_values
    result = capability(system)
    held, free = _two_cylinders(values, U, None), _two_cylinders(values, U, 0.0)
    assert result.held_inputs == ("F2",)
    assert result.max_hold_force_N == pytest.approx(held["F"], rel=1e-9) and held["F"] == pytest.approx(18328.1, abs=0.05)
    assert result.hold.current_A == pytest.approx(held["i"], rel=1e-9) and held["i"] == pytest.approx(24.06, abs=5e-3)
    assert result.max_hold_force_reverse_N == pytest.approx(held["F"], rel=1e-9)
    assert result.free_speed_m_s == pytest.approx(free["v1"], rel=1e-9) and free["v1"] == pytest.approx(0.302256, abs=5e-7)
    assert result.envelope[0].current_A == pytest.approx(free["i"], rel=1e-9)
    for point in result.envelope:
        hand = _two_cylinders(values, U, point.load_N)
        assert point.speed_m_s == pytest.approx(hand["v1"], rel=1e-8, abs=1e-12)
        assert point.current_A == pytest.approx(hand["i"], rel=1e-9)
    moving = steady_motion(system, 5e3, 0.1)
    assert moving["F2"] == 0.0
    hand = _two_cylinders(values, moving["U"], 5e3)
    assert hand["v1"] == pytest.approx(0.1, rel=1e-9)


def _variant(tmp_path: Path, name: str, *edits: tuple[str, str]) -> str:
    text = FREE.read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


def test_a_torque_load_on_the_shaft_is_met_at_the_shaft_speed(tmp_path, capsys, monkeypatch):
    """The load on the motor's shaft (``jm -> SF``, F in N*m): the free speed is the shaft's 755.868 rad/s, not the
    piston's 0.601501 (m/s) labelled rad/s."""
    path = _variant(tmp_path, "shaft_load", ('"jx -> SF"', '"jm -> SF"'), ('F = { unit = "N" }', 'F = { unit = "N*m" }'))
    result = capability(compile_model(path))
    shaft = U / (R_A * (B_M + LEAD**2 * C) / K_T + K_T)
    assert shaft == pytest.approx(755.868, abs=5e-4)
    assert result.speed_unit == "rad/s" and result.free_speed_m_s == pytest.approx(shaft, rel=1e-9)
    assert result.max_hold_force_N == pytest.approx(K_T * U / R_A, rel=1e-9)
    for point in result.envelope:  # the shaft under a torque F: (K_t U/R_a - F) / (B_m + l^2 c + K_t^2/R_a)
        assert point.speed_m_s == pytest.approx((K_T * U / R_A - point.load_N) / (B_M + LEAD**2 * C + K_T**2 / R_A),
                                                rel=1e-9, abs=1e-9)
    assert "| 0 | 755.868 | 380 | 2.066 | voltage |" in capability_text(result)
    assert main(["capability", path, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["speed_unit"] == "rad/s" and data["free_speed_m_s"] == pytest.approx(shaft, rel=1e-9)
    drawn = {}
    monkeypatch.setattr(capability_plot, "figure_png", lambda figure: drawn.setdefault("figure", figure) and b"")
    capability_plot.capability_png(result, paper_points=False)
    (axis,) = drawn["figure"].axes
    assert axis.get_ylabel() == "steady shaft speed [rad/s]"
    assert max(axis.lines[0].get_ydata()) == pytest.approx(shaft, rel=1e-9)


def test_an_output_v_in_mm_per_s_leaves_the_load_s_speed_in_m_per_s(tmp_path):
    """``v = "1000*f(jx)"``: the free speed was 601.50 'm/s' beside a rod force of c * 0.6015 m/s = 1203 N."""
    path = _variant(tmp_path, "mm", ('v = "f(jx)"', 'v = "1000*f(jx)"'))
    result = capability(compile_model(path))
    assert result.speed_unit == "m/s" and result.free_speed_m_s == pytest.approx(LEAD * _omega(0.0), rel=1e-9)
    free = result.envelope[0]
    assert free.rod_force_N == pytest.approx(C * free.speed_m_s, rel=1e-9)
    assert result.held_integrals == () and result.max_hold_force_N == pytest.approx(K_T * U / (R_A * LEAD), rel=1e-9)


def test_the_missing_envelope_names_the_current_limit_that_binds():
    """i_max = 1e-9 A: at its current limit the drive turns back at (K_t i_max - k th_s)/B_m = -500 rad/s,
    R_a i_max + K_t omega = -150 V, against the spring's far torque k th_s = 10 N*m; it said 'the unloaded drive
    at 380 V moves the other way'."""
    result = capability(compile_model(str(ROTARY), {"i_max": 1e-9}))
    assert result.free_speed_m_s is None
    said = result.steady_motion
    assert "the unloaded drive (at its current limit 1e-09 A, -150 V) moves the other way" in said
    assert "(at its current limit 1e-09 A, 150 V) moves the other way" in said and "380 V" not in said


def test_the_free_motion_of_the_rotary_drive_is_at_its_current_limit():
    """(K_t i_max - k th_s)/B_m = (18 - 10)/0.02 = 400 rad/s at 0.8*60 + 0.3*400 = 168 V."""
    result = capability(compile_model(str(ROTARY)))
    free = result.envelope[0]
    assert free.binding == "current" and result.free_speed_m_s == pytest.approx(400.0, rel=1e-9)
    assert free.voltage_V == pytest.approx(168.0, rel=1e-9) and free.current_A == pytest.approx(60.0, rel=1e-9)


def test_a_motion_outside_every_limit_is_no_free_speed():
    """k th_s = 2000 N*m back-drives the shaft beyond every limit: it printed a free speed of 3000 rad/s at
    6393 V and 6867 A (limits 380 V, 60 A); at the speed limit it would take (2000 - 0.02*3000)/0.3 = 6467 A."""
    result = capability(compile_model(str(ROTARY), {"k": 1000.0}))
    assert result.free_speed_m_s is None and result.steady_motion.startswith("none:")
    assert "none within every drive limit (at its speed limit it would take 4273 V, 6467 A, -3000 rad/s)" in result.steady_motion


def test_a_torque_load_beside_a_saturating_spring_on_the_piston_meets_its_far_force(tmp_path):
    """The spring's position x moves with the piston (the output v), the lead l times the shaft's speed: the far
    force k xs = 100 N is met as before, and the free speed is the shaft's, (K_t U/R_a - l (M g + k xs)) /
    (B_m + K_t^2/R_a + l^2 c) = 1252.58 rad/s (it printed the piston's 0.797417 m/s as rad/s)."""
    text = (DATA / "models" / "screw_saturating_spring.toml").read_text()
    path = tmp_path / "saturating_torque.toml"
    path.write_text(text.replace('"jx -> SF"', '"jm -> SF"').replace('F = { unit = "N" }', 'F = { unit = "N*m" }'))
    result = capability(compile_model(str(path)))
    r_a, k_t, b_m, lead, weight, c = 1.5, 0.3, 2e-4, 4e-3 / (2 * math.pi), 20.0 * 9.81, 800.0
    shaft = (k_t * U / r_a - lead * (weight + 50e3 * 2e-3)) / (b_m + k_t**2 / r_a + lead**2 * c)
    assert shaft == pytest.approx(1252.58, abs=5e-3) and "tends to 100" in result.motion
    assert result.speed_unit == "rad/s" and result.free_speed_m_s == pytest.approx(shaft, rel=1e-9)
