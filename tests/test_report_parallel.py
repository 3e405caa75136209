"""The report's shortcuts compute what the long way computes: a forked worker, shared steady equations, one rest solve."""

import os

import pytest

from ehspcs_sym.analysis.capability import SteadyEquations, capability, rest_state
from ehspcs_sym.errors import EhspcsError, ModelError
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.report import parallel
from ehspcs_sym.report.parallel import Beside


def _pid_and_square(x):
    return os.getpid(), x * x


def _refuse(name):
    raise ModelError(f"model.toml: element {name!r}: refused in the worker")


def _die():
    os._exit(3)


def test_the_worker_runs_in_another_process_and_hands_back_its_value():
    assert parallel.can_fork()  # Linux: fork exists, and the test runner is no daemon
    with Beside(_pid_and_square, 12, fork=True) as half:
        pid, value = half.result()
    assert value == 144 and pid != os.getpid()


def test_without_a_second_cpu_the_function_is_called_when_asked(monkeypatch):
    monkeypatch.setattr(parallel, "parallel_pays", lambda: False)
    with Beside(_pid_and_square, 3) as half:
        assert half.result() == (os.getpid(), 9)


@pytest.mark.parametrize("cpus, load, others, pays", [
    (2, 0.4, 1, True), (2, 1.0, 1, True), (2, 1.6, 1, False), (1, 0.0, 0, False), (4, 2.5, 3, True),
    (2, 1.1, 0, True),  # the lag of the average after a run just ended: nothing else runnable now
    (2, 1.1, None, False), (2, 2.0, 0, False), (4, 3.5, 0, True), (4, 3.5, 1, False),
])
def test_a_worker_is_forked_only_onto_a_free_cpu(monkeypatch, cpus, load, others, pays):
    monkeypatch.setattr(parallel, "_cpus", lambda: cpus)
    monkeypatch.setattr(parallel.os, "getloadavg", lambda: (load, load, load))
    monkeypatch.setattr(parallel, "_running_others", lambda: others)
    assert parallel.parallel_pays() is pays


def test_the_runnable_count_leaves_this_process_out():
    """/proc/loadavg counts its reader among the runnable: on an otherwise idle machine the count is 0 or small."""
    others = parallel._running_others()
    assert others is None or 0 <= others < 1000


@pytest.mark.parametrize("fork", [True, False])
def test_a_failure_in_the_worker_keeps_its_type_and_message(fork):
    with pytest.raises(ModelError, match="element 'R1': refused in the worker"):
        with Beside(_refuse, "R1", fork=fork) as half:
            half.result()


def test_a_worker_that_dies_is_an_error_naming_its_exit_code():
    with pytest.raises(EhspcsError, match="exit code 3"):
        with Beside(_die, fork=True) as half:
            half.result()


def test_shared_steady_equations_give_each_value_set_its_own_capability():
    """Equations lambdified once with the parameters as arguments agree with those of each value set's own
    substituted expressions (the oracle: the path every capability call took before), for other values too."""
    base = compile_model(None)
    shared = SteadyEquations(base)
    for values in ({}, {"R_p": 1.98e11}, {"R_w": 2.0, "D_p": 3e-6}):
        system = with_parameter_values(base, values)
        fast, own = capability(system, 380.0, points=3, equations=shared), capability(system, 380.0, points=3)
        assert fast.max_hold_force_N == pytest.approx(own.max_hold_force_N, rel=1e-9)
        assert [p.speed_m_s for p in fast.envelope] == pytest.approx([p.speed_m_s for p in own.envelope], rel=1e-9, abs=1e-15)
    assert capability(with_parameter_values(base, {"R_p": 1.98e11}), equations=shared).max_hold_force_N > 10 * fast.max_hold_force_N


def test_the_plant_solves_the_rest_state_once_per_value_set(monkeypatch):
    from ehspcs_sym.simulate import run
    from ehspcs_sym.statespace import linearise

    solves = []
    monkeypatch.setattr(run, "rest_state", lambda system, position, equations: solves.append(position) or rest_state(system, position, equations))
    system = compile_model(None)
    plant = run.Plant(linearise(system), library=None)  # the rest state needs neither the library nor the steady equations
    first = plant.rest_state(system, 1e-3)
    assert first == pytest.approx(rest_state(system, 1e-3), abs=1e-12) and first["x"] == 1e-3
    first["U"] = 1.0  # a caller's copy: the kept one is untouched
    assert plant.rest_state(system, 1e-3)["U"] == 0.0 and len(solves) == 1
    other = with_parameter_values(system, {"R_p": 10 * system.graph.parameter_values["R_p"]})
    plant.rest_state(other, 1e-3)
    plant.rest_state(system, 2e-3)
    assert solves == [1e-3, 1e-3, 2e-3]  # new values, a new position: new solves
    assert sorted(key[0] for key in plant.memo) == ["rest"] * 3 + ["steady"]  # a linear plant: one set of equations


def test_a_nonlinear_plant_starts_from_the_rest_state_to_the_last_bit():
    """The rig's runs start from its rest state: solved on its own substituted equations, as without the plant."""
    from ehspcs_sym.simulate.run import Plant
    from ehspcs_sym.statespace import linearise

    rig = compile_model("ehspcs_rig")
    plant = Plant(linearise(rig), library=None)
    assert plant.rest_state(rig, 0.0) == rest_state(rig, 0.0)
    assert plant.steady_equations(rig) is plant.steady_equations(rig)  # the capability check reuses them
    point = plant.rest_state(rig, 0.0)
    shared = plant.linearised_at(rig, point)
    assert plant.linearised_at(rig, dict(point)) is shared
    values = rig.graph.parameter_values
    assert (shared.numeric(values).A == linearise(rig, at=point).numeric(values).A).all()


def test_the_holds_of_one_value_set_decide_their_creep_on_one_set_of_exact_matrices():
    """The rig's holds at three loads share one rest point: its 60 and 90 digit matrices are made once, and
    they give the DC gains the matrices made afresh give (the oracle: what each hold made before)."""
    from ehspcs_sym.analysis.operating_point import Linearisation
    from ehspcs_sym.simulate.run import Plant
    from ehspcs_sym.statespace import linearise

    rig = compile_model("ehspcs_rig")
    plant = Plant(linearise(rig), library=None)
    point = plant.rest_state(rig, 0.0)
    space, numeric = plant.linearised_at(rig, point), plant.numeric(rig, point)
    shared = plant.exact_matrices(rig, point, space, numeric)
    assert plant.exact_matrices(rig, dict(point), space, numeric) is shared
    fresh = Linearisation(rig, space, numeric, rig.graph.parameter_values).exact
    assert shared is not fresh and type(shared) is type(fresh)
    u, v = numeric.inputs.index("U"), numeric.outputs.index("v")
    assert shared.dc_gain(u, v) == fresh.dc_gain(u, v)
    other = with_parameter_values(rig, {"R_w": 2 * rig.graph.parameter_values["R_w"]})
    assert plant.exact_matrices(other, point, space, plant.numeric(other, point)) is not shared  # other values: their own


def _steps_one_by_one(sizes, h):
    """The oracle: walk the steps sample by sample, as the replay's sizes were read before."""
    counts, position = [], 0
    while position < len(sizes):
        m = int(round(h / sizes[position]))
        counts.append(m)
        position += m
    return counts


def test_the_steps_of_each_sample_are_read_off_in_one_pass():
    import numpy as np

    from ehspcs_sym.analysis.energy_states import _steps_per_sample

    h = 1e-4
    rng = np.random.default_rng(7)
    for per_sample in ([1], [2, 2, 4, 1, 1, 2, 8, 8], list(rng.choice([1, 2, 4, 16, 4096], size=500))):
        sizes = np.concatenate([np.full(m, h / m) for m in per_sample])
        assert list(_steps_per_sample(sizes, h)) == _steps_one_by_one(sizes, h) == list(per_sample)
    assert list(_steps_per_sample(np.zeros(0), h)) == []
    with pytest.raises(EhspcsError, match="whole samples"):
        _steps_per_sample(np.full(3, h / 2), h)  # one and a half samples of two steps
