"""The energy balance on the Radau path: every power by the step's own quadrature, losses by component."""

from __future__ import annotations

import pytest

from ehspcs_sym.analysis.energy import analyse
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import SimulateOptions, simulate
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.statespace import linearise


def test_rig_step_balance_closes_on_the_radau_path():
    """E_in - E_out - E_R - dH, each computed on its own (sources, every R, the stored energy of every C and I,
    the stops' and pole piece's springs included), vanishes to 1e-6 of the input; every nonlinear part is listed."""
    system = compile_model("ehspcs_rig")
    trajectory = simulate(system, scenario("step").with_options(t_end=0.2), SimulateOptions())
    report = analyse(system, trajectory, linearise(system).numeric(system.graph.parameter_values))
    assert report.integration == "radau"
    assert abs(report.balance_residual) < 1e-6
    assert {"relief_12", "relief_21", "check_1", "check_2", "seal", "stops", "pole", "motor", "pump"} <= set(report.losses)
    assert all(loss >= -1e-9 * report.energy_in_J for loss in report.losses.values())  # every part only dissipates
    shares = [s.efficiency for s in report.stages]
    assert shares[0] == pytest.approx(1.0) and all(a > b for a, b in zip(shares, shares[1:]))
