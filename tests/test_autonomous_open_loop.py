"""A model without inputs (constant sources only) runs its open loop under ``simulate`` with no --input and no
closed-loop option; the closed loop, when asked for, and a stray --input say how to run it (a model with
inputs but no voltage keeps the closed loop's refusal, the one sweep gives too)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ehspcs_sym.cli import main

NO_INPUTS = """
format = "ehspcs-bondgraph/1"
name = "noin"
bonds = ["E -> j", "j -> R1", "j -> C1"]
[parameters]
V0 = { value = 2.0, unit = "V" }
R = { value = 10.0, unit = "ohm" }
C = { value = 0.01, unit = "F" }
[elements]
E = { kind = "Se", value = "V0" }
j = { kind = "1" }
R1 = { kind = "R", value = "R" }
C1 = { kind = "C", value = "C", state = "q" }
[outputs]
vc = "e(C1)"
"""


@pytest.fixture
def model(tmp_path):
    path = tmp_path / "noin.toml"
    path.write_text(NO_INPUTS)
    return path


@pytest.mark.parametrize("integrator, tolerance", [("auto", 1e-12), ("radau", 1e-7)])
def test_the_capacitor_charges_as_the_closed_form(model, tmp_path, capsys, integrator, tolerance):
    """v_C = V0 (1 - exp(-t / (R C))) from rest, V0 = 2 V, R C = 0.1 s: the exact hold of the affine model at
    every sample, the generated Radau step to 1e-7 V; with --set the new values run."""
    target = tmp_path / "run.csv"
    assert main(["simulate", str(model), "--t-end", "0.5", "--integrator", integrator, "--csv", str(target)]) == 0
    out, err = capsys.readouterr()
    plant = "zoh" if integrator == "auto" else "radau"
    assert out.startswith(f"noin: open loop, no inputs; 5001 samples of 0.0001 s, {plant} plant; at t = 0.5 s: vc = 1.98652")
    assert err == ""
    lines = target.read_text().splitlines()
    assert lines[0] == "t,q,vc" and len(lines) == 5002
    t, vc = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])[:, [0, 2]].T
    assert np.abs(vc - 2.0 * (1 - np.exp(-t / 0.1))).max() < tolerance * 2.0
    assert main(["simulate", str(model), "--t-end", "0.5", "--set", "V0=3", "--set", "R=20"]) == 0
    assert f"vc = {3.0 * (1 - math.exp(-0.5 / 0.2)):.6g}" in capsys.readouterr().out


def test_outputs_choose_what_the_open_loop_of_a_model_without_inputs_plots(model, tmp_path, capsys):
    """``--outputs`` chooses the plotted outputs of the open loop a model without inputs runs, as of an
    --input run: another output name gets the list of the valid ones; the closed loop, asked for, refuses it."""
    plot, chosen = tmp_path / "all.png", tmp_path / "vc.png"
    assert main(["simulate", str(model), "--t-end", "0.1", "--plot", str(plot)]) == 0
    assert main(["simulate", str(model), "--t-end", "0.1", "--plot", str(chosen), "--outputs", "vc"]) == 0
    assert capsys.readouterr().err == "" and chosen.read_bytes()[:4] == b"\x89PNG"
    extra = model.with_name("two.toml")
    extra.write_text(NO_INPUTS + 'i = "f(R1)"\n')
    both, one = tmp_path / "both.png", tmp_path / "one.png"
    assert main(["simulate", str(extra), "--t-end", "0.1", "--plot", str(both)]) == 0
    assert main(["simulate", str(extra), "--t-end", "0.1", "--plot", str(one), "--outputs", "vc"]) == 0
    assert both.read_bytes() != one.read_bytes()  # one panel fewer
    capsys.readouterr()
    assert main(["simulate", str(extra), "--t-end", "0.1", "--plot", str(tmp_path / "x.png"), "--outputs", "w"]) == 2
    assert "unknown output 'w' (valid: vc, i)" in capsys.readouterr().err
    assert main(["simulate", str(extra), "--t-end", "0.1", "--outputs", "vc"]) == 2
    assert "--outputs does not apply to a run without --plot" in capsys.readouterr().err
    for closed in (["--load", "5"], ["--scenario", "hold"]):
        assert main(["simulate", str(extra), "--t-end", "0.1", "--plot", str(tmp_path / "y.png"), "--outputs", "vc",
                     *closed]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err and not (tmp_path / "y.png").exists()


def test_the_open_loop_plot_has_no_warnings(model, tmp_path, capsys):
    plot = tmp_path / "run.png"
    assert main(["simulate", str(model), "--t-end", "0.1", "--plot", str(plot)]) == 0
    assert capsys.readouterr().err == "" and plot.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("flags, hint", [
    (["--scenario", "step"], "the model has no inputs: without --scenario simulate runs its open loop"),
    (["--controller", "pi", "--u-max", "10"], "without --controller and --u-max simulate runs its open loop"),
    (["--input", "E=1"], "--input E: the model has no inputs (its sources are constant values); simulate without "
                         "--input runs its open loop"),
])
def test_what_does_not_run_says_how_it_runs(model, capsys, flags, hint):
    assert main(["simulate", str(model), *flags]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and hint in err and "Traceback" not in err, err
