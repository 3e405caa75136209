"""A rotary model (x an angle in rad, the load F a torque in N*m) is printed in its own units and words: the
energy header said "+3 mm at 0.75 s", simulate "final position error ... m", the energy plot's title "load 0.5 N",
capability "the rod force (nothing else acts on the rod)" and its plot "steady piston speed [rad/s]"; the paper's
model keeps its wording (3 mm, m, N, rod force, piston speed)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.analysis.capability import capability, capability_text
from ehspcs_sym.analysis.rod_force import drive_units
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report import capability_plot, figures
from ehspcs_sym.report.figures import EnergyPlot

ROTARY = Path(__file__).parent / "data" / "rotary" / "dc_motor_rotary.toml"


def run(capsys, *argv: str) -> str:
    code = main(list(argv))
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return captured.out


def test_the_units_are_the_models_own():
    assert drive_units(compile_model(ROTARY)) == drive_units(None).__class__("N*m", "rad/s", "rad")
    paper = drive_units(compile_model("ehspcs"))
    assert (paper.load, paper.speed, paper.position, paper.force_words, paper.speed_words) == (
        "N", "m/s", "m", "rod force", "piston speed")


def test_energy_and_its_markdown_give_the_step_in_radians_and_the_load_in_newton_metres(capsys, tmp_path):
    notes = tmp_path / "energy.md"
    printed = run(capsys, "energy", str(ROTARY), "--load", "0.5", "--t-end", "1", "--markdown", str(notes))
    for text in (printed, notes.read_text()):
        header = text.splitlines()[0]
        assert "+0.003 rad at 0.75 s" in header and "load F 0.5 N*m" in header and "mm" not in header, header
    paper = run(capsys, "energy", "--t-end", "1").splitlines()[0]
    assert "+3 mm at 0.75 s" in paper and "load F 0 N," in paper, paper


def test_simulate_gives_the_position_error_in_radians(capsys):
    printed = run(capsys, "simulate", str(ROTARY), "--t-end", "1")
    assert "final position error" in printed and printed.split("final position error ")[1].split(",")[0].endswith(" rad")
    paper = run(capsys, "simulate", "--t-end", "1")
    assert paper.split("final position error ")[1].split(",")[0].endswith(" m"), paper


def test_the_energy_plot_names_the_torque_load_and_the_first_stage(capsys, tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr(figures, "png", lambda figure, dpi: drawn.append(figure) or b"")
    run(capsys, "energy", str(ROTARY), "--load", "0.5", "--t-end", "1", "--plot", str(tmp_path / "e.png"))
    (figure,) = drawn
    assert "load 0.5 N*m," in figure._suptitle.get_text(), figure._suptitle.get_text()
    assert figure.axes[1].get_ylabel() == "energy / electric input [%]"
    t = np.linspace(0, 1, 5)
    plot = EnergyPlot(t, (("motor input", t), ("shaft", t)), (("motor_input", 100.0), ("shaft", 40.0)), None, "a run")
    plot.png()
    assert drawn[-1].axes[1].get_ylabel() == "energy / motor input [%]"  # the first stage, not "electric input"


def test_capability_says_shaft_torque_and_shaft_speed(monkeypatch):
    result = capability(compile_model(ROTARY), points=3)
    text = capability_text(result)
    assert "the shaft torque (nothing else acts on the shaft)" in text and "rod" not in text, text
    drawn = {}
    monkeypatch.setattr(capability_plot, "figure_png", lambda figure: drawn.setdefault("figure", figure) and b"")
    capability_plot.capability_png(result, paper_points=False)
    (axis,) = drawn["figure"].axes
    assert axis.get_xlabel() == "shaft torque [N*m]" and axis.get_ylabel() == "steady shaft speed [rad/s]"
    assert any(label.startswith("max hold: shaft torque ") for label in axis.get_legend_handles_labels()[1])
    paper = capability_text(capability(compile_model("ehspcs"), points=3))
    assert "the rod force (nothing else acts on the rod)" in paper


@pytest.mark.parametrize("model", ["ehspcs", "ehspcs_rig"])
def test_the_paper_models_keep_their_words(model, monkeypatch):
    result = capability(compile_model(model), trace=False)
    drawn = {}
    monkeypatch.setattr(capability_plot, "figure_png", lambda figure: drawn.setdefault("figure", figure) and b"")
    capability_plot.capability_png(result, paper_points=False)
    (axis,) = drawn["figure"].axes
    assert axis.get_xlabel() == "rod force [N]" and axis.get_ylabel() == "steady piston speed [m/s]"


def test_the_runs_warnings_give_torques_angles_and_the_shaft(capsys):
    """"the drive cannot hold 200 N: even at 380 V the load pushes the piston back at 434 m/s ...; the position error
    at the end is 59.5 m" and "holds a load F of at most 142 N" for a 200 N*m torque on the rotary model."""
    from ehspcs_sym.report.hold_text import hold_outcome

    assert main(["simulate", str(ROTARY), "--scenario", "hold", "--load", "200", "--t-end", "0.2"]) == 0
    said = [line for line in capsys.readouterr().err.splitlines() if "cannot hold" in line]
    assert len(said) == 2 and all("200 N*m" in line and " N " not in line + " " for line in said), said
    assert "pushes the shaft back at " in said[0] and " rad/s (" in said[0] and said[0].endswith(" rad")
    assert said[1].endswith("holds a load F of at most 142 N*m")
    warnings = tuple(line.removeprefix("ehspcs-gen: warning: ") for line in said)
    assert hold_outcome(warnings, 59.5).startswith("pushed back at 434 rad/s")
    assert main(["simulate", str(ROTARY), "--t-end", "0.76"]) == 0
    assert "not settled: the position error at the end is 0.003 rad (more than 1e-06 rad)" in capsys.readouterr().err
    assert main(["simulate", "--t-end", "0.76"]) == 0
    assert "not settled: the position error at the end is 0.003 m (more than 1 um)" in capsys.readouterr().err
