"""A run held still at rest by a voltage beyond the drive's limit is refused, not run from a state the limited
drive never reached (the tester's 200 kg weight on the paper model: a 561 V rest at 380 V, whose run spent 28 kJ
of rotor energy the supply never gave and warned only 'not settled')."""

import subprocess
import sys
from pathlib import Path

import pytest

VERT = Path(__file__).parent / "data" / "affine" / "vert.toml"
G = 9.80665  # the library's gravity component


def _rest_voltage_by_hand(mass: float) -> float:
    """Table 1's still hold of a weight: the chambers' difference W/A, the cylinder's leakage through R_c and both
    lines, the pump's internal leakage at its own pressure difference, the motor's torque and back-EMF."""
    R_w, m, D_p, R_p, R_c, A, R_g = 1.5, 0.2, 3e-6, 1.98e8, 5e11, 1.256e-3, 9.17e6
    dp_cylinder = mass * G / A
    q_cylinder = dp_cylinder / R_c
    dp_pump = dp_cylinder + 2 * R_g * q_cylinder
    omega = (dp_pump / R_p + q_cylinder) / D_p
    current = D_p * dp_pump / m
    return R_w * current + m * omega


def _run(*args):
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *args], capture_output=True, text=True, timeout=300)


def test_a_weight_the_drive_cannot_hold_is_refused_naming_the_voltage_it_needs():
    needed = _rest_voltage_by_hand(200.0)
    assert 380 < needed < 600
    result = _run("simulate", str(VERT), "--scenario", "hold", "--load", "0", "--t-end", "0.01", "--set", "load_M=200")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert "cannot hold the model's own constant load" in line and "380 V limit" in line and "--u-max" in line
    said = float(line.split("U = ")[1].split(" V")[0])
    assert said == pytest.approx(needed, rel=1e-3)
    energy = _run("energy", str(VERT), "--scenario", "hold", "--load", "0", "--t-end", "0.01", "--set", "load_M=200")
    assert energy.returncode == 2 and "cannot hold the model's own constant load" in energy.stderr
    assert "--u-max" in energy.stderr  # energy runs simulate's closed loop, with its --u-max


def test_a_weight_within_the_limit_still_starts_held():
    assert _rest_voltage_by_hand(100.0) < 380
    result = _run("simulate", str(VERT), "--scenario", "hold", "--load", "0", "--t-end", "0.01", "--set", "load_M=100",
                  "--csv", "-")
    assert result.returncode == 0, result.stderr
    first = result.stdout.splitlines()[1].split(",")
    header = result.stdout.splitlines()[0].split(",")
    assert float(first[header.index("U")]) == pytest.approx(_rest_voltage_by_hand(100.0), rel=1e-3)
