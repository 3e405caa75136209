"""An R law ``out = c*own`` may take either causality: its inverse is found with or without the probe that
skips the cancellation of a law that surely is not ``c*own`` (``ehspcs_sym.model.format._linear_inverse``)."""

import pytest
import sympy

from ehspcs_sym.budget import bounded_cancel
from ehspcs_sym.graph import ElementKind, LawOutput, effort_symbol, flow_symbol
from ehspcs_sym.model.format import _linear_inverse, _varies_with

f, e = flow_symbol("r"), effort_symbol("r")
b, c, w, p0 = sympy.symbols("b c w p0", positive=True)

LAWS = [
    b * f,
    (b + c) * f,
    b * (f**2 + f) / (f + 1),  # linear once cancelled: sympy does not cancel it on its own
    b * f * (1 + c / b) - c * f,  # b*f, written the long way
    f * (sympy.tanh(c) + b),  # a constant function of a parameter
    b * f + c,
    b * f**3,
    c * sympy.tanh(f / w),
    b * f / sympy.sqrt(f**2 + w**2),
    b * f * sympy.exp(-(f / w) ** 2),
    b * (f - p0) ** 2 * f,
    sympy.Abs(f) * b,
    b * f * (sympy.tanh(f) ** 2 + 1 / sympy.cosh(f) ** 2),  # = b*f: the probe cannot tell, the cancellation cannot see it
]


def _by_cancellation_only(expression):
    """The inverse as it was found before the probe: the cancellation alone."""
    coefficient = bounded_cancel(expression / f)
    return None if coefficient.has(f) or coefficient == 0 else e / coefficient


@pytest.mark.parametrize("law", LAWS, ids=str)
def test_the_inverse_is_the_one_of_the_cancellation_alone(law):
    assert _linear_inverse(ElementKind.R, "r", LawOutput.EFFORT, law) == _by_cancellation_only(law)


def test_a_law_linear_once_cancelled_gets_its_inverse():
    assert sympy.simplify(_linear_inverse(ElementKind.R, "r", LawOutput.EFFORT, b * (f**2 + f) / (f + 1)) - e / b) == 0


def test_the_probe_decides_only_what_surely_varies():
    assert _varies_with(c * sympy.tanh(f / w) / f, f)
    assert not _varies_with(b * (f**2 + f) / ((f + 1) * f), f)  # constant in f: left to the cancellation
    assert not _varies_with(b / (f - sympy.Rational(3, 7)), f)  # not a number at a probe point: left to it
