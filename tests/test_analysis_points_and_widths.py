"""A tester's items on analyse, sensitivity and draw: the operating point echoed and a non-equilibrium named
(M1, M2), an efficiency of a run with no energy (M4), ``--set`` in SI (M6), draw's scenario load (M10).

Oracles: the state rates by hand (tests/data/tester_t2s/pump_turbulent_leak_spring.toml, a tester's m4: dxs/dt = pM/M
= 3/150 kg = 0.02 m/s at pM = 3), an equilibrium of it found by the tester with fsolve (residual 1e-11), and the
pump cylinder's hold by hand (tests/test_capability_integrators.py: 6180.37 N at 380 V), which 70 kN exceeds.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from tests.test_capability_integrators import _pump_hold

MODELS = Path(__file__).parent / "data" / "tester_t2s"
NONLINEAR = str(MODELS / "pump_turbulent_leak_spring.toml")
STAGES = str(MODELS / "pump_cylinder_stages.toml")
MOVING = ["--at", "xs=0.01", "--at", "q1=2e-7", "--at", "lam=0.02", "--at", "h=1", "--at", "pM=3", "--at", "U=100"]
EQUILIBRIUM = ["--at", "lam=0.1534753497547337", "--at", "h=0.32846379110713064", "--at", "q1=6.426688330072855e-07",
               "--at", "xs=0.0179144888020978", "--at", "U=100"]


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_analyse_names_a_point_that_is_not_an_equilibrium_and_echoes_it(capsys):
    code, out, err = _run(capsys, "analyse", NONLINEAR, *MOVING, "--json")
    assert code == 0
    assert json.loads(out)["operating_point"] == {"lam": 0.02, "h": 1.0, "q1": 2e-7, "pM": 3.0, "xs": 0.01, "U": 100.0,
                                                  "F": 0.0}
    (line,) = [w for w in err.splitlines() if "not an equilibrium" in w]
    assert f"dxs/dt = {3 / 150:.4g}" in line and "DC gain" in line
    code, out, err = _run(capsys, "analyse", NONLINEAR, *MOVING)
    assert "linearised at lam=0.02, h=1, q1=2e-07, pM=3, xs=0.01, U=100" in out and "not an equilibrium" in err


def test_analyse_at_an_equilibrium_warns_of_nothing(capsys):
    code, out, err = _run(capsys, "analyse", NONLINEAR, *EQUILIBRIUM)
    assert code == 0 and "not an equilibrium" not in err


def test_sensitivity_says_the_point_is_held_fixed(capsys):
    code, out, err = _run(capsys, "sensitivity", NONLINEAR, "--wrt", "k", *MOVING)
    assert code == 0
    assert "held fixed" in out and "not an equilibrium" in err
    code, out, err = _run(capsys, "sensitivity", NONLINEAR, "--wrt", "k", *EQUILIBRIUM, "--json")
    assert json.loads(out)["operating_point"]["xs"] == 0.0179144888020978 and "not an equilibrium" not in err
    with pytest.raises(SystemExit):
        main(["sensitivity", "--help"])
    assert "held fixed" in capsys.readouterr().out


@pytest.mark.parametrize("command", ["analyse", "sensitivity", "capability"])
def test_set_is_said_to_take_si_values(capsys, command):
    with pytest.raises(SystemExit):
        main([command, "--help"])
    assert "in SI units" in " ".join(capsys.readouterr().out.split())


def test_an_efficiency_of_a_run_without_energy_is_a_dash_with_its_reason(capsys):
    """The step comes at 0.75 s: a run to 0.5 s moves nothing, every stage energy is 0 and 0/0 printed nan."""
    code, out, _ = _run(capsys, "sensitivity", STAGES, "--scenario", "step", "--wrt", "R_l", "--of", "energy",
                        "--t-end", "0.5")
    assert code == 0 and "nan" not in out
    assert "| electric | 0 | - |" in out and "energy is 0 over the run" in out


def test_draw_names_its_scenario_load_and_warns_beyond_the_hold(capsys, tmp_path):
    svg = tmp_path / "hold.svg"
    code, _, err = _run(capsys, "draw", STAGES, "--scenario", "hold", "--out", str(svg))
    assert 70e3 > _pump_hold() and code == 0
    assert "cannot hold 70 kN" in err
    assert "<title>pumpcyls: bond graph (mean |power| of the hold scenario, load F = 70000 N)</title>" in svg.read_text()
    code, _, err = _run(capsys, "draw", STAGES, "--scenario", "hold", "--load", "5000", "--out", str(svg))
    assert 5000 < _pump_hold() and code == 0 and "cannot hold" not in err
    assert "load F = 5000 N)</title>" in svg.read_text()
    assert main(["draw", STAGES, "--load", "5000"]) == 2  # a load without a scenario draws nothing with it
