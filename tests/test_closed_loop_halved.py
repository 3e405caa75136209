"""The closed loop takes a sample whose counts fail again in halves (``<prefix>_advance_halved``), as the open loop does.

With the energies under the tolerance (tests/test_sample_energy.py) a closed loop on a user's end stop (the 3 mm step
on ``relief_stop_drive`` with its stops at +-2 mm) asks finer counts of the sample at t = 0.0659 s, and at h/4096 the
step at the switch has no Newton solution: the run stopped ("simulation diverged at t = 0.0659 s").  Keeping the
coarser count that converged instead accepted a result whose finer count was never checked (a step law's stick then
came one sample late, tests/test_step_law_reversal.py).  Now the sample is taken in halves, recorded as one sample of
h/4096, and as unmet where it does not meet the tolerance.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.codegen.build import CodegenError
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import scenario

DRIVE = Path(__file__).parent / "data" / "models" / "relief_stop_drive.toml"
H = 1e-4
SWITCH = 659  # the sample at t = 0.0659 s


@pytest.fixture(scope="module")
def runs():
    system = compile_model(DRIVE, {"stops_stroke": 0.004})
    # a run of t_end / h + 1 samples advances each of them, the last one's too (the record counts it)
    runs = [simulate(system, scenario("step").with_options(t_end=k * H)) for k in (SWITCH - 1, SWITCH, SWITCH + 1)]
    return system, *runs


def test_the_sample_whose_counts_fail_is_taken_in_halves(runs):
    system, _, _, after = runs
    library = prepare_plant(system).library
    library.set_parameters(**system.graph.parameter_values)
    x, u = after.states[SWITCH], after.inputs[SWITCH]
    with pytest.raises(CodegenError, match="also in 2.44141e-08 s steps"):
        library.advance_energy(x, u, H, np.zeros(library.npowers))  # no count converges all the way
    energy = np.zeros(library.npowers)
    halved, steps = library.advance_halved(x, u, H, energy)
    assert steps == 4096
    np.testing.assert_array_equal(after.states[SWITCH + 1], halved)  # the loop's own sample, to the bit
    np.testing.assert_array_equal(after.interval_energies.values[SWITCH], energy)


def test_the_halved_sample_is_recorded_as_unmet(runs):
    _, before, switched, _ = runs  # their samples up to 0.0658 s and up to 0.0659 s
    assert switched.unmet.samples == before.unmet.samples + 1
    assert switched.unmet.count == before.unmet.count + 1


def test_a_sample_newton_cannot_solve_at_any_step_is_refused_not_halved_for_minutes(tmp_path):
    """At h = 1e-3 the chamber of ``relief_stop_drive`` rests at V ~ 1e-20 m^3 while the closed relief valve's law
    rounds to ~1e-19 m^3/s: no count of any sample from t = 0.004 s converges, and twenty halvings of each such sample
    took seconds a sample (the run did not end in 300 s).  The closed loop halves four times at most
    (CLOSED_LOOP_HALVINGS) and refuses the sample in one line, as before the loop halved at all."""
    import subprocess
    import sys

    env = {**__import__("os").environ, "EHSPCS_CACHE": str(tmp_path / "cache")}
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(DRIVE), "--h", "1e-3", "--t-end", "0.2"],
                         capture_output=True, text=True, env=env, timeout=240)
    assert run.returncode == 2, run.stderr
    errors = [line for line in run.stderr.splitlines() if line.startswith("ehspcs-gen: error:")]
    assert len(errors) == 1 and "simulation diverged at t = " in errors[0], run.stderr
