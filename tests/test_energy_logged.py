"""The energies the closed loop integrates as it goes equal the replay's, and the step it integrates on is Radau IIA.

The loop (``<prefix>_advance_energy``) applies the Radau quadrature to every power of the
energy balance on the stages of the steps it keeps.  The oracle is the replay
(:func:`~ehspcs_sym.analysis.energy_states.radau_energies`): a second C pass that must end
exactly at every logged state, with the powers evaluated by ``sympy.lambdify`` in numpy.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis import energy_states
from ehspcs_sym.analysis.energy import analyse, energy_terms
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.power_balance import balance_powers
from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import scenario


@pytest.fixture(scope="module")
def rig():
    system = compile_model("ehspcs_rig")
    return system, prepare_plant(system), energy_terms(system)


@pytest.mark.parametrize("name, load, t_end", [("hold", 70e3, 0.02), ("step", 0.0, 0.01)])
def test_the_loops_energies_are_the_replays(rig, name, load, t_end):
    """Every power of the balance, over a run with the end-stop impact (70 kN, up to 512 steps a sample) and
    the chambers' charging through the check valves: the loop's sum equals the replay's to 1e-9 of the term
    and 1e-13 of the input (measured over the report's full runs: 4e-11 at worst, the stops' damper, whose
    contact switch is an exponential of an argument of 1e4), and the balance closes as tightly."""
    system, plant, terms = rig
    trajectory = simulate(system, scenario(name).with_options(load=load, t_end=t_end), SimulateOptions(), plant)
    logged = energy_states.logged_energies(system, trajectory, len(terms.powers))
    replayed = energy_states.radau_energies(system, trajectory, terms.power_functions, plant.library)
    assert logged is not None and np.count_nonzero(replayed) > 10
    assert np.all(np.abs(logged - replayed) <= 1e-9 * np.abs(replayed) + 1e-13 * abs(replayed[0]))
    numeric = plant.space.numeric(system.graph.parameter_values)
    report = analyse(system, trajectory, numeric, terms, plant.library)
    assert report.integration == "radau" and abs(report.balance_residual) < 1e-9
    assert report.energy_in_J == logged[0]


def test_analyse_takes_the_log_and_leaves_another_runs_log_to_the_replay(rig, monkeypatch):
    """With the loop's log the replay is never called; a trajectory analysed under other values than its run's
    is not given the log's energies: the replay runs, finds the steps do not end at the logged states, and refuses."""
    system, plant, terms = rig
    trajectory = simulate(system, scenario("hold").with_options(load=70e3, t_end=0.005), SimulateOptions(), plant)
    numeric = plant.space.numeric(system.graph.parameter_values)
    calls = []
    real = energy_states.replay_stages
    monkeypatch.setattr(energy_states, "replay_stages", lambda *a: calls.append(1) or real(*a))
    analyse(system, trajectory, numeric, terms, plant.library)
    assert calls == []
    other = with_parameter_values(system, {"R_p": 2.5e8})
    with pytest.raises(EhspcsError, match="do not end where the loop's did"):
        analyse(other, trajectory, numeric, terms, plant.library)
    assert calls == [1]
    with pytest.raises(EhspcsError, match="energy log has shape"):
        energy_states.logged_energies(system, replace(trajectory, states=trajectory.states[:-1]), len(terms.powers))


def test_balance_powers_in_c_are_the_expressions(rig):
    """``<prefix>_balance_powers`` at logged rows (valves open and shut, the rod on its stop) equals
    ``sympy.lambdify`` of :func:`balance_powers` to 1e-12 of each row's largest power."""
    system, plant, _ = rig
    trajectory = simulate(system, scenario("hold").with_options(load=70e3, t_end=0.02), SimulateOptions(), plant)
    plant.library.set_parameters(**system.graph.parameter_values)
    rows = slice(None, None, 7)
    c_values = plant.library.balance_powers_rows(trajectory.states[rows], trajectory.inputs[rows])
    variables = [*system.state_symbols, *system.input_symbols]
    function = sympy.lambdify([variables, system.parameter_symbols], list(balance_powers(system)), "numpy")
    table = np.hstack([trajectory.states[rows], trajectory.inputs[rows]])
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    expected = np.column_stack([np.broadcast_to(np.asarray(v, dtype=float), len(table)) for v in function(table.T, parameters)])
    scale = np.abs(expected).max(axis=1, keepdims=True)
    assert np.all(np.abs(c_values - expected) <= 1e-12 * scale)


def test_the_rigs_banded_step_solves_the_radau_stage_equations(rig):
    """One generated step of the rig (its Newton matrix banded: 11 states of bandwidth 2) at states the run
    visits: the stage increments solve ``Z = h (A kron I) F(x + Z)`` (numpy, the generated f) to Newton's
    tolerance, and the new state is the last stage."""
    import ctypes

    from ehspcs_sym.codegen.c_functions import model_functions
    from ehspcs_sym.codegen.c_library import _newton_context

    system, plant, _ = rig
    compiled = plant.library
    layout = _newton_context(model_functions(system, "rig").jacobian_x)
    assert (layout["newton_banded"], layout["newton_lower"], layout["newton_upper"]) == (1, 2, 2)
    trajectory = simulate(system, scenario("hold").with_options(load=70e3, t_end=0.02), SimulateOptions(), plant)
    compiled.set_parameters(**system.graph.parameter_values)
    a = np.array([[0.1968154772236604, -0.06553542585019839, 0.02377097434822015],
                  [0.3944243147390873, 0.2920734116652285, -0.04154875212599793],
                  [0.37640306270046725, 0.5124858261884216, 0.1111111111111111]])
    increments = compiled._call("step_stages", [ctypes.c_void_p], ctypes.POINTER(ctypes.c_double))
    nx, h = compiled.nx, trajectory.scenario.h / 2
    for k in (0, 3, 50, 120, 180):
        x, u = trajectory.states[k], trajectory.inputs[k]
        end = compiled.step(x, u, h)
        z = np.ctypeslib.as_array(increments(compiled._workspace[0]), shape=(3 * nx,)).reshape(3, nx).copy()
        f = np.array([compiled.rhs(x + z[s], u) for s in range(3)])
        residual = z - h * a @ f
        scale = np.abs(z) + np.abs(x) + 1e-30
        assert np.all(np.abs(residual) <= 1e-8 * scale), k
        np.testing.assert_array_equal(end, x + z[2])


def test_the_embedded_error_estimate_is_the_formula_and_shrinks_as_h_to_the_fourth(rig):
    """``<prefix>_step_error`` after a step of the rig solves ``(g I - h J) e = h f(x0) + d . Z`` with numpy's f and
    df/dx from the generated ones (Hairer & Wanner IV.8 (8.20)) to a backward error of 1e-13 of the terms; on a smooth stretch it falls about 16-fold
    per halving of h (an O(h^4) estimate), so it is far above the step's own O(h^6) error as the loop uses it."""
    import ctypes

    system, plant, _ = rig
    compiled = plant.library
    trajectory = simulate(system, scenario("hold").with_options(load=140e3, t_end=0.05), SimulateOptions(), plant)
    compiled.set_parameters(**system.graph.parameter_values)
    error_of = compiled._call("step_error", [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p], ctypes.c_int)
    increments = compiled._call("step_stages", [ctypes.c_void_p], ctypes.POINTER(ctypes.c_double))
    gamma = 3.637834252744496
    d = np.array([-(13 + 7 * 6**0.5) / 3, (-13 + 7 * 6**0.5) / 3, -1 / 3])
    nx, k = compiled.nx, 400
    x, u = trajectory.states[k], trajectory.inputs[k]
    sizes = []
    for h in (1e-4, 5e-5, 2.5e-5):
        compiled.step(x, u, h)
        z = np.ctypeslib.as_array(increments(compiled._workspace[0]), shape=(3 * nx,)).reshape(3, nx).copy()
        error = np.zeros(nx)
        assert error_of(compiled._workspace[0], ctypes.byref(compiled.params), x.ctypes.data, u.ctypes.data, error.ctypes.data) == 0
        matrix, terms = gamma * np.eye(nx) - h * compiled.jacobian_x(x, u), np.vstack([h * compiled.rhs(x, u), d[:, None] * z])
        # a small difference of large terms (O(h^4) out of O(h)): checked as the C's backward error on them
        backward = np.abs(matrix @ error - terms.sum(axis=0))
        assert np.all(backward <= 1e-13 * (np.abs(terms).sum(axis=0) + np.abs(matrix) @ np.abs(error))), backward
        sizes.append(np.abs(error).max())
    assert 8 < sizes[0] / sizes[1] < 40 and 8 < sizes[1] / sizes[2] < 40, sizes


def test_the_memory_budget_counts_the_energy_log(rig):
    """A Radau run logs every power of the balance per sample besides its states, inputs and outputs: the budget
    refuses a run whose logs with the energy log exceed 2 GiB though the logs alone would fit (estimate: samples x
    columns x 16 bytes), and the exact transition, which writes no energy log, is not charged for it."""
    from ehspcs_sym.simulate.budget import MEMORY_LIMIT_BYTES, BudgetError, logged_columns

    system, plant, _ = rig
    sources = sum(1 for e in system.graph.elements if e.kind.is_source)  # each source's own power is logged too
    powers = 2 + len(system.resistors) + len(system.stage_powers) + sources
    h = 1e-4
    samples = MEMORY_LIMIT_BYTES / (16.0 * (logged_columns(system) + powers / 2))  # between the two estimates
    run = scenario("hold").with_options(t_end=round(samples) * h, h=h)
    with pytest.raises(BudgetError, match=f"of {logged_columns(system) + powers} columns"):
        simulate(system, run, SimulateOptions(), plant)
    with pytest.raises(EhspcsError, match="needs a linear model"):  # past the budget: zoh is refused for the rig itself
        simulate(system, run, SimulateOptions(integrator="zoh"), plant)
