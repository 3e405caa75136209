"""The controller reads only what a drive measures, honours its current and speed limits, and says when a loop is unhealthy.

Oracles: hand calculations from Table 1 (the winding's current law), the
reduced model's own analytic response (the observer), the Python controller
(the generated C), and sampled sines (the oscillation detector).
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.controllers import PythonController, design_controller, measure, python_closed_loop
from ehspcs_sym.simulate.health import health_warnings, loop_health, oscillation
from ehspcs_sym.simulate.integrators import zero_order_hold
from ehspcs_sym.simulate.reduced import motor_current_model, observer_gains
from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise


@pytest.fixture(scope="module")
def rig():
    return compile_model("ehspcs_rig")


def test_current_model_is_the_winding_of_table_1_by_hand(rig):
    """di/dt = (U - R_w i - m omega)/I_w over one sample with the speed frozen: alpha = exp(-h R_w/I_w)."""
    numeric = linearise(rig).numeric(rig.graph.parameter_values)
    names = rig.output_names
    model = motor_current_model(numeric, rig.inputs.index("U"), names.index("i"), names.index("omega"), 1e-4)
    alpha = math.exp(-1e-4 * 1.5 / 0.0025)
    assert model.alpha == pytest.approx(alpha, rel=1e-12)
    assert model.gain == pytest.approx((1 - alpha) / 1.5, rel=1e-12)
    assert model.emf == pytest.approx(0.2, rel=1e-12)


def test_observer_poles_and_its_estimate_of_the_reduced_models_acceleration():
    """Fed the exact response of x''' = -a2 x'' - a1 x' - a0 x + b U, the observer recovers a = x''."""
    from ehspcs_sym.simulate.reduced import ReducedModel, acceleration_observer

    model = ReducedModel(a0=50.0, a1=300.0, a2=40.0, b=2.0, b_load=-0.1)
    gains = observer_gains(model, 200.0)
    a_r = np.array([[0.0, 1.0, 0.0], [-model.a1, -model.a2, 1.0], [0.0, 0.0, 0.0]]) - np.outer(gains, [1, 0, 0])
    np.testing.assert_allclose(np.sort(np.linalg.eigvals(a_r).real), [-200.0] * 3, atol=0.5)  # a triple pole
    h = 1e-4
    phi, gamma = acceleration_observer(model, 200.0, h)
    plant = np.array([[0, 1, 0], [0, 0, 1], [-model.a0, -model.a1, -model.a2]], float)
    block = np.zeros((4, 4))
    block[:3, :3], block[2, 3] = plant, model.b
    step = expm(block * h)
    state, z, u_prev, errors = np.zeros(3), None, 0.0, []
    for k in range(3000):
        x, v, a = state
        z = np.array([v, 0.0, 0.0]) if z is None else phi @ z + gamma @ [u_prev, 0.0, x, v]
        if k > 1000:
            errors.append(z[1] - a)
        u_prev = 50.0 * math.sin(2 * math.pi * 5 * k * h)  # 5 Hz, inside the observer's band
        state = (step @ np.append(state, u_prev))[:3]
    scale = 50.0 * model.b / 30.0  # about the size of the acceleration at 5 Hz
    assert np.abs(errors).max() < 0.02 * scale


def test_design_does_not_read_the_plant_state(rig):
    """The law has no row of the plant's state or right-hand side: only measured outputs, the load and its past voltage."""
    numeric = linearise(rig).numeric(rig.graph.parameter_values)
    design = design_controller(rig, numeric)
    fields = {f.name for f in dataclasses.fields(design)}
    assert not {"accel_row", "accel_x", "accel_u"} & fields
    assert design.output_i == rig.output_names.index("i") and design.i_max == 100.0 and design.omega_max == 1571.0


SHORT_RIG = dataclasses.replace(SCENARIOS["step"], t_step=2e-3, t_end=0.08)


def test_generated_loop_equals_the_python_oracle_on_the_rig(rig):
    """Nonlinear plant, generated Radau step, current limit binding: C and Python agree to rounding."""
    trajectory = simulate(rig, SHORT_RIG)
    design = trajectory.design
    library = prepare_plant(rig).library
    library.set_parameters(**rig.graph.parameter_values)
    controller = PythonController(design)
    x = trajectory.states[0].copy()
    held = trajectory.inputs[0].copy()  # the outputs do not depend on the held input here
    voltages = []
    for k in range(SHORT_RIG.samples - 1):
        y = library.outputs(x, held)
        voltage = controller.control(measure(design, y, trajectory.x_ref[k], 0.0))
        voltages.append(voltage)
        held = np.array([voltage, 0.0])
        x = library.step(x, held, SHORT_RIG.h)
    logged = trajectory.input("U")[:-1]
    assert np.abs(logged).max() > 100  # the step is taken
    assert trajectory.health.current_limited_fraction > 0  # and the current limit acts in it
    np.testing.assert_allclose(voltages, logged, rtol=1e-9, atol=1e-9 * np.abs(logged).max())


def test_rig_step_respects_the_current_limit_and_settles(rig):
    trajectory = simulate(rig, SCENARIOS["step"])
    current = np.abs(trajectory.output("i"))
    assert current.max() <= 100.0 * 1.02  # the window predicts the next sample with the speed frozen
    assert current.max() > 95.0  # and the limit is reached
    error = np.abs(trajectory.x_ref - trajectory.output("x"))
    assert error[-1] < 1e-6
    assert trajectory.health.oscillation == "none"
    # with the observer above the oil column's resonance the drive no longer bangs between +380 V and -100 A
    # before it settles (the detector itself is tested on synthetic signals in test_loop_health.py)
    assert trajectory.health.chattering == ()
    assert not any(w.startswith("chattering") for w in trajectory.warnings)


def test_speed_limit_holds_the_motor_below_omega_max():
    system = compile_model("ehspcs_rig", {"omega_max": 1300.0})
    trajectory = simulate(system, dataclasses.replace(SCENARIOS["step"], t_end=1.5))
    speed = trajectory.output("omega")
    assert 1250.0 < np.abs(speed).max() <= 1300.0 * 1.005  # without the limit the step takes 1533 rad/s


@pytest.mark.parametrize("r_p", [1e8, 1e10, 1e12])
def test_smc_settles_for_any_pump_leakage(r_p):
    """Designed from the derived model's modes at each R_p: the paper's step settles within 1 um."""
    system = compile_model(parameters={"R_p": r_p})
    trajectory = simulate(system, SCENARIOS["step"])
    error = np.abs(trajectory.x_ref - trajectory.output("x"))
    assert error[np.searchsorted(trajectory.t, 1.5):].max() < 1e-6
    assert np.abs(trajectory.input("U")).max() <= 380.0
    assert trajectory.warnings == () and trajectory.health.chattering == ()


def test_smc_settles_with_a_slower_winding_at_a_stiff_oil_column():
    """R_w = 2 Ohm at R_p = 1e12: with the observer at 200 s^-1 the loop undamps the oil column (-4.7 mm, chattering)."""
    system = compile_model(parameters={"R_p": 1e12, "R_w": 2.0})
    trajectory = simulate(system, SCENARIOS["step"])
    error = np.abs(trajectory.x_ref - trajectory.output("x"))
    assert error[np.searchsorted(trajectory.t, 1.5):].max() < 1e-6
    assert trajectory.warnings == () and trajectory.health.chattering == ()


def test_oscillation_detector_names_limit_cycles_growth_and_decay():
    t = np.arange(0, 1, 1e-4)
    assert oscillation(t, 1e-5 * np.sin(2 * np.pi * 10 * t))[:2] == ("limit cycle", pytest.approx(0.1, rel=1e-3))
    assert oscillation(t, 1e-5 * np.exp(3 * t) * np.sin(2 * np.pi * 10 * t))[0] == "unstable"
    assert oscillation(t, 1e-5 * np.exp(-3 * t) * np.sin(2 * np.pi * 10 * t))[0] == "decaying"
    assert oscillation(t, 1e-9 * np.sin(2 * np.pi * 10 * t))[0] == "none"  # below the 0.1 um floor
    assert oscillation(t, 1e-5 * np.exp(-5 * t))[0] == "none"


def test_a_detuned_loop_is_named_a_limit_cycle():
    """PI at 100 times its gain on a tight pump (R_p = 1e12): the generated loop cycles without decaying; named so."""
    system = compile_model(parameters={"R_p": 1e12})
    scenario = dataclasses.replace(SCENARIOS["step"], t_end=1.5, t_step=0.1)
    tuned = simulate(system, scenario, SimulateOptions(controller="pi"))
    assert tuned.health.oscillation == "none"
    detuned = dataclasses.replace(tuned.design, kp=2e4)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    library = prepare_plant(system).library
    library.set_parameters(**system.graph.parameter_values)
    loop = library.closed_loop(detuned, zero_order_hold(numeric, scenario.h))
    states, inputs, outputs, failed = loop.run(np.zeros(len(system.states)), scenario.command(), scenario.loads())
    assert failed is None
    run = dataclasses.replace(tuned, design=detuned, states=states, inputs=inputs, outputs=outputs)
    health = loop_health(run)
    assert health.oscillation == "limit cycle"
    assert 0.1 < health.oscillation_period_s < 0.4 and health.oscillation_amplitude_m > 1e-4
    assert health.saturation_fraction == 0.0 and np.abs(inputs[:, 0]).max() < 380.0  # a linear loop at its stability edge
    (note,) = [n for n in health_warnings(health, 380.0, math.inf) if "limit cycle" in n]
    assert "without decaying" in note and "period" in note


def test_hold_reports_its_saturation_as_json(capsys):
    assert main(["simulate", "--scenario", "hold", "--json", "--t-end", "0.2"]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    assert summary["health"]["voltage_limited_fraction"] > 0.9
    assert summary["health"]["saturation_fraction"] >= summary["health"]["voltage_limited_fraction"]
    assert any("380 V limit" in w for w in summary["warnings"]) and "380 V limit" in captured.err
