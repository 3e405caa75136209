"""Three messages a tester found misleading: a kilogram-force suggested 'kg' (a mass for a force), an energy that
misses its law by 1.25e-6 was shown as two equal-looking numbers, and capability printed N and m/s for a rotary
drive whose load is a torque in N*m and whose speed is in rad/s."""

from __future__ import annotations

import json

import pytest
import sympy

from ehspcs_sym.analysis.capability import capability, capability_text
from ehspcs_sym.model.format import energy_problem
from ehspcs_sym.units import parse_unit_text
from tests.conftest import compile_text
from tests.test_reversed_supply import GEAR


def test_a_kilogram_force_is_refused_with_its_newtons_not_a_mass():
    with pytest.raises(Exception) as caught:
        parse_unit_text("kgf/cm^2")
    said = str(caught.value)
    assert "give the value in N (1 kgf = 9.80665 N)" in said and "'kg'?" not in said


def test_an_energy_off_its_law_says_how_far():
    """d/dx of (1 + 1e-6) k x^2 / 2 against the law k x: a relative difference of 1e-6 / (1 + 1e-6), by hand."""
    x, k = sympy.symbols("x k", real=True)
    said = energy_problem((1 + sympy.Rational(1, 10**6)) * k * x**2 / 2, k * x, x, {k: 2.0})
    assert "differs from the law" in said and f"relative difference {1e-6 / (1 + 1e-6):.3g}," in said


def test_capability_of_a_rotary_drive_is_in_newton_metres_and_radians_per_second():
    """The gear drive's hold by hand: K_t U / (R_a r1 r2) = 2850 N*m at 380 V."""
    result = capability(compile_text(GEAR.format(supply="SU -> je")), points=3)
    assert result.max_hold_force_N == pytest.approx(0.3 * 380 / (0.8 * 0.25 * 0.2), rel=1e-12)
    text = capability_text(result)
    assert "max_hold_force_N 2850 N*m: held still" in text and "a load F of at most 2850 N*m, the shaft torque (nothing else acts on the shaft)" in text
    assert "| load F [N*m] | speed [rad/s] |" in text
    data = json.loads(json.dumps(result.as_json()))
    assert (data["load_unit"], data["speed_unit"]) == ("N*m", "rad/s")
