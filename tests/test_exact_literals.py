"""Decimal literals in a model's values are exact rationals, so merged storages' terms cancel exactly.

A tester's model (found by a new user): a C merged with an I through a TF and a GY,
with the resistor written ``"17.0"``.  With the literal read as a double, the state
equation kept a remainder of about 2**-50 of one term that should cancel; at
C = 1e-19 (where the merged inertia term dominates by 1e17) A flipped sign.  The
oracle is the hand derivation: the I seen through the gyrator is a capacitance L/k**2
in parallel with C, so A = -1 / (17 (C + L / k**2)).
"""

from __future__ import annotations

import pytest

from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise

MERGED = """format = "ehspcs-bondgraph/1"
name = "float_cancel"
bonds = ["Qs -> tf", "tf -> n", "n -> C1", "n -> R2", "n -> gy", "gy -> j3", "j3 -> L3"]
[parameters]
L = 0.5
C = {C}
k = 7.0
[inputs]
Q = {{ unit = "A" }}
[elements]
Qs = {{ kind = "Sf", input = "Q" }}
tf = {{ kind = "TF", value = "1/(3*k)" }}
n  = {{ kind = "0" }}
C1 = {{ kind = "C", value = "{capacitance}", state = "q" }}
R2 = {{ kind = "R", value = "{resistance}" }}
gy = {{ kind = "GY", value = "k" }}
j3 = {{ kind = "1" }}
L3 = {{ kind = "I", value = "L", state = "p3" }}
[outputs]
y = "e(n)"
"""


def _a(C: float, resistance: str = "17.0", capacitance: str = "C") -> float:
    system = compile_graph(parse_model(MERGED.format(C=C, resistance=resistance, capacitance=capacitance), "m.toml"))
    numeric = linearise(system).numeric(system.graph.parameter_values)
    assert numeric.A.shape == (1, 1)
    return float(numeric.A[0, 0])


@pytest.mark.parametrize("C", [1e-3, 1e-15, 1e-19, 7e-14])
def test_a_decimal_resistance_cancels_exactly(C):
    assert _a(C) == pytest.approx(-1 / (17 * (C + 0.5 / 49)), rel=1e-14)


@pytest.mark.parametrize("capacitance, scale", [("C*1e-3", 1e-3), ("C/1000", 1e-3), ("0.25*C", 0.25)])
def test_a_decimal_factor_in_a_storage_cancels_exactly(capacitance, scale):
    C = 1e-16
    assert _a(C, resistance="17", capacitance=capacitance) == pytest.approx(-1 / (17 * (scale * C + 0.5 / 49)), rel=1e-14)


def test_a_decimal_literal_is_the_rational_it_writes():
    """``17.0`` and ``17`` derive the same symbolic matrices; ``0.1`` is 1/10, not the double nearest it."""
    def matrices(resistance):
        system = compile_graph(parse_model(MERGED.format(C=1e-3, resistance=resistance, capacitance="C"), "m.toml"))
        return linearise(system).A
    assert matrices("17.0") == matrices("17")
    assert matrices("0.1") == matrices("1/10")
