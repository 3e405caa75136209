"""The capability of a screw drive whose position enters through laws written with max and min: an end stop
``k max(x - x_e, 0) + k min(x + x_e, 0)`` and a spring that saturates at ``+-k x_s`` by clamping.  sympy's limit
cannot take a Max or a Min, so both were "steady motion: none decided"; far along a motion each Max and Min is
the argument that is larger (smaller) there.

The drive is tests/data/models/screw_saturating_spring.toml with the spring's law replaced; the oracles are the
force balance by hand (tests/test_capability_far_forces.py) and the open loop, which stalls on the stop.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_signal

SCREW = Path(__file__).parent / "data" / "models" / "screw_saturating_spring.toml"
SPRING = 'effort = "k*xs*tanh(x/xs)"'
R_A, K_T, B_M, LEAD, M, G, C = 1.5, 0.3, 2e-4, 4e-3 / (2 * math.pi), 20.0, 9.81, 800.0
END_STOP = ('effort = "k*max(x - xs, 0) + k*min(x + xs, 0)", '
            'energy = "k*max(x - xs, 0)**2/2 + k*min(x + xs, 0)**2/2"')
CLAMPED = ('effort = "min(max(k*x, -k*xs), k*xs)", '
           'energy = "k*min(max(x, -xs), xs)**2/2 + k*xs*(abs(x) - min(abs(x), xs))"')


def _model(tmp_path, law: str) -> Path:
    text = SCREW.read_text()
    assert SPRING in text
    path = tmp_path / "screw.toml"
    path.write_text(text.replace(SPRING, law))
    return path


def _screw_force(u: float = 380.0) -> float:
    """The force the screw delivers held still at the voltage ``u``: K_t u / (R_a lead)."""
    return K_T * u / (R_A * LEAD)


def test_an_end_stop_written_with_max_and_min_stops_every_motion(tmp_path):
    """Past x_e = 2 mm the stop pushes back k (x - x_e) without bound: no steady motion (decided: "none", its
    force "has no finite limit"), which the open loop shows: at 380 V the screw stalls on the stop (k = 5 MN/m) where
    k (x - x_e) is the screw's force less the weight, at 25.8 mm."""
    path, k, x_e = _model(tmp_path, END_STOP), 5e6, 2e-3
    result = capability(compile_model(path, {"k": k}))
    assert result.free_speed_m_s is None and result.envelope == (result.hold,)
    assert result.steady_motion.startswith("none: ") and "has no finite limit" in result.steady_motion
    assert "sympy can take" not in result.steady_motion
    assert result.hold.load_N == pytest.approx(_screw_force() - M * G, rel=1e-9)
    system = compile_model(path, {"k": k})
    run = simulate_open_loop(system, {"U": parse_signal("step(0,380)")}, system.graph.parameter_values,
                             OpenLoopOptions(t_end=0.5, h=1e-4))
    assert float(run.output("x")[-1]) == pytest.approx(x_e + (_screw_force() - M * G) / k, rel=1e-4)
    assert abs(float(run.output("v")[-1])) < 1e-6


def test_a_spring_clamped_with_max_and_min_is_met_at_its_limit_force(tmp_path):
    """min(max(k x, -k x_s), k x_s) tends to k x_s = 10 kN as tanh's does: the free speed is the force balance's
    l (K_t U / R_a - l (M g + k x_s)) / (B_m + K_t^2 / R_a + l^2 c) = 0.7311 m/s."""
    result = capability(compile_model(_model(tmp_path, CLAMPED), {"xs": 0.1, "k": 1e5}))
    hand = LEAD * (K_T * 380 / R_A - LEAD * (M * G + 1e4)) / (B_M + K_T**2 / R_A + LEAD**2 * C)
    assert result.steady_motion is None and "tends to 10000" in result.motion
    assert result.free_speed_m_s == pytest.approx(hand, rel=1e-9) and hand == pytest.approx(0.7311, abs=1e-4)
