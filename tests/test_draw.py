"""The bond-graph drawing: one SVG group per bond, causal strokes at the right end, the JSON contract."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from ehspcs_sym.causality import CausalStroke
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report.draw import drawing, render_svg

TEXTBOOK = Path(__file__).parent / "data" / "textbook"
SVG = "{http://www.w3.org/2000/svg}"


def _point(line, which: int) -> tuple[float, float]:
    return float(line.get(f"x{which}")), float(line.get(f"y{which}"))


@pytest.mark.parametrize("model", [None, TEXTBOOK / "dc_motor.toml", TEXTBOOK / "rlc.toml"])
def test_one_group_per_bond_and_strokes_at_the_effort_receiving_end(model):
    """The stroke bar crosses the bond line at its head end when the tail sets the effort
    (CausalStroke.HEAD) and at its tail end otherwise, checked geometrically on the SVG."""
    system = compile_model(model)
    root = ET.fromstring(render_svg(drawing(system)))
    groups = {g.get("id"): g for g in root.iter(f"{SVG}g") if (g.get("id") or "").startswith("bond-")}
    assert sorted(groups) == sorted(f"bond-{b.index}" for b in system.graph.bonds)
    for bond in system.graph.bonds:
        group = groups[f"bond-{bond.index}"]
        line = group.find(f"{SVG}line[@class='bond-line']")
        stroke = group.find(f"{SVG}line[@class='causal-stroke']")
        start, end = _point(line, 1), _point(line, 2)
        middle = tuple((a + b) / 2 for a, b in zip(_point(stroke, 1), _point(stroke, 2)))
        at_head = math.dist(middle, end) < 0.02 and math.dist(middle, start) > 1.0
        at_tail = math.dist(middle, start) < 0.02 and math.dist(middle, end) > 1.0
        assert at_head == (system.causal.strokes[bond.index] is CausalStroke.HEAD)
        assert at_head != at_tail
        # the stroke is perpendicular to the bond
        bond_vector = (end[0] - start[0], end[1] - start[1])
        stroke_vector = tuple(b - a for a, b in zip(_point(stroke, 1), _point(stroke, 2)))
        cosine = (bond_vector[0] * stroke_vector[0] + bond_vector[1] * stroke_vector[1]) / (math.hypot(*bond_vector) * math.hypot(*stroke_vector))
        assert abs(cosine) < 2e-3
        # the half-arrow starts at the head end: power flows tail -> head
        arrow = group.find(f"{SVG}line[@class='half-arrow']")
        assert math.dist(_point(arrow, 1), end) < 0.02


def test_json_contract_and_layering_along_the_power_flow(capsys):
    from ehspcs_sym.cli import main

    assert main(["draw", str(TEXTBOOK / "dc_motor.toml"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"bonds", "elements"}
    assert all(set(b) == {"index", "from", "to", "stroke_at"} for b in data["bonds"])
    assert all(set(e) == {"name", "kind", "x", "y"} for e in data["elements"])
    x = {e["name"]: e["x"] for e in data["elements"]}
    for bond in data["bonds"]:  # an acyclic graph: every bond points right
        assert x[bond["to"]] > x[bond["from"]]
    # the inductor in integral causality receives effort: its stroke is at its end
    la = next(b for b in data["bonds"] if b["to"] == "La")
    assert la["stroke_at"] == "La"


def test_domains_and_derivative_storages_are_marked():
    system = compile_model(Path(__file__).parent / "data" / "models" / "rigid_ehspcs.toml")
    picture = drawing(system)
    assert system.causal.derivative_storages, "the rigid model has a storage in derivative causality"
    marked = {e.name for e in picture.elements if e.derivative}
    assert marked == set(system.causal.derivative_storages)
    svg = render_svg(picture)
    for name in marked:
        assert f'id="element-{name}" class="element kind-' in svg and "derivative causality" in svg
    paper = drawing(compile_model())
    domains = {(b.tail, b.head): b.domain for b in paper.bonds}
    assert domains[("Se1", "motor_current")] == "electric"
    assert domains[("motor_GY", "motor_speed")] == "rotational"
    assert domains[("pump_TF", "pump_displacement")] == "hydraulic"
    assert domains[("cylinder_area1", "cylinder_piston")] == "translational"


def test_draw_writes_the_svg_file(tmp_path, capsys):
    from ehspcs_sym.cli import main

    target = tmp_path / "graph.svg"
    assert main(["draw", str(TEXTBOOK / "rlc.toml"), "--out", str(target)]) == 0
    root = ET.fromstring(target.read_text())
    assert root.tag == f"{SVG}svg" and capsys.readouterr().out == ""


def test_scenario_bond_widths_follow_the_mean_power():
    """The electric input bond's mean |power| is the mean of |U i| (i = P1 / I_w) over the
    closed-loop step run (0.8 s), recomputed here from the trajectory."""
    import numpy as np

    from ehspcs_sym.analysis.bond_power import mean_bond_powers
    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import scenario

    system = compile_model()
    run = simulate(system, scenario("step").with_options(t_end=0.8))
    powers = mean_bond_powers(system, run.states, run.inputs, samples=400)
    step = max(1, len(run.t) // 400)
    flux = run.states[::step, [s.name for s in system.states].index("P1")]
    current = flux / system.graph.parameter_values["I_w"]  # the winding inductance of the built-in model
    electric = next(b.index for b in system.graph.bonds if b.tail == "Se1")
    expected = np.mean(np.abs(run.inputs[::step, system.inputs.index("U")] * current))
    assert expected > 0 and powers[electric] == pytest.approx(expected, rel=1e-9)
    svg = render_svg(drawing(system, powers))
    widths = {int(g.get("id")[5:]): float(g.get("stroke-width")) for g in ET.fromstring(svg).iter(f"{SVG}g")
              if (g.get("id") or "").startswith("bond-")}
    order = sorted(powers, key=powers.get)
    assert [widths[i] for i in order] == sorted(widths[i] for i in order)
    assert max(widths.values()) == pytest.approx(8.0)
