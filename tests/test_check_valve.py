"""The check and relief valves pass only their leakage while closed (a seat), and the rig's balance still closes.

The relief valve's rounding ``ramp(z) = (z + sqrt(z^2 + w^2))/2`` left the rig's
checks a constant reverse flow ``K w^2/(4 p_crack)`` = 3.0e-6 m^3/s at every reverse
pressure, 0.96 MPa (rest) to 31.5 MPa: with the other check a bypass across the piston,
and check_1 dissipated 3.66 J in the report's step, more than the cylinder delivered
(2.27 J).  The check now rounds with ``tight_ramp`` (tail ``w^6/(32 |z|^5)``), and so do
the relief valves, whose ``ramp`` conducted ``K w^2/(4 p_set^2)`` = 1.3e-13 m^3/(s Pa) each while
closed: the rig's cross-port pair 13-21 % of the cylinder's own leakage.
"""

from __future__ import annotations

import mpmath
import numpy as np
import pytest
import sympy

from ehspcs_sym.graph import effort_symbol, make_symbol
from ehspcs_sym.pipeline import compile_model

REVERSE_BOUND = 5e-8
"""m^3/s: the most the rig's check may pass beyond its leakage G_leak dp backwards (the old law: 3.0e-6)."""


def _reference_flow(dp: float, values: dict[str, float], valve: str = "check_1") -> mpmath.mpf:
    """The documented law, evaluated on its own: ``G dp + K`` times the integral from 0 to ``dp`` of the slope
    ``1/2 + (15 s - 10 s^3 + 3 s^5)/16``, ``s = z/sqrt(z^2 + w^2)``, ``z = dp' - p_setting`` (quadrature, 40 digits),
    with the rig's values of the check valve ``check_1`` or the relief valve ``relief_12``."""
    mpmath.mp.dps = 40
    names = ("K_check", "p_crack", "band_check") if valve.startswith("check") else ("K_relief", "p_relief", "band_relief")
    g = mpmath.mpf(values[f"{valve}_G_leak"])
    k, p_set, w = (mpmath.mpf(values[n]) for n in names)

    def slope(x):
        s = (x - p_set) / mpmath.sqrt((x - p_set) ** 2 + w**2)
        return mpmath.mpf(1) / 2 + (15 * s - 10 * s**3 + 3 * s**5) / 16

    low, high = sorted((mpmath.mpf(0), mpmath.mpf(dp)))
    breaks = [low, *(p_set + c * w for c in (-20, -5, 0, 5, 20) if low < p_set + c * w < high), high]
    integral = mpmath.quad(slope, breaks) * (1 if dp >= 0 else -1)
    return g * dp + k * integral


@pytest.fixture(scope="module")
def rig():
    return compile_model("ehspcs_rig")


def _law(rig, valve: str = "check_1"):
    element = next(e for e in rig.graph.elements if e.name == f"{valve}_valve")
    values = {make_symbol(n): sympy.Float(v, 30) for n, v in rig.graph.parameter_values.items()}
    return element.law.expression.xreplace(values), effort_symbol(f"{valve}_valve")


@pytest.mark.parametrize("dp", [-31.5e6, -0.96e6, -0.1e6, 0.0, 0.02e6, 0.03e6, 0.1e6, 0.5e6])
def test_the_rigs_check_law_is_its_documented_law(rig, dp):
    """The law the rig derives (the expression the C is printed from) equals the independent quadrature of its
    slope, at reverse, rest, cracking and open pressures."""
    law, effort = _law(rig)
    value = law.xreplace({effort: sympy.Float(dp, 30)}).evalf(30)
    reference = _reference_flow(dp, rig.graph.parameter_values)
    assert abs(float(value) - float(reference)) <= 1e-12 * max(abs(float(reference)), 1e-12)


def test_backwards_a_closed_check_passes_its_leakage_and_not_a_bypass(rig):
    """At 31.5 MPa reverse and at the rig's 0.96 MPa at rest the check passes G_leak dp and at most
    REVERSE_BOUND beyond it (its rounded seat's K tight_ramp(-p_crack) = 4.1e-8 m^3/s), the derived law as the
    independent evaluation has it; the old law's 3.0e-6 m^3/s is 60 times over."""
    values = rig.graph.parameter_values
    law, effort = _law(rig)
    for dp in (-31.5e6, -0.96e6):
        flow = float(law.xreplace({effort: sympy.Float(dp, 30)}).evalf(30))
        assert flow == pytest.approx(float(_reference_flow(dp, values)), rel=1e-12)
        beyond = flow - values["check_1_G_leak"] * dp
        assert -REVERSE_BOUND < beyond < 0.0, dp
    k, w, p_crack = values["K_check"], values["band_check"], values["p_crack"]
    old = k * (w**2 / 4) / p_crack
    assert old > 50 * REVERSE_BOUND


def test_the_check_law_is_increasing_and_passive_everywhere(rig):
    """Slope >= 0 (no negative incremental resistance) and Q dp >= 0 from -31.5 MPa to +31.5 MPa, in 30 digits,
    at pressures packed around the cracking pressure."""
    law, effort = _law(rig)
    slope = sympy.diff(law, effort)
    crack = rig.graph.parameter_values["p_crack"]
    grid = sorted({*np.linspace(-31.5e6, 31.5e6, 61), *(crack + np.linspace(-0.2e6, 0.2e6, 81)), 0.0})
    for dp in grid:
        at = {effort: sympy.Float(float(dp), 30)}
        assert float(slope.xreplace(at).evalf(30)) >= 0.0, dp
        assert float((law * effort).xreplace(at).evalf(30)) >= 0.0, dp


def test_in_the_rigs_step_the_checks_dissipate_a_small_part_of_what_the_cylinder_delivers(rig):
    """The report's rig step (2 s, +3 mm at 0.75 s against the pole piece): the balance closes to 1e-9 of the
    input, the checks' reverse flow at rest (the C's bond flows at the first sample) is within REVERSE_BOUND of
    their leakage, and together they dissipate under 5 % of the cylinder's output (before: 3.77 J against 2.27 J)."""
    from ehspcs_sym.analysis.energy import analyse
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.simulate.run import SimulateOptions, simulate
    from ehspcs_sym.simulate.scenarios import scenario
    from ehspcs_sym.statespace import linearise

    trajectory = simulate(rig, scenario("step"), SimulateOptions())
    report = analyse(rig, trajectory, linearise(rig).numeric(rig.graph.parameter_values))
    assert abs(report.balance_residual) < 1e-9
    cylinder = next(s.energy_J for s in report.stages if s.name == "cylinder_output")
    assert report.losses["check_1"] + report.losses["check_2"] < 0.05 * cylinder
    library = build_library(rig)
    flows = library.bond_flow(trajectory.states[0], trajectory.inputs[0])
    efforts = library.bond_effort(trajectory.states[0], trajectory.inputs[0])
    leak = rig.graph.parameter_values["check_1_G_leak"]
    for bond in rig.graph.bonds:
        if bond.head in ("check_1_valve", "check_2_valve") and efforts[bond.index] < 0:
            assert abs(flows[bond.index] - leak * efforts[bond.index]) < REVERSE_BOUND


@pytest.mark.parametrize("dp", [-40e6, -20e6, -1e6, 0.0, 1e6, 10e6, 20e6, 31.0e6, 31.5e6, 32.0e6, 34.5e6, 40e6])
def test_the_rigs_relief_law_is_its_documented_law(rig, dp):
    """relief_12's derived law against the seated law integrated on its own, below, at and above the setting."""
    law, effort = _law(rig, "relief_12")
    flow = float(law.xreplace({effort: sympy.Float(dp, 30)}).evalf(30))
    reference = float(_reference_flow(dp, rig.graph.parameter_values, "relief_12"))
    assert flow == pytest.approx(reference, rel=1e-12, abs=1e-30)


def test_a_closed_relief_pair_passes_its_leakage_and_not_a_bypass(rig):
    """The cross-port pair at 1 kPa, 10 MPa and 20 MPa across the piston (both valves closed): what passes from
    the high to the low chamber beyond the leakage ``G_leak dp`` is under 1e-6 of the cylinder's own leakage
    ``dp/R_c``; the old law (``ramp``) passed 13 %, 14 % and 21 % of it."""
    values = rig.graph.parameter_values
    forward, effort_12 = _law(rig, "relief_12")
    backward, effort_21 = _law(rig, "relief_21")
    k, w, p_set = values["K_relief"], values["band_relief"], values["p_relief"]

    def old(z):  # the plain rounding the relief valves had
        return (z + np.sqrt(z**2 + w**2)) / 2

    for dp in (1e3, 10e6, 20e6):  # chamber 1 above chamber 2 by dp: relief_12 sees +dp, relief_21 sees -dp
        through = (float(forward.xreplace({effort_12: sympy.Float(dp, 30)}).evalf(30))
                   - float(backward.xreplace({effort_21: sympy.Float(-dp, 30)}).evalf(30)))
        beyond = through - 2 * values["relief_12_G_leak"] * dp
        cylinder = dp / values["R_c"]
        assert 0.0 <= beyond < 1e-6 * cylinder, dp
        old_pair = k * (old(dp - p_set) - old(-p_set)) - k * (old(-dp - p_set) - old(-p_set))
        assert old_pair > 0.12 * cylinder


def test_the_relief_law_is_increasing_and_passive_and_opens_with_its_override(rig):
    """Slope >= 0 and Q dp >= 0 from -40 MPa to +40 MPa (packed around the setting), in 30 digits; 3 MPa above
    the setting the flow is the override ``K (dp - p_set)`` and the leakage ``G_leak dp``, to the rounding's
``w^6/(32 z^5)`` (``tight_ramp(z) = z + O(w^6/z^5)``: 6.7e-7 relative at ``z = 6 w``)."""
    law, effort = _law(rig, "relief_12")
    values = rig.graph.parameter_values
    slope = sympy.diff(law, effort)
    p_set = values["p_relief"]
    grid = sorted({*np.linspace(-40e6, 40e6, 81), *(p_set + np.linspace(-3e6, 3e6, 61)), 0.0})
    for dp in grid:
        at = {effort: sympy.Float(float(dp), 30)}
        assert float(slope.xreplace(at).evalf(30)) >= 0.0, dp
        assert float((law * effort).xreplace(at).evalf(30)) >= 0.0, dp
    open_flow = float(law.xreplace({effort: sympy.Float(p_set + 3e6, 30)}).evalf(30))
    assert open_flow == pytest.approx(values["K_relief"] * 3e6 + values["relief_12_G_leak"] * (p_set + 3e6), rel=1e-6)
