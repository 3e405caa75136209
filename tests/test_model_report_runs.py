"""``report MODEL``: the energy stages say which run they integrate, against the step plot's, and where the shares
are not efficiencies.

The vertical model's weight (a constant source) acts in the energy run, from rest: unsupported, it falls 1360 m in
448 s and drives the pump and motor back (electric 4770.79 J, pmsm -71495 J, pump -1.21e6 J), while the step plot is
the change A, B, C, D give without it.  The section said "over the open-loop unit step of U" (and the docstring
"the same run as the step plot") with no word on the weight, and printed -1.5e+03 % and -2.54e+04 % as shares with
no note."""

from __future__ import annotations

from pathlib import Path

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.report import model_report
from ehspcs_sym.report.model_report import model_report_sections

MODELS = Path(__file__).parent / "data" / "models"


def _sections(model) -> str:
    return model_report_sections(linearise_at(model)).markdown


def test_the_vertical_models_energy_run_names_its_weight_and_is_not_the_step_plots():
    text = _sections(MODELS / "ehspcs_vertical.toml")
    bode, stages = text.split("## Energy stages")
    assert "The step plot is the change A, B, C, D give from x = 0, without the constant source load_weight = " in bode
    assert "from rest (x = 0), `U` stepped from 0 to 1 at t = 0, `F` at 0 and the constant source load_weight" in stages
    assert "acting" in stages and "This is not the step plot's run" in stages and "without the constant source" in stages
    assert ("Negative energy at pmsm_output, pump_output: power flowed back through those stages (a source drove the "
            "machine), so the shares are not efficiencies.") in stages
    assert "-0 %" not in stages


def test_a_linear_model_without_constant_sources_is_the_step_plots_response():
    stages = _sections(MODELS.parent / "rotary" / "dc_motor_rotary.toml").split("## Energy stages")[1]
    assert "This is the step plot's response (a linear model without constant sources)" in stages
    assert "constant source" not in stages.replace("without constant sources", "") and "not efficiencies" not in stages


def test_a_nonlinear_models_run_is_not_its_linearisations():
    stages = _sections(MODELS / "motor_screw_tanh.toml").split("## Energy stages")[1]
    assert "This is not the step plot's run" in stages and "of the linearisation (this run is the nonlinear model's)" in stages


def test_shares_of_a_first_stage_that_took_nothing_or_less_are_not_given_and_never_minus_zero():
    cell = model_report._share_cell
    assert cell(-0.0, 5.0) == "0 %" and cell(-1e-9, 5.0) == "-2e-08 %" and cell(-3.0, 5.0) == "-60 %"
    assert cell(-3.0, -3.0) == "-" and cell(1.0, 0.0) == "-"  # a negative input: no "100 %"
    note = model_report._share_note([("electric", -2.0), ("load", 1.0)])
    assert note[-1] == ("The first stage (electric) took -2 J: the shares are not efficiencies (nothing, or less "
                        "than nothing, entered it).")
    assert model_report._share_note([("electric", 2.0), ("load", -0.0)]) == []  # -0 J is no backward flow
    assert "Negative energy at load:" in model_report._share_note([("electric", 2.0), ("load", -18.5)])[-1]


OFFSET = """\
format = "ehspcs-bondgraph/1"
name = "offset_damper"
bonds = ["SF -> j", "j -> m", "j -> d"]
[parameters]
M = 1.0
c = 2.0
f0 = 0.5
[inputs]
U = {}
[elements]
SF = { kind = "Se", input = "U" }
j = { kind = "1" }
m = { kind = "I", value = "M", state = "p" }
d = { kind = "R", effort = "c*f(d) + f0" }
[outputs]
v = "f(j)"
[stages]
supplied = "e(SF)*f(SF)"
"""


def test_an_offset_in_a_law_is_named_as_the_constant_term_it_makes(tmp_path):
    """No constant source, but the damper's offset f0 puts a constant in dp/dt: the energy run has it, the step
    plot not, and both say so."""
    model = tmp_path / "offset.toml"
    model.write_text(OFFSET)
    bode, stages = _sections(model).split("## Energy stages")
    assert "The step plot is the change A, B, C, D give from x = 0, without the constant terms of dp/dt." in bode
    assert "and the constant terms of dp/dt acting" in stages and "without the constant terms of dp/dt:" in stages
