"""ehspcs-gen report MODEL: the generic sections for any model."""

from __future__ import annotations

import math
import re
from pathlib import Path

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.report.model_report import model_report_files

TEXTBOOK = Path(__file__).parent / "data" / "textbook"


def test_report_of_a_model_with_stages(tmp_path, capsys):
    """RLC with stages, through the CLI: the energy supplied by a unit step E from rest up to t is
    E q(t) = E C u_C(t) (u_C from the analytic response), against the report's trapezoidal integral of E i."""
    from ehspcs_sym.cli import main

    model = tmp_path / "rlc_stages.toml"
    model.write_text((TEXTBOOK / "rlc.toml").read_text() + '[stages]\nsupplied = "e(E)*f(E)"\nresistor = "e(R1)*f(R1)"\n')
    out = tmp_path / "report"
    assert main(["report", str(model), "--out", str(out)]) == 0
    files = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(files) >= {"report.md", "bond_graph.svg", "linear.png", "step_response.csv"}
    files = {name: data if name.endswith(".png") else data.decode() for name, data in files.items()}
    text = files["report.md"]
    for heading in ("## Bond graph", "## Matrices", "## Modes", "## Bode and step response", "## Energy stages"):
        assert heading in text
    assert files["bond_graph.svg"].count('id="bond-') == 4 and files["linear.png"][:4] == b"\x89PNG"
    t_end = float(re.search(r"unit step of `E` \(([0-9.e+-]+) s", text).group(1))
    R, L, C = 10.0, 0.5, 1e-3
    a, w = R / (2 * L), math.sqrt(1 / (L * C) - (R / (2 * L)) ** 2)
    u_c = 1 - math.exp(-a * t_end) * (math.cos(w * t_end) + a / w * math.sin(w * t_end))
    supplied = float(re.search(r"\| supplied \| .* \| ([0-9.e+-]+) \| 100 % \|", text).group(1))
    assert math.isclose(supplied, C * u_c, rel_tol=1e-5)


def test_report_sections_without_stages():
    files = model_report_files(linearise_at(TEXTBOOK / "msd.toml"))
    assert "## Modes" in files["report.md"] and "Energy stages" not in files["report.md"]
    assert "step_response.csv" not in files


def test_report_refuses_model_options_without_a_model(capsys):
    from ehspcs_sym.cli import main

    assert main(["report", "--set", "R_w=2"]) == 2
    assert "apply to the report of a MODEL" in capsys.readouterr().err
