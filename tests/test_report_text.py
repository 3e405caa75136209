"""What the report's words say about its hold rows, checked against the runs themselves and hand calculations.

Oracles: the rig's own trajectories (the piston at its retracted stop, far from the command), the hand steady
state of Table 1's machine (pressure F/A, the line flow A v + (F/A)/R_c, the pump leakage, U = R_w i + K_t w)
maximised over v/F by scipy for the best steady efficiency, the same hand balance at 380 V for the steady
push-back, and a 60-digit solve of the still hold with external leakage for the suction caveat.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from ehspcs_sym.analysis.capability import steady_at_voltage
from ehspcs_sym.analysis.efficiency_bound import steady_efficiency_bound
from ehspcs_sym.analysis.energy import energy_terms, stage_power_rows
from ehspcs_sym.analysis.ripple import ripple
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.report.fit_section import suction_caveat
from ehspcs_sym.report.hold_text import efficiency_cell, hold_outcome, power_cell
from ehspcs_sym.report.readings import readings
from ehspcs_sym.report.report import RIG, _reading_runs, _Runs
from ehspcs_sym.report.study import HOLD_LOADS, steady_holds_lines, study_lines
from ehspcs_sym.simulate.run import prepare_plant
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise
from tests.test_fit_section import pushed_back


@pytest.fixture(scope="module")
def rig_study():
    runs = _Runs()
    return runs, _reading_runs(runs, RIG)


@pytest.fixture(scope="module")
def paper():
    system = compile_model()
    plant = prepare_plant(system)
    return system, plant, energy_terms(system)


def test_the_rigs_hold_rows_say_the_piston_is_on_its_end_stop(rig_study):
    """Each of the rig's holds ends on the retracted stop, 50 mm from the command (its own trajectory), and the row
    says so, with the most the drive holds; the old rows read as a successful hold (a cylinder column of 7.6e-11 W)."""
    runs, study = rig_study
    system = runs.system(None, RIG.model)
    half = system.graph.parameter_values["stroke"] / 2
    assert len(study.outcomes) == len(HOLD_LOADS)
    for load, outcome in zip(HOLD_LOADS, study.outcomes):
        trajectory, _ = runs.run(system, SCENARIOS["hold"].with_options(load=load))
        x = trajectory.output("x")
        assert x[-1] < -half + 1e-3 and trajectory.x_ref[-1] - x[-1] > 0.049  # on the retracted stop, not held
        assert outcome is not None and "on the retracted end stop" in outcome and "50 mm from the command" in outcome
        # which force: the load F held (572 N), and the rod force, which also carries the pole piece at x = 0:
        # its preload and its spring over the 1 mm from first contact, 500 + 1e5 x 1e-3 = 600 N by hand
        values = system.graph.parameter_values
        rod = 571.55 + values["F_pre"] + values["k_pole"] * (0.0 - values["x_contact"])
        assert f"holds a load F of at most 572 N (rod force {rod / 1e3:.3g} kN; speed limit binds)" in outcome
    text = "\n".join(study_lines([study]))
    rows = [line for line in text.splitlines() if line.startswith("| the rig (ehspcs_rig) | ") and " N | " in line]
    assert len(rows) == len(HOLD_LOADS)  # its Table 2 rows
    for row in rows:
        assert "no: on the retracted end stop" in row and "| 0 W (< " in row and "| 0 % |" in row
    assert "a cylinder column near 0" not in text and "onto an end stop" in text
    assert "mean stage powers over t = 1-2 s of each 2 s closed-loop run" in text and "is no steady state" in text


def test_the_paper_models_rows_say_which_runs_held(paper):
    """Table 1 as printed cannot hold 70 kN (1.33 kN at most, the hand balance): pushed back; its loads read in
    newtons hold (tens of volts), and say so."""
    runs = _Runs()
    table1, newtons = [next(r for r in readings() if r.name == name) for name in ("table1_as_printed", "loads_in_newtons")]
    for outcome in _reading_runs(runs, table1).outcomes:
        assert outcome.startswith("pushed back at ") and outcome.endswith("holds a load F of at most 1.33 kN")
    assert _reading_runs(runs, newtons).outcomes == (None,) * len(HOLD_LOADS)


def test_a_run_that_held_keeps_its_numbers_and_noise_prints_as_zero():
    assert hold_outcome(("the voltage is at its +/-380 V limit in 1% of the samples",), 1e-19) is None
    assert power_cell(2.484e-11, 6.1e-8) == "0 W (< 6.1e-08)" and power_cell(3.183e-9, 9.3e-10) == "3.183e-09 W"
    assert power_cell(2.484e-11, None) == "2.484e-11 W"  # a solved row: no run to resolve it
    assert efficiency_cell(2.484e-11, 4622.0, 6.1e-8) == "0 %"


def hand_efficiency(p: dict, load: float, speed: float) -> float:
    """F v / (U i) of Table 1's machine moving steadily (no friction, no external leakage): pressure F/A, line flow
    Q = A v + (F/A)/R_c, pump pressure F/A + (R_g1 + R_g2) Q, speed (Q + dp/R_p)/D_p, i = D_p dp/K_t, U = R_w i + K_t w."""
    dp_c = load / p["A"]
    flow = p["A"] * speed + dp_c / p["R_c"]
    dp = dp_c + (p["R_g1"] + p["R_g2"]) * flow
    omega = (flow + dp / p["R_p"]) / p["D_p"]
    current = p["D_p"] * dp / p["m"]
    return load * speed / ((p["R_w"] * current + p["m"] * omega) * current)


@pytest.mark.parametrize("channel", [1.0, 0.0])
def test_the_best_steady_efficiency_is_the_hand_maximum(paper, channel):
    """53.9 % for Table 1 (R_g1 = R_g2), 64.3 % with R_g1 = 0 (the tool at 1e-9 R_g2): below Fig. 10's 72.6 %."""
    system, plant, terms = paper
    values = dict(system.graph.parameter_values)
    model = system if channel else with_parameter_values(system, {"R_g1": 1e-9 * values["R_g2"]})
    values["R_g1"] *= channel
    hand = minimize_scalar(lambda s: -hand_efficiency(values, 1.0, np.exp(s)), bounds=(-25, 5), method="bounded",
                           options={"xatol": 1e-12})
    bound = steady_efficiency_bound(model, lambda x, u: stage_power_rows(model, x, u, plant.library, terms),
                                    plant.steady_equations(model))
    assert bound.efficiency == pytest.approx(-hand.fun, rel=1e-7)
    assert bound.speed_per_newton == pytest.approx(np.exp(hand.x), rel=1e-4)
    assert bound.efficiency == pytest.approx(0.539 if channel else 0.643, abs=5e-4) and bound.efficiency < 0.726


def test_the_steady_push_back_is_the_hand_balance_at_380_V(paper):
    """The state the voltage-limited holds head to: 2.896e5 W at 70 kN against the runs' 1.964e5 (0-2 s) and
    2.565e5 W (1-2 s)."""
    system, plant, terms = paper
    for load in HOLD_LOADS:
        point = steady_at_voltage(system, load, 380.0, plant.steady_equations(system))
        hand = pushed_back(system.graph.parameter_values, load, 380.0)
        assert point["v"] == pytest.approx(hand["v"], rel=1e-9)
        rows = stage_power_rows(system, np.array([[point[s.name] for s in system.states]]),
                                np.array([[point[n] for n in system.inputs]]), plant.library, terms)
        for stage in ("electric_input", "pmsm_output", "pump_output", "cylinder_output"):
            assert rows[f"P_{stage}"][0] == pytest.approx(hand[stage], rel=1e-9)
    lines = steady_holds_lines(list(system.stage_names), [(hand["v"], hand)] * 3, 380.0)
    assert any("Neither window is a steady state" in line for line in lines)


def test_with_external_leakage_the_low_side_holds_the_whole_load_as_suction():
    """The still hold with k_ep > 0, solved in 60 digits from the model's A and B (v = 0, U free): p_a = 0 and the
    inlet at -F/A gauge (-55.73 MPa at 70 kN), which the fit section's caveat prints."""
    system = with_parameter_values(compile_model(), {"k_ep": 1e-12})
    values = system.graph.parameter_values
    numeric = linearise(system).numeric(values)
    names = [s.name for s in system.states]
    rows = [k for k, n in enumerate(names) if n != "x"]
    unknown = [k for k, n in enumerate(names) if n not in ("x", "P4")]
    matrix = np.hstack([numeric.A[np.ix_(rows, unknown)], numeric.B[rows][:, [0]]])
    mpmath.mp.dps = 60
    z = mpmath.lu_solve(mpmath.matrix(matrix.tolist()), mpmath.matrix((-numeric.B[rows][:, 1] * 70e3).tolist()))
    state = dict(zip([names[k] for k in unknown], (float(v) for v in z)))
    assert abs(state["V2"] / values["C_a"]) < 1.0  # p_a: 0 (Pa)
    assert state["V4"] / values["C_b"] == pytest.approx(-70e3 / values["A"], rel=1e-4)
    text = " ".join(suction_caveat(values, HOLD_LOADS))
    assert "-55.73 MPa at 70 kN" in text and "-F/(2A) = -27.9 MPa" in text and "-0.1 MPa" in text


def test_one_sample_of_an_oscillating_speed_is_not_its_trend():
    """A 61 Hz ripple of 0.2 m/s on a trend still rising: the period means follow the trend, the last sample does not."""
    t = np.arange(0.0, 2.0, 1e-4)
    trend = -10.4 * (1 - np.exp(-2 * t))
    wave = ripple(t, trend + 0.2 * np.sin(2 * np.pi * 61 * t + 1.0), 1.0)
    assert wave.frequency_Hz == pytest.approx(61, abs=1.0) and wave.amplitude == pytest.approx(0.2, rel=0.05)
    assert wave.trend_end == pytest.approx(trend[-82], abs=0.01)  # the mean over the last period: its middle
    assert abs(wave.last - trend[-1]) > 0.1  # the last sample is off the trend by the ripple
