"""components --json documents every type; the README's component reference is generated from it."""

from __future__ import annotations

import json
from pathlib import Path

from ehspcs_sym.components import default_library
from ehspcs_sym.report.components_doc import README_BEGIN, README_END, readme_section
from ehspcs_sym.units import parse_unit


def test_every_type_has_ports_with_domains_and_parameters_with_units(capsys):
    from ehspcs_sym.cli import main

    assert main(["components", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    library = default_library()
    assert [c["type"] for c in data["components"]] == list(library.names)
    for entry in data["components"]:
        ctype = library[entry["type"]]
        assert entry["doc"] == ctype.doc
        assert [p["name"] for p in entry["ports"]] == [p.name for p in ctype.ports]
        assert all(p["domain"] in {"electric", "rotational", "hydraulic", "translational"} for p in entry["ports"])
        assert [p["name"] for p in entry["parameters"]] == [p.name for p in ctype.parameters]
        for parameter in entry["parameters"]:
            assert parse_unit(parameter["unit"]) is not None and parameter["doc"]
        assert entry["states"] == list(ctype.states)
    pmsm = next(c for c in data["components"] if c["type"] == "pmsm")
    assert {p["name"]: p["domain"] for p in pmsm["ports"]} == {"electric": "electric", "shaft": "rotational"}
    assert "K_{t}" in pmsm["equations"]["torque"]


def test_one_type_and_an_unknown_one(capsys):
    from ehspcs_sym.cli import main

    assert main(["components", "hydraulic_line", "--json"]) == 0
    assert [c["type"] for c in json.loads(capsys.readouterr().out)["components"]] == ["hydraulic_line"]
    assert main(["components", "hydraulic_lin"]) == 2
    assert "did you mean 'hydraulic_line'" in capsys.readouterr().err


def test_readme_component_reference_is_the_generated_text():
    """Regenerate with: ehspcs-gen components --markdown (between the README's markers)."""
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    start, end = readme.index(README_BEGIN), readme.index(README_END) + len(README_END)
    assert readme[start:end] == readme_section(default_library())
