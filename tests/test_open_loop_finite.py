"""An open-loop run whose numbers leave the finite ones is refused by its time, quietly.

An output whose expression is not defined at the state reached (``log(e(C1))``
of a negative voltage, ``sqrt(f(L1))`` of a negative current, ``p_L/q_C`` at an
empty capacitor) was written to the CSV as ``nan`` or ``-inf`` and printed in
the summary with exit 0; a state that overflows on the exact hold printed two
numpy warnings before the refusal.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ehspcs_sym.cli import main

RLC = (Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text()


@pytest.mark.parametrize("output, value, time", [
    ("log(e(C1))", "-inf", "0"),  # log(0) at rest
    ("f(L1)**0.5", "nan", "0.0001"),  # the current turns negative under E = -1
    ("flux/charge", "nan", "0"),  # 0/0 at rest
])
def test_an_output_that_is_not_finite_stops_the_run_with_its_time_and_state(output, value, time, tmp_path, capsys):
    model = tmp_path / "rlc.toml"
    model.write_text(RLC.replace('i = "f(L1)"', f'i = "{output}"'))
    target = tmp_path / "run.csv"
    assert main(["simulate", str(model), "--input", "E=-1", "--t-end", "0.003", "--csv", str(target)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert f"error: output 'i' is {value} at t = {time} s: its expression" in err and "state reached (flux = " in err
    assert not target.exists()


def test_the_same_outputs_where_they_are_defined_still_run(tmp_path, capsys):
    """sqrt of the current under E = +1 stays real: the run and its CSV are as before."""
    model = tmp_path / "rlc.toml"
    model.write_text(RLC.replace('i = "f(L1)"', 'i = "f(L1)**0.5"'))
    target = tmp_path / "run.csv"
    assert main(["simulate", str(model), "--input", "E=1", "--t-end", "0.003", "--csv", str(target)]) == 0
    assert "nan" not in target.read_text() and "inf" not in target.read_text()


def test_a_state_that_overflows_on_the_exact_hold_is_refused_without_numpy_warnings(tmp_path):
    """An integrator fed by itself, dQi/dt = Qi + f(L1), grows as e^t and overflows a double near t = 710 s: one
    line naming the time, no RuntimeWarning on standard error (which numpy's matrix product printed twice)."""
    import subprocess
    import sys

    model = tmp_path / "rlc.toml"
    model.write_text(RLC + '[integrators]\nQi = "Qi + f(L1)"\n')
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(model), "--input", "E=1",
                          "--t-end", "800", "--h", "1"], capture_output=True, text=True)
    assert run.returncode == 2, run.stdout
    assert run.stderr.count("\n") == 1 and "RuntimeWarning" not in run.stderr, run.stderr
    assert "simulation diverged at t = 7" in run.stderr


def test_a_coarse_sample_time_no_longer_changes_a_nonlinear_run(tmp_path):
    """The open loop of a small nonlinear model is error-controlled as the closed loop's samples are: the Duffing
    oscillator (linearised modes at 20-30 rad/s) stepped at h = 0.1 s (h |lambda| about 3) ran in one Radau step per
    sample and was 1.5 mm off a 27 mm swing; now each sample is split until two step counts agree. Oracle: scipy's
    Radau at rtol 1e-11 on the model's own state equations (hand-written from the file)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    model = Path(__file__).parent / "data" / "models" / "duffing.toml"
    rows = {}
    for h in ("0.1", "0.001"):
        target = tmp_path / f"run{h}.csv"
        assert main(["simulate", str(model), "--input", "F=step(0,3)", "--h", h, "--t-end", "2", "--csv", str(target)]) == 0
        rows[h] = np.loadtxt(target, delimiter=",", skiprows=1)
    M, c, c2, k1, k3 = 0.5, 0.3, 0.05, 200.0, 4e4

    def rates(t, z):
        p, x = z
        v = p / M
        return [3.0 - c * v - c2 * v * np.sqrt(v * v + 0.01) - k1 * x - k3 * x**3, v]

    reference = solve_ivp(rates, (0.0, 2.0), [0.0, 0.0], method="Radau", rtol=1e-11, atol=1e-14,
                          t_eval=rows["0.1"][:, 0]).y.T
    columns = [1, 2]  # p, x after t
    assert np.abs(rows["0.1"][:, columns] - reference).max() < 1e-8 * np.abs(reference).max()
    assert np.abs(rows["0.1"][:, columns] - rows["0.001"][::100, columns]).max() < 1e-8 * np.abs(reference).max()
