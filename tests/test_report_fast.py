"""The report's cheaper paths compute what the long way computes.

Oracles: the stage powers of the steady rows against the model's own stage
expressions evaluated by sympy at those rows, and against the samples of the
whole run; the BLAS thread request in a fresh process.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis.energy import energy_terms, power_samples, stage_power_rows
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def hold_run():
    system = compile_model(None)
    plant = prepare_plant(system)
    trajectory = simulate(system, SCENARIOS["hold"].with_options(load=70e3, t_end=0.05), plant=plant)
    return system, plant, trajectory


def test_the_stage_powers_of_some_rows_are_those_rows_of_the_samples(hold_run):
    """The steady means of Table 2 need the stage powers of the second half only: the same numbers, to the bit,
    as the samples of the whole run at those rows (each row's power is computed from that row alone)."""
    system, plant, trajectory = hold_run
    terms = energy_terms(system)
    samples = power_samples(system, trajectory, plant.library, terms)
    steady = trajectory.t >= trajectory.t[-1] / 2
    rows = stage_power_rows(system, trajectory.states[steady], trajectory.inputs[steady], plant.library, terms)
    assert set(rows) == {f"P_{name}" for name in system.stage_names}
    for name, values in rows.items():
        assert np.array_equal(values, samples[name][steady])


def test_the_stage_powers_equal_the_models_expressions(hold_run):
    """z^T Q z of each stage's quadratic form against the stage expression itself, lambdified by sympy."""
    system, plant, trajectory = hold_run
    table = np.hstack([trajectory.states, trajectory.inputs])[::50]
    rows = stage_power_rows(system, trajectory.states[::50], trajectory.inputs[::50], plant.library, energy_terms(system))
    values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()}
    variables = [*system.state_symbols, *system.input_symbols]
    for name, power in zip(system.stage_names, system.stage_powers):
        expected = sympy.lambdify(variables, power.xreplace(values), "numpy")(*table.T)
        scale = np.abs(expected).max()
        assert scale > 0 and np.allclose(rows[f"P_{name}"], expected, rtol=1e-12, atol=1e-12 * scale)


_THREADS = ("import os; from ehspcs_sym.report.parallel import one_blas_thread; one_blas_thread(); import numpy; "
            "print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['OMP_NUM_THREADS'])")


@pytest.mark.parametrize("given, expected", [(None, "1 1"), ("3", "3 1")])
def test_the_report_asks_for_one_blas_thread_unless_told(given, expected):
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    if given:
        env["OPENBLAS_NUM_THREADS"] = given
    done = subprocess.run([sys.executable, "-c", _THREADS], env=env, capture_output=True, text=True, check=True)
    assert done.stdout.split() == expected.split()
