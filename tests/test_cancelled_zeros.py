"""Zeros cancelled by poles (decoupling zeros) are named as such, with the minimal transfer function's counts;
a sensitivity with no input says so rather than printing an empty DC-gain table."""

from __future__ import annotations

from pathlib import Path

from ehspcs_sym import cli
from ehspcs_sym.analysis.analyse import analyse
from ehspcs_sym.analysis.linear import AnalysisOptions, cancelled_zeros

DATA = Path(__file__).parent / "data"


def test_zeros_at_a_chain_of_integrators_the_output_does_not_see():
    # F -> v of a mass with a damper c = 2 and two integrators after it: exactly 1 / (3 s + 2)
    _, result, _ = analyse(DATA / "integrator_chain_cd.toml", {"c": 2.0}, options=AnalysisOptions(output="v"))
    assert len(result.zeros) == 2 and len(result.poles) == 3
    assert cancelled_zeros(result.zeros, result.poles) == [0, 0]
    text = result.zeros_text()
    assert "2 cancelled by poles" in text and "minimal transfer function has 0 finite zeros and 1 poles" in text


def test_no_cancellation_is_plain():
    assert cancelled_zeros([-1.0], [-2.0, -3.0]) == []


def test_sensitivity_without_inputs_says_so(capsys):
    assert cli.main(["sensitivity", str(DATA / "free_msd.toml"), "--wrt", "c"]) == 0
    out, _ = capsys.readouterr()
    assert "the model has no inputs" in out and "| input -> output |" not in out
