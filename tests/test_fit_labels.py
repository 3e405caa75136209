"""The report's fitted parameter set is labelled by what IPOPT returned: a fit that ran out of iterations is
its last iterate (not determined by Table 2), never 'fitted' values."""

from __future__ import annotations

from ehspcs_sym.analysis.fit import FitResult
from ehspcs_sym.report.report import fit_parameter_lines

DEFAULTS = {"R_p": 1.98e8, "k_ep": 0.0}


def _fit(status: str) -> FitResult:
    return FitResult({"R_p": 4.2e12, "k_ep": 4.5e-16}, 10.7, {}, {}, status)


def test_a_fit_that_did_not_converge_is_its_last_iterate():
    lines = fit_parameter_lines(_fit("Maximum_Iterations_Exceeded"), DEFAULTS)
    assert lines[0] == "| parameter | default | where IPOPT stopped |"
    assert "| R_p | 1.98e+08 | 4.2e+12 |" in lines
    text = " ".join(lines)
    assert "Solver status: Maximum_Iterations_Exceeded." in text and "not a minimum" in text and "fitted" not in text


def test_a_converged_fit_is_fitted():
    lines = fit_parameter_lines(_fit("Solve_Succeeded"), DEFAULTS)
    assert lines[0] == "| parameter | default | fitted |" and "not a minimum" not in " ".join(lines)
