"""Closed-loop scenario sensitivities: the CasADi closed loop is the C closed loop, and its AD derivatives of the
energies ``energy`` reports equal central differences of real closed-loop runs.

The oracle of the derivatives is the code path of ``ehspcs-gen energy --set P=...``
(the values checked and pushed into the compiled library, the controller
designed anew for them, the closed loop run in the generated C,
``analyse``'s exact interval integrals), at ``P (1 +- 1e-3)``: the
derivatives must agree to 1e-5 relative (the central difference's own
error, measured, is 1e-6 to 1e-7 at that step and 1e-5 at 1e-5 from
rounding).  Short scenarios keep the runs cheap: the step command at 10 ms.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from ehspcs_sym.analysis.casadi_loop import DesignVector, closed_loop_graph
from ehspcs_sym.analysis.energy import analyse
from ehspcs_sym.analysis.scenario_sensitivity import LoopSettings, NoDerivative, closed_loop_sensitivities
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.simulate.integrators import zero_order_hold
from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import Scenario, scenario
from ehspcs_sym.statespace import linearise

STEP = Scenario("short step", "3 mm at 10 ms", t_end=0.06, x_step=3e-3, t_step=0.01)
HOLD = scenario("hold").with_options(load=1000.0, t_end=0.03)


@pytest.fixture(scope="module")
def paper():
    system = compile_model()
    return system, linearise(system), prepare_plant(system)


def _energy_run(paper, chosen, values, controller="smc"):
    """The ``energy --set`` code path: checked values, a new design, the C loop, the exact interval integrals."""
    system, space, plant = paper
    valued = with_parameter_values(system, {k: v for k, v in values.items() if k in system.parameters})
    trajectory = simulate(valued, chosen, SimulateOptions(controller=controller), plant)
    report = analyse(valued, trajectory, space.numeric(valued.graph.parameter_values))
    return trajectory, np.array([s.energy_J for s in report.stages]), np.array([s.efficiency for s in report.stages])


@pytest.mark.parametrize("chosen, controller, values", [
    (STEP, "smc", {}), (STEP, "pi", {"R_w": 2.0}), (HOLD, "smc", {"I_c": 300.0}), (HOLD, "pi", {})])
def test_the_casadi_closed_loop_is_the_c_closed_loop(paper, chosen, controller, values):
    """The same law (observer, sliding surface, fuzzy gain, current window, voltage limit, PI anti-windup)
    sample for sample: on the C loop's own transition to 1e-9 (1e-15 but for the shaft twist, whose lightly damped
    131 kHz mode amplifies rounding), on CasADi's own exponential to 1e-8."""
    system, space, _ = paper
    trajectory, _, _ = _energy_run(paper, chosen, values, controller)
    full = {**system.graph.parameter_values, **values}
    n = len(system.states)
    scale = np.abs(trajectory.states).max(axis=0) + 1e-300
    transition = zero_order_hold(space.numeric(full), chosen.h)
    for fixed, tolerance in ((transition, 1e-9), (None, 1e-8)):
        graph = closed_loop_graph(system, space, full, ["R_w"], trajectory.design, chosen, transition=fixed)
        z = np.array(graph.function()([full["R_w"]], DesignVector.of(trajectory.design).values)[0])
        assert np.abs(z[:n].T - trajectory.states).max(axis=0) / scale == pytest.approx(0, abs=tolerance)
        assert np.abs(z[n:].T - trajectory.inputs).max() <= tolerance * np.abs(trajectory.inputs).max()


def test_the_current_window_and_speed_taper_are_the_c_loops_too():
    """The paper model with a 2 A current limit and a 300 rad/s speed limit (outputs i and omega): the window
    holds the current at 2 A during the step, and the CasADi loop still equals the C loop to 1e-9."""
    from ehspcs_sym.model.format import default_model_path, parse_model
    from ehspcs_sym.pipeline import compile_graph

    text = default_model_path().read_text().replace(
        "[parameters]\n", '[parameters]\ni_max = { value = 2.0, unit = "A" }\nomega_max = { value = 300.0, unit = "rad/s" }\n', 1)
    text = text.replace('x = "x"', 'i = "f(motor_current)"\nomega = "f(motor_speed)"\nx = "x"', 1)
    system = compile_graph(parse_model(text, "limited.toml"))
    space = linearise(system)
    trajectory = simulate(system, STEP)
    assert np.abs(trajectory.output("i")).max() == pytest.approx(2.0, rel=1e-3)
    values = dict(system.graph.parameter_values)
    graph = closed_loop_graph(system, space, values, ["i_max"], trajectory.design, STEP,
                              transition=zero_order_hold(space.numeric(values), STEP.h))
    z, branches = (np.array(v) for v in graph.function()([2.0], DesignVector.of(trajectory.design).values))
    n = len(system.states)
    scale = np.abs(trajectory.states).max(axis=0) + 1e-300
    assert np.abs(z[:n].T - trajectory.states).max(axis=0) / scale == pytest.approx(0, abs=1e-9)
    assert set(branches[1]) == {0.0, 1.0}  # the current window switched on and off


def _central(paper, chosen, values, name, relative=1e-3):
    step = relative * abs(values[name])
    sides = []
    for sign in (1, -1):
        moved = {**values, name: values[name] + sign * step}
        run = chosen.with_options(load=moved["load"]) if name == "load" else chosen
        sides.append(_energy_run(paper, run, moved)[1:])
    (e_plus, eta_plus), (e_minus, eta_minus) = sides
    return (e_plus - e_minus) / (2 * step), (eta_plus - eta_minus) / (2 * step)


def test_closed_loop_energy_derivatives_equal_central_differences_of_energy_runs(paper):
    """R_p (pump leakage), I_c (piston mass) at steps of 1e-3, B_m (motor damping, at 0.01 N m s) at 1e-2.

    (B_m's effect is small: at 1e-4 N m s the runs' rounding makes central
    differences scatter by 1e-3 whatever the step, so the check is at 0.01.)
    """
    system, space, _ = paper
    values = {**system.graph.parameter_values, "B_m": 1e-2}
    wrt = ["R_p", "I_c", "B_m"]
    steps = {"R_p": 1e-3, "I_c": 1e-3, "B_m": 1e-2}
    stages = closed_loop_sensitivities(system, space, values, wrt, LoopSettings(STEP, check_step=1e-2))
    _, energies, efficiencies = _energy_run(paper, STEP, values)
    assert [s.energy_J for s in stages] == pytest.approx(energies, rel=1e-8, abs=1e-12)
    assert [s.efficiency for s in stages] == pytest.approx(efficiencies, rel=1e-8, abs=1e-12)
    for name in wrt:
        d_energy, d_efficiency = _central(paper, STEP, values, name, steps[name])
        for stage, fd, fd_eta in zip(stages, d_energy, d_efficiency):
            assert stage.d_energy[name] == pytest.approx(fd, rel=1e-5, abs=1e-9 * abs(d_energy[0])), (stage.name, name)
            assert stage.d_efficiency[name] == pytest.approx(fd_eta, rel=1e-5, abs=1e-12 / values[name]), (stage.name, name)
        assert any(abs(s.d_energy[name]) > 0 for s in stages)


def test_the_load_is_a_variable_too(paper):
    """d/dF of the hold at 1 kN (the voltage at its limit part of the time, on one smooth piece)."""
    system, space, _ = paper
    chosen = HOLD.with_options(t_end=0.02)
    stages = closed_loop_sensitivities(system, space, dict(system.graph.parameter_values), ["load"],
                                       LoopSettings(chosen, check_step=1e-3))
    d_energy, _ = _central(paper, chosen, {**system.graph.parameter_values, "load": chosen.load}, "load")
    assert [s.d_energy["load"] for s in stages] == pytest.approx(d_energy, rel=1e-5, abs=1e-9 * abs(d_energy[0]))


def test_a_switch_of_the_voltage_limit_within_the_step_is_refused(paper):
    """At 10 % around R_w the hold's voltage leaves its limit at another sample: no derivative, no number."""
    system, space, _ = paper
    with pytest.raises(NoDerivative, match=r"no derivative w\.r\.t\. R_w .*not smooth.*switches at sample"):
        closed_loop_sensitivities(system, space, dict(system.graph.parameter_values), ["R_w"],
                                  LoopSettings(HOLD, check_step=0.1))


def test_a_value_at_the_edge_of_what_set_allows_is_refused(paper):
    """B_m = 0 (its default): B_m < 0 is a motor that generates power, which --set refuses (a damping is not negative)."""
    system, space, _ = paper
    with pytest.raises(NoDerivative, match=r"B_m = -0\.0001 .*refused by --set.*viscous damping of the rotor\) must not be negative"):
        closed_loop_sensitivities(system, space, dict(system.graph.parameter_values), ["B_m"], LoopSettings(STEP))


def test_the_cli_prints_closed_loop_sensitivities_and_refuses_in_one_line(capsys):
    short = ["--of", "energy", "--scenario", "hold", "--load", "1000", "--t-end", "0.02", "--json"]
    assert main(["sensitivity", "--wrt", "R_p,load", *short]) == 0
    energy = json.loads(capsys.readouterr().out)["energy"]
    assert energy["inputs"] == "closed loop"
    assert energy["stages"][0]["d_energy"]["R_p"] != 0 and energy["stages"][0]["d_energy"]["load"] != 0
    assert main(["sensitivity", "--wrt", "B_m", *short]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no derivative w.r.t. B_m" in err and "Traceback" not in err
    assert main(["sensitivity", "--wrt", "R_p", "--t-end", "1"]) == 2
    assert "--t-end applies to the scenario's energies only" in capsys.readouterr().err
