"""Project files that promises rest on: the licence, true dependency floors, the CI pins."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

from ehspcs_sym.codegen.digest import versions_on_disk

REPO = Path(__file__).resolve().parents[1]


def _floors() -> dict[str, tuple[int, ...]]:
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    floors = {}
    for requirement in project["dependencies"]:
        match = re.fullmatch(r"([A-Za-z0-9_.-]+)(?:\[[^]]*\])?>=([0-9.]+)", requirement.replace(" ", ""))
        assert match, f"{requirement}: a floor (>=), not a pin"
        floors[match.group(1).lower()] = tuple(int(part) for part in match.group(2).split("."))
    return floors


def test_the_licence_is_the_one_pyproject_states():
    project = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
    assert project["license"] == {"text": "MIT"}
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License") and "THE SOFTWARE IS PROVIDED \"AS IS\"" in text


def test_numpy_floor_has_trapezoid():
    """np.trapezoid (used by the energy analysis) arrived in numpy 2.0."""
    sources = "".join(p.read_text() for p in (REPO / "ehspcs_sym").rglob("*.py"))
    if "np.trapezoid" in sources:
        assert _floors()["numpy"] >= (2, 0)


def test_ci_pins_the_printing_libraries_that_wrote_the_committed_output():
    pins = dict(
        line.split("==") for line in (REPO / "constraints.txt").read_text().splitlines() if line and not line.startswith("#")
    )
    shipped = json.loads((REPO / "generated" / "ehspcs" / "ehspcs-inspect.json").read_text())["key"]["versions"]
    assert {**shipped, **versions_on_disk(REPO / "generated" / "ehspcs", "ehspcs")} == pins  # the C's and the shipped inspect's
    floors = _floors()
    for name, version in pins.items():
        if name in floors:  # the project's own dependencies (the others come with them)
            assert tuple(int(part) for part in version.split(".")) >= floors[name], name
    assert "-c constraints.txt" in (REPO / ".ci" / "run").read_text()
