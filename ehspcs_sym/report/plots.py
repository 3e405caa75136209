"""Figures: the analogue of the paper's Fig. 8 (the component quantities of a run).

The eight signals of Fig. 8 come from the generated bond efforts and flows
of the built-in model's components (found by element name); for any other
model the figure shows its inputs and outputs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.files import figure_png, write_file
from ehspcs_sym.simulate.run import Trajectory

# (title, unit, tail, head, "effort"|"flow") of bonds of the built-in model's components
FIG8 = (
    ("(a) input voltage", "V", "Se1", "motor_current", "effort"),
    ("(b) input current", "A", "Se1", "motor_current", "flow"),
    ("(c) PMSM speed", "rad/s", "motor_GY", "motor_speed", "flow"),
    ("(d) PMSM torque", "N m", "motor_GY", "motor_speed", "effort"),
    ("(e) pump flow", "m^3/s", "pump_TF", "pump_displacement", "flow"),
    ("(f) pump pressure rise", "Pa", "pump_TF", "pump_displacement", "effort"),
    ("(g) cylinder speed", "m/s", "cylinder_area1", "cylinder_piston", "flow"),
    ("(h) cylinder force A p_1", "N", "cylinder_area1", "cylinder_piston", "effort"),
)


def fig8_signals(system: SymbolicSystem, trajectory: Trajectory) -> list[tuple[str, str, np.ndarray]]:
    """``(title, unit, values)`` per panel, from the generated bond efforts and flows."""
    bonds = {(b.tail, b.head): b.index for b in system.graph.bonds}
    if not all((tail, head) in bonds for _, _, tail, head, _ in FIG8):
        panels = [(f"input {n}", "", trajectory.inputs[:, i]) for i, n in enumerate(trajectory.input_names)]
        return panels + [(f"output {n}", "", trajectory.outputs[:, i]) for i, n in enumerate(trajectory.output_names)]
    compiled = build_library(system)
    efforts = np.array([compiled.bond_effort(x, u) for x, u in zip(trajectory.states, trajectory.inputs)])
    flows = np.array([compiled.bond_flow(x, u) for x, u in zip(trajectory.states, trajectory.inputs)])
    return [
        (title, unit, (efforts if kind == "effort" else flows)[:, bonds[(tail, head)]])
        for title, unit, tail, head, kind in FIG8
    ]


def plot_fig8(system: SymbolicSystem, trajectory: Trajectory, path: Path) -> None:
    """Write the Fig. 8 analogue as a PNG (through the one writer)."""
    write_file(path, fig8_png(system, trajectory))


def plot_energy(trajectory: Trajectory, report, samples: dict, path: Path, paper_ratios=None) -> None:
    """Write the Fig. 9 and Fig. 10 analogues as a PNG (through the one writer)."""
    write_file(path, energy_png(trajectory, report, samples, paper_ratios))


def fig8_png(system: SymbolicSystem, trajectory: Trajectory) -> bytes:
    """The Fig. 8 analogue as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    panels = fig8_signals(system, trajectory)
    rows = (len(panels) + 1) // 2
    figure, axes = plt.subplots(rows, 2, figsize=(11, 2.2 * rows), sharex=True, squeeze=False)
    for axis, (title, unit, values) in zip(axes.flat, panels):
        axis.plot(trajectory.t, values, linewidth=1.0)
        axis.set_title(title, fontsize=9)
        axis.set_ylabel(unit, fontsize=8)
        axis.grid(True, linewidth=0.3)
    for axis in axes[-1]:
        axis.set_xlabel("t [s]")
    s = trajectory.scenario
    figure.suptitle(f"{system.graph.name}: {s.name} scenario, {trajectory.design.kind} control, load {s.load:g} N", fontsize=10)
    figure.tight_layout()
    png = figure_png(figure, dpi=110)
    plt.close(figure)
    return png


def energy_png(trajectory: Trajectory, report, samples: dict, paper_ratios=None) -> bytes:
    """The analogues of the paper's Fig. 9 (stage powers over time) and Fig. 10 (energy output ratios), as PNG bytes."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    figure, (powers, ratios) = plt.subplots(1, 2, figsize=(12, 4), gridspec_kw={"width_ratios": [2, 1]})
    for stage in report.stages:
        powers.plot(trajectory.t, samples[f"P_{stage.name}"], linewidth=1.0, label=stage.name.replace("_", " "))
    powers.set_xlabel("t [s]")
    powers.set_ylabel("power [W]")
    powers.set_title("stage powers (cf. Fig. 9)", fontsize=10)
    powers.legend(fontsize=8)
    powers.grid(True, linewidth=0.3)
    names = [s.name.replace("_", "\n") for s in report.stages]
    positions = np.arange(len(names))
    ratios.bar(positions - 0.2, [100 * s.efficiency for s in report.stages], width=0.4, label="this model")
    if paper_ratios is not None:
        ratios.bar(positions + 0.2, paper_ratios, width=0.4, label="paper")
    ratios.set_xticks(positions, names, fontsize=7)
    ratios.set_ylabel("energy / electric input [%]")
    ratios.set_title("energy output ratios (cf. Fig. 10)", fontsize=10)
    ratios.legend(fontsize=8)
    figure.tight_layout()
    png = figure_png(figure, dpi=110)
    plt.close(figure)
    return png
