"""Open-loop simulation: signals, the exact ZOH path against analytic responses, Radau against scipy."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, run_open_loop, simulate_open_loop
from ehspcs_sym.simulate.signals import SignalError, parse_signal
from tests.conftest import compile_text

TEXTBOOK = Path(__file__).parent / "data" / "textbook"


def _rlc_step(t, E0, R, L, C):
    """Underdamped series RLC from rest, E = E0 from t = 0:
    u_C = E0 (1 - exp(-a t) (cos(w t) + a/w sin(w t))), i = C du_C/dt = E0/(w L) exp(-a t) sin(w t)."""
    a = R / (2 * L)
    w = math.sqrt(1 / (L * C) - a * a)
    decay = np.exp(-a * t)
    return E0 * (1 - decay * (np.cos(w * t) + a / w * np.sin(w * t))), E0 / (w * L) * decay * np.sin(w * t)


@pytest.mark.parametrize("values", [{}, {"R": 3.0, "L": 0.1, "C": 2e-4}])
def test_series_rlc_step_is_the_exact_response(values):
    """The exact ZOH transition gives the analytic step response at every sample (1e-6 of E0)."""
    system = compile_model(TEXTBOOK / "rlc.toml")
    parameters = {**system.graph.parameter_values, **values}
    run = simulate_open_loop(system, {"E": parse_signal("step(0, 5)")}, parameters, OpenLoopOptions(0.4, 1e-3))
    assert run.integrator == "zoh"
    u_c, current = _rlc_step(run.t, 5.0, parameters["R"], parameters["L"], parameters["C"])
    assert np.abs(run.output("u_C") - u_c).max() < 1e-6 * 5
    assert np.abs(run.output("i") - current).max() < 1e-6 * 5


def test_delayed_step_and_radau_agree_with_the_exact_response():
    """A step at t0 = 0.05 s on the sample grid: the response is the t - t0 shifted one; the
    generated Radau IIA step (order 5) agrees at h = 1e-4 s."""
    system = compile_model(TEXTBOOK / "rlc.toml")
    parameters = system.graph.parameter_values
    signal = {"E": parse_signal("step(0.05, 2)")}
    exact = simulate_open_loop(system, signal, parameters, OpenLoopOptions(0.3, 1e-4))
    expected, _ = _rlc_step(np.clip(exact.t - 0.05, 0, None), 2.0, 10.0, 0.5, 1e-3)
    assert np.abs(exact.output("u_C") - expected).max() < 1e-6 * 2
    radau = simulate_open_loop(system, signal, parameters, OpenLoopOptions(0.3, 1e-4, "radau"))
    assert radau.integrator == "radau"
    assert np.abs(radau.output("u_C") - expected).max() < 1e-6 * 2


NONLINEAR = (Path(__file__).parent / "data" / "models" / "tank_orifice.toml").read_text()
"""A tank drained by a smooth orifice (also tests/test_open_loop_budget.py)."""


def test_nonlinear_model_uses_radau_and_matches_a_fine_reference():
    """dV/dt = Q_in - k p / sqrt(1 + p^2), p = V/C, under a sine inflow held over each sample:
    the generated Radau IIA step (one per sample, h |lambda| = 0.4) against classical RK4 with
    40 substeps per sample (an independent integrator)."""
    system = compile_text(NONLINEAR)
    h, t_end, C, k = 2e-5, 0.01, 2e-3, 40.0
    run = simulate_open_loop(system, {"Q_in": parse_signal("sine(0.2, 100)")}, system.graph.parameter_values,
                             OpenLoopOptions(t_end, h))
    assert run.integrator == "radau"

    def rate(V, Q):
        return Q - k * (V / C) / math.sqrt(1 + (V / C) ** 2)

    V, dt, reference = 0.0, h / 40, [0.0]
    for Q in run.inputs[:-1, 0]:
        for _ in range(40):
            k1 = rate(V, Q)
            k2 = rate(V + dt / 2 * k1, Q)
            k3 = rate(V + dt / 2 * k2, Q)
            k4 = rate(V + dt * k3, Q)
            V += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        reference.append(V)
    reference = np.array(reference)
    assert np.abs(run.states[:, 0] - reference).max() <= 1e-6 * np.abs(reference).max()
    assert np.allclose(run.output("p"), run.states[:, 0] / C, rtol=1e-14)


def test_signal_forms():
    t = np.array([0.0, 0.5, 1.0, 2.0])
    assert parse_signal("step(1, 3)").at(t, 2.0).tolist() == [0, 0, 3, 3]
    assert parse_signal("ramp(0.5, 2)").at(t, 2.0).tolist() == [0, 0, 1, 3]
    assert np.allclose(parse_signal("sine(2, 0.25, 90)").at(t, 2.0), 2 * np.cos(2 * np.pi * 0.25 * t))
    chirp = parse_signal("chirp(1, 1, 3)").at(t, 2.0)  # phase 2 pi (t + t^2/2)
    assert np.allclose(chirp, np.sin(2 * np.pi * (t + t * t / 2)))
    assert parse_signal("-4.5").at(t, 2.0).tolist() == [-4.5] * 4


def test_table_signal_linear_and_held(tmp_path):
    table = tmp_path / "u.csv"
    table.write_text("t,value\n0,0\n1,10\n3,-2\n")
    t = np.array([-1.0, 0.5, 1.0, 2.0, 5.0])
    assert parse_signal(f"table({table})").at(t, 5).tolist() == [0, 5, 10, 4, -2]
    assert parse_signal(f"table({table}, held)").at(t, 5).tolist() == [0, 0, 10, 10, -2]


@pytest.mark.parametrize("text, message", [
    ("sin(1, 2)", "did you mean 'sine'"),
    ("step(1)", "expected step(t0, amplitude)"),
    ("sine(1, 0)", "> 0 Hz"),
    ("ramp(0, x)", "'x' is not a number"),
    ("step(0, inf)", "not finite"),
    ("table(/nonexistent.csv)", "cannot read"),
    ("table(a.csv, cubic)", "'linear' or 'held'"),
    ("banana", "expected a number or one of"),
])
def test_bad_signals_are_refused(text, message):
    with pytest.raises(SignalError, match=message.replace("(", r"\(").replace(")", r"\)")):
        parse_signal(text)


def test_cli_open_loop_csv_columns_and_bad_names(tmp_path, capsys):
    from ehspcs_sym.cli import main

    target = tmp_path / "run.csv"
    model = str(TEXTBOOK / "rlc.toml")
    assert main(["simulate", model, "--input", "E=step(0, 1)", "--t-end", "0.01", "--h", "1e-3", "--csv", str(target)]) == 0
    lines = target.read_text().splitlines()
    assert lines[0] == "t,flux,charge,E,u_C,i" and len(lines) == 12
    assert main(["simulate", model, "--input", "e=step(0, 1)"]) == 2
    assert "did you mean 'E'" in capsys.readouterr().err
    assert main(["simulate", model, "--input", "E=step(0, 1)", "--plot", str(tmp_path / "u.png"), "--outputs", "u_c"]) == 2
    assert "did you mean 'u_C'" in capsys.readouterr().err
    assert main(["simulate", model, "--input", "E=1", "--load", "5"]) == 2
    assert "--load does not apply" in capsys.readouterr().err
    assert main(["simulate", "--outputs", "v"]) == 2
    assert "--outputs does not apply" in capsys.readouterr().err
    with pytest.raises(EhspcsError, match="positive number of seconds"):
        run_open_loop(model, ["E=1"], {}, OpenLoopOptions(t_end=-1.0))


def test_paper_model_open_loop_needs_an_input_u(capsys):
    """The built-in model keeps its closed loop unless U is driven: --input F alone is refused;
    with U driven the run is open loop, the other inputs zero."""
    from ehspcs_sym.cli import main

    assert main(["simulate", "--input", "F=step(0, 100)"]) == 2
    assert "--input U=SIGNAL" in capsys.readouterr().err
    summary, run, _ = run_open_loop(None, ["U=10"], {}, OpenLoopOptions(t_end=0.05, h=1e-4))
    assert run.integrator == "zoh" and "open loop" in summary
    assert np.all(run.inputs[:, 0] == 10.0) and np.all(run.inputs[:, 1] == 0.0)


def test_a_line_above_the_dense_size_runs_banded_radau_and_matches_the_exact_transition(tmp_path):
    """60 lumps (120 states, above DENSE_LIMIT): auto picks the generated Radau step with its banded
    Newton matrix; the states at every sample agree with the exact zero-order-hold transition (scipy's
    expm of the same A, B: no C involved) to 1e-6 of their largest value; no dense Jacobian exists, and
    the exact path, for at most DENSE_LIMIT states, is refused by that limit (not by a memory it does not need)."""
    from benchmarks.lumped_line import lumped_line_model
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.codegen.c_functions import DENSE_LIMIT
    from ehspcs_sym.errors import CodegenError
    from ehspcs_sym.simulate.integrators import zero_order_hold
    from ehspcs_sym.statespace import linearise

    path = tmp_path / "line.toml"
    path.write_text(lumped_line_model(60).replace("R_l = 1e8", "R_l = 3e9"))
    system = compile_model(path)
    assert len(system.states) > DENSE_LIMIT
    values = system.graph.parameter_values
    run = simulate_open_loop(system, {"Q_in": parse_signal("step(0, 1e-6)")}, values, OpenLoopOptions(0.01, 1e-4))
    assert run.integrator == "radau"
    numeric = linearise(system).numeric(values)
    phi, gamma = zero_order_hold(numeric, 1e-4)
    exact = np.zeros_like(run.states)
    for k in range(1, len(exact)):
        exact[k] = phi @ exact[k - 1] + gamma @ run.inputs[k - 1]
    scale = np.abs(exact).max(axis=0)
    assert (scale > 0).all()  # the step has reached the far end of the line
    np.testing.assert_allclose(run.states, exact, rtol=0, atol=1e-6 * scale.max())
    reached = scale > 1e-2 * scale.max()  # the states the step has reached: each to 1e-5 of its own amplitude
    assert reached.sum() > 10
    assert (np.abs(run.states - exact).max(axis=0)[reached] < 1e-5 * scale[reached]).all()
    with pytest.raises(CodegenError, match="no dense Jacobian"):
        build_library(system).jacobian_x(np.zeros(len(system.states)), np.zeros(1))
    with pytest.raises(EhspcsError, match="zoh is for models of at most 100 states .*this one has 120"):
        simulate_open_loop(system, {"Q_in": parse_signal("step(0, 1)")}, values, OpenLoopOptions(0.01, 1e-4, "zoh"))


def test_a_line_above_the_dense_size_warns_when_one_step_a_sample_is_too_coarse(tmp_path):
    """51 lumps (102 states): above DENSE_LIMIT a sample is one Radau IIA step without error control.  At
    h = 4e-3 the end pressure is about 10 % off the exact zero-order-hold transition (scipy's expm on the
    balanced generator), and the run says so in one warning from the steps' embedded error estimates, naming
    a smaller --h; at h = 2e-4 the run is within 1e-3 of the exact transition in every state and says
    nothing."""
    from benchmarks.lumped_line import lumped_line_model
    from ehspcs_sym.codegen.c_functions import DENSE_LIMIT
    from ehspcs_sym.simulate.integrators import zero_order_hold
    from ehspcs_sym.simulate.one_step import ONE_STEP_TOLERANCE
    from ehspcs_sym.statespace import linearise

    path = tmp_path / "line.toml"
    path.write_text(lumped_line_model(51))
    system = compile_model(path)
    assert len(system.states) == DENSE_LIMIT + 2
    values = system.graph.parameter_values
    numeric = linearise(system).numeric(values)
    signals = {"Q_in": parse_signal("step(0, 1e-4)")}

    def errors(h):
        run = simulate_open_loop(system, signals, values, OpenLoopOptions(0.2, h))
        phi, gamma = zero_order_hold(numeric, h)
        exact = np.zeros_like(run.states)
        for k in range(1, len(exact)):
            exact[k] = phi @ exact[k - 1] + gamma @ run.inputs[k - 1]
        scale = np.abs(exact).max(axis=0)
        return run, np.abs(run.states - exact).max(axis=0) / scale

    coarse, off = errors(4e-3)
    assert coarse.integrator == "radau" and off.max() > 0.05  # the oracle sees what the warning is about
    (line,) = coarse.warnings
    assert "embedded error estimate" in line and "choose --h" in line
    assert coarse.one_step.relative > ONE_STEP_TOLERANCE
    suggested = coarse.one_step.suggested_h()
    assert suggested < 4e-3
    fine, off = errors(2e-4)
    assert off.max() < 1e-3 and fine.warnings == ()
    assert fine.one_step.estimated == fine.one_step.samples == 1000


def test_states_ahead_of_a_line_s_front_are_judged_against_their_quantity_s_largest(tmp_path):
    """A tester's 300-lump line warned of 3.4e-4 in G60, whose peak was 1.15e-27 (the front had not reached it)
    while G1 peaked at 557, and the whole run was within 1.8e-7 of a Radau run at rtol 1e-10.  Here the
    51-lump line over 0.01 s at h = 1e-4: the estimate was 0.0014 of G41's own peak of 1.9e-27 and the run
    warned; against at least 1e-4 of the largest momentum (or volume) it is 1.8e-5, quiet, and the exact
    zero-order-hold transition agrees: every state within 1e-5 of the largest of its quantity."""
    from benchmarks.lumped_line import lumped_line_model
    from ehspcs_sym.simulate.integrators import zero_order_hold
    from ehspcs_sym.simulate.one_step import ONE_STEP_TOLERANCE
    from ehspcs_sym.statespace import linearise

    path = tmp_path / "line.toml"
    path.write_text(lumped_line_model(51))
    system = compile_model(path)
    values = system.graph.parameter_values
    h = 1e-4
    run = simulate_open_loop(system, {"Q_in": parse_signal("step(0, 1e-4)")}, values, OpenLoopOptions(0.01, h))
    assert run.warnings == () and run.one_step.relative < ONE_STEP_TOLERANCE
    phi, gamma = zero_order_hold(linearise(system).numeric(values), h)
    exact = np.zeros_like(run.states)
    for k in range(1, len(exact)):
        exact[k] = phi @ exact[k - 1] + gamma @ run.inputs[k - 1]
    from ehspcs_sym.simulate.one_step import state_quantities

    quantities = state_quantities(system)
    assert set(quantities) == {("name", "C", "V"), ("name", "I", "G")}
    peak = np.abs(exact).max(axis=0)
    for quantity in set(quantities):
        mine = np.array([q == quantity for q in quantities])
        assert np.abs(run.states - exact)[:, mine].max() < 1e-5 * peak[mine].max()
    far = np.abs(run.states[:, -1]).max()
    assert 0 < far < 1e-20 * peak.max()  # the far end: ahead of the front, as the tester's G60 was
