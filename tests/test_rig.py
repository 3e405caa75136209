"""The built-in rig model, built-in models by name, and the steady capability against a hand computation."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.cli import main
from ehspcs_sym.model.format import builtin_models, load_model
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import SimulateOptions, simulate
from ehspcs_sym.simulate.scenarios import scenario


def hand_max_hold(values: dict, u_max: float) -> tuple[float, float]:
    """FACTS' still hold from Table 1, written out: (force, current) at the voltage limit.

    Per newton of load: chamber pressure 1/A; cylinder leakage dp/R_c through R_g1 + R_g2, so the pump
    side sees dp + (R_g1 + R_g2) Q_c; pump leakage that over R_p; pump speed the total flow over D_p;
    current D_p dp_pump / K_t; voltage R_w i + K_t omega.  Linear in F.
    """
    dp = 1.0 / values["A"]
    q_c = dp / values["R_c"]
    dp_pump = dp + (values["R_g1"] + values["R_g2"]) * q_c
    omega = (q_c + dp_pump / values["R_p"]) / values["D_p"]
    current = values["D_p"] * dp_pump / values["m"]
    volts_per_newton = values["R_w"] * current + values["m"] * omega
    force = u_max / volts_per_newton
    return force, current * force


def test_capability_max_hold_is_the_steady_balance_of_table_1():
    """1.33 kN, 15.9 A at 380 V (FACTS), and the same balance at 200 V and another R_p."""
    for overrides, u_max in (({}, 380.0), ({"R_p": 1.98e11}, 200.0)):
        system = compile_model(None, overrides)
        result = capability(system, u_max, points=3)
        force, current = hand_max_hold(system.graph.parameter_values, u_max)
        assert result.max_hold_force_N == pytest.approx(force, rel=1e-9)
        assert result.hold.current_A == pytest.approx(current, rel=1e-9)
        assert result.hold.binding == "voltage" and abs(result.hold.speed_m_s) < 1e-12
    assert capability(compile_model(None), 380.0, points=3).max_hold_force_N == pytest.approx(1.33e3, rel=3e-3)
    assert result.envelope[0].speed_m_s > result.envelope[1].speed_m_s > 0  # speed falls with the load


def test_capability_json_and_models_list(capsys):
    assert main(["capability", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {"max_hold_force_N", "envelope", "binding"} <= set(data) and data["binding"] == "voltage"
    assert main(["models"]) == 0
    listed = capsys.readouterr().out
    assert "ehspcs:" in listed and "ehspcs_rig:" in listed
    assert main(["inspect", "no_such_model"]) == 2
    assert "built-in: ehspcs, ehspcs_rig" in capsys.readouterr().err


def test_builtin_models_are_addressed_by_name():
    assert set(builtin_models()) >= {"ehspcs", "ehspcs_rig"}
    rig = load_model("ehspcs_rig")
    assert rig.name == "ehspcs_rig" and rig.source == "ehspcs_rig.toml"
    assert {"x", "v", "p1", "p2", "F_rod"} <= {o.name for o in rig.outputs}
    for parameter in rig.parameters:  # every value beyond Table 1's says it is assumed, and why
        if parameter.name in ("p_relief", "stroke", "p_charge", "k_pole", "k_stop", "F_pre"):
            assert parameter.doc.startswith("ASSUMED") and len(parameter.doc) > 40


def test_rig_hold_of_210_kN_is_bounded_by_the_stop_and_the_checks():
    """210 kN pushes the piston onto the retracted stop (reached within ~20 ms): within stroke/2 + 1 mm,
    chamber pressures between -0.1 MPa and 1.2 p_relief, no divergence (the first 60 ms, impact included)."""
    system = compile_model("ehspcs_rig")
    values = system.graph.parameter_values
    trajectory = simulate(system, scenario("hold").with_options(load=210e3, t_end=0.06), SimulateOptions())
    x = trajectory.output("x")
    assert x.min() >= -values["stroke"] / 2 - 1e-3 and x.max() <= values["stroke"] / 2 + 1e-3
    assert x[-1] < -values["stroke"] / 2 + 1e-4  # on the stop
    for chamber in ("p1", "p2"):
        p = trajectory.output(chamber)
        assert p.min() >= -0.1e6 and p.max() <= 1.2 * values["p_relief"]
    assert np.isfinite(trajectory.states).all()
    said = " | ".join(trajectory.warnings)  # what happened, physically
    assert "piston at the retracted stop after" in said and "relief valve never opened" in said
    assert ("the drive cannot hold 210 kN; at 380 V, 100 A, 1571 rad/s it holds a load F of at most 572 N "
            "(rod force 1.17 kN; speed limit binds)") in said  # the load F, and the rod force (+600 N of pole piece)
    assert "pushes the piston back" not in said  # the linear creep estimate ignores the stop


def test_rig_piston_held_short_of_the_stop_by_the_contact_law_is_on_it():
    """20 kN pushes the piston onto the retracted stop at 28 ms; from 30 ms on the smooth contact law holds it about
    1.3 um short of -stroke/2 (the stop carries 18-19 kN there), so it is on the stop 91% of the run, not the 1% of the
    samples beyond -stroke/2; the depth is the impact's 0.092 mm on that side (the old text took |x| over both sides)."""
    system = compile_model("ehspcs_rig")
    values = system.graph.parameter_values
    trajectory = simulate(system, scenario("hold").with_options(load=20e3, t_end=0.3), SimulateOptions())
    x, half, w = trajectory.output("x"), values["stroke"] / 2, values["w_contact"]
    assert -half < x[-1] < -half + w and np.mean(x <= -half) < 0.02  # held inside the law's width, short of the stop
    said = [note for note in trajectory.warnings if "stop after" in note]
    assert len(said) == 1 and said[0].startswith("piston at the retracted stop after 28.2 ms (on it 91% of the run, ")
    assert "deepest 0.0919 mm in" in said[0] and "within the contact law's 0.01 mm of the stop" in said[0]


def test_stop_contacts_follow_one_rule():
    """First contact, share and depth all by z > -w; short of the stop is said as such; a sharp stop (w = 0) is z >= 0."""
    from ehspcs_sym.simulate.events import stop_contacts

    t = np.arange(10) * 0.01
    x = np.array([0, -0.3, -0.49, -0.4999, -0.49995, -0.49998, -0.49998, -0.4, 0.2, 0.1])
    said = stop_contacts(t, x, 0.5, 1e-4)
    assert said == ["piston at the retracted stop after 30 ms (on it 40% of the run, at most 0.02 mm short of it; "
                    "on it: within the contact law's 0.1 mm of the stop)"]
    assert stop_contacts(t, -x, 0.5, 1e-4) == [said[0].replace("retracted", "extended")]
    assert stop_contacts(t, x, 0.5, 0.0) == []  # a sharp stop: only beyond it
    x[4] = -0.5003
    assert stop_contacts(t, x, 0.5, 0.0) == ["piston at the retracted stop after 40 ms (on it 10% of the run, deepest 0.3 mm in)"]


def test_capability_holds_within_the_speed_limit():
    """At the rig's 1571 rad/s the pump turns too slowly to feed the leakage of the 380 V hold (1781 rad/s): the speed
    limit binds, and the hold is the balance at omega = omega_max, v = 0."""
    rig = compile_model("ehspcs_rig")
    result = capability(rig)
    assert result.hold.binding == "speed" and result.hold.omega_rad_s == pytest.approx(1571.0, rel=1e-9)
    assert result.max_hold_force_N < result.max_hold_force_at_voltage_limit_N
    unlimited = capability(compile_model("ehspcs_rig", {"omega_max": 1e4}))
    assert unlimited.hold.binding == "voltage" and unlimited.max_hold_force_N == pytest.approx(result.max_hold_force_at_voltage_limit_N)
