"""The seated valves' rounding evaluates in doubles to a few ulps at every pressure: no terms that cancel.

``tight_ramp(z) = (z + S)/2 - w^2/(4 S) - w^4/(16 S^3)``, ``S = sqrt(z^2 + w^2)``, sums terms of about ``|z|``
to ``w^6/(32 |z|^5)`` below the seat, so in doubles it was off by about ``|z| eps``: 333 times its value at
``z = -1000 w``.  On relief_stop_drive (setting 10 MPa, band 0.2 MPa, K_open 3.3e-10 m^3/(s Pa)) the closed relief's
flow at the chamber at rest rounded to ~1e-19 m^3/s, more than Newton can correct a chamber of V ~ 1e-20 m^3 by,
and the closed loop at h = 1e-3 was refused at t = 0.084 s.  The same function is now
``P^2 (P^2/(4 S^2) + 2 w^2)/(64 S^5)``, ``P = (z + S)^2 + w^2``: positive terms only (below the seat ``z + S`` is all
rounding, but squared beside ``w^2`` it is ``eps w^2`` at most).  The references are in 50 digits, below the seat in
the cancellation-free ``w^6 (3 S - z)/(16 S^3 (S - z)^3)`` (the same function there: checked at 400 digits).
"""

from __future__ import annotations

from pathlib import Path

import mpmath
import numpy as np
import pytest
import sympy

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.components import smooth
from ehspcs_sym.pipeline import compile_model

EPS = float(np.finfo(float).eps)
DRIVE = Path(__file__).parent / "data" / "models" / "relief_stop_drive.toml"


def _reference(z, w) -> mpmath.mpf:
    """The documented function in 50 digits: ``(z + S)/2 - w^2/(4 S) - w^4/(16 S^3)`` above the seat, its
    cancellation-free ``w^6 (3 S - z)/(16 S^3 (S - z)^3)`` below it."""
    mpmath.mp.dps = 50
    z, w = mpmath.mpf(z), mpmath.mpf(w)
    root = mpmath.sqrt(z**2 + w**2)
    if z < 0:
        return w**6 * (3 * root - z) / (16 * root**3 * (root - z) ** 3)
    return (z + root) / 2 - w**2 / (4 * root) - w**4 / (16 * root**3)


def test_the_references_two_forms_are_one_function():
    """Below the seat the two forms of the value and of the slope agree to 340 of 400 digits (the documented forms
    lose up to 54 to their cancellation at z = -1e9 w)."""
    mpmath.mp.dps = 400
    for z in (-3.7, -1e3, -1e9):
        root = mpmath.sqrt(mpmath.mpf(z) ** 2 + 1)
        documented = (z + root) / 2 - 1 / (4 * root) - 1 / (16 * root**3)
        assert abs(documented / ((3 * root - z) / (16 * root**3 * (root - z) ** 3)) - 1) < mpmath.mpf(10) ** -340
        s, x = z / root, 1 / (2 * root * (root - z))
        slope = mpmath.mpf(1) / 2 + (15 * s - 10 * s**3 + 3 * s**5) / 16
        assert abs(slope / (x**3 * (6 * x**2 - 15 * x + 10)) - 1) < mpmath.mpf(10) ** -340


def _reference_slope(z, w) -> mpmath.mpf:
    """``1/2 + (15 s - 10 s^3 + 3 s^5)/16``, ``s = z/S``, in 50 digits; below the seat the same quintic in
    ``x = (1 + s)/2 = w^2/(2 S (S - z))``, ``x^3 (6 x^2 - 15 x + 10)``, which does not cancel there."""
    mpmath.mp.dps = 50
    z, w = mpmath.mpf(z), mpmath.mpf(w)
    root = mpmath.sqrt(z**2 + w**2)
    if z < 0:
        x = w**2 / (2 * root * (root - z))
        return x**3 * (6 * x**2 - 15 * x + 10)
    s = z / root
    return mpmath.mpf(1) / 2 + (15 * s - 10 * s**3 + 3 * s**5) / 16


RATIOS = sorted({*(-np.logspace(-3, 12, 151)), *np.logspace(-3, 12, 151), 0.0})
"""``z/w`` from -1e12 to 1e12, both sides of the seat and at it."""


def test_tight_ramp_in_doubles_is_its_value_to_a_few_ulps():
    """The sympy form, evaluated in doubles, within 16 ulps of the 50-digit value from z = -1e12 w to 1e12 w (6.9 at
    most measured); the old form was 333 times its value off at z = -1000 w, and negative there."""
    z, w = sympy.symbols("z w", real=True)
    evaluate = sympy.lambdify((z, w), smooth.tight_ramp(z, w), "math")
    width = 2e5
    for ratio in RATIOS:
        reference = _reference(ratio * width, width)
        assert abs(evaluate(ratio * width, width) - reference) <= 16 * EPS * reference, ratio


def test_tight_ramp_is_the_documented_function_with_its_slope_at_every_z():
    """Value and sympy's derivative (what the Jacobians and the linearisation are printed from) equal the documented
    function and its quintic-smoothstep slope in 30 digits, at z = 0 too; the text form is the sympy form."""
    from ehspcs_sym.model.expressions import Scope, parse_expression

    z, w = sympy.symbols("z w", real=True)
    law = smooth.tight_ramp(z, w)
    slope = sympy.diff(law, z)
    width = sympy.Float(3, 30)
    for ratio in (-1e12, -1000, -40, -3, -1, -0.25, 0, 0.25, 1, 3, 40, 1000, 1e12):
        at = {z: sympy.Float(ratio, 30) * width, w: width}
        assert float(law.xreplace(at).evalf(30)) == pytest.approx(float(_reference(ratio * 3, 3)), rel=1e-25, abs=0)
        assert float(slope.xreplace(at).evalf(30)) == pytest.approx(float(_reference_slope(ratio * 3, 3)), rel=1e-25, abs=0)
    text = parse_expression(smooth.tight_ramp_text("z", "w"), Scope({"z": z, "w": w}))
    assert sympy.simplify(text - law) == 0


@pytest.fixture(scope="module")
def drive():
    system = compile_model(DRIVE)
    return system, build_library(system)


def test_the_drives_relief_law_in_the_generated_c_is_its_value_to_a_few_ulps(drive):
    """relief_stop_drive's relief flow as the generated C computes it (``bond_flow`` at chamber volumes giving dp from
    -1e8 to 1e8 Pa across the valve) against the 50-digit law at the C's own dp: within 1e-14 of its value (the
    closed valve's leakage and seat, the open valve's override).  The old form was 5.2e-11 off at the chamber at rest
    (dp = -p_T: 1.03e-19 m^3/s of 2e-9; now 2.8e-25) and 1e-12 at dp = -1e8 Pa."""
    system, library = drive
    values = system.graph.parameter_values
    bond = next(b.index for b in system.graph.bonds if b.head == "rv_valve")
    k, w, p_set, leak = (mpmath.mpf(values[n]) for n in ("Ko", "bnd", "ps", "rv_G_leak"))
    names = [s.name for s in system.states]
    for dp in sorted({*np.linspace(-1e8, 1e8, 41), *(-np.logspace(0, 8, 17)), *np.logspace(0, 8, 17), -values["p_T"]}):
        x = np.zeros(len(names))
        x[names.index("V")] = values["Cap"] * (dp + values["p_T"])
        u = np.zeros(2)
        effort = library.bond_effort(x, u)[bond]  # the C's own dp
        flow = library.bond_flow(x, u)[bond]
        reference = leak * effort + k * (_reference(effort - p_set, w) - _reference(-p_set, w))
        assert abs(flow - reference) <= 1e-14 * abs(reference), dp
