"""The batched per-sample C functions (``<prefix>_*_rows``) and the vectorised power samples.

The oracle of a ``_rows`` function is its single-sample function called once
per row (the same generated code, so the numbers must be bit-identical); the
oracle of the power samples is the causality-free numeric assembly of
``tests/test_energy_oracle.py``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ehspcs_sym.analysis.energy import energy_terms, power_samples
from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.pipeline import compile_model
from tests.test_energy_oracle import LOSSY, _assembled_powers


def _random_rows(system, samples: int, seed: int):
    rng = np.random.default_rng(seed)
    states = rng.normal(size=(samples, len(system.states))) * 1e-3
    inputs = rng.uniform(-380, 380, size=(samples, len(system.inputs)))
    return states, inputs


@pytest.mark.parametrize("model", ["ehspcs", "ehspcs_rig"])
def test_rows_equal_one_call_per_sample(model):
    system = compile_model(model)
    compiled = build_library(system)
    states, inputs = _random_rows(system, 37, seed=3)
    pairs = list(zip(states, inputs))
    np.testing.assert_array_equal(compiled.bond_effort_rows(states, inputs), [compiled.bond_effort(x, u) for x, u in pairs])
    np.testing.assert_array_equal(compiled.bond_flow_rows(states, inputs), [compiled.bond_flow(x, u) for x, u in pairs])
    np.testing.assert_array_equal(compiled.dissipation_rows(states, inputs), [compiled.dissipation(x, u) for x, u in pairs])
    np.testing.assert_array_equal(compiled.stored_energy_rows(states), [compiled.stored_energy(x) for x in states])
    assert np.abs(compiled.dissipation_rows(states, inputs)).max() > 0  # exercised


def test_rows_refuse_mismatched_shapes():
    system = compile_model()
    compiled = build_library(system)
    states, inputs = _random_rows(system, 5, seed=4)
    with pytest.raises(CodegenError, match="rows of length"):
        compiled.dissipation_rows(states[:, :-1], inputs)
    with pytest.raises(CodegenError, match="5 of them"):
        compiled.dissipation_rows(states, inputs[:4])


@pytest.mark.parametrize("with_terms", [False, True])
def test_power_samples_on_a_shared_library_equal_the_numeric_assembly(with_terms):
    """A library compiled with other values, handed in, is set to the system's values; the stage powers
    from the quadratic forms (with_terms) equal the assembly as the direct evaluation does."""
    system = compile_model(parameters=LOSSY)
    other = build_library(compile_model())  # the same structure, the default values in its struct
    states, inputs = _random_rows(system, 9, seed=5)
    inputs[:, 1] *= 100
    trajectory = SimpleNamespace(states=states, inputs=inputs, t=np.arange(9) * 1e-4)
    ours = power_samples(system, trajectory, other, energy_terms(system) if with_terms else None)
    names = [s.name for s in system.states]
    expected = [_assembled_powers(system, dict(zip(names, x)), dict(zip(system.inputs, u))) for x, u in zip(states, inputs)]
    assert set(ours) == set(expected[0])
    for key in ours:
        reference = np.array([row[key] for row in expected])
        np.testing.assert_allclose(ours[key], reference, rtol=1e-9, atol=1e-12 * np.abs(reference).max(), err_msg=key)
