"""A closed loop that runs away, or has not settled at its end, is no ok sweep row (the health's ``settling``).

The tester's pump-cylinder model at Fc = 500 N, vs = 1e-12 m/s and --t-end 1.5: the piston ran the wrong way to
-45.7 mm for a 3 mm command with the drive chattering between its rails, health.oscillation "none", and the row
was ``ok`` (at the default --t-end 2 it blows up at 1.91 s: ``unstable``).  The built-in model holding 1 kN: pushed
back to -0.321 m, creeping back at 0.045 m/s, 0.276 m off at 2 s, ``ok``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas
import pytest

from ehspcs_sym.simulate.health import settling
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.sweep.evaluate import STATUSES, ModelSpec, RunSettings, evaluate_point, prepare

RUNAWAY = Path(__file__).parent / "data" / "models" / "pump_cylinder_runaway.toml"
BAND = 1e-5


def test_the_settling_verdict_of_a_window():
    """Growing with the drive from rail to rail: diverging; growing held on one rail or off them, or creeping
    back: unsettled; an offset: steady."""
    t = np.linspace(0.0, 1.0, 301)
    rails = np.where(np.arange(len(t)) % 2, 1.0, -1.0)  # chattering between them, always at one
    free = np.zeros(len(t))
    assert settling(0.03 + 0.02 * t, rails, BAND) == "diverging"
    assert settling(-(0.03 + 0.02 * t), rails, BAND) == "diverging"  # either sign of the error
    assert settling(0.03 + 0.02 * t, np.where(np.arange(len(t)) % 4 == 0, -1.0, 0.0), BAND) == "unsettled"  # 25 %
    # held on one rail: a load outrunning the drive until the pressure builds (the built-in hold of 1 kN over its
    # first 0.3 s, then it creeps back) or one it cannot hold: the window cannot tell
    assert settling(0.03 + 0.02 * t, np.ones(len(t)), BAND) == "unsettled"
    assert settling(0.03 + 0.02 * t, free, BAND) == "unsettled"  # not on the drive's limits: not a lost loop
    assert settling(0.306 - 0.045 * t, free, BAND) == "unsettled"  # creeping back, far outside the band
    assert settling(0.306 - 0.045 * t, rails, BAND) == "unsettled"  # shrinking: no divergence, on the rails or not
    assert settling(2e-4 + 1e-7 * np.sin(50 * t), free, BAND) == "steady"  # an offset that holds still
    assert settling(3e-6 * np.exp(-t), rails, BAND) == "settled"
    assert settling(np.array([0.1]), np.array([1.0]), BAND) == "steady"  # one sample: no trend to read


@pytest.fixture(scope="module")
def runaway():
    return prepare(ModelSpec.from_file(RUNAWAY, {"Fc": 500.0}).system())


def test_a_run_that_runs_away_on_its_rails_is_unstable_whatever_its_end(runaway):
    """--t-end 1.5: final error 0.0487 m, health "none" with the drive rail to rail; the row was ok."""
    row = evaluate_point(runaway, {"vs": 1e-12}, RunSettings(scenario("step").with_options(t_end=1.5)))
    assert row["status"] == "unstable", row["message"]
    assert ("diverging: the position error grows away from the command without turning back (from 0.0336 to "
            "0.0487 m over 1.25-1.5 s) with the drive swinging between its opposite limits, at one in 100% of those "
            "samples") in row["message"]
    assert math.isnan(row["final_error_m"]) and math.isnan(row["energy_in_J"])  # as the run that blows up later


def test_the_simulate_health_says_diverging_where_the_sweep_says_unstable():
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import simulate

    system = compile_model(RUNAWAY, {"Fc": 500.0, "vs": 1e-12})
    trajectory = simulate(system, scenario("step").with_options(t_end=1.4))
    health = trajectory.health.as_json()
    assert health["oscillation"] == "none" and health["window_rail_to_rail"] is True
    assert health["settling"] == "diverging" and health["settle_band_m"] == pytest.approx(6e-5)
    assert health["window_start_error_m"] == pytest.approx(0.0287, abs=1e-4)
    assert health["final_error_m"] == pytest.approx(0.0425, abs=1e-4)
    assert any(w.startswith("not settled: the position error at the end is 0.0425 m (more than 1 um); diverging:")
               for w in trajectory.warnings), trajectory.warnings


@pytest.fixture(scope="module")
def paper():
    return prepare(ModelSpec.from_file(None).system())


def test_a_hold_still_creeping_back_at_its_end_is_unsettled(paper):
    """The built-in model holding 1 kN (286 V by hand: feasible): 0.276 m off at 2 s, moving at 0.045 m/s."""
    row = evaluate_point(paper, {"R_p": 1.98e8}, RunSettings(scenario("hold").with_options(load=1000.0)))
    assert row["status"] == "unsettled", row["message"]
    assert row["final_error_m"] == pytest.approx(0.276, abs=1e-3) and math.isnan(row["settle_time_s"])
    assert ("unsettled: the position error is outside its 10 um settle band at the end and still changing (from "
            "0.306 to 0.276 m over 1.33-2 s; a longer --t-end shows where it goes)") in row["message"]


def test_the_paper_models_step_and_holds_keep_their_statuses(paper):
    """The step settles (ok); the paper's holds, 70 to 210 kN, cannot be held (infeasible, checked first)."""
    assert evaluate_point(paper, {"R_w": 1.5}, RunSettings(scenario("step")))["status"] == "ok"
    assert evaluate_point(paper, {"R_w": 1.5}, RunSettings(scenario("hold").with_options(load=0.0)))["status"] == "ok"
    for load in (70e3, 140e3, 210e3):
        row = evaluate_point(paper, {"R_w": 1.5}, RunSettings(scenario("hold").with_options(load=load)))
        assert row["status"] == "infeasible", row["message"]
        assert "diverging" not in row["message"] and "not settled" not in row["message"]  # the cause says it


def test_every_status_is_counted_in_the_summary_drawn_or_failed_and_documented():
    from ehspcs_sym.report.sweep_plots import DRAWN
    from ehspcs_sym.sweep.api import FAILED
    from ehspcs_sym.sweep.command import SUMMARY_ORDER, summary_line

    assert sorted(SUMMARY_ORDER) == sorted(STATUSES) and set(DRAWN) | set(FAILED) == set(STATUSES)
    assert "unsettled" in DRAWN and "unstable" in FAILED
    frame = pandas.DataFrame({"status": ["ok", "unstable", "unsettled", "unsettled"]})
    assert summary_line("sw.csv", frame) == "sw.csv: 4 points (1 ok, 0 infeasible, 0 oscillating, 2 unsettled, 1 unstable, 0 error)"
    docs = (Path(__file__).parents[1] / "docs" / "sweep.md").read_text()
    assert all(f"| `{status}` |" in docs for status in STATUSES)
