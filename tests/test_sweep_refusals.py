"""A run refused before its first sample is an ``error`` row in the command's own words, not ``unstable``."""

from __future__ import annotations

import math

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, prepare

HOLD = scenario("hold").with_options(load=70000.0, t_end=0.3)


@pytest.fixture(scope="module")
def rig():
    return prepare(ModelSpec.from_file("ehspcs_rig").system())


@pytest.mark.parametrize("values, fragment", [
    ({"R_g1": 9.17e12, "R_g2": 9.17e6}, "no steady state found at this drive limit"),
    ({"R_g1": 9.17e12, "R_g2": 9.17e12}, "the drive cannot hold the model's own constant load still"),
])
def test_a_start_energy_refuses_is_an_error_row_not_unstable(rig, values, fragment, capsys):
    """ehspcs_rig at these leakages: energy --set refuses the start (exit 2, nothing simulated); the row was
    ``unstable``, which the docs keep for a run that diverged."""
    row = evaluate_point(rig, values, RunSettings(HOLD))
    assert row["status"] == "error" and fragment in row["message"], row
    assert math.isnan(row["energy_in_J"])
    sets = [flag for name, value in values.items() for flag in ("--set", f"{name}={value:g}")]
    assert main(["energy", "ehspcs_rig", *sets, "--scenario", "hold", "--load", "70000", "--t-end", "0.3"]) == 2
    line = capsys.readouterr().err.splitlines()[0].removeprefix("ehspcs-gen: error: ")
    assert fragment in line
    if "cannot hold" in fragment:  # energy's advice names --u-max; the row's names what a sweep can change
        assert line.endswith("(raise --u-max or lighten the load)")
        assert row["message"].endswith("a sweep runs at 380 V, it has no --u-max)") and "raise --u-max" not in row["message"]
        assert row["message"].split(" (lighten")[0] == line.split(" (raise")[0]
    else:
        assert row["message"] == line
