"""Closed-loop simulation in the generated C: against the Python oracle and a reference integrator, and the physics."""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.controllers import python_closed_loop
from ehspcs_sym.simulate.integrators import cvodes_stepper, zero_order_hold
from ehspcs_sym.simulate.run import SimulateOptions, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise

SHORT = dataclasses.replace(SCENARIOS["step"], t_step=1e-3, t_end=0.2)  # the step early, to keep the reference short


@pytest.fixture(scope="module")
def system():
    return compile_model()


@pytest.fixture(scope="module")
def numeric(system):
    return linearise(system).numeric(system.graph.parameter_values)


@pytest.mark.parametrize("kind", ["smc", "pi"])
def test_generated_loop_equals_the_python_oracle(system, numeric, kind):
    """Same controller law, same exact transition: C and Python agree to rounding."""
    trajectory = simulate(system, SHORT, SimulateOptions(controller=kind, integrator="zoh"))
    phi, gamma = zero_order_hold(numeric, SHORT.h)
    oracle = python_closed_loop(system, numeric, trajectory.design, SHORT, lambda x, u: phi @ x + gamma @ u)
    position = trajectory.output("x")
    np.testing.assert_allclose(position, oracle[:, 9], rtol=1e-10, atol=1e-12 * np.abs(oracle[:, 9]).max())


@pytest.mark.parametrize("integrator", ["zoh", "radau"])
def test_generated_loop_equals_a_reference_integration(system, numeric, integrator):
    """CasADi cvodes at rtol 1e-12 over every sample, with the Python controller: 1e-6 relative in position."""
    trajectory = simulate(system, SHORT, SimulateOptions(integrator=integrator))
    reference = python_closed_loop(system, numeric, trajectory.design, SHORT, cvodes_stepper(system, SHORT.h))
    scale = np.abs(reference[:, 9]).max()
    assert scale > 1e-3  # the piston has moved most of the 3 mm
    assert np.abs(trajectory.output("x") - reference[:, 9]).max() <= 1e-6 * scale


def test_step_settles_within_a_micrometre_and_respects_the_voltage_limit(system):
    trajectory = simulate(system, SCENARIOS["step"])
    error = np.abs(trajectory.output("x") - trajectory.x_ref)
    assert error[-1] < 1e-6
    assert error[np.searchsorted(trajectory.t, 1.5):].max() < 1e-6  # settled, not passing through
    assert np.abs(trajectory.input("U")).max() <= 380.0
    assert trajectory.warnings == ()


def test_smc_settles_faster_and_without_the_overshoot_of_pi(system):
    results = {kind: simulate(system, SCENARIOS["step"], SimulateOptions(controller=kind)) for kind in ("smc", "pi")}
    final = {k: abs(r.output("x")[-1] - 3e-3) for k, r in results.items()}
    overshoot = {k: max(r.output("x").max() - 3e-3, 0.0) for k, r in results.items()}
    assert final["smc"] < 1e-3 * final["pi"]
    assert overshoot["smc"] < 1e-9 < overshoot["pi"]
    assert np.abs(results["pi"].input("U")).max() <= 380.0


@pytest.mark.parametrize("load", [70e3, 140e3, 210e3])
def test_holding_the_paper_loads_saturates_and_says_so(system, load):
    """Table 1's leakage cannot be made up at 380 V: the voltage saturates, the load pushes the piston back."""
    trajectory = simulate(system, SCENARIOS["hold"].with_options(load=load, t_end=0.2))
    voltage = trajectory.input("U")
    assert np.abs(voltage).max() <= 380.0 and np.mean(np.abs(voltage) == 380.0) > 0.9
    assert trajectory.output("x")[-1] < -1e-3  # pushed back, not held
    assert any("cannot hold" in w for w in trajectory.warnings)


def test_cli_writes_the_csv_and_the_plot(tmp_path, capsys):
    table, figure = tmp_path / "step.csv", tmp_path / "step.png"
    assert main(["simulate", "--t-end", "1.0", "--csv", str(table), "--plot", str(figure)]) == 0
    assert "final position error" in capsys.readouterr().out
    rows = list(csv.reader(table.open()))
    assert rows[0] == ["t", "P1", "P2", "V1", "P3", "V2", "V3", "P4", "V4", "V5", "x", "U", "F", "v", "x_ref"]
    assert len(rows) == 1 + 10001 and float(rows[-1][0]) == pytest.approx(1.0)
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_cli_hold_warns_on_stderr(capsys):
    assert main(["simulate", "--scenario", "hold", "--load", "70000", "--t-end", "0.05"]) == 0
    err = capsys.readouterr().err
    assert "warning: the drive cannot hold 70 kN: even at 380 V" in err
    assert "warning: the drive cannot hold 70 kN; at 380 V it holds a load F of at most 1.33 kN" in err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--scenario", "ramp"], "unknown scenario 'ramp'"),
        (["--controller", "lqr"], "unknown controller 'lqr'"),
        (["--t-end", "0"], "--t-end 0.0: must be a positive"),
        (["--h=-1e-4"], "--h -0.0001: must be a positive"),
        (["--set", "nope=1"], "--set nope: not a parameter"),
        (["--integrator", "euler"], "unknown integrator 'euler'"),
    ],
)
def test_bad_simulate_input_exits_2(tmp_path, capsys, argv, fragment):
    table = tmp_path / "out.csv"
    assert main(["simulate", *argv, "--csv", str(table)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and fragment in err
    assert not table.exists()


def test_a_diverging_run_stops_naming_time_and_state(tmp_path, capsys):
    """A load beyond the double range: the run stops at the first non-finite state.

    (Negative damping, which made the plant unstable, is now refused before the run: see test_laws.)
    """
    table = tmp_path / "out.csv"
    assert main(["simulate", "--load", "1e308", "--integrator", "radau", "--t-end", "2", "--csv", str(table)]) == 2
    err = capsys.readouterr().err
    assert "simulation diverged at t =" in err and "in state" in err
    assert not table.exists()


@pytest.mark.parametrize("integrator", ["zoh", "radau"])
def test_a_run_in_chunks_gives_the_bits_of_one_call(system, integrator, capsys):
    """With a progress bar the loop runs in chunks of 1000 samples into one set of logs: the same
    trajectory, bit for bit, as the single call."""
    one = simulate(system, SHORT, SimulateOptions(integrator=integrator))
    chunked = simulate(system, SHORT, SimulateOptions(integrator=integrator, progress=True))
    assert "100%" in capsys.readouterr().err and len(one.t) == SHORT.samples > 2000
    for name in ("states", "inputs", "outputs"):
        assert getattr(one, name).tobytes() == getattr(chunked, name).tobytes()
