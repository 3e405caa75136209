"""Shares and percentages are printed by one formatter, which never prints ``-0`` (a negative zero, or a share
that rounds to 0): the energy table, the report's Fig. 10, hold and bound cells, the sensitivity table."""

from __future__ import annotations

import json
from pathlib import Path

from ehspcs_sym.analysis.energy import StageEnergy
from ehspcs_sym.analysis.stage_text import stage_row
from ehspcs_sym.cli import main

MODELS = Path(__file__).parent / "data" / "models"


def test_the_formatter_prints_0_for_a_negative_zero_and_keeps_every_other_value():
    from ehspcs_sym.analysis.stage_text import percent, share_number

    assert percent(-0.0) == "0 %" and percent(0.0) == "0 %" and share_number(-0.0, 4) == "0"
    assert percent(5.4383715) == "5.44 %" and percent(-3.29e-5) == "-3.29e-05 %" and percent(100.0) == "100 %"
    assert percent(-3.036813e8) == "-3.04e+08 %" and share_number(0.0011942, 4) == "0.001194"
    assert percent(float("nan")) == "nan %"


def test_every_share_cell_of_a_negative_zero_is_0_percent():
    """A stage that took exactly nothing over a first stage that took less than nothing: its share is -0.0."""
    from ehspcs_sym.report.hold_text import efficiency_cell
    from ehspcs_sym.report.report import _stage_row
    from ehspcs_sym.report.study import _bound_cell

    zero = StageEnergy("friction", 0.0, 0.0, -0.0)
    assert stage_row(zero, 1e-12) == "| friction | 0 | 0 | 0 % |"

    class Energy:
        stages = (StageEnergy("gravity", -1.0, -1.0, 1.0), zero)

    class Bound:
        efficiency = -0.0

    assert _stage_row("run", Energy) == "| run | 100 % | 0 % |"
    assert efficiency_cell(-0.0, 4622.0, None) == "0 %"
    assert _bound_cell(Bound) == "0 %"


def test_energy_prints_0_percent_for_a_stage_that_took_nothing_beside_a_first_stage_that_took_less(tmp_path, capsys):
    """The screw model with its stages gravity first: held against -2 kN, the weight takes -3.6e-6 J, and the
    friction stage (B_m = 0) exactly 0 J, whose share 0 / -3.6e-6 is -0.0: it printed "-0 %". The JSON keeps the
    number as computed."""
    text = (MODELS / "screw_linear_spring.toml").read_text()
    head, _ = text.split("[stages]")
    path = tmp_path / "gravity_first.toml"
    path.write_text(head + '[stages]\ngravity = "e(Wg)*f(Wg)"\nfriction = "e(Bm)*f(Bm)"\nelectric = "e(SU)*f(SU)"\n')
    run = ["energy", str(path), "--set", "B_m=0", "--scenario", "hold", "--load", "-2000", "--t-end", "0.5"]
    assert main(run) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| friction |")]
    assert rows == ["| friction | 0 | 0 | 0 % |"], rows
    assert main([*run, "--json"]) == 0
    out = capsys.readouterr().out
    stages = json.JSONDecoder().raw_decode(out)[0]["stages"]
    assert [s["efficiency"] for s in stages][1] == 0 and stages[0]["energy_J"] < 0
