"""The closed loop on the exact transition has two implementations in the generated C: the
register loop (models of at most REGISTER_LIMIT states: the rows of Phi x + Gamma u held in SSE2
registers across the law, outputs and law in line) and the general loop (rows through memory).
They must give the same bits: states, inputs, outputs, the carried controller state, the failed
sample and the state handed back when a result is not finite."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ehspcs_sym.codegen import loop_context
from ehspcs_sym.codegen.build import CompiledModel, compile_shared
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.simulate.controllers import design_controller
from ehspcs_sym.simulate.integrators import zero_order_hold
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise
from tests import test_textbook as textbook


def both_loops(system, folder):
    """The library as generated (register loop), rendered with the register loop left out, and that
    compiled without SSE2 (the scalar code other architectures run)."""
    sources = render_library(system, CLibraryOptions(system.graph.name, "test"))
    assert "_register_loop(" in sources[f"{system.graph.name}_loop.c"]
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(loop_context, "REGISTER_LIMIT", 0)
        general = render_library(system, CLibraryOptions(system.graph.name, "test"))
    assert "_register_loop(" not in general[f"{system.graph.name}_loop.c"]
    # the third: the general loop without SSE2, as a compiler for another architecture builds it
    builds = (("registers", sources, ()), ("general", general, ()), ("portable", general, ("-U__SSE2__",)))
    return [CompiledModel(system, compile_shared(files, folder / label / f"lib{system.graph.name}.so", flags), system.graph.name)
            for label, files, flags in builds]


def run_both(models, design, transition, x_ref, load):
    runs = []
    for model in models:
        loop = model.closed_loop(design, transition)
        x = np.zeros(model.nx)
        states, inputs, outputs, failed = loop.run(x, x_ref, load)
        carried = bytes(loop.state)  # the held input, integral, s, observer state, ...
        runs.append((states, inputs, outputs, failed, x, carried))
    return runs


def assert_same_bits(first, second):
    for a, b in zip(first[:3], second[:3]):
        assert a.tobytes() == b.tobytes()
    assert first[3] == second[3]
    assert first[4].tobytes() == second[4].tobytes()
    assert first[5] == second[5]


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    """The paper model's two libraries, its SMC design and exact transition, the step scenario."""
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    scenario = SCENARIOS["step"]
    design = design_controller(system, numeric, "smc", scenario.h, linear=True)
    return both_loops(system, tmp_path_factory.mktemp("paper")), design, zero_order_hold(numeric, scenario.h), scenario


def test_the_register_loop_gives_the_bits_of_the_general_loop(paper):
    """The paper model (10 states: five registers), the 2 s step under SMC against a load rising
    to 500 N (so that both inputs, and their order in each row, count), run in two chunks so the
    carried state (held input, observer) crosses a call as well."""
    models, design, transition, scenario = paper
    x_ref = scenario.command()
    load = np.linspace(0.0, 500.0, len(x_ref))
    runs = []
    for model in models:
        loop = model.closed_loop(design, transition)
        x = np.zeros(model.nx)
        first = loop.run(x, x_ref[:9000], load[:9000])
        second = loop.run(x, x_ref[9000:], load[9000:])
        runs.append([np.concatenate([a, b]) for a, b in zip(first[:3], second[:3])] + [first[3] or second[3], x, bytes(loop.state)])
    assert runs[0][3] is None and np.ptp(runs[0][1][:, design.input_u]) > 100.0  # it ran and the controller moved
    for other in runs[1:]:
        assert_same_bits(runs[0], other)


def test_a_result_that_is_not_finite_stops_both_loops_alike(paper):
    """An infinite load at sample 40: the same failed sample, the same non-finite state handed back,
    the same logs and carried state."""
    models, design, transition, _ = paper
    x_ref = np.full(200, 1e-3)
    load = np.zeros(200)
    load[40] = np.inf
    first, *others = run_both(models, design, transition, x_ref, load)
    assert first[3] == 40 and not np.all(np.isfinite(first[4]))
    for other in others:
        assert_same_bits(first, other)


def test_an_odd_number_of_states_without_a_load_input(paper, tmp_path):
    """The RLC circuit (3 states: one register and one scalar row, one input, no load input) under
    the same controller settings, position = u_C, velocity = i: a loop that means nothing
    physically, but every row and input of the transition is exercised."""
    system = compile_graph(parse_model(textbook.RLC, "rlc.toml"))
    numeric = linearise(system).numeric(system.graph.parameter_values)
    design = dataclasses.replace(paper[1], input_u=0, input_load=-1, output_x=1, output_v=0, u_max=5.0)
    models = both_loops(system, tmp_path)
    x_ref = np.where(np.arange(3000) > 10, 0.5, 0.0)
    first, *others = run_both(models, design, zero_order_hold(numeric, 1e-4), x_ref, np.zeros(3000))
    assert first[3] is None and np.ptp(first[0][:, 2]) > 0.0
    for other in others:
        assert_same_bits(first, other)
