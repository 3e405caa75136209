"""The report's shared work gives what each run computing its own gives.

Oracles: the drive's capability computed afresh for each value set (by
:func:`~ehspcs_sym.analysis.capability.capability` without any shared
equations, which substitutes the values itself) against what the runs of a
shared plant use; the warnings of a run on a plant that has served other
loads and other values against those of a run on a plant of its own.
"""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.simulate.run import prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS

SHORT = 0.02  # s: the warnings about holding do not need the whole 2 s run


@pytest.fixture(scope="module")
def paper():
    system = compile_model(None)
    return system, prepare_plant(system)


def _hold(load: float):
    return SCENARIOS["hold"].with_options(load=load, t_end=SHORT)


def test_one_capability_per_value_set_and_voltage(paper):
    """The holds of one value set share one capability whatever their load; other values or another voltage
    limit get their own, each equal to the capability computed afresh with the values substituted."""
    system, plant = paper
    leaky = with_parameter_values(system, {"R_p": system.graph.parameter_values["R_p"] / 7})
    for load in (70e3, 140e3, 210e3):
        simulate(system, _hold(load), plant=plant)
        simulate(leaky, _hold(load), plant=plant)
    held = {key: value for key, value in plant.memo.items() if key[0] == "capability"}
    assert len(held) == 2  # the paper's values and the leaky ones, at 380 V: not one per load
    for one in (system, leaky):
        for u_max in (380.0, 120.0):
            shared = plant.capability(one, u_max)
            alone = capability(one, u_max, points=2)
            assert shared is plant.capability(one, u_max)
            assert np.isclose(shared.max_hold_force_N, alone.max_hold_force_N, rtol=1e-9, atol=0)
            assert shared.hold.binding == alone.hold.binding
    assert plant.capability(leaky, 380.0).max_hold_force_N < 0.5 * plant.capability(system, 380.0).max_hold_force_N


def test_the_warnings_of_a_shared_plant_are_those_of_a_plant_of_its_own(paper):
    """A run after runs at other loads and values says what a run on a new plant says, word for word: that the
    drive cannot hold 70 kN, with the largest load it holds."""
    system, plant = paper
    leaky = with_parameter_values(system, {"R_p": system.graph.parameter_values["R_p"] / 7})
    simulate(leaky, _hold(140e3), plant=plant)
    simulate(system, _hold(210e3), plant=plant)
    shared = simulate(system, _hold(70e3), plant=plant).warnings
    alone = simulate(system, _hold(70e3), plant=prepare_plant(system)).warnings
    assert shared == alone
    assert any(w.startswith("the drive cannot hold 70 kN") for w in shared)


def test_the_shared_matrices_are_those_of_each_value_set_and_read_only(paper):
    """One evaluation of A, B, C, D per value set, equal to the bit to a fresh evaluation of the symbolic
    matrices at those values; an R_p seven times smaller shows in A; nobody can write into the shared arrays."""
    system, plant = paper
    leaky = with_parameter_values(system, {"R_p": system.graph.parameter_values["R_p"] / 7})
    for one in (system, leaky):
        shared, fresh = plant.numeric(one), plant.space.numeric(one.graph.parameter_values)
        assert shared is plant.numeric(one)
        for name in "ABCD":
            assert np.array_equal(getattr(shared, name), getattr(fresh, name))
            with pytest.raises(ValueError):
                getattr(shared, name)[0, 0] = 1.0
    assert not np.array_equal(plant.numeric(system).A, plant.numeric(leaky).A)


def test_one_structure_digest_per_model_structure(monkeypatch):
    """The report's runs hash a model's structure once: a value set of the same derivation (``--set``, the fit,
    the channel-free bound) has its digest (values are no part of it), and the library's key is given it rather
    than hashing the graph again (each digest is an srepr of the whole graph, 15 ms for the paper's model);
    the digest given is the one the graph has."""
    import ehspcs_sym.codegen.build as build
    import ehspcs_sym.report.report as report

    digested = []
    own = build.structure_digest

    def counted(graph):
        digested.append(graph.name)
        return own(graph)

    monkeypatch.setattr(build, "structure_digest", counted)
    monkeypatch.setattr(report, "structure_digest", counted)
    runs = report._Runs()
    system = runs.system()
    leaky = runs.system({"R_p": system.graph.parameter_values["R_p"] / 7})
    free = runs.with_values(system, {"R_g1": 1.0})
    assert runs.shared(system) is runs.shared(leaky) is runs.shared(free)
    assert digested == ["ehspcs"]
    assert runs._digest(free) == own(free.graph) == own(system.graph)


def test_a_run_from_a_held_start_evaluates_no_matrices_at_zero():
    """A nonlinear model's run starts held at its rest state and takes its matrices there; those at the zero state
    were evaluated as well (0.02 s of the rig's half) and read by nothing: a Radau run's energies come from its
    loop, not from the matrices.  Only the rest state's are evaluated, and the run's energies are those of a
    plant that has both."""
    from ehspcs_sym.analysis.energy import analyse, energy_terms

    rig = compile_model("ehspcs_rig")
    plant, scenario = prepare_plant(rig), SCENARIOS["step"].with_options(t_end=SHORT)
    trajectory = simulate(rig, scenario, plant=plant)
    evaluated = [key[2] for key in plant.memo if key[0] == "numeric"]
    assert len(evaluated) == 1 and evaluated[0] is not None
    terms = energy_terms(rig)
    assert analyse(rig, trajectory, None, terms, plant.library) == analyse(rig, trajectory, plant.numeric(rig), terms,
                                                                           plant.library)


def test_the_stage_forms_are_found_once_per_value_set(paper):
    """The stage powers' matrices Q at a value set are found once and kept with the energy terms, read-only (a
    report asks 44 times for 6 value sets); another value set gets its own, each equal to Q found afresh."""
    from ehspcs_sym.analysis.energy import _stage_forms, energy_terms

    system, _ = paper
    leaky = with_parameter_values(system, {"R_p": system.graph.parameter_values["R_p"] / 7})
    terms = energy_terms(system)
    first = _stage_forms(system, terms)
    assert all(a is b for a, b in zip(first, _stage_forms(system, terms)))
    assert all(not q.flags.writeable for q in first if q is not None)
    for values in (system, leaky):
        kept, fresh = _stage_forms(values, terms), _stage_forms(values, energy_terms(values))
        assert all(np.array_equal(a, b) for a, b in zip(kept, fresh))
    assert len(terms._stage_matrices) == 2
