"""The generated closed loop's exact transition: column-major Phi and Gamma, summed row by row
in the order x then u (the same bits as a plain row sum), and refused at the wrong shape."""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.controllers import design_controller
from ehspcs_sym.simulate.integrators import zero_order_hold
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise


@pytest.fixture(scope="module")
def plant():
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    scenario = SCENARIOS["step"]
    design = design_controller(system, numeric, "smc", scenario.h, linear=True)
    return build_library(system), design, zero_order_hold(numeric, scenario.h)


def row_sums(phi, gamma, x, u):
    """x+ = Phi x + Gamma u in plain Python floats, each row summed x_0, x_1, ... then u_0, u_1, ..."""
    out = []
    for i in range(len(x)):
        total = 0.0
        for j, value in enumerate(x):
            total += float(phi[i, j]) * value
        for j, value in enumerate(u):
            total += float(gamma[i, j]) * value
        out.append(total)
    return out


def test_each_sample_is_the_row_sum_to_the_last_bit(plant):
    compiled, design, (phi, gamma) = plant
    n = 40
    x_ref = np.linspace(0.0, 0.02, n)  # a ramp: the controller moves every sample
    load = np.full(n, 150.0)
    x = np.zeros(compiled.nx)
    states, inputs, _, failed = compiled.closed_loop(design, (phi, gamma)).run(x, x_ref, load)
    assert failed is None
    assert np.ptp(inputs[:, design.input_u]) > 0.0 and np.all(inputs[:, design.input_load] == 150.0)
    after = [*states[1:], x]
    for k in range(n):
        expected = row_sums(phi, gamma, [float(v) for v in states[k]], [float(v) for v in inputs[k]])
        assert list(after[k]) == expected, k


def test_a_transposed_or_misshapen_transition_is_refused(plant):
    compiled, design, (phi, gamma) = plant
    with pytest.raises(CodegenError, match="shapes"):
        compiled.closed_loop(design, (phi, gamma.T))
    with pytest.raises(CodegenError, match="shapes"):
        compiled.closed_loop(design, (phi[:-1], gamma))
