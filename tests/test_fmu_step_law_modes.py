"""Model Exchange of a model with a step law keeps the law's mode between events and decides a stick only at the
crossing of the law's own event indicator.

Before, ``fmi2NewDiscreteStates`` ran the stick rule after every event from wherever the state was (the rule
moves the state along the gradient of the law's flow to the switch), so any event of a run whose friction slides
against a load within its bound ended in "the run sticks on a step law": ``coast_friction`` (m = 1 kg,
c = 0.01 N s/m, F_c sign(v) with F_c = 0.5 N) under F = 2 N then 0.3 N from 0.5 s failed at that time event with
v = 0.74813 m/s, and ``gear_stop_friction`` at an end-stop contact at t = 0.2236254 s (w_l = -10.5 rad/s).  And
a real stick was never seen: the right-hand side switched sign(v) inside the importer's steps, so CVode
chattered at v = 0 ("mxstep steps taken" at 4.87902 s, rtol 1e-6 and 1e-8) or at rtol 1e-4 went through it
(v = 5.3e-6 m/s at 6 s, where it is 0).  Now the sign is frozen to the mode the last event set, the importer
locates the indicator's crossing, and its event says the run sticks, at the exact time to 4e-7 s.

Oracles: the closed form of the coast (m v' = F - c v - F_c sign(v)); scipy's Radau at rtol 1e-11 on the gear's
equations written below from its bond graph, each mode held between the events it locates.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main

MODELS = Path(__file__).resolve().parent / "data" / "models"
M, C, F_C = 1.0, 0.01, 0.5
"""coast_friction.toml's values."""


@pytest.fixture(scope="module")
def coast_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fmu") / "coast.fmu"
    assert main(["fmu", str(MODELS / "coast_friction.toml"), "--out", str(path)]) == 0
    return path


def coast(v0: float, x0: float, force: float, t: float) -> tuple[float, float]:
    """Velocity and position after ``t`` sliding forward (v > 0): m v' = F - F_c - c v, x' = v."""
    terminal = (force - F_C) / C
    decay = math.exp(-C * t / M)
    v = terminal + (v0 - terminal) * decay
    x = x0 + terminal * t + (v0 - terminal) * M / C * (1.0 - decay)
    return v, x


def test_a_time_event_leaves_a_sliding_law_alone(coast_fmu):
    """F = 2 N to 0.5 s, then 0.3 N (within F_c): the mass slows but still slides at 1 s (v = 0.64465 m/s)."""
    v_half, x_half = coast(0.0, 0.0, 2.0, 0.5)
    v_end, x_end = coast(v_half, x_half, 0.3, 0.5)
    assert v_end == pytest.approx(0.6446464, abs=1e-7) and x_end == pytest.approx(0.5353600, abs=1e-7)
    forces = np.array([(0.0, 2.0), (0.5, 2.0), (0.5, 0.3), (1.0, 0.3)], dtype=[("time", float), ("F", float)])
    for kind, rtol, error in (("CoSimulation", None, 1e-8), ("ModelExchange", 1e-4, 1e-4), ("ModelExchange", 1e-8, 1e-6)):
        options = {} if rtol is None else {"relative_tolerance": rtol}  # CVode's x within 1.7e-5 at 1e-4, 6e-8 at 1e-8
        result = simulate_fmu(str(coast_fmu), fmi_type=kind, stop_time=1.0, output_interval=1e-3, input=forces,
                              output=["v", "x"], **options)
        assert result["v"][-1] == pytest.approx(v_end, abs=error) and result["x"][-1] == pytest.approx(x_end, abs=error)


@pytest.mark.parametrize("rtol", [1e-4, 1e-6, 1e-8])
def test_model_exchange_says_where_the_law_sticks(coast_fmu, capfd, rtol):
    """From v = 1 m/s under 0.3 N the mass stops at 100 ln(21/20) = 4.8790164 s and the load is within F_c: the
    event of the indicator's crossing ends the run with the reason, at that time."""
    stuck = M / C * math.log((1.0 - (0.3 - F_C) / C) / (0.0 - (0.3 - F_C) / C))
    assert stuck == pytest.approx(100.0 * math.log(21.0 / 20.0), rel=1e-14)
    with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
        simulate_fmu(str(coast_fmu), fmi_type="ModelExchange", stop_time=6.0, relative_tolerance=rtol,
                     output_interval=1e-2, start_values={"F": 0.3, "p": 1.0}, output=["v", "x"])
    log = capfd.readouterr()
    text = log.out + log.err
    assert "sticks on a step law" in text and "its event indicator at 0 (crossed, or at the start)" in text and "Radau" not in text
    assert "e.g. F_c*tanh(f(fr)/v_s) (v_s a new parameter, small against the flow's typical size)" in text  # whole
    at = float(text.split("sticks on a step law at t = ")[1].split(":")[0])
    assert at == pytest.approx(stuck, abs=1e-6)


def test_model_exchange_at_rest_under_no_load_stays(coast_fmu):
    """At rest under F = 0 the law needs no force (sign(0) = 0 holds exactly): no stick is declared, v stays 0;
    a load of 0.3 N set at 1 s, within F_c, is a stick at that time event."""
    result = simulate_fmu(str(coast_fmu), fmi_type="ModelExchange", stop_time=1.0, relative_tolerance=1e-8,
                          output_interval=1e-2, start_values={"F": 0.0}, output=["v", "x"])
    assert np.all(result["v"] == 0.0) and np.all(result["x"] == 0.0)
    forces = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 0.3), (2.0, 0.3)], dtype=[("time", float), ("F", float)])
    with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
        simulate_fmu(str(coast_fmu), fmi_type="ModelExchange", stop_time=2.0, relative_tolerance=1e-8,
                     output_interval=1e-2, input=forces, output=["v", "x"])


GEAR = dict(R_a=0.8, L_a=2e-3, K_t=0.3, J_1=5e-4, B_m=1e-3, N=0.2, J_2=0.1, k_th=50.0, k_s=2e5, th_m=0.3,
            T_c=1.5, b_l=0.5, w_s=1.0)
"""gear_stop_friction.toml's values in SI, with the brief's --set values (N, k_s, th_m, w_s, J_2, R_a)."""
SETS = ["--set", "N=0.2", "--set", "k_s=2e5", "--set", "th_m=0.3", "--set", "w_s=1.0", "--set", "J_2=0.1", "--set", "R_a=0.8"]


def gear_reference(t_end: float) -> np.ndarray:
    """(i, w_m, th) at ``t_end``: L_a i' = U - R_a i - K_t w_m, (J_1 + N^2 J_2) w_m' = K_t i - B_m w_m - N (T_sp + T_fr
    - T_L), th' = N w_m, T_sp = k_th th + k_s max(th - th_m, 0) + k_s min(th + th_m, 0), T_fr = T_c sign(w_l) + b_l w_l
    + b_l w_s tanh(w_l / w_s), U = 24 V to 0.15 s then -24 V, T_L = 2 N m, from i = 10 A, w_m = 10 rad/s, th = 0.
    Each mode (sign(w_l), the contacts) is held between the events located on it; a w_l crossing within the
    friction's bound would be a stick (none here)."""
    g = GEAR
    inertia = g["J_1"] + g["N"] ** 2 * g["J_2"]
    t, y = 0.0, np.array([10.0, 10.0, 0.0])
    mode = (1.0, False, False)  # sign(w_l), th > th_m, th < -th_m

    def f(t, y, mode, voltage):
        i, w_m, th = y
        w_l = g["N"] * w_m
        spring = g["k_th"] * th + g["k_s"] * (th - g["th_m"]) * mode[1] + g["k_s"] * (th + g["th_m"]) * mode[2]
        friction = g["T_c"] * mode[0] + g["b_l"] * w_l + g["b_l"] * g["w_s"] * np.tanh(w_l / g["w_s"])
        return [(voltage - g["R_a"] * i - g["K_t"] * w_m) / g["L_a"],
                (g["K_t"] * i - g["B_m"] * w_m - g["N"] * (spring + friction - 2.0)) / inertia, w_l]

    for stop, voltage in ((0.15, 24.0), (t_end, -24.0)):
        while t < stop:
            events = [lambda t, y, *_: y[1], lambda t, y, *_: y[2] - g["th_m"], lambda t, y, *_: y[2] + g["th_m"]]
            for event, direction in zip(events, (-mode[0], -1.0 if mode[1] else 1.0, 1.0 if mode[2] else -1.0)):
                event.terminal, event.direction = True, direction  # leaving the present mode only
            run = solve_ivp(f, (t, stop), y, method="Radau", rtol=1e-11, atol=1e-13, events=events,
                            args=(mode, voltage))
            t, y = run.t[-1], run.y[:, -1]
            if run.t_events[0].size:  # w_l = 0: the net torque there, the step at 0, must be beyond T_c (no stick)
                rate = f(t, y, (0.0, *mode[1:]), voltage)[1]
                assert abs(rate) * inertia > g["N"] * g["T_c"]
                mode = (float(np.sign(rate)), *mode[1:])
            if run.t_events[1].size:
                mode = (mode[0], not mode[1], mode[2])
            if run.t_events[2].size:
                mode = (mode[0], mode[1], not mode[2])
    return y


def test_model_exchange_through_end_stop_contacts_with_a_sliding_law(tmp_path):
    """The gear hits its stop while the friction slides fast (w_l about -10.5 rad/s at 0.2236 s): before, that
    contact's event ended the run as a stick; now it runs to 0.4 s as the reference does."""
    path = tmp_path / "gear.fmu"
    assert main(["fmu", str(MODELS / "gear_stop_friction.toml"), "--out", str(path), "--nominal", "U=24",
                 "--nominal", "T_L=5", *SETS]) == 0
    i, w_m, th = gear_reference(0.4)
    assert (i, w_m, th) == pytest.approx((-29.934, -2.9830, -0.294856), abs=2e-3)
    inputs = np.array([(0.0, 24.0, 2.0), (0.15, 24.0, 2.0), (0.15, -24.0, 2.0), (0.4, -24.0, 2.0)],
                      dtype=[("time", float), ("U", float), ("T_L", float)])
    for rtol in (1e-6, 1e-10):
        result = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=0.4, relative_tolerance=rtol,
                              output_interval=1e-3, input=inputs, start_values={"lam": 0.02, "h1": 5e-3},
                              output=["i", "w_m", "th"])
        error = 2e-2 if rtol > 1e-8 else 2e-5
        assert result["i"][-1] == pytest.approx(i, abs=error * abs(i))
        assert result["w_m"][-1] == pytest.approx(w_m, abs=error * abs(w_m))
        assert result["th"][-1] == pytest.approx(th, abs=error * abs(th))


def test_model_exchange_through_many_reversals_to_the_real_stick(tmp_path, capfd):
    """stop_friction_mass under 12 N bounces on its stop, its friction reversing 233 times, before it sticks in the
    stop at 0.69904399 s (scipy's Radau at rtol 1e-12 with every reversal and contact located:
    tests/test_step_law_reversal.py's reference); at rtol 1e-10 Model Exchange says so at 0.6990440 s.  A guard of
    the frozen modes (each reversal an event that sets the law's new mode): the run said so before them too."""
    from tests.test_step_law_reversal import reference

    segments = reference(12.0, 1.0)
    assert segments[-1][0] == "stick" and len(segments) > 200
    expected = float(segments[-1][1])
    path = tmp_path / "stop.fmu"
    assert main(["fmu", str(MODELS / "stop_friction_mass.toml"), "--out", str(path)]) == 0
    capfd.readouterr()
    with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
        simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=1.0, relative_tolerance=1e-10,
                     start_values={"F": 12.0}, output=["x"], output_interval=1e-3)
    text = "".join(capfd.readouterr())
    at = float(text.split("sticks on a step law at t = ")[1].split(":")[0])
    assert at == pytest.approx(expected, abs=1e-6)
