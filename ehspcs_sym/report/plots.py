"""Figures: the analogue of the paper's Fig. 8 (the component quantities of a run).

The signals of Fig. 8 come from the generated bond efforts and flows of the
built-in models' components (found by element name), with the force the rod
delivers (the output ``F_rod`` where the model has one, else the load and the
other forces on its junction, :mod:`~ehspcs_sym.analysis.rod_force`, never
``A p_1``), the piston position with its
command and the position error; for any other model the figure shows its
inputs and outputs.

Drawing is kept cheap: figures are ``matplotlib.figure.Figure`` objects on the
Agg canvas at the resolution they are saved at (no pyplot, matplotlib imported
only when a figure is drawn), laid out with fixed margins in inches (no
``tight_layout``), and a time series of more points than its axes have pixel
columns is drawn through the first, last, lowest and highest sample of each
column (:mod:`ehspcs_sym.report.columns`); titles are pinned, log tick labels
are plain text and the PNG is encoded by numpy and zlib
(:mod:`ehspcs_sym.report.rendering`).  What a report figure shows is
gathered first, as a small frozen object (:class:`EnergyPlot`,
:class:`PanelsPlot`, :class:`LinearPlot`, in :mod:`ehspcs_sym.report.figures`) that any process
can draw; this module gathers them from a run or an analysis.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.files import write_file
from ehspcs_sym.report.columns import plot_series
from ehspcs_sym.report.figures import DPI, EnergyPlot, LinearPlot, PanelsPlot, new_figure
from ehspcs_sym.report.rendering import png, set_title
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
)


def fig8_signals(system: SymbolicSystem, trajectory: Trajectory, compiled=None) -> list[tuple[str, str, np.ndarray]]:
    """``(title, unit, values)`` per panel, from the generated bond efforts and flows (all samples in one call;
    ``compiled``: a library of this structure, set to ``system``'s values here, built if not given)."""
    bonds = {(b.tail, b.head): b.index for b in system.graph.bonds}
    if not all((tail, head) in bonds for _, _, tail, head, _ in FIG8):
        panels = [(f"input {n}", "", trajectory.inputs[:, i]) for i, n in enumerate(trajectory.input_names)]
        return panels + [(f"output {n}", "", trajectory.outputs[:, i]) for i, n in enumerate(trajectory.output_names)]
    if compiled is None:
        compiled = build_library(system)
    else:
        compiled.set_parameters(**system.graph.parameter_values)
    efforts = compiled.bond_effort_rows(trajectory.states, trajectory.inputs)
    flows = compiled.bond_flow_rows(trajectory.states, trajectory.inputs)
    panels = [
        (title, unit, (efforts if kind == "effort" else flows)[:, bonds[(tail, head)]])
        for title, unit, tail, head, kind in FIG8
    ]
    panels.append(("(h) rod force", "N", _rod_force(system, trajectory, efforts)))
    position = trajectory.output("x")
    panels.append(("(i) piston position (line) and command (dashed)", "m", np.column_stack([position, trajectory.x_ref])))
    panels.append(("(j) position error x_ref - x", "m", trajectory.x_ref - position))
    return panels


def _rod_force(system: SymbolicSystem, trajectory: Trajectory, efforts: np.ndarray) -> np.ndarray:
    """The force the rod delivers: the output ``F_rod``, else the load and the other forces on its junction
    (:mod:`~ehspcs_sym.analysis.rod_force`: a weight on the rod, a spring), as capability's ``rod_force_N``."""
    from ehspcs_sym.analysis.rod_force import rod_force_samples

    if "F_rod" in trajectory.output_names:
        return trajectory.output("F_rod")
    return rod_force_samples(system.graph, efforts)


ENVELOPE_BUCKETS = 1000
"""Buckets of a decimated time series: more than the ~1000 pixels of the widest axes drawn here."""


def envelope(t: np.ndarray, values: np.ndarray, buckets: int = ENVELOPE_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """The samples a line plot needs: the first, the last, and each bucket's minimum and maximum, in time order.

    A series of at most ``4 * buckets`` samples is returned as it is.  Every
    extremum of the series (global, and per bucket of ``ceil(n / buckets)``
    samples) is kept exactly, so no peak is clipped or shifted.  For a 2-D
    ``values`` (one column per line) the rows kept are those of every column.
    """
    values = np.asarray(values)
    n = len(values)
    if n <= 4 * buckets:
        return t, values
    size = -(-n // buckets)
    starts = np.arange(0, n, size)
    keep = [np.array([0, n - 1])]
    for column in values.reshape(n, -1).T:
        padded = np.concatenate([column, np.full(len(starts) * size - n, column[-1])]).reshape(len(starts), size)
        keep += [np.minimum(starts + np.argmin(padded, axis=1), n - 1), np.minimum(starts + np.argmax(padded, axis=1), n - 1)]
    rows = np.unique(np.concatenate(keep))
    return t[rows], values[rows]


def plot_fig8(system: SymbolicSystem, trajectory: Trajectory, path: Path) -> None:
    """Write the Fig. 8 analogue as a PNG (through the one writer)."""
    write_file(path, fig8_png(system, trajectory))


def plot_energy(trajectory: Trajectory, report, samples: dict, path: Path, paper_ratios=None, title: str | None = None) -> None:
    """Write the Fig. 9 and Fig. 10 analogues as a PNG (through the one writer)."""
    write_file(path, energy_png(trajectory, report, samples, paper_ratios, title))


def fig8_png(system: SymbolicSystem, trajectory: Trajectory, compiled=None, title: str | None = None) -> bytes:
    """The Fig. 8 analogue as PNG bytes (``compiled`` as :func:`fig8_signals`; ``title``: model, scenario, load and
    parameter set, by default the model file's values)."""
    from ehspcs_sym.analysis.rod_force import load_text

    s = trajectory.scenario
    title = title or f"{system.graph.name}: {s.name} scenario, {load_text(s.load, system)}, parameters: {system.graph.source}"
    return panels_png(fig8_signals(system, trajectory, compiled), trajectory, title)


def panels_plot(panels: list[tuple[str, str, np.ndarray]], trajectory: Trajectory, title: str) -> PanelsPlot:
    """The panels of :func:`fig8_signals` over the run's time, titled ``title`` and the control."""
    return PanelsPlot(trajectory.t, tuple(panels), f"{title}, {trajectory.design.kind} control")


def panels_png(panels: list[tuple[str, str, np.ndarray]], trajectory: Trajectory, title: str) -> bytes:
    """The panels of :func:`fig8_signals` over the run's time, two columns, as PNG bytes (``title``, then the control)."""
    return panels_plot(panels, trajectory, title).png()


def energy_plot(trajectory: Trajectory, report, samples: dict, paper_ratios=None, title: str | None = None) -> EnergyPlot:
    """The Fig. 9 / Fig. 10 analogue of a run: its stage power samples and stage shares (``paper_ratios``, the
    paper's bars, only for the paper's own model; ``title``: model, scenario, load, parameter set)."""
    s = trajectory.scenario
    return EnergyPlot(
        trajectory.t, tuple((stage.name.replace("_", " "), samples[f"P_{stage.name}"]) for stage in report.stages),
        tuple((stage.name, 100 * stage.efficiency) for stage in report.stages),
        None if paper_ratios is None else tuple(paper_ratios), title or f"{s.name} scenario, load {s.load:g} N")


def energy_png(trajectory: Trajectory, report, samples: dict, paper_ratios=None, title: str | None = None) -> bytes:
    """The analogues of the paper's Fig. 9 (stage powers over time) and Fig. 10 (energy output ratios), as PNG bytes.

    ``paper_ratios`` (the paper's bars) only for the paper's own model; ``title``: model, scenario, load, parameter set.
    """
    return energy_plot(trajectory, report, samples, paper_ratios, title).png()


def step_times(analysis) -> np.ndarray:
    """An explicit time grid for a step response: five times the slowest non-zero time constant."""
    constants = [m.time_constant_s for m in analysis.modes if m.time_constant_s is not None and m.eigenvalue != 0]
    t_end = 5 * max(constants) if constants else 1.0
    return np.linspace(0.0, min(t_end, 1e6), 2001)


def step_response(numeric, input_name: str, output_name: str, times: np.ndarray) -> np.ndarray:
    """``output_name`` after a unit step of ``input_name`` at t = 0 from the zero state, on the uniform grid
    ``times``: the exact zero-order-hold transition (the input is constant, so the samples are exact).

    Of ``A, B, C, D`` only: the change the step causes, without a model's constant terms
    (:mod:`~ehspcs_sym.simulate.affine`), which the plot's title says."""
    from ehspcs_sym.analysis.linear import double_range
    from ehspcs_sym.simulate.integrators import zero_order_hold

    j, i = numeric.inputs.index(input_name), numeric.outputs.index(output_name)
    with double_range("the step response's zero-order-hold transition"):
        phi, gamma = zero_order_hold(numeric, float(times[1] - times[0]))
    drive, row, feedthrough = gamma[:, j], numeric.C[i], float(numeric.D[i, j])
    x = np.zeros(numeric.A.shape[0])
    response = np.empty(len(times))
    for k in range(len(times)):
        response[k] = row @ x + feedthrough
        x = phi @ x + drive
    return response


def linear_plot(numeric, analysis) -> LinearPlot:
    """What the Bode, pole-zero and step-response figure of the analysed input-output pair of ``numeric`` draws:
    ``analysis.frequency_response`` (the grid and values the analysis reports), its poles and zeros, and
    :func:`step_response` on :func:`step_times` (computed here, where the matrices are)."""
    response = analysis.frequency_response
    times = step_times(analysis)
    return LinearPlot(response.input, response.output, response.frequency_Hz, response.magnitude, response.phase_deg,
                      np.asarray(analysis.poles, dtype=complex), np.asarray(analysis.zeros, dtype=complex), times,
                      step_response(numeric, response.input, response.output, times))


def linear_png(numeric, analysis) -> bytes:
    """Bode, pole-zero and step-response plots of the analysed input-output pair of ``numeric`` (:func:`linear_plot`)."""
    return linear_plot(numeric, analysis).png()


def open_loop_png(name: str, trajectory, outputs: list[str]) -> bytes:
    """The chosen outputs of an open-loop run over time, one panel each, with the inputs on top."""
    panels = len(outputs) + 1
    figure = new_figure(9, 1.9 * panels + 0.6, margins=(0.85, 0.2, 0.5, 0.55), space=(0.2, 0.5))
    axes = figure.subplots(panels, 1, sharex=True, squeeze=False)
    for j, input_name in enumerate(trajectory.input_names):
        axes[0, 0].step(*envelope(trajectory.t, trajectory.inputs[:, j]), where="post", linewidth=1.0, label=input_name)
    set_title(axes[0, 0], "inputs (held over each sample)" if trajectory.input_names else "no inputs", fontsize=9)
    if trajectory.input_names:
        axes[0, 0].legend(fontsize=8)
    for axis, output in zip(axes[1:, 0], outputs):
        plot_series(axis, trajectory.t, trajectory.output(output), linewidth=1.0)
        set_title(axis, output, fontsize=9)
    for axis in axes[:, 0]:
        axis.grid(True, linewidth=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    figure.suptitle(f"{name}: open loop, {trajectory.integrator} plant", fontsize=10)
    return png(figure, DPI)


def tornado_bars(result, top: int = 20) -> list[tuple[str, float]]:
    """The chart's ``(label, value)`` bars, smallest of the ``top`` largest first: a sensitivity that is None (a
    defective eigenvalue, a gain of 0) has no bar.  The copies of a repeated eigenvalue whose derivatives do not
    pair with its modes have none of their own: one bar per parameter for the eigenvalue, named by all its modes,
    the largest of its set (some copy moves so much; which one is not said)."""
    bars, shown = [], set()
    for k, mode in enumerate(result.modes or ()):
        z = mode.eigenvalue
        label = f"|lambda_{k + 1}| ({abs(z):.3g} 1/s)"
        bars += [(f"{label} / {p}", v) for p, v in mode.normalised.items() if v is not None]
        cluster = getattr(mode, "repeated", None)
        if cluster is not None and not cluster["paired"] and tuple(cluster["modes"]) not in shown:
            shown.add(tuple(cluster["modes"]))
            label = f"|lambda_{','.join(map(str, cluster['modes']))}| ({abs(z):.3g} 1/s, repeated: largest)"
            for p, values in cluster["normalised"].items():
                known = [v for v in values if v is not None]
                if known:
                    bars.append((f"{label} / {p}", max(known, key=abs)))
    for gain in result.dc_gain or ():
        bars += [(f"DC {gain.input}->{gain.output} / {p}", v) for p, v in gain.normalised.items() if v is not None]
    for stage in result.energy or ():
        bars += [(f"E {stage.name} / {p}", v) for p, v in stage.normalised.items() if v is not None]
    return sorted(bars, key=lambda item: -abs(item[1]))[:top][::-1]


def tornado_png(result, top: int = 20) -> bytes:
    """A tornado chart of normalised sensitivities (eigenvalue moduli, DC gains, stage energies), largest first."""
    bars = tornado_bars(result, top)
    label_width = 0.3 + 0.06 * max((len(name) for name, _ in bars), default=0)  # 7 pt labels: about 0.06 in a character
    figure = new_figure(9 + label_width, 0.32 * max(len(bars), 3) + 1.2, margins=(label_width, 0.25, 0.55, 0.35))
    axis = figure.subplots()
    positions = np.arange(len(bars))
    axis.barh(positions, [v for _, v in bars], color=["#d62728" if v < 0 else "#1f77b4" for _, v in bars])
    axis.set_yticks(positions, [name for name, _ in bars], fontsize=7)
    axis.axvline(0.0, color="black", linewidth=0.8)
    axis.set_xlabel("normalised sensitivity (theta / q) dq / d theta")
    set_title(axis, "sensitivities, largest first", fontsize=10)
    axis.grid(True, axis="x", linewidth=0.3)
    return png(figure, DPI)
