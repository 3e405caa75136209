"""The report's reproduction study: readings shipped with their rationale, the paper's needs computed."""

from __future__ import annotations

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
