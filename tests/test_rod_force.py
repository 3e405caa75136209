"""capability's ``rod_force_N`` and ``max_hold_force_N`` are the force the rod delivers, not the load input F.

With a weight on the rod the two differ by ``M g``: the tester's screw drive holding 50 N reported
238711 N forward and 238811 N reverse as "the largest rod force held still", against 238761 N both ways by hand
(``K_t U / (R_a lead)``, held still: no back-EMF, no damper force).  The oracles: that closed form, Table 1's
hand balance of the paper model (pressure W/A, the cylinder's leakage through R_c and both lines, the pump's
leakage, torque D_p dp, current torque/m, voltage R_w i + m omega) and the weight ``M g`` on the rod.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.analysis.capability import capability, capability_text
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import SimulateOptions, simulate
from ehspcs_sym.simulate.scenarios import scenario
from tests.conftest import compile_text
from tests.test_no_load_input import SCREW_WEIGHT_NO_F

VERT = Path(__file__).parent / "data" / "affine" / "vert.toml"
G = 9.80665  # the library's gravity component
SCREW_WEIGHT = SCREW_WEIGHT_NO_F.format(extra_bonds=', "jx -> SF"', extra_parameters="",
                                        extra_elements='\nSF = { kind = "Se", input = "F" }').replace(
    'U = { unit = "V" }', 'U = { unit = "V" }\nF = { unit = "N" }')


def _paper_voltage(force: float) -> float:
    """Table 1's still hold of a rod force: the voltage that holds it (linear in the force)."""
    R_w, m, D_p, R_p, R_c, A, R_g = 1.5, 0.2, 3e-6, 1.98e8, 5e11, 1.256e-3, 9.17e6
    dp_cylinder = force / A
    q_cylinder = dp_cylinder / R_c
    dp_pump = dp_cylinder + 2 * R_g * q_cylinder
    omega = (dp_pump / R_p + q_cylinder) / D_p
    return R_w * D_p * dp_pump / m + m * omega


def test_the_rod_force_of_a_screw_holding_a_weight_is_the_same_either_way():
    system = compile_text(SCREW_WEIGHT)
    values = system.graph.parameter_values
    screw = values["K_t"] * 380.0 / (values["R_a"] * values["lead"])  # held still: i = U / R_a
    assert screw == pytest.approx(238761.0417, rel=1e-9)
    result = capability(system)
    assert result.max_hold_force_N == pytest.approx(screw, rel=1e-12)
    assert result.max_hold_force_reverse_N == pytest.approx(screw, rel=1e-12)
    assert result.hold.load_N == pytest.approx(screw - values["Fg"], rel=1e-12)  # the loads were right
    assert result.reverse_hold.load_N == pytest.approx(-screw - values["Fg"], rel=1e-12)
    assert result.reverse_hold.rod_force_N == pytest.approx(-screw, rel=1e-12)
    data = json.loads(json.dumps(result.as_json()))
    assert data["hold"]["rod_force_N"] == pytest.approx(screw, rel=1e-12)
    text = capability_text(result)
    # the headline says which force: the rod force held, and the load F it is (the screw's force less the weight)
    assert "max_hold_force_N 238761 N: held still (voltage limit binds" in text
    assert "a rod force of at most 238761 N, which is a load F of at most 238711 N" in text
    assert f"the difference, {values['Fg']:.6g} N, is the other forces on the rod (a preload, a weight)" in text
    assert "a load F of at most 238811 N (F = -238811 N)" in text  # the other way: -screw - Fg
    assert data["max_hold_load_F_N"] == pytest.approx(screw - values["Fg"], rel=1e-12)
    assert data["max_hold_load_F_reverse_N"] == pytest.approx(-screw - values["Fg"], rel=1e-12)


def test_the_paper_model_carrying_a_weight_holds_its_own_rod_force():
    """The built-in model with 100 kg hung on the rod: the rod holds what the plain model holds at 380 V, by
    hand; the load held is that less the weight."""
    result = capability(compile_model(VERT))
    rod = 380.0 / _paper_voltage(1.0)
    assert rod == pytest.approx(1328.19, rel=1e-5)
    assert result.max_hold_force_N == pytest.approx(rod, rel=1e-6)
    assert result.hold.load_N == pytest.approx(rod - 100.0 * G, rel=1e-6)


def test_the_rod_force_panel_shows_the_weight_held():
    """Fig. 8's rod force panel (the same quantity) on the weighted paper model held with no load: M g from the
    first sample (it showed the load input, 0 N)."""
    from ehspcs_sym.report.plots import fig8_signals

    system = compile_model(VERT)
    hold = simulate(system, scenario("hold").with_options(load=0.0, t_end=0.01), SimulateOptions())
    rod = next(values for title, _, values in fig8_signals(system, hold) if title == "(h) rod force")
    assert np.allclose(rod, 100.0 * G, rtol=1e-6)
    assert math.isclose(hold.input("F")[0], 0.0)
