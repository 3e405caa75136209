"""A loop-health window too short to decide says so: it is neither "none" nor an ok sweep row."""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.simulate.health import health_warnings, oscillation
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, prepare

MOTOR_STOP = "tests/data/models/motor_stop.toml"


def test_a_window_of_fewer_than_two_periods_is_undetermined_not_none():
    """1.6 periods of a steady 20 Hz swing (3 turning points): it was "none"; a settling overshoot stays "none"."""
    t = np.arange(0.0, 0.08, 1e-4)
    kind, period, amplitude, centre = oscillation(t, 8e-3 + 5e-3 * np.sin(2 * np.pi * 20 * t))
    assert kind == "undetermined" and period is None
    assert amplitude == pytest.approx(5e-3, rel=3e-2) and centre == pytest.approx(8e-3, rel=3e-2)
    overshoot = 1e-4 * np.exp(-60 * t) * np.cos(2 * np.pi * 10 * t)  # one turn back, then it settles
    assert oscillation(t, overshoot)[0] == "none"
    assert oscillation(t, 1e-4 * np.exp(-40 * t))[0] == "none"  # no turn at all


@pytest.fixture(scope="module")
def motor_stop():
    return prepare(ModelSpec.from_file(MOTOR_STOP).system())


def test_a_run_hammering_between_its_stops_in_a_short_window_is_not_ok(motor_stop):
    """motor_stop.toml at --t-end 1: the window [0.917, 1] s holds 1.6 of its 50 ms periods, the error swings
    2.9-13.8 mm and U goes from -380 to +380 V; the health said "none" and the row was ok."""
    row = evaluate_point(motor_stop, {"Fc": 20.0}, RunSettings(scenario("step").with_options(t_end=1.0)))
    assert row["status"] == "oscillating", row["message"]
    assert "oscillation undetermined" in row["message"] and "a longer --t-end decides" in row["message"]
    assert "the drive swings between its opposite limits over 0.917-1 s" in row["message"]


def test_the_rail_to_rail_flag_is_warned_without_chattering():
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import simulate

    trajectory = simulate(compile_model(MOTOR_STOP), scenario("step").with_options(t_end=1.0))
    health = trajectory.health
    assert health.oscillation == "undetermined" and health.window_rail_to_rail and health.chattering == ()
    assert health.as_json()["window_rail_to_rail"] is True
    notes = health_warnings(health, 380.0, float("inf"))
    assert not any(n.startswith("not settled") for n in notes)  # the undetermined verdict says more
