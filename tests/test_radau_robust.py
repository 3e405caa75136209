"""The Radau step on a DC motor driving a ball screw into an end stop, with seal friction.

Physics checked: the motor model's right-hand side against the same machine written
out by hand (the inertia of the screw's mass referred to the shaft, every force on
the nut through the lead); the step from a state where the piston rests on the stop
(corrections stall at the rounding of a force balance of 3 kN summed to 5e-5 N m)
against scipy's Radau at tight tolerances on the model's own compiled functions.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ehspcs_sym.analysis.operating_point import as_system
from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.components.end_stop import spring_force
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_inputs

MODEL = Path(__file__).parent / "data" / "models" / "motor_stop.toml"

RESTING = np.array([4.99895069e-03, 2.04827011e-06, 5.26117354e-03, 5.26117354e-03])
"""The state (lam, h, x, stop_position) at 1.0442 s of a 5 V step: the nut pressed on the stop at
5.26 mm, the shaft nearly still.  A step of 1e-4 s from it failed (Newton did not converge)."""


@pytest.fixture(scope="module")
def motor():
    system = as_system(str(MODEL), {})
    return system, build_library(system)


def by_hand(values: dict[str, float], state: np.ndarray, u: np.ndarray) -> np.ndarray:
    """d(lam, h, x, z)/dt of the machine: i = lam/L_a, w = h/J, v = lead w, the mass M referred to the
    shaft as M lead^2; the nut's forces: damper c v, spring k x, load F, tanh friction, the seal's
    Stribeck law, the stop's spring and damper at +-stroke/2 (smooth over w)."""
    p = values
    lam, h, x, z = state
    U, F = u
    i, w = lam / p["L_a"], h / p["J"]
    v = p["lead"] * w
    seal = (math.sqrt(2 * math.e) * (p["seal_F_brk"] - p["seal_F_C"]) * math.exp(-(v / p["seal_v_St"]) ** 2) * v / p["seal_v_St"]
            + p["seal_F_C"] * math.tanh(v / p["seal_v_C"]) + p["seal_f_v"] * v)
    stroke, width = p["stop_stroke"], p["stop_w"]
    spring = float(spring_force(z, stroke, p["stop_k_stop"], width))

    def switch(a):
        return (1 + a / math.sqrt(a * a + width * width)) / 2

    damper = p["stop_c_stop"] * (switch(z - stroke / 2) + switch(-z - stroke / 2)) * v
    nut = p["c"] * v + p["k"] * x + F + p["Fc"] * math.tanh(v / p["vc"]) + seal + spring + damper
    torque = p["K_t"] * i - p["B_m"] * w - p["lead"] * nut
    dh = torque / (1 + p["M"] * p["lead"] ** 2 / p["J"])
    return np.array([U - p["R_a"] * i - p["K_t"] * w, dh, v, v])


@pytest.mark.parametrize("speed", [0.01, 0.2, 0.5, -0.5, 2.0])
def test_right_hand_side_and_jacobian_stay_finite_at_speed(motor, speed):
    """The seal's exp(-(v/v_St)^2) was put over one denominator as exp(+(v/v_St)^2)/..., which
    overflows above v = 26.6 v_St = 0.266 m/s (the closed loop failed at 0.90 s there)."""
    system, library = motor
    values = system.graph.parameter_values
    x = np.array([0.02, speed / values["lead"] * values["J"], 0.0044, 0.0044])
    u = np.array([-210.0, 0.0])
    expected = by_hand(values, x, u)
    np.testing.assert_allclose(library.rhs(x, u), expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    jacobian = library.jacobian_x(x, u)
    assert np.all(np.isfinite(jacobian))
    for j in range(4):  # central differences of the hand-written machine
        dx = np.zeros(4)
        dx[j] = 1e-6 * max(abs(x[j]), 1e-6)
        column = (by_hand(values, x + dx, u) - by_hand(values, x - dx, u)) / (2 * dx[j])
        np.testing.assert_allclose(jacobian[:, j], column, rtol=1e-5, atol=1e-6 * np.abs(jacobian).max())


def test_step_from_rest_on_the_stop_converges(motor):
    system, library = motor
    u = np.array([5.0, 0.0])
    end, steps = library.sample(RESTING, u, 1e-4)
    assert steps == 1  # Newton's stalled corrections are taken as converged: no halving needed
    np.testing.assert_array_equal(end, library.step(RESTING, u, 1e-4))
    reference = solve_ivp(lambda t, y: library.rhs(y, u), (0.0, 1e-4), RESTING, method="Radau", rtol=1e-12, atol=1e-16,
                          jac=lambda t, y: library.jacobian_x(y, u))
    np.testing.assert_allclose(end, reference.y[:, -1], rtol=1e-10, atol=1e-16)


def test_open_loop_run_settles_on_the_stop(motor):
    """Past 1.0442 s, where it stopped before; against scipy's Radau on the compiled functions."""
    system, _ = motor
    signals = parse_inputs(["U=step(0,5)"], system.inputs)
    run = simulate_open_loop(system, signals, system.graph.parameter_values, OpenLoopOptions(t_end=1.1, h=1e-4))
    u = np.array([5.0, 0.0])
    library = build_library(system)
    reference = solve_ivp(lambda t, y: library.rhs(y, u), (0.0, 1.1), np.zeros(4), method="Radau", rtol=1e-9, atol=1e-13,
                          jac=lambda t, y: library.jacobian_x(y, u))
    assert reference.status == 0
    np.testing.assert_allclose(run.states[-1], reference.y[:, -1], rtol=1e-6, atol=1e-11)
    assert 5.25e-3 < run.output("x")[-1] < 5.27e-3  # the nut on the stop (stroke/2 = 5 mm, the stop's spring yields)


def test_closed_loop_energy_passes_the_fast_stroke(capsys):
    """The closed-loop step drives the nut at up to 0.27 m/s at 0.90 s (where it stopped with
    the overflowing seal term); the run goes on, and its energy balance closes."""
    import json

    from ehspcs_sym.cli import main

    assert main(["energy", str(MODEL), "--t-end", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert abs(report["balance_residual"]) < 1e-10
    assert report["energy_in_J"] > 0 and report["energy_dissipated_J"] > 0
