"""The report's fitted parameter set is labelled by what IPOPT returned: a fit that ran out of iterations is
its last iterate (not determined by Table 2), never 'fitted' values; a value on the edge of its box is set by
the box; a stage that is 0 at every still hold is named as not fitted."""

from __future__ import annotations

from ehspcs_sym.analysis.fit import FitResult, SteadyHold
from ehspcs_sym.report.fit_section import fit_parameter_lines

DEFAULTS = {"R_p": 1.98e8, "k_ep": 0.0}


def _fit(status: str, at_bound: tuple[str, ...] = (), unfitted: tuple[str, ...] = (),
         undetermined: tuple[str, ...] = (), sensitivity: tuple[float, ...] = (2.3, 0.15)) -> FitResult:
    holds = SteadyHold({}, {})
    return FitResult({"R_p": 4.2e12, "k_ep": 4.5e-16}, 10.7, holds, holds, status, {"electric_input": 12.5},
                     unfitted, at_bound, sensitivity, undetermined)


def test_a_fit_that_did_not_converge_is_its_last_iterate():
    lines = fit_parameter_lines(_fit("Maximum_Iterations_Exceeded"), DEFAULTS)
    assert lines[0] == "| parameter | default | where IPOPT stopped |"
    assert "| R_p | 1.98e+08 | 4.2e+12 |" in lines
    text = " ".join(lines)
    assert "Solver status: Maximum_Iterations_Exceeded." in text and "not a minimum" in text and "fitted" not in text


def test_a_converged_fit_is_fitted():
    lines = fit_parameter_lines(_fit("Solve_Succeeded"), DEFAULTS)
    assert lines[0] == "| parameter | default | fitted |" and "not a minimum" not in " ".join(lines)
    assert "electric_input 12.5 (a factor 2.68e+05)" in " ".join(lines)  # e^12.5 = 268337


def test_a_value_on_its_box_and_a_stage_not_fitted_are_named():
    lines = fit_parameter_lines(_fit("Solve_Succeeded", ("R_p",), ("cylinder_output",)), DEFAULTS)
    assert "| R_p | 1.98e+08 | 4.2e+12 (on the edge of its box: set by the box, not by Table 2) |" in lines
    assert "| k_ep | 0 | 4.5e-16 |" in lines
    assert "Not fitted: cylinder_output, which is 0 at every still hold" in " ".join(lines)


def test_a_value_the_misfit_does_not_change_with_is_not_determined():
    lines = fit_parameter_lines(_fit("Solve_Succeeded", undetermined=("k_ep",), sensitivity=(2.3, 1e-12)), DEFAULTS)
    assert "| k_ep | 0 | 4.5e-16 (not determined: the misfit does not change with it) |" in lines
    text = " ".join(lines)
    assert "singular values 2.3, 1e-12: not determined by Table 2: k_ep." in text and "determines every" not in text
    assert "none near 0" in " ".join(fit_parameter_lines(_fit("Solve_Succeeded"), DEFAULTS))
