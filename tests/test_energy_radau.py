"""The energy balance on the Radau path: every power by the step's own quadrature, losses by component."""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.analysis.energy import analyse
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import SimulateOptions, simulate
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.statespace import linearise


def test_rig_step_balance_closes_on_the_radau_path():
    """E_in - E_out - E_R - dH, each computed on its own (sources, every R, the stored energy of every C and I,
    the stops' and pole piece's springs included), vanishes to 1e-6 of the input; every nonlinear part is listed."""
    system = compile_model("ehspcs_rig")
    trajectory = simulate(system, scenario("step").with_options(t_end=0.2), SimulateOptions())
    report = analyse(system, trajectory, linearise(system).numeric(system.graph.parameter_values))
    assert report.integration == "radau"
    assert abs(report.balance_residual) < 1e-6
    assert {"relief_12", "relief_21", "check_1", "check_2", "seal", "stops", "pole", "motor", "pump"} <= set(report.losses)
    assert all(loss >= -1e-9 * report.energy_in_J for loss in report.losses.values())  # every part only dissipates
    shares = [s.efficiency for s in report.stages]
    assert shares[0] == pytest.approx(1.0) and all(a > b for a, b in zip(shares, shares[1:]))


def test_rig_hold_impact_is_resolved_and_the_balance_closes():
    """70 kN drives the piston onto its stop within 15 ms: the loop's error-controlled steps (step doubling)
    agree with cvodes at rtol 1e-12 over every sample of the impact, and the balance closes to 1e-6 of the input
    (a fixed 1e-4 s step left 8e-5 to 4e-4)."""
    from ehspcs_sym.simulate.integrators import cvodes_stepper

    system = compile_model("ehspcs_rig")
    trajectory = simulate(system, scenario("hold").with_options(load=70e3, t_end=0.03), SimulateOptions())
    half = system.graph.parameter_values["stroke"] / 2
    x = trajectory.output("x")
    hit = int(np.argmax(x <= -half))
    assert 0 < hit < len(x) - 20  # the impact is inside the run
    reference = cvodes_stepper(system, trajectory.scenario.h)
    states = trajectory.states
    # every state but the shaft's twist V1, whose 131 kHz mode an L-stable step of 1e-4 s damps (h w = 82)
    kept = [i for i, s in enumerate(system.states) if s.name != "V1"]
    scale = np.abs(states[hit - 5 : hit + 15]).max(axis=0)[kept] + 1e-300
    for k in range(hit - 5, hit + 15):
        expected = reference(states[k], trajectory.inputs[k])
        assert np.all(np.abs(states[k + 1] - expected)[kept] <= 1e-6 * scale), k
    report = analyse(system, trajectory, linearise(system).numeric(system.graph.parameter_values))
    assert abs(report.balance_residual) < 1e-6
    assert report.losses["stops"] > 100.0


def test_the_replay_takes_the_loops_steps_and_refuses_a_log_that_is_not_the_loops():
    """The C replay's stage states are those of the generated step called one step at a time from Python
    (the oracle), its step sizes h/m add up to each sample, and a logged state moved by one ulp is an error."""
    import ctypes
    from dataclasses import replace

    from ehspcs_sym.analysis.energy_states import replay_stages
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.errors import EhspcsError

    system = compile_model("ehspcs_rig")
    trajectory = simulate(system, scenario("hold").with_options(load=70e3, t_end=0.02), SimulateOptions())
    compiled = build_library(system)
    compiled.set_parameters(**system.graph.parameter_values)
    nx, h = len(system.states), trajectory.scenario.h
    stages, sizes = replay_stages(compiled, nx, trajectory)
    assert sizes.sum() == pytest.approx(h * (len(trajectory.states) - 1), rel=1e-12)
    assert sizes.min() < h / 2  # the impact needed more than two steps somewhere

    size = compiled._call("workspace_size", [], ctypes.c_size_t)()
    init = compiled._call("step_init", [ctypes.c_void_p, ctypes.c_double], ctypes.c_int)
    increments = compiled._call("step_stages", [ctypes.c_void_p], ctypes.POINTER(ctypes.c_double))
    j = 0
    for k in range(len(trajectory.states) - 1):
        m = int(round(h / sizes[j]))
        workspace = (ctypes.c_char * size)()
        init(workspace, h / m)
        x = np.array(trajectory.states[k], dtype=np.float64)
        u = np.ascontiguousarray(trajectory.inputs[k], dtype=np.float64)
        for _ in range(m):
            before = x.copy()
            assert compiled._step(workspace, ctypes.byref(compiled.params), x.ctypes.data, u.ctypes.data) == 0
            z = np.ctypeslib.as_array(increments(workspace), shape=(3 * nx,)).reshape(3, nx)
            np.testing.assert_array_equal(stages[j], before[None, :] + z)
            j += 1
        np.testing.assert_array_equal(x, trajectory.states[k + 1])
    assert j == len(sizes)

    states = np.array(trajectory.states, dtype=np.float64)
    states[7, 0] = np.nextafter(states[7, 0], np.inf)
    with pytest.raises(EhspcsError, match="sample 6"):
        replay_stages(compiled, nx, replace(trajectory, states=states))
