"""The closed loop takes a sample whose counts fail again in halves (``<prefix>_advance_halved``), as the open loop does.

With the energies under the tolerance (tests/test_sample_energy.py) a closed loop on a user's end stop (the 3 mm step
on ``relief_stop_drive`` with its stops at +-2 mm) asked finer counts of the sample at t = 0.0659 s, and at h/4096 the
step had no Newton solution: the run stopped ("simulation diverged at t = 0.0659 s").  Keeping the coarser count that
converged instead accepted a result whose finer count was never checked (a step law's stick then came one sample
late, tests/test_step_law_reversal.py).  Now the sample is taken in halves, recorded as one sample of h/4096, and as
unmet where it does not meet the tolerance.

What Newton could not solve there was the closed relief valve's law: its seated rounding summed terms of ~|z| to
~w^6/|z|^5 and rounded to more than the chamber at rest could be corrected by.  The component now evaluates the same
function without cancellation (tests/test_seated_rounding.py) and ``relief_stop_drive`` asks no halving any more (none
up to 0.07 s at h = 1e-4); these tests take the law's earlier form, written out as an R element in
relief_stop_drive_cancelling.toml, whose sample at t = 0.059 s at h = 1e-3 no count solves.
"""

from __future__ import annotations

from pathlib import Path

import mpmath
import numpy as np
import pytest

from ehspcs_sym.codegen.build import CodegenError
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import scenario

DRIVE = Path(__file__).parent / "data" / "models" / "relief_stop_drive.toml"
CANCELLING = DRIVE.with_name("relief_stop_drive_cancelling.toml")
H = 1e-3
SWITCH = 59  # the sample at t = 0.059 s of the cancelling law's drive


@pytest.fixture(scope="module")
def runs():
    system = compile_model(CANCELLING)
    # a run of t_end / h + 1 samples advances each of them, the last one's too (the record counts it)
    runs = [simulate(system, scenario("step").with_options(t_end=k * H, h=H)) for k in (SWITCH - 1, SWITCH, SWITCH + 1)]
    return system, *runs


def test_the_sample_whose_counts_fail_is_taken_in_halves(runs):
    system, _, _, after = runs
    library = prepare_plant(system).library
    library.set_parameters(**system.graph.parameter_values)
    x, u = after.states[SWITCH], after.inputs[SWITCH]
    with pytest.raises(CodegenError, match="also in 2.44141e-07 s steps"):
        library.advance_energy(x, u, H, np.zeros(library.npowers))  # no count converges all the way
    energy = np.zeros(library.npowers)
    halved, steps = library.advance_halved(x, u, H, energy)
    assert steps == 4096
    np.testing.assert_array_equal(after.states[SWITCH + 1], halved)  # the loop's own sample, to the bit
    np.testing.assert_array_equal(after.interval_energies.values[SWITCH], energy)


def test_the_halved_sample_is_recorded_as_unmet(runs):
    _, before, switched, _ = runs  # their samples up to 0.058 s and up to 0.059 s
    assert switched.unmet.samples == before.unmet.samples + 1
    assert switched.unmet.count == before.unmet.count + 1


def test_a_sample_newton_cannot_solve_at_any_step_is_refused_not_halved_for_minutes(tmp_path):
    """At h = 1e-3 the chamber of ``relief_stop_drive`` rests at V ~ 1e-20 m^3 while a closed relief valve's law in
    the seated rounding's earlier form (``(z + S)/2 - w^2/(4 S) - w^4/(16 S^3)``, written out in
    relief_stop_drive_cancelling.toml) rounds to ~1e-19 m^3/s: no count of any sample from t = 0.004 s converges,
    and twenty halvings of each such sample took seconds a sample (the run did not end in 300 s).  The closed loop
    halves four times at most (CLOSED_LOOP_HALVINGS) and refuses the sample in one line, as before the loop halved
    at all.  (The relief_valve component now evaluates the same function without cancellation:
    test_the_drive_at_a_coarse_sample_runs_at_its_equilibrium.)"""
    import subprocess
    import sys

    env = {**__import__("os").environ, "EHSPCS_CACHE": str(tmp_path / "cache")}
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(CANCELLING), "--h", "1e-3", "--t-end", "0.2"],
                         capture_output=True, text=True, env=env, timeout=240)
    assert run.returncode == 2, run.stderr
    errors = [line for line in run.stderr.splitlines() if line.startswith("ehspcs-gen: error:")]
    assert len(errors) == 1 and "simulation diverged at t = " in errors[0], run.stderr


def _equilibrium(values: dict[str, float]) -> dict[str, float]:
    """The drive held at x = 0 with no load, in 50 digits: the chamber at p = 0 (the piston holds no force), the pump
    running backwards at the flow the relief valve lets in from the tank, ``D w = Q(-p_T)`` (its seated law in the
    documented form, ``G dp + K (tight_ramp(dp - p_set) - tight_ramp(-p_set))``), the motor's torque its friction's."""
    mpmath.mp.dps = 50
    v = {name: mpmath.mpf(value) for name, value in values.items()}

    def tight_ramp(z):
        root = mpmath.sqrt(z**2 + v["bnd"] ** 2)
        return (z + root) / 2 - v["bnd"] ** 2 / (4 * root) - v["bnd"] ** 4 / (16 * root**3)

    dp = -v["p_T"]
    flow = v["rv_G_leak"] * dp + v["Ko"] * (tight_ramp(dp - v["ps"]) - tight_ramp(-v["ps"]))
    speed = flow / v["D"]
    current = v["B_m"] * speed / v["K_t"]
    return {"h": float(v["J"] * speed), "lam": float(v["L_a"] * current), "U": float(v["R_a"] * current + v["K_t"] * speed)}


def test_the_drive_at_a_coarse_sample_runs_at_its_equilibrium():
    """``relief_stop_drive`` at h = 1e-3 (refused at t = 0.084 s while its relief valve's law cancelled) runs to
    0.2 s, every sample at the 50-digit equilibrium: the motor's momentum and the voltage to 1e-14 (the cancelling
    law's start was 2.7e-9 off, its run drifted to x = 7e-16 m by 0.08 s), the flux to 2e-12 (the current is the
    small difference ``(U - K_t w)/R_a``, 1/800 of the voltage's ``U/R_a``: the controller's 1e-15 of U is 1e-12 of
    it), the chamber and the rod at rest to the rounding of the flows through the chamber (2e-9 m^3/s: V under
    1e-24 m^3, x under 1e-20 m)."""
    system = compile_model(DRIVE)
    run = simulate(system, scenario("step").with_options(t_end=0.2, h=1e-3))
    assert len(run.t) == 201
    expected = _equilibrium(system.graph.parameter_values)
    np.testing.assert_allclose(run.states[:, run.state_names.index("h")], expected["h"], rtol=1e-14, atol=0)
    np.testing.assert_allclose(run.states[:, run.state_names.index("lam")], expected["lam"], rtol=2e-12, atol=0)
    np.testing.assert_allclose(run.input("U"), expected["U"], rtol=1e-14, atol=0)
    assert np.abs(run.states[:, run.state_names.index("V")]).max() < 1e-24
    assert np.abs(run.output("x")).max() < 1e-20
