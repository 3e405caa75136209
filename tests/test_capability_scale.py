"""The steady solve behind ``capability`` is the same at any drive limit: a tiny or huge ``--u-max`` gives the
right numbers or a one-line refusal, never a wrong number.

The solve had absolute floors: a residual passed at ``RESOLUTION * size + 1e-25``, the Newton stopped at a step of
1e-12 and its damping compared norms that square to 0 below 1e-154.  The built-in model at 1e-160 V held
3.33e-166 N (3.50e-160 N by linearity), its envelope at 1e-159 V a free speed of 5.7e-167 m/s (1.09e-161), and
1e-10 V and 1e100 V were refused ("residual 4.29e-19", "3.89e+84").

Oracles: the built-in model is linear, so every steady quantity is proportional to U, and its hold is Table 1's
hand balance (1328.19 N at 380 V, tests/test_rod_force.py); a tester's pump with a regularised turbulent leak
(tests/data/tester_t2s/pump_turbulent_leak_spring.toml, nonlinear: Q = G p / (p^2 + pcr^2)^(1/4) / sqrt(pcr)) is
held by hand at a pressure p: the pump makes up the leak, omega = Q/D_p, torque D_p p + B_m omega = K_t i, voltage
R_w i + K_t omega, load p A.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ehspcs_sym.analysis.capability import CapabilityError, capability
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model

PUMP = Path(__file__).parent / "data" / "tester_t2s" / "pump_turbulent_leak_spring.toml"


def _paper_voltage(force: float) -> float:
    """Table 1's still hold of a rod force: the voltage that holds it (linear in the force)."""
    R_w, m, D_p, R_p, R_c, A, R_g = 1.5, 0.2, 3e-6, 1.98e8, 5e11, 1.256e-3, 9.17e6
    dp_cylinder = force / A
    q_cylinder = dp_cylinder / R_c
    dp_pump = dp_cylinder + 2 * R_g * q_cylinder
    omega = (dp_pump / R_p + q_cylinder) / D_p
    return R_w * D_p * dp_pump / m + m * omega


def _pump_hold(p: float) -> tuple[float, float, float]:
    """The turbulent-leak pump held still at the pressure ``p`` [Pa], by hand: (voltage, current, load)."""
    R_w, K_t, B_m = 1.5, 0.2, 1e-4
    D_p, G, pcr, A = 6e-6 / (2 * math.pi), 0.2e-3 / 60, 1e5, 1256e-6
    leak = G * p / (p * p + pcr * pcr) ** 0.25 / math.sqrt(pcr)
    omega = leak / D_p
    current = (D_p * p + B_m * omega) / K_t
    return R_w * current + K_t * omega, current, p * A


@pytest.fixture(scope="module")
def paper():
    system = compile_model()
    return system, capability(system, 380.0)


def test_the_paper_models_hold_at_380_V_is_the_hand_balance(paper):
    _, at_380 = paper
    assert at_380.max_hold_force_N == pytest.approx(1328.19, rel=5e-6)  # the README's 6 digits
    assert at_380.max_hold_force_N == pytest.approx(380.0 / _paper_voltage(1.0), rel=1e-12)


@pytest.mark.parametrize("u_max", [1e-160, 1e-159, 1e-150, 1e-100, 1e-20, 1e-15, 1e-13, 1e-12, 3e-11, 1e-11, 1e-10,
                                   1e-5, 1.0, 1e4, 1e100, 1e300])
def test_every_steady_quantity_of_the_paper_model_is_proportional_to_the_voltage_limit(paper, u_max):
    """The holds both ways, their currents, the free speed and every envelope row (load, speed, current) are
    those at 380 V times u_max/380 (to 1e-9: the solve meets them to about 1e-13), and the hold is the hand one."""
    system, at_380 = paper
    ratio = u_max / 380.0
    result = capability(system, u_max)
    assert result.max_hold_force_N / u_max == pytest.approx(1.0 / _paper_voltage(1.0), rel=1e-9)
    assert result.max_hold_force_N == pytest.approx(at_380.max_hold_force_N * ratio, rel=1e-9)
    assert result.max_hold_force_reverse_N == pytest.approx(at_380.max_hold_force_reverse_N * ratio, rel=1e-9)
    assert result.hold.current_A == pytest.approx(at_380.hold.current_A * ratio, rel=1e-9)
    assert result.free_speed_m_s == pytest.approx(at_380.free_speed_m_s * ratio, rel=1e-9)
    assert len(result.envelope) == len(at_380.envelope)
    for point, scaled in zip(result.envelope, at_380.envelope):
        assert point.load_N == pytest.approx(scaled.load_N * ratio, rel=1e-9, abs=1e-9 * at_380.max_hold_force_N * ratio)
        assert point.speed_m_s == pytest.approx(scaled.speed_m_s * ratio, rel=1e-9, abs=1e-9 * at_380.free_speed_m_s * ratio)
        assert point.current_A == pytest.approx(scaled.current_A * ratio, rel=1e-9)
        assert point.voltage_V == u_max and point.binding == "voltage"


@pytest.mark.parametrize("u_max", [1e-297, 1e-305])
def test_a_hold_below_what_a_double_resolves_is_refused(paper, u_max):
    """The chamber volumes at 1e-305 V would be 1.6e-316 m^3, where a double keeps 8 digits (the free speed came
    out 2e-8 off): refused, naming the state."""
    system, _ = paper
    with pytest.raises(CapabilityError, match=r"V1 would be about .*below the smallest normal double"):
        capability(system, u_max)


def test_the_command_refuses_a_hold_below_a_double_in_one_line(capsys):
    assert main(["capability", "--u-max", "1e-305"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1
    assert "no steady state resolved at this drive limit" in err and "below the smallest normal double" in err


@pytest.mark.parametrize("pressure", [1e-160, 1e-140, 1e-20, 1.0, 1e5, 1e7, 1e9, 1e12, 1e150])
def test_the_turbulent_leak_pump_holds_the_hand_load_at_any_pressure(pressure):
    """Linear in p below pcr = 1 bar, a square root above: the hold at the hand voltage is the hand load and
    current both ways (was 1.198e-169 N for 1.256e-163 N at 1e-160 Pa)."""
    voltage, current, load = _pump_hold(pressure)
    result = capability(compile_model(str(PUMP)), voltage)
    assert result.max_hold_force_N == pytest.approx(load, rel=1e-9)
    assert result.max_hold_force_reverse_N == pytest.approx(load, rel=1e-9)
    assert result.hold.current_A == pytest.approx(current, rel=1e-9)


def test_the_turbulent_leak_pump_beyond_a_double_is_refused_in_one_line():
    """At 1e160 Pa the leak's p^2 overflows: one line, no number."""
    voltage, _, _ = _pump_hold(1e160)
    with pytest.raises(CapabilityError, match="the numbers overflow"):
        capability(compile_model(str(PUMP)), voltage)


VERTICAL = Path(__file__).parent / "data" / "models" / "ehspcs_vertical.toml"


@pytest.mark.parametrize("u_max", [1e-3, 1.0, 380.0, 1e100])
def test_the_paper_model_under_a_weight_holds_its_rod_force_in_proportion(u_max):
    """Under 100 kg the rod holds what the plain model holds (the hand balance, linear in U); the load is that
    less the weight."""
    result = capability(compile_model(str(VERTICAL)), u_max, trace=False)
    assert result.max_hold_force_N == pytest.approx(u_max / _paper_voltage(1.0), rel=1e-9)
    assert result.max_hold_force_reverse_N == pytest.approx(u_max / _paper_voltage(1.0), rel=1e-9)


@pytest.mark.parametrize("model, u_max", [(str(VERTICAL), 1e-16), (str(VERTICAL), 1e-120), ("ehspcs_rig", 1e-12),
                                          ("ehspcs_rig", 1e-120)])
def test_a_hold_within_the_rounding_of_a_weight_or_preload_is_refused(model, u_max):
    """The rod force of a hold against a weight (981 N) or the rig's 600 N pole preload is their difference from
    the load: below about 3e-4 N it is their rounding (0 N at 1e-16 V under the weight, 2.2 N/V on the rig at
    1e-12 V for 3.49 N/V), refused in one line."""
    with pytest.raises(CapabilityError, match=r"the rod force held, .* is within the rounding of the forces it balances"):
        capability(compile_model(model), u_max, trace=False)


def test_the_rig_holds_the_same_force_per_volt_where_it_is_resolved():
    """The rig's holds from 1e-3 V to 1 V: 3.4934 N/V (the pole preload's law bends it by 7e-6 between them)."""
    system = compile_model("ehspcs_rig")
    per_volt = [capability(system, u, trace=False).max_hold_force_N / u for u in (1e-3, 1e-2, 1.0)]
    assert per_volt == pytest.approx([per_volt[0]] * 3, rel=1e-5)
    assert per_volt[0] == pytest.approx(3.49336, rel=1e-5)
