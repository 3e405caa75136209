"""Outputs that depend on the inputs (a D term) in the closed loop on the exact transition.

The loop measures the outputs at sample k with the input held over the sample before (the
controller has not yet chosen u_k), then logs them again with u_k.  A model whose outputs read
no input (every other test model) cannot tell the held input from the new one, nor from none.
Here a series RLC circuit driven by a voltage source U (and a second one, W, which the loop holds
at zero), with a current source F into the capacitor's node, measures x = e(U) = U (pure
feedthrough: only the held input tells it) and v = f(C1) = i + F, and logs u_L = e(L1) =
U + W - R i - u_C.  The oracle is the loop written in
Python (PythonController on Phi x + Gamma u, outputs C x + D u from the linear model), and the
logged outputs are checked against C x_k + D u_k evaluated in numpy from the logs.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ehspcs_sym.errors import CodegenError
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.simulate.controllers import ControllerDesign, design_controller, python_closed_loop
from ehspcs_sym.simulate.integrators import zero_order_hold
from ehspcs_sym.statespace import linearise
from tests.test_closed_loop_registers import both_loops

FEEDTHROUGH = """
format = "ehspcs-bondgraph/1"
name = "rlc_feedthrough"
bonds = ["E -> j", "W -> j", "j -> R1", "j -> L1", "j -> n", "Q -> n", "n -> C1"]
[parameters]
R = { value = 10.0, unit = "ohm" }
L = { value = 0.5, unit = "H" }
C = { value = 1e-3, unit = "F" }
[inputs]
U = { unit = "V" }
F = { unit = "A" }
W = { unit = "V" }
[elements]
E  = { kind = "Se", input = "U" }
Q  = { kind = "Sf", input = "F" }
W  = { kind = "Se", input = "W" }
j  = { kind = "1" }
n  = { kind = "0" }
R1 = { kind = "R", value = "R" }
L1 = { kind = "I", value = "L", state = "p_L" }
C1 = { kind = "C", value = "C", state = "q_C" }
[outputs]
x = "e(E)"
v = "f(C1)"
u_L = "e(L1)"
"""

H = 1e-4
SAMPLES = 3000


@pytest.fixture(scope="module")
def circuit(tmp_path_factory):
    system = compile_graph(parse_model(FEEDTHROUGH, "rlc_feedthrough.toml"))
    numeric = linearise(system).numeric(system.graph.parameter_values)
    # PI on the held voltage: u_k = kp (r - U_(k-1)) + ki h sum(r - U): converges to r, never saturates (the
    # sliding-mode settings are unused by PI; the model has no piston to design them from)
    design = ControllerDesign(
        kind="pi", h=H, u_max=50.0, input_u=0, input_load=1, output_x=0, output_v=1, lam=1.0, a0=0.0, a1=0.0, a2=0.0,
        b=1.0, b_load=0.0, phi=0.3, k0=18.0, observer_bandwidth=0.0, observer_phi=(0.0,) * 9, observer_gamma=(0.0,) * 12,
        kp=0.4, ki=300.0,
    )
    models = both_loops(system, tmp_path_factory.mktemp("feedthrough"))
    return system, numeric, design, models


def test_the_outputs_read_the_inputs(circuit):
    """The premise: D has the terms the physics says (x = U, v = i + F, u_L = U + W - R i - u_C)."""
    system, numeric, _, models = circuit
    assert system.output_names == ("x", "v", "u_L") and system.inputs == ("U", "F", "W")
    np.testing.assert_array_equal(numeric.D, [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]])
    header = render_library(system, CLibraryOptions("rlc_feedthrough", "test"))["rlc_feedthrough.h"]
    assert "rlc_feedthrough_OUTPUTS_USE_U = 1," in header


def test_measured_with_the_held_input_and_logged_with_the_new_one(circuit):
    system, numeric, design, models = circuit
    phi, gamma = zero_order_hold(numeric, H)
    x_ref = np.where(np.arange(SAMPLES) >= 10, 2.0, 0.0)
    load = 0.05 * np.sin(np.arange(SAMPLES) * 2e-3)  # the load input enters the output v directly
    scenario = SimpleNamespace(samples=SAMPLES, command=lambda: x_ref, loads=lambda: load)
    oracle = python_closed_loop(system, numeric, design, scenario, lambda x, u: phi @ x + gamma @ u)
    runs = []
    for model in models:  # the register loop, the general loop, the general loop without SSE2
        loop = model.closed_loop(design, (phi, gamma))
        states, inputs, outputs, failed = loop.run(np.zeros(model.nx), x_ref, load)
        assert failed is None
        runs.append((states, inputs, outputs))
    states, inputs, outputs = runs[0]
    for other in runs[1:]:
        assert all(a.tobytes() == b.tobytes() for a, b in zip(runs[0], other))
    scale = np.abs(oracle).max(axis=0)
    np.testing.assert_allclose(states, oracle, rtol=0, atol=1e-10 * scale.max())
    assert abs(inputs[-1, 0] - 2.0) < 1e-3 and np.abs(inputs[:, 0]).max() < 50.0  # the loop worked, unsaturated
    # logged: C x_k + D u_k with the new input (numpy, not the generated outputs function)
    np.testing.assert_allclose(outputs, states @ numeric.C.T + inputs @ numeric.D.T, rtol=1e-13, atol=1e-13)
    held = np.vstack([np.zeros((1, 3)), inputs[:-1]])
    assert np.abs(outputs[:, 0] - (states @ numeric.C.T + held @ numeric.D.T)[:, 0]).max() > 0.1  # the D term counted


def test_a_run_in_chunks_writes_into_one_set_of_logs(circuit):
    """Rows 0:1000 and 1000:3000 of logs made once (as simulate runs in chunks) hold the bits of one run;
    logs the C would write past or across are refused before the call."""
    system, numeric, design, models = circuit
    transition = zero_order_hold(numeric, H)
    x_ref, load = np.full(SAMPLES, 1.0), np.linspace(0.0, 0.1, SAMPLES)
    whole = models[0].closed_loop(design, transition).run(np.zeros(2), x_ref, load)
    loop = models[0].closed_loop(design, transition)
    logs, x = loop.new_logs(SAMPLES), np.zeros(2)
    for rows in (slice(0, 1000), slice(1000, SAMPLES)):
        assert loop.run(x, x_ref[rows], load[rows], [log[rows] for log in logs])[3] is None
    assert all(a.tobytes() == b.tobytes() for a, b in zip(whole[:3], logs))
    states, inputs, outputs = loop.new_logs(10)
    assert (states.shape, inputs.shape, outputs.shape) == ((10, 2), (10, 3), (10, 3))
    for bad in ([states[:9], inputs, outputs], [states, np.zeros((10, 3), dtype=np.float32), outputs],
                [np.zeros((10, 4))[:, ::2], inputs, outputs], [states, inputs]):
        with pytest.raises(CodegenError, match="logs of shapes"):
            loop.run(np.zeros(2), x_ref[:10], load[:10], bad)
    for state in (np.zeros(3), np.zeros(2, dtype=np.float32), np.zeros(4)[::2]):
        with pytest.raises(CodegenError, match="state as a writeable"):
            loop.run(state, x_ref[:10], load[:10])


def _poisoned(loop, samples):
    """Logs from ``new_logs`` (not initialised) filled with NaN first, so an entry the C skips shows."""
    logs = loop.new_logs(samples)
    for log in logs:
        log.fill(np.nan)
    return logs


def test_every_entry_of_the_logs_is_written(circuit):
    """new_logs does not clear its memory: the loop must write every entry of every row it runs (the
    exact transition in all three builds, the Radau step, the paper model's register loop), and run
    clears the rows after a failed sample (an infinite load at sample 40: the state goes infinite)."""
    system, numeric, design, models = circuit
    transition = zero_order_hold(numeric, H)
    x_ref, load = np.full(500, 1.0), np.full(500, 0.01)
    for model, plant in [(m, transition) for m in models] + [(models[0], None)]:
        loop = model.closed_loop(design, plant)
        logs = _poisoned(loop, 500)
        assert loop.run(np.zeros(2), x_ref, load, logs)[3] is None
        assert not any(np.isnan(log).any() for log in logs)
        infinite = load.copy()
        infinite[40] = np.inf
        logs = _poisoned(loop, 500)
        assert loop.run(np.zeros(2), x_ref, infinite, logs)[3] == 40
        assert not any(np.isnan(log).any() for log in logs) and not any(log[41:].any() for log in logs)
    paper = compile_model()
    paper_numeric = linearise(paper).numeric(paper.graph.parameter_values)
    paper_design = design_controller(paper, paper_numeric, "smc", H)
    loop = build_library(paper).closed_loop(paper_design, zero_order_hold(paper_numeric, H))
    logs = _poisoned(loop, 2000)
    assert loop.run(np.zeros(10), np.full(2000, 1e-3), np.zeros(2000), logs)[3] is None
    assert not any(np.isnan(log).any() for log in logs)
