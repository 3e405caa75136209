"""The measured numbers of docs/energy.md are those its commands print now.

They went stale as the models and integrators changed: the rig's step read 14764 J closing to 6.9e-14 (now
14769.5 J, -1.26e-14), its open-loop report step 18.6232 J over 442 s (now 18.6242 J over 441.9 s).  Each test
runs a command the page names and looks for the page's sentence written from the printed numbers."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main

DOC = Path(__file__).resolve().parents[1] / "docs" / "energy.md"


def _doc() -> str:
    return re.sub(r"\s+", " ", DOC.read_text(encoding="utf-8"))


def _energy_json(capsys, *argv: str) -> dict:
    assert main(["energy", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_the_screw_lifts_balance_line(tmp_path, capsys):
    from tests.test_energy_sources import LIFT

    model = tmp_path / "msw.toml"
    model.write_text(LIFT)
    assert main(["energy", str(model)]) == 0
    line = next(row for row in capsys.readouterr().out.splitlines() if row.startswith("Balance: "))
    assert line in _doc()


def test_the_paper_models_residuals(capsys):
    doc = _doc()
    step = _energy_json(capsys, "--t-end", "2")["balance_residual"]
    holds = [_energy_json(capsys, "--scenario", "hold", "--load", load)["balance_residual"] for load in ("70000", "140000", "210000")]
    assert (f"the residual (`balance_residual` of `--json`) is {step:.1e} on the step (`ehspcs-gen energy`) and {holds[0]:.1e}, {holds[1]:.1e}, "
            f"{holds[2]:.1e} on the holds at 70, 140 and 210 kN") in doc


def test_the_rigs_closed_loop_residuals(capsys):
    step = _energy_json(capsys, "ehspcs_rig")
    short = _energy_json(capsys, "ehspcs_rig", "--scenario", "hold", "--load", "70000", "--t-end", "0.3")
    whole = _energy_json(capsys, "ehspcs_rig", "--scenario", "hold", "--load", "70000")
    said = (f"the step closes to within 1e-13 of the input ({step['energy_in_J']:.6g} J); the hold at "
            f"70 kN to within 1e-11 ({short['energy_in_J']:.5g} J over 0.3 s), its impact on the "
            f"retracted end stop included (the stops dissipate {short['losses']['stops']:.5g} J of it); over the whole "
            f"2 s hold, to within 1e-11 of {whole['energy_in_J']:.6g} J.")
    assert " ".join(said.split()) in " ".join(_doc().split())
    # the residuals are rounding: the page states their bounds, which the runs must meet
    assert abs(step["balance_residual"]) < 1e-13
    assert abs(short["balance_residual"]) < 1e-11 and abs(whole["balance_residual"]) < 1e-11


def test_the_rigs_open_loop_report_step():
    from ehspcs_sym.analysis.operating_point import linearise_at
    from ehspcs_sym.graph import make_symbol
    from ehspcs_sym.lambdified import lambdified
    from ehspcs_sym.report.model_report import model_report_sections
    from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
    from ehspcs_sym.simulate.signals import parse_signal
    from tests.test_model_report_radau import _printed, _step_seconds

    point = linearise_at("ehspcs_rig")
    t_end, printed = _printed(model_report_sections(point).markdown, "U")
    system, seconds = point.system, _step_seconds(point)
    run = simulate_open_loop(system, {"U": parse_signal("step(0, 1)")}, point.parameters, OpenLoopOptions(seconds, seconds / 4000))
    values = {make_symbol(n): v for n, v in point.parameters.items()}
    arguments = [*system.state_symbols, *system.input_symbols]
    trapezoid = {name: float(np.trapezoid(np.broadcast_to(lambdified(arguments, power.xreplace(values), "numpy")(
        *run.states.T, *run.inputs.T), run.t.shape), run.t)) for name, power in zip(system.stage_names, system.stage_powers)}
    assert t_end == pytest.approx(seconds, rel=1e-3)
    said = (f"on the rig's {seconds:.4g} s step in 4000 samples (`ehspcs-gen report ehspcs_rig`) the electric input is "
            f"{printed['electric_input']} J and the pump stage {printed['pump_output']} J, as at 400,000 samples to 8 "
            f"digits (the pump's to 4e-9 J), where the samples' trapezoid gave {trapezoid['electric_input']:.6g} J and "
            f"+{trapezoid['pump_output']:.6g} J")
    assert said in _doc()
