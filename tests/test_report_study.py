"""The report's reproduction study: readings shipped with their rationale, the paper's needs computed."""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.paper_data import TABLE2
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report.readings import readings
from ehspcs_sym.report.report import _paper_needs


def test_readings_are_labelled_parameter_sets_with_a_rationale():
    shipped = readings()
    assert shipped[0].name == "table1_as_printed" and shipped[0].parameters == {}
    by_name = {r.name: r for r in shipped}
    assert by_name["rp_per_litre"].parameters == {"R_p": 1.98e11}
    assert by_name["loads_in_newtons"].load_scale == 1e-3
    assert all(len(r.rationale) > 40 for r in shipped)


def test_what_table_2_would_need_is_computed_from_its_losses():
    """70 kN row by hand: i = sqrt((6.51 - 5.84)/1.5), dp = 0.2 i / 3e-6, area = 70e3/dp, R_p = dp^2/(5.84 - 5.31)."""
    row = next(line for line in _paper_needs(compile_model()) if line.startswith("| 70 kN"))
    current = ((TABLE2[70e3]["electric_input"] - TABLE2[70e3]["pmsm_output"]) / 1.5) ** 0.5
    pressure = 0.2 * current / 3e-6
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[1].split()[0]) == pytest.approx(current, rel=2e-3)
    assert float(cells[2].split()[0]) == pytest.approx(pressure / 1e3, rel=2e-4)
    assert float(cells[3].split()[0]) == pytest.approx(70e3 / pressure, rel=2e-4)
    assert float(cells[4].split()[0]) == pytest.approx(pressure**2 / 0.53, rel=2e-3)


def test_moving_piston_readings_ship_their_command_speed():
    """Table 2's cylinder column, 0.0700 W per kN: 7.0e-5 m/s against kN, or 0.07 m/s against N."""
    by_name = {r.name: r for r in readings()}
    assert by_name["moving_piston"].command_speed == 7.0e-5 and by_name["moving_piston"].load_scale == 1.0
    newtons = by_name["moving_piston_loads_in_newtons"]
    assert newtons.command_speed * newtons.load_scale == pytest.approx(7.0e-5)  # the same W per kN
    assert newtons.parameters == {"R_p": 1.98e11} and "F^2" in newtons.rationale


def test_a_command_speed_makes_the_command_a_ramp():
    import dataclasses

    from ehspcs_sym.simulate.scenarios import SCENARIOS

    hold = dataclasses.replace(SCENARIOS["hold"], x_rate=0.07)
    np_t = hold.times()
    assert hold.command() == pytest.approx(0.07 * np_t)


def test_moving_piston_in_newtons_reproduces_the_efficiency_falling_with_load():
    """The rows are the steady motion at the commanded 0.07 m/s, solved: the cylinder delivers F v exactly (the
    closed loop lagged the ramp at 0.061 m/s and its rows were 12 % short); copper grows as F^2."""
    from ehspcs_sym.report.report import _reading_runs, _Runs
    from ehspcs_sym.report.study import trends as _trends

    reading = next(r for r in readings() if r.name == "moving_piston_loads_in_newtons")
    runs = _reading_runs(_Runs(), reading)
    efficiencies = []
    for load, powers in runs.holds:
        force = load * reading.load_scale
        assert powers["cylinder_output"] == pytest.approx(force * 0.07, rel=1e-9)
        assert powers["electric_input"] > powers["pmsm_output"] > powers["pump_output"] > powers["cylinder_output"] > 0
        efficiencies.append(powers["cylinder_output"] / powers["electric_input"])
    assert efficiencies[0] > efficiencies[1] > efficiencies[2] > 0.5
    assert _trends(runs)[2] is True
    assert [note.split(":")[0] for note in runs.notes] == ["70 N", "140 N", "210 N"]
    assert all("solved" in note for note in runs.notes)


def test_the_solved_motion_is_where_the_open_loop_at_its_voltage_settles():
    """Oracle for the solved row at 70 N: the model's own open loop, U held at the solved voltage and F = 70 N for
    60 s (exact hold), settles at v = 0.07 m/s, and its electric power there is the row's (R_p = 1.98e11)."""
    import re

    from ehspcs_sym.analysis.capability import steady_motion
    from ehspcs_sym.report.report import _reading_runs, _Runs
    from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
    from ehspcs_sym.simulate.signals import parse_signal

    reading = next(r for r in readings() if r.name == "moving_piston_loads_in_newtons")
    runs = _reading_runs(_Runs(), reading)
    voltage = float(re.search(r"solved \(([0-9.]+) V\)", runs.notes[0]).group(1))
    system = compile_model(None, reading.parameters)
    exact = steady_motion(system, 70.0, 0.07)["U"]
    assert voltage == pytest.approx(exact, rel=1e-3)  # the note's 4 digits
    run = simulate_open_loop(system, {"U": parse_signal(repr(exact)), "F": parse_signal("70")},
                             system.graph.parameter_values, OpenLoopOptions(60.0, 0.01))
    assert run.output("v")[-1] == pytest.approx(0.07, rel=1e-9)
    current = run.states[-1][0] / system.graph.parameter_values["I_w"]  # P1 / I_w: the winding current
    assert exact * current == pytest.approx(runs.holds[0][1]["electric_input"], rel=1e-9)


def test_figures_are_titled_with_model_scenario_load_and_parameter_set():
    from ehspcs_sym.report.report import figure_title
    from ehspcs_sym.simulate.scenarios import SCENARIOS

    title = figure_title(compile_model("ehspcs_rig"), SCENARIOS["hold"].with_options(load=140e3), "ehspcs_rig.toml")
    assert title == "ehspcs_rig: hold scenario, load 140000 N, parameters: ehspcs_rig.toml"


def test_fig8_shows_the_rod_force_and_the_position_with_its_command():
    """The rod force panel is the rig's F_rod output (stops, pole piece, load), and the paper model's load F."""
    import dataclasses

    from ehspcs_sym.report.plots import fig8_signals
    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import SCENARIOS

    rig = compile_model("ehspcs_rig")
    trajectory = simulate(rig, dataclasses.replace(SCENARIOS["step"], t_step=1e-3, t_end=0.02))
    panels = {title: values for title, _, values in fig8_signals(rig, trajectory)}
    assert panels["(h) rod force"] == pytest.approx(trajectory.output("F_rod"))
    assert panels["(h) rod force"][0] == pytest.approx(600.0, rel=1e-4)  # the pole piece: 500 N + 1e5 N/m x 1 mm (smooth switch)
    command = panels["(i) piston position (line) and command (dashed)"]
    assert command[:, 1] == pytest.approx(trajectory.x_ref) and command[:, 0] == pytest.approx(trajectory.output("x"))
    paper = compile_model()
    hold = simulate(paper, SCENARIOS["hold"].with_options(load=5e3, t_end=0.01))
    rod = next(values for title, _, values in fig8_signals(paper, hold) if title == "(h) rod force")
    assert rod == pytest.approx(np.full(len(rod), 5e3))


def test_a_still_piston_reproduces_no_trend_of_table_2():
    """The rig on its stop: powers positive but the cylinder's 1e-10 W is rounding, not work; no trend is claimed."""
    from types import SimpleNamespace

    from ehspcs_sym.report.study import ReadingRuns, trends as _trends

    step = SimpleNamespace(stages=[SimpleNamespace(efficiency=e) for e in (1.0, 0.3, 0.01, 0.001)])
    still = [(load, {"electric_input": 4622.0, "pmsm_output": 4333.0, "pump_output": 4.66, "cylinder_output": c})
             for load, c in ((70e3, 7.8e-11), (140e3, 7.2e-11), (210e3, 7.0e-11))]
    assert _trends(ReadingRuns(readings()[0], step, tuple(still))) == (True, False, False)
    moving = [(load, {"electric_input": e, "pmsm_output": 0.8 * e, "pump_output": 0.75 * e, "cylinder_output": c})
              for load, e, c in ((70e3, 6.0, 4.5), (140e3, 13.6, 9.0), (210e3, 23.5, 13.6))]
    assert _trends(ReadingRuns(readings()[0], step, tuple(moving)))[2] is True


def test_the_delivering_rule_counts_for_the_steps_fig_10_shares_too():
    """The footnote says a trend counts only where the cylinder delivers at least 0.1 % of the input; the rig's step
    (its cylinder at 0.0154 % of the electric input) was still "yes" for "Fig. 10 shares fall along the chain",
    the rule being applied to the holds only."""
    from types import SimpleNamespace

    from ehspcs_sym.report.study import DELIVERING, ReadingRuns, _study_footnote, trends as _trends

    def falling(*shares):
        step = SimpleNamespace(stages=[SimpleNamespace(efficiency=e) for e in shares])
        return _trends(ReadingRuns(readings()[0], step, ()))[0]

    assert not falling(1.0, 0.928, 0.0507, 1.54e-4)  # the rig's step: falling, but the cylinder does no work
    assert falling(1.0, 0.928, 0.0507, DELIVERING) and falling(1.0, 0.874, 0.777, 0.726)
    assert not falling(1.0, 0.9, -0.1, -0.2) and not falling(1.0, 0.9, 0.95, 0.5)
    said = _study_footnote([])[0]
    assert "the cylinder at least 0.1 % of the electric input" in said and "Fig. 10 shares" in said and "Table 2" in said


def test_the_study_claims_of_the_paper_only_what_it_says():
    """Sec. 5.3 says Table 2 shows "the power values and transfer efficiency" after "the simulation and experimental
    results": the rows said "measured". Sec. 5.2 states no load for the step: the report said its shares "were
    measured on its rolling-mill rig under load"."""
    from ehspcs_sym.report.report import STEP_PAPER_NOTE
    from ehspcs_sym.report.study import study_lines

    rows = [line for line in study_lines([]) if line.startswith("| paper, Table 2 |")]
    assert len(rows) == 3 and all(row.endswith("| the paper's holding (Sec. 5.3); simulated or measured: not said |")
                                  for row in rows), rows
    note = " ".join(STEP_PAPER_NOTE)
    assert '"during the experiment" (Sec. 5.2)' in note and "a lithium battery rolling machine (Sec. 5.1)" in note
    assert "under load" not in note and "it states no load for the step" in note


def test_the_per_litre_rationale_states_the_step_it_measures_the_leakage_in():
    """"the pump leaks 92 % of its flow at 40 kPa" held only for a flow it did not state; the rationale now names
    the sample (the step's largest pump pressure rise) and the flows there, and they are the run's."""
    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import SCENARIOS

    system = compile_model()
    p = system.graph.parameter_values
    run = simulate(system, SCENARIOS["step"].with_options(t_end=1.0))
    state = {s.name: run.states[:, k] for k, s in enumerate(system.states)}
    rise = state["V2"] / p["C_a"] - state["V4"] / p["C_b"]
    k = int(np.argmax(rise))
    leak, flow = rise[k] / p["R_p"], p["D_p"] * state["P3"][k] / p["I_p"]
    said = next(r for r in readings() if r.name == "rp_per_litre").rationale
    litres = f"{leak:.1e}".replace("e-0", "e-")
    assert (f"the pump's largest pressure rise, {rise[k] / 1e3:.3g} kPa at t = {run.t[k]:.2f} s, drives {litres} m^3/s "
            f"through its leakage, {100 * leak / flow:.0f} % of its displacement flow D_p omega") in said
    assert f"the piston, at {run.output('v')[k]:.2g} m/s, takes the rest" in said
    assert leak + p["A"] * run.output("v")[k] == pytest.approx(flow, rel=2e-2)  # the rest is the piston's A v


def test_the_rig_section_says_its_cylinder_share_is_below_what_a_trend_counts():
    """The rig's section said "falling along the chain, the cylinder doing work" beside the study's "no" for its
    step (the cylinder at 0.0154 % of the input, under the 0.1 % rule)."""
    from ehspcs_sym.report.report import _rig_cylinder_words

    assert _rig_cylinder_words(1.539e-4) == ("the cylinder's work on the pole piece below the 0.1 % of the input a "
                                              "trend of the study counts")
    assert _rig_cylinder_words(0.3) == "the cylinder doing work on the pole piece"
