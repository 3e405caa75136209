"""An element given both a ``value`` and a law (``effort``/``flow``) is refused in one line naming it: before, the law
won and the value was silently ignored."""

from __future__ import annotations

import pytest

from ehspcs_sym.errors import ModelError
from ehspcs_sym.pipeline import compile_model

MODEL = '''format = "ehspcs-bondgraph/1"
name = "both"
bonds = ["E -> loop", "loop -> R1", "loop -> C1", "loop -> L1"]
[parameters]
R = 10.0
C = 1e-3
L = 0.5
[inputs]
E = {{ unit = "V" }}
[elements]
E = {{ kind = "Se", input = "E" }}
loop = {{ kind = "1" }}
R1 = {{ kind = "R", {R1} }}
C1 = {{ kind = "C", state = "q", {C1} }}
L1 = {{ kind = "I", state = "p", {L1} }}
[outputs]
u = "e(C1)"
'''
LINEAR = {"R1": 'value = "R"', "C1": 'value = "C"', "L1": 'value = "L"'}


@pytest.mark.parametrize("element, spec, key", [
    ("C1", 'value = "C", effort = "2*q/C"', "effort"),
    ("R1", 'value = "R", effort = "R*f(R1)"', "effort"),
    ("R1", 'value = "R", flow = "e(R1)/R"', "flow"),
    ("L1", 'value = "L", flow = "p/L"', "flow"),
])
def test_value_and_law_together_are_refused_naming_the_element(tmp_path, element, spec, key):
    path = tmp_path / "both.toml"
    path.write_text(MODEL.format(**{**LINEAR, element: spec}))
    with pytest.raises(ModelError) as error:
        compile_model(path)
    assert list(error.value.problems) == [
        f"{path}: element {element!r}: 'value' and {key!r} both give its law ({key!r} would silently win): "
        f"keep {key!r} and remove 'value', or keep 'value' alone for the linear law"]


def test_the_law_alone_is_what_runs(tmp_path):
    """effort = "2*q/C" alone is the law that runs: dp/dt = E - 2 q/C - R p/L, so A[p, q] = -2/C."""
    from ehspcs_sym.statespace import linearise

    path = tmp_path / "law.toml"
    path.write_text(MODEL.format(**{**LINEAR, "C1": 'effort = "2*q/C"'}))
    numeric = linearise(compile_model(path)).numeric({"R": 10.0, "C": 1e-3, "L": 0.5})
    q, p = numeric.states.index("q"), numeric.states.index("p")
    assert numeric.A[p, q] == pytest.approx(-2 / 1e-3, rel=1e-15)
