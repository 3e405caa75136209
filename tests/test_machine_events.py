"""What a run says about the machine: decided from the model's structure, worded from what happened.

A tester found: end stops and relief valves decided by parameter NAME (a model with a parameter ``stroke`` and
no stops was said to sit on a stop 926 mm deep and lost its "cannot hold" warning; a model with ``end_stop`` and
``relief_valve`` instances got no word of either); "the current is at its +/-20 A limit" where the current
window cut the voltage back (the samples never passing 1.36 A), and no word where the samples passed the limit
(22.31 A, omega 17.5 % over at --h 5e-3); "at 380 V the load pushes the piston back" for a pulling load at -380 V;
"not settled" beside "the drive cannot hold" on a nonlinear model; a tank source said to hold a weight's
potential energy; an angle's error under a key ending in _m with no unit.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ehspcs_sym.analysis.energy import source_words
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model, load_graph
from ehspcs_sym.report.hold_text import hold_outcome
from ehspcs_sym.simulate.machine_parts import machine_parts
from ehspcs_sym.simulate.run import simulate
from ehspcs_sym.simulate.scenarios import scenario
from tests.conftest import compile_text

DATA = Path(__file__).parent / "data"
MODELS = DATA / "models"
DRIVE = MODELS / "relief_stop_drive.toml"
VERTICAL = MODELS / "ehspcs_vertical.toml"


def _with_stroke_parameter() -> str:
    """ehspcs_vertical with one more parameter named ``stroke`` (and no stops)."""
    text = VERTICAL.read_text()
    line = 'stroke = { value = 0.2, unit = "m", doc = "stroke of the cylinder (no stops modelled)" }\n'
    return text.replace("[parameters]\n", "[parameters]\n" + line, 1)


def test_a_parameter_named_stroke_makes_no_stops():
    """The tester's 500 N hold: "piston at the retracted stop after 304 ms (... deepest 926 mm in)" without stops, and
    the right warning dropped; now the same warnings as the file without the parameter."""
    system = compile_text(_with_stroke_parameter())
    assert "stroke" in system.graph.parameter_values and machine_parts(system).stops == ()
    chosen = scenario("hold").with_options(load=500.0, t_end=0.5)
    said = simulate(system, chosen).warnings
    assert not any("stop" in note for note in said), said
    assert any(note.startswith("the drive cannot hold 500 N: even at 380 V the load pushes the piston back at ")
               for note in said), said
    assert said == simulate(compile_model(VERTICAL), chosen).warnings


def test_the_rig_parts_are_its_instances():
    """The rig declares its stops and reliefs as components: one stop on the state x, the cross-port reliefs and the
    checks on the cylinder's chambers, each with its own parameters by the names it gives them."""
    system = compile_model("ehspcs_rig")
    parts = machine_parts(system)
    values = system.graph.parameter_values
    assert [(p.instance.name, p.state) for p in parts.stops] == [("stops", "x")]
    assert parts.stops[0].instance.value("stroke", values) == 0.1
    assert [(p.instance.name, p.chambers) for p in parts.reliefs] == [("relief_12", True), ("relief_21", True)]
    assert [(p.instance.name, p.chambers) for p in parts.checks] == [("check_1", True), ("check_2", True)]
    assert parts.reliefs[0].instance.value("p_set", values) == 31.5e6


def test_an_instance_parameter_takes_only_its_own_values():
    """An instance's parameter is evaluated at the values of its own symbols only (``k_ip = 1/R_p``: ``R_p``): the
    model's other values are not even read (``subs`` with all 47 of the rig's sympified every one, 2.5 ms a
    call), so a value it does not use cannot change or break it."""
    system = compile_model("ehspcs_rig")
    values = dict(system.graph.parameter_values)
    pump = next(c for c in system.graph.components if c.name == "pump")
    expected = 1 / values["R_p"]
    values["A"] = object()  # not a number: read, it would not sympify
    assert pump.value("k_ip", values) == expected


def test_a_users_end_stop_is_said_with_its_own_stroke_and_the_command_beyond_it():
    """``stops = { type = "end_stop", stroke = 0.02, ... }`` with --set stops_stroke=0.004 (stops at +-2 mm) and the
    3 mm step: the piston sits on the extended stop (x = 2.13 mm) and nothing said so; now both are said."""
    system = compile_model(DRIVE, {"stops_stroke": 0.004})
    trajectory = simulate(system, scenario("step"))
    said = trajectory.warnings
    on = [note for note in said if note.startswith("piston at the extended stop after ")]
    assert len(on) == 1 and "within the contact law's 0.1 mm of the stop" in on[0], said
    assert 2.0e-3 < trajectory.output("x")[-1] < 2.2e-3
    assert ("the commanded position 3 mm lies beyond the extended stop at 2 mm (the stroke is 4 mm): the piston "
            "cannot reach it") in said


def test_a_users_relief_valve_is_said_when_it_opens():
    """A 20 kN hold drives the chamber past the relief valve's 100 bar (a valve to a tank, not across chambers)."""
    said = simulate(compile_model(DRIVE), scenario("hold").with_options(load=20e3, t_end=0.3)).warnings
    assert any(note.startswith("relief valve open ") and note.endswith(" s of 0.3 s") for note in said), said
    quiet = simulate(compile_model(DRIVE), scenario("hold").with_options(load=100.0, t_end=0.3)).warnings
    assert any(note.startswith("relief valve never opened (largest pressure difference across a relief valve ")
               and note.endswith("setting 10 MPa)") for note in quiet), quiet
    assert not any("stop" in note for note in quiet), quiet  # within its 20 mm of stroke: no contact, no command beyond


def test_a_pulling_load_is_said_at_the_negative_limit():
    """-2.5 kN on ehspcs_vertical: the drive ends at -380 V and the load pulls the piston forward (the old text: "at
    380 V the load pushes the piston back"); the report's row says it likewise."""
    said = simulate(compile_model(VERTICAL), scenario("hold").with_options(load=-2500.0, t_end=0.5)).warnings
    (note,) = [n for n in said if ": even at" in n]
    assert note.startswith("the drive cannot hold -2.5 kN: even at -380 V the load pulls the piston forward at "), note
    assert hold_outcome((note,), 0.1).startswith("pulled forward at ")


def test_the_specific_statement_replaces_not_settled_on_a_nonlinear_model():
    """The rig (nonlinear, with stops) on 20 kN: "the drive cannot hold" from machine_events, no "not settled"."""
    said = simulate(compile_model("ehspcs_rig"), scenario("hold").with_options(load=20e3, t_end=0.05)).warnings
    assert any(note.startswith("the drive cannot hold 20 kN; ") for note in said), said
    assert not any(note.startswith("not settled") for note in said), said


def test_limits_are_worded_from_what_the_window_did_and_what_the_samples_did(capsys):
    """--h 5e-3: the samples reach 22.31 A (i_max 20 A) and 369.2 rad/s (omega_max 314.16): said with when and how
    much, and in the JSON's health; --h 0.01 step: the window cut the voltage back while the samples stayed small."""
    model = str(MODELS / "pump_cylinder_limits.toml")
    assert main(["simulate", model, "--h", "5e-3", "--t-end", "1", "--scenario", "hold", "--load", "30000", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    said = data["warnings"]
    assert any(n.startswith("the voltage was cut back by the current window in 33% of the samples") for n in said), said
    current = next(n for n in said if n.startswith("the sampled current passes its +/-20 A limit: "))
    assert "|i| reaches 22.31 A (11.6 % over), first beyond it at t = " in current and "a smaller --h" in current
    speed = next(n for n in said if n.startswith("the sampled speed passes its +/-314.16 rad/s limit: "))
    assert "|omega| reaches 369.2 rad/s (17.5 % over)" in speed
    assert not any("limit in" in n and "current is at" in n for n in said)
    assert data["health"]["over_current"]["peak"] == pytest.approx(22.31, abs=0.01)
    assert data["health"]["over_speed"]["limit"] == pytest.approx(314.159, abs=1e-3)
    assert "current_limited_fraction" in data["health"] and data["position_unit"] == "m"
    assert main(["simulate", model, "--h", "0.01", "--t-end", "2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert any(n.startswith("the voltage was cut back by the current window in 35% ") for n in data["warnings"])
    assert data["health"]["over_current"] is None
    assert not any(n.startswith("the sampled current passes") for n in data["warnings"])


def test_a_tank_source_is_said_as_what_it_is():
    """The energy note named the tank PT "(a weight lifted holds it as potential energy)"; now by its element."""
    system = compile_model(DRIVE)
    assert source_words(system, "PT") == "an effort source of constant value p_T = 200000 Pa"
    assert source_words(system, "SF") == "an effort source driven by the input F"


def test_a_rotary_models_position_unit_is_in_the_json(capsys):
    """``final_position_error_m`` keeps its key; ``position_unit`` says it is in rad for a rotary model."""
    model = str(DATA / "rotary" / "dc_motor_rotary.toml")
    assert main(["simulate", model, "--t-end", "0.2", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["position_unit"] == "rad" and "final_position_error_m" in data


def test_graph_keeps_the_instances_with_their_parameters():
    graph = load_graph(DRIVE)
    types = {c.name: c.type for c in graph.components}
    assert types == {"stops": "end_stop", "rv": "relief_valve"}
    assert graph.instances_of("end_stop")[0].value("stroke", graph.parameter_values) == 0.02
