"""Steady states of models with integrators other than the piston position: an angle inside a law (a crank
``r0*cos(th)``, a pump's flow ripple ``D_p*(1 + a*sin(9*th))``) and meters (``Ein = e(SU)*f(SU)``, ``Q = f(je)``).

Such a state's rate row does not hold the state, so it cannot decide where the state rests; the steady solve took
it as a free unknown, and a least-squares Newton ran the crank's angle off to -6.9e282 rad: capability printed a
hold of 12147.4 N (5700/cos(-6.9e282)) and an envelope of rows leaving 600-6000 N unbalanced, and refused the meter
and ripple models ("residual 2.69", "27.6").  Now they are held at 0 like the positions.

Oracles: the steady balances by hand.  Crank (tests/data/tester_t2s/crank.toml) held still: h = 0, pM = 0, so the
current is U/R_a and the torque K_t U/R_a = r0 cos(th) F, F = 5700 N at th = 0.  Pump cylinder
(tests/data/tester_t2s/pump_cylinder_meters_base.toml, a tester's m1): pressure F/A leaks through R_l, the pump makes
it up at omega = (p/R_l)/D_p, torque D_p p + B_m omega, U = R_w i + K_t omega.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.analysis.capability import CapabilityError, _Steady, capability, steady_at_voltage
from ehspcs_sym.pipeline import compile_model

MODELS = Path(__file__).parent / "data" / "tester_t2s"
CRANK, PUMP, SCREW = MODELS / "crank.toml", MODELS / "pump_cylinder_meters_base.toml", MODELS / "screw_merged_mass.toml"


def _pump_hold(u: float = 380.0) -> float:
    """m1's hold by hand: p = F/A, omega = p/(R_l D_p), K_t i = D_p p + B_m omega, u = R_w i + K_t omega."""
    r_w, k_t, b_m = 1.5, 0.2, 0.01e-3 * 60 / (2 * math.pi)
    d_p, r_l, area = 6e-6 / (2 * math.pi), 0.5e5 * 60 / 1e-3, 1256e-6
    volts_per_pascal = r_w * (d_p + b_m / (r_l * d_p)) / k_t + k_t / (r_l * d_p)
    return u / volts_per_pascal * area


def _variant(tmp_path: Path, name: str, *edits: tuple[str, str]) -> Path:
    text = PUMP.read_text()
    for old, new in edits:
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_the_crank_is_held_at_its_angle_0_with_the_hand_force():
    """The crank's hold is K_t (U/R_a) / r0 = 5700 N both ways (was 12147.4 N from th = -6.9e282), th is named as
    held at 0, and no envelope is traced (a motion turns the crank: its law changes along it)."""
    result = capability(compile_model(CRANK))
    hand = 0.3 * (380.0 / 0.5) / 0.04
    assert result.max_hold_force_N == pytest.approx(hand, rel=1e-12)
    assert result.hold.load_N == pytest.approx(hand, rel=1e-12)
    assert result.reverse_hold.load_N == pytest.approx(-hand, rel=1e-12)
    assert result.hold.current_A == pytest.approx(760.0, rel=1e-12)
    assert result.held_integrals == ("th",)
    assert result.envelope == (result.hold,) and result.free_speed_m_s is None
    assert "th" in result.steady_motion and result.steady_motion.startswith("none decided")


def test_no_steady_motion_of_the_crank_is_printed_from_a_diverged_solve():
    """steady_at_voltage of the crank gave th = -2.2e283 rad; it is refused naming th."""
    with pytest.raises(CapabilityError, match=r"\bth\b"):
        steady_at_voltage(compile_model(CRANK), 5700.0, 380.0)


def test_the_residual_test_is_scaled_by_the_terms_not_the_unknowns():
    """At the point the old solve returned for an envelope row (th = -6.94e282 rad, the crank's belt force qb/Cb =
    4554.7 N against F = 0 and pM = 0: 4554.7 N unbalanced in dpM/dt) the scale of the rows stays the size of the
    rows' terms (kN), so the residual is refused; it was 1e283 (the angle times its coefficient)."""
    system = compile_model(CRANK)
    steady = _Steady(system)
    names = [s.name for s in system.states] + list(system.inputs)
    z = np.zeros(len(names))
    values = {"lam": 380.0 / 0.5 * 2e-3, "th": -6.94e282, "qb": 4554.7 * 2e-6, "U": 380.0}
    for name, value in values.items():
        z[names.index(name)] = value
    rows = list(range(len(steady.free)))
    scale = steady._scale(z, rows, np.zeros(len(rows)))
    residual = np.abs(steady.value(z)[rows])
    assert residual.max() > 4000
    assert np.all(scale < 1e9)
    assert np.any(residual > 1e-8 * scale)


@pytest.mark.parametrize("name, edits", [
    ("meter.toml", [('"x"]', '"x", "Ein"]'), ('x = "f(jx)"\n', 'x = "f(jx)"\nEin = "e(SU)*f(SU)"\n')]),
    ("charge.toml", [('"x"]', '"x", "Q"]'), ('x = "f(jx)"\n', 'x = "f(jx)"\nQ = "f(je)"\n')]),
])
def test_a_meter_integrator_does_not_enter_the_steady_solve(tmp_path, name, edits):
    """A meter's rate (the power drawn, the current) cannot be 0 at a hold; it measures, so the drive's steady
    states are m1's: the hand hold 6180.37 N and the same envelope (was refused, "residual 2.69")."""
    base = capability(compile_model(PUMP))
    result = capability(compile_model(_variant(tmp_path, name, *edits)))
    assert result.max_hold_force_N == pytest.approx(_pump_hold(), rel=1e-10)
    assert result.held_integrals == (edits[0][1].split('"')[-2],)
    assert [p.speed_m_s for p in result.envelope] == pytest.approx([p.speed_m_s for p in base.envelope], rel=1e-12)
    assert result.free_speed_m_s == pytest.approx(base.free_speed_m_s, rel=1e-12)


def test_a_pump_ripple_is_held_at_the_rotor_angle_0(tmp_path):
    """D_p (1 + a sin(9 th)) at th = 0 is D_p: the hold is m1's 6180.37 N (was refused, "residual 27.6")."""
    path = _variant(tmp_path, "ripple.toml", ('"x"]', '"x", "th"]'), ('B = { value = 2.0, unit = "kN*s/m" }\n',
                    'B = { value = 2.0, unit = "kN*s/m" }\na = 0.05\n'),
                    ('P = { kind = "TF", value = "D_p" }', 'P = { kind = "MTF", value = "D_p*(1 + a*sin(9*th))" }'),
                    ('x = "f(jx)"\n', 'x = "f(jx)"\nth = "f(jm)"\n'))
    result = capability(compile_model(path))
    assert _pump_hold() == pytest.approx(6180.37, abs=0.005)
    assert result.max_hold_force_N == pytest.approx(_pump_hold(), rel=1e-10)
    assert result.held_integrals == ("th",) and result.free_speed_m_s is None


def test_a_held_rotor_speed_below_the_solve_resolution_is_0():
    """The screw's rotor held still printed -4.93e-28 rad/s (+4.93e-28 the other way): its rounding.  The hold is
    K_t (U/R_a) 2 pi/lead = 104457.96 N."""
    result = capability(compile_model(SCREW))
    assert result.max_hold_force_N == pytest.approx(0.35 * 380 / 0.8 * 2 * math.pi / 0.01, rel=1e-12)
    assert result.hold.omega_rad_s == 0.0 and result.reverse_hold.omega_rad_s == 0.0
    lead = 0.01 / (2 * math.pi)  # free: K_t (U - K_t omega)/R_a = (B_m + c lead^2) omega
    free = 0.35 * 380 / 0.8 / (0.35**2 / 0.8 + 2e-4 + 1500 * lead**2)
    assert result.envelope[0].omega_rad_s == pytest.approx(free, rel=1e-12)
