"""The check valve passes only its leakage backwards (a closed seat), and the rig's balance still closes.

The relief valve's rounding ``ramp(z) = (z + sqrt(z^2 + w^2))/2`` left the rig's
checks a constant reverse flow ``K w^2/(4 p_crack)`` = 3.0e-6 m^3/s at every reverse
pressure, 0.96 MPa (rest) to 31.5 MPa: with the other check a bypass across the piston,
and check_1 dissipated 3.66 J in the report's step, more than the cylinder delivered
(2.27 J).  The check now rounds with ``tight_ramp`` (tail ``w^6/(32 |z|^5)``).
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


def _reference_flow(dp: float, values: dict[str, float]) -> mpmath.mpf:
    """The documented law, evaluated on its own: ``G dp + K`` times the integral from 0 to ``dp`` of the slope
    ``1/2 + (15 s - 10 s^3 + 3 s^5)/16``, ``s = z/sqrt(z^2 + w^2)``, ``z = dp' - p_crack`` (quadrature, 40 digits)."""
    mpmath.mp.dps = 40
    g, k, p_crack, w = (mpmath.mpf(values[n]) for n in ("check_1_G_leak", "K_check", "p_crack", "band_check"))

    def slope(x):
        s = (x - p_crack) / mpmath.sqrt((x - p_crack) ** 2 + w**2)
        return mpmath.mpf(1) / 2 + (15 * s - 10 * s**3 + 3 * s**5) / 16

    low, high = sorted((mpmath.mpf(0), mpmath.mpf(dp)))
    breaks = [low, *(p_crack + c * w for c in (-20, -5, 0, 5, 20) if low < p_crack + c * w < high), high]
    integral = mpmath.quad(slope, breaks) * (1 if dp >= 0 else -1)
    return g * dp + k * integral


@pytest.fixture(scope="module")
def rig():
    return compile_model("ehspcs_rig")


def _law(rig):
    element = next(e for e in rig.graph.elements if e.name == "check_1_valve")
    values = {make_symbol(n): sympy.Float(v, 30) for n, v in rig.graph.parameter_values.items()}
    return element.law.expression.xreplace(values), effort_symbol("check_1_valve")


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
