"""A stage power or integrator that divides by zero at rest (where every run starts) is refused when the
model is read and checked, naming the file and the stage or integrator; so is an ambiguous port in a stage."""

from __future__ import annotations

from pathlib import Path

import pytest

from ehspcs_sym.errors import ModelError
from ehspcs_sym.pipeline import compile_model

RLC = (Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text()


def _model(tmp_path, extra: str, parameters: str = "") -> Path:
    text = RLC.replace('state = "charge"', 'state = "q_C"').replace('state = "flux"', 'state = "p_L"')
    text = text.replace("[inputs]", parameters + "[inputs]")
    path = tmp_path / "m.toml"
    path.write_text(text + extra)
    return path


@pytest.mark.parametrize("extra, parameters, problem", [
    ('[stages]\ns = "1/q_C"\n', "", "stage 's' divides by zero: q_C is 0 at the operating point"),
    ('[integrators]\nw = "1/p_L"\n', "", "integrator 'w' divides by zero: p_L is 0 at the operating point"),
    ('[stages]\ns = "e(C1)/Z"\n', "Z = 0.0\n", "stage 's' divides by zero: Z is 0"),
    ('[stages]\nshaft = "e(loop)*f(C1)"\n', "",
     "stage 'shaft': e(loop) is ambiguous: use e()/f() of a one-port, e() of a 0- or f() of a 1-junction"),
    ('[integrators]\nw = "f(loop)"\ny = "e(loop)"\n', "",
     "integrator 'y': e(loop) is ambiguous: use e()/f() of a one-port, e() of a 0- or f() of a 1-junction"),
])
def test_refused_naming_the_file_and_the_stage_or_integrator(tmp_path, extra, parameters, problem):
    path = _model(tmp_path, extra, parameters)
    with pytest.raises(ModelError) as error:
        compile_model(path)
    assert list(error.value.problems) == [f"{path}: {problem}"]


def test_divisions_that_are_not_zero_at_rest_are_accepted(tmp_path):
    """1/(p_L + L) is 1/L at rest; a stage power e*f/C divides by a non-zero parameter."""
    system = compile_model(_model(tmp_path, '[integrators]\nw = "1/(p_L + L)"\n[stages]\ns = "e(C1)*f(C1)/C"\n'))
    assert system.stage_names == ("s",) and [s.name for s in system.states][-1] == "w"
