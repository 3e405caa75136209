"""Samples long beside a model's damped modes, and run times just off the sample grid.

A tester's ``simulate tests/data/models/duffing.toml --input 'F=step(0, 1)' --t-end 6000 --h 3000`` and
``report tests/data/models/relief_stop_drive.toml`` (its step horizon gives samples of 500 s) ended in an
``OverflowError`` traceback: the fraction of a mode that a sample keeps against the mode's own decay,
``exp(m ln|R| - Re(lambda) h)``, is about ``exp(24500)`` for a mode of -49 1/s over 500 s (the step keeps far more
of it than the mode keeps of itself: it hides nothing).  And ``--t-end 0.0999999999 --h 0.1`` was refused as
"--t-end 0.1: must be a whole number ... of samples of h = 0.1 s" while ``--t-end 0.10000001`` ran.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.simulate.fast_modes import hiding_pair, run_fraction

MODELS = Path(__file__).resolve().parent / "data" / "models"


def test_a_heavily_damped_mode_over_a_long_sample_hides_nothing():
    pair, fraction = hiding_pair(complex(-49.0, 195.0), 500.0)
    assert fraction == pytest.approx(1.7976931348623157e308) and math.isfinite(fraction)
    assert run_fraction(complex(-49.0, 195.0), 500.0, (3, 0, 1)) > 1.0


def test_duffing_over_samples_of_3000_s(tmp_path, capsys):
    out = tmp_path / "d.csv"
    assert main(["simulate", str(MODELS / "duffing.toml"), "--input", "F=step(0, 1)", "--t-end", "6000", "--h", "3000",
                 "--csv", str(out)]) == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows.shape[0] == 3 and rows[-1, 0] == 6000.0
    assert "Traceback" not in capsys.readouterr().err


def test_report_of_relief_stop_drive(tmp_path):
    assert main(["report", str(MODELS / "relief_stop_drive.toml"), "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "report.md").exists()


@pytest.mark.parametrize("t_end", ["0.0999999999", "0.10000001"])
def test_run_times_within_the_grid_tolerance_either_side(tmp_path, t_end):
    out = tmp_path / "s.csv"
    assert main(["simulate", str(MODELS / "duffing.toml"), "--input", "F=1", "--t-end", t_end, "--h", "0.1",
                 "--csv", str(out)]) == 0
    assert np.loadtxt(out, delimiter=",", skiprows=1)[-1, 0] == pytest.approx(0.1, rel=1e-15)


def test_a_run_time_off_the_grid_is_said_with_its_digits(capsys):
    assert main(["simulate", str(MODELS / "duffing.toml"), "--input", "F=1", "--t-end", "0.09999", "--h", "0.1"]) == 2
    assert "--t-end 0.09999: must be a whole number (at least 1) of samples of h = 0.1 s" in capsys.readouterr().err


@pytest.mark.parametrize("command", [
    ["simulate", str(MODELS / "duffing.toml"), "--input", "F=step(0,1)", "--t-end", "1e308"],
    ["simulate", "--t-end", "2e304"],
    ["energy", "--t-end", "1e308"],
])
def test_more_samples_than_a_double_counts(capsys, command):
    """``t_end / h`` of inf was an OverflowError traceback in ``round``; now one line."""
    assert main(command) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is more samples than a double counts" in err, err


def test_a_signal_beyond_a_double_is_said_as_such(capsys):
    """``sine(1,1e308)`` is NaN from t = 0 (2 pi 1e308 overflows): it leaked numpy's warnings and was called a
    divergence of the solver."""
    assert main(["simulate", str(MODELS / "duffing.toml"), "--input", "F=sine(1,1e308)", "--t-end", "0.05"]) == 2
    err = capsys.readouterr().err
    assert "RuntimeWarning" not in err and "diverged" not in err
    assert "--input F=sine(1,1e308): the signal is not a finite number at t = 0 s" in err
