"""DC-gain derivatives: never a number where the derivative does not exist or doubles cannot resolve it.

Oracles: the exact DC gain of the paper model at k_ep = 1e-20, 1e-14 and 1e-12
(sympy rationals, the position integrator left out: it does not feed back) is the
same number to every digit, so d(U -> v)/d k_ep is 0 from the right, while the
group-inverse formula gave -45351 (k_ep moves the oil-volume zero eigenvalue off
0); and the 60- and 90-digit derivatives (``PreciseMatrices.gain_derivative``)
for the doubles formula that models beyond the precise path's size get.
"""

from __future__ import annotations

import pytest
import sympy

from ehspcs_sym.analysis.linear import BalancedSystem, dc_gain
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.precise_gains import RankChange, UndecidedGain
from ehspcs_sym.analysis.sensitivity import (
    _balanced_derivative, gain_derivative, matrix_derivative, sensitivities, symbolic_derivative,
)
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from tests.test_textbook import DC_MOTOR

MASS_SPRING = """
format = "ehspcs-bondgraph/1"
name = "mass_spring"
bonds = ["Fs -> j", "j -> m1", "j -> b1", "j -> k1"]
[parameters]
m = 2.0
b = 3.0
k = 1e6
[inputs]
F = { unit = "N" }
[elements]
Fs = { kind = "Se", input = "F" }
j = { kind = "1" }
m1 = { kind = "I", value = "m", state = "p" }
b1 = { kind = "R", value = "b" }
k1 = { kind = "C", value = "1/k", state = "q" }
[outputs]
spring = "e(k1)"
stretch = "q"
damper = "e(b1)"
"""


def _exact_gain_u_to_v(k_ep: sympy.Rational) -> sympy.Rational:
    point = linearise_at(None)
    space = point.space
    values = {make_symbol(n): sympy.Rational(repr(v)) for n, v in point.parameters.items()}
    values[make_symbol("k_ep")] = k_ep
    keep = [i for i, name in enumerate(space.states) if str(name) != "x"]
    A = space.A.xreplace(values).extract(keep, keep)
    b = space.B.xreplace(values).extract(keep, [0])
    c = space.C.xreplace(values).extract([0], keep)
    return space.D.xreplace(values)[0, 0] - (c * A.LUsolve(b))[0, 0]


def test_the_paper_models_gain_does_not_move_with_the_leakage():
    """The oracle itself: the exact U -> v gain at three small leakages is one number."""
    gains = {_exact_gain_u_to_v(sympy.Rational(1, 10**e)) for e in (20, 14, 12)}
    assert len(gains) == 1


def test_a_parameter_that_moves_a_zero_eigenvalue_has_no_gain_derivative():
    result = sensitivities(None, ["k_ep"], of=("dc_gain",))
    for row in result.dc_gain:
        if row.dc_gain is not None:
            assert row.derivatives["k_ep"] is None and "moves a zero eigenvalue" in row.note, row


def _pairs(system, parameters):
    point = linearise_at(system)
    balanced = BalancedSystem.of(point.numeric)
    for p in parameters:
        derivative = _balanced_derivative(balanced, matrix_derivative(point.space, p, point.parameters))
        for j in range(len(point.numeric.inputs)):
            for k in range(len(point.numeric.outputs)):
                if dc_gain(balanced, j, k, point.exact) is not None:
                    yield point, balanced, derivative, p, j, k


@pytest.mark.parametrize("text", [DC_MOTOR, MASS_SPRING])
def test_the_doubles_derivative_is_the_precise_one_or_none(text):
    system = compile_graph(parse_model(text, "model.toml"))
    given = 0
    for point, balanced, derivative, p, j, k in _pairs(system, system.parameters):
        precise = point.precise.gain_derivative(symbolic_derivative(point.space, p), p, j, k)
        try:
            doubles = gain_derivative(balanced, derivative, j, k)
        except UndecidedGain:
            continue
        given += 1
        assert doubles == pytest.approx(float(precise), rel=1e-9), (p, j, k)
    assert given > 0


def test_the_doubles_derivative_of_a_singular_a_is_never_given():
    """The paper model (singular A: the position integrator and the oil volume): d(U -> v)/d C_c1 is exactly 0
    at 60 and 90 digits; the doubles formula gave -12.2."""
    for point, balanced, derivative, p, j, k in _pairs(None, ["C_c1", "R_w", "k_ep"]):
        with pytest.raises(UndecidedGain) as refused:
            gain_derivative(balanced, derivative, j, k)
        assert (p == "k_ep") == isinstance(refused.value, RankChange)


def test_a_parameter_that_enters_no_term_gives_0_in_doubles():
    """The mass enters no DC gain of the mass-spring (every term of its derivative is structurally 0): 0, given;
    the oracle is the 60- and 90-digit derivative, exactly 0."""
    system = compile_graph(parse_model(MASS_SPRING, "model.toml"))
    rows = [(point, balanced, derivative, j, k) for point, balanced, derivative, p, j, k in _pairs(system, ["m"])]
    assert rows
    for point, balanced, derivative, j, k in rows:
        assert point.precise.gain_derivative(symbolic_derivative(point.space, "m"), "m", j, k) == 0
        assert gain_derivative(balanced, derivative, j, k) == 0.0
