"""What the report's figures draw, and the drawing: light enough for a process that only draws.

The report gathers what each figure shows as a small frozen object of
arrays and strings (:class:`EnergyPlot`, :class:`PanelsPlot`,
:class:`LinearPlot`) in the process that ran the model; any process draws it
to PNG bytes with a :class:`Painter`.  This module imports numpy and, when a
figure is drawn, matplotlib: nothing of the model's derivation (sympy, the
compiled library), so a process forked to draw before those are imported
(:class:`~ehspcs_sym.report.parallel.Drawer`) never imports them.
The rules that keep a figure cheap are :mod:`ehspcs_sym.report.rendering`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.report.columns import plot_series
from ehspcs_sym.report.rendering import (
    gathered_minor_ticks,
    gathered_x_ticks,
    legend,
    new_canvas,
    plain_log_labels,
    png,
    set_title,
    unlabelled_x_ticks,
)

DPI = 110
"""The resolution every figure is drawn and saved at (its pixel columns are those the time series are sampled for)."""


def new_figure(width: float, height: float, margins: tuple[float, float, float, float] = (0.8, 0.2, 0.55, 0.45),
               space: tuple[float, float] = (0.3, 0.35)):
    """An Agg figure of ``width`` x ``height`` inches at :data:`DPI` with fixed margins (left, right, bottom, top,
    in inches) and spacing between panels (``wspace``, ``hspace``, as fractions of a panel), without pyplot."""
    from matplotlib.figure import Figure

    figure = Figure(figsize=(width, height), dpi=DPI)
    new_canvas(figure)
    left, right, bottom, top = margins
    figure.subplots_adjust(left=left / width, right=1 - right / width, bottom=bottom / height, top=1 - top / height,
                           wspace=space[0], hspace=space[1])
    return figure



def _panels_layout(count: int) -> tuple:
    """The figure of a :class:`PanelsPlot` of ``count`` panels, two columns, and its axes."""
    figure = new_figure(11, 2.2 * ((count + 1) // 2), margins=(0.8, 0.2, 0.5, 0.7), space=(0.22, 0.55))
    axes = figure.subplots((count + 1) // 2, 2, sharex=True, squeeze=False)
    for upper in axes[:-1].flat:  # no x tick labels: their ticks drawn as two lines each
        unlabelled_x_ticks(upper)
    return figure, axes


def _energy_layout() -> tuple:
    """The figure of an :class:`EnergyPlot` and its two axes (stage powers, energy ratios)."""
    figure = new_figure(12, 4, margins=(0.85, 0.2, 0.75, 0.7), space=(0.22, 0.3))  # room for the suptitle
    return figure, figure.subplots(1, 2, gridspec_kw={"width_ratios": [2, 1]})


@dataclass(frozen=True)
class PanelsPlot:
    """What the Fig. 8 analogue draws: ``(title, unit, values)`` panels over the times ``t`` (a 2-D ``values``:
    a signal and its command, dashed), two columns, under ``title``."""

    t: np.ndarray
    panels: tuple[tuple[str, str, np.ndarray], ...]
    title: str

    def png(self, painter: "Painter | None" = None) -> bytes:
        """The PNG bytes (``painter``: the figure of this layout to draw on, else a new one)."""
        figure, axes = (painter or Painter()).figure(("panels", len(self.panels)), lambda: _panels_layout(len(self.panels)))
        for axis, (name, unit, values) in zip(axes.flat, self.panels):
            if np.ndim(values) == 2:  # a signal and its command
                plot_series(axis, self.t, values[:, 0], linewidth=1.0)
                plot_series(axis, self.t, values[:, 1], linewidth=1.0, linestyle="--")
            else:
                plot_series(axis, self.t, values, linewidth=1.0)
            set_title(axis, name, fontsize=9)
            axis.set_ylabel(unit, fontsize=8)
            axis.grid(True, linewidth=0.3)
        for axis in axes[-1]:
            axis.set_xlabel("t [s]")
        for upper in axes[:-1].flat:
            gathered_x_ticks(upper)
        figure.suptitle(self.title, fontsize=10)
        return png(figure, DPI)



@dataclass(frozen=True)
class EnergyPlot:
    """What the analogues of the paper's Fig. 9 and Fig. 10 draw: each stage's power at the times ``t``
    (``powers``: legend label and watts) and each stage's energy as a share of the first stage's, the electric
    input in the paper's model (``shares``: name and percent), with the paper's bars beside them where given."""

    t: np.ndarray
    powers: tuple[tuple[str, np.ndarray], ...]
    shares: tuple[tuple[str, float], ...]
    paper: tuple[float, ...] | None
    title: str

    @property
    def reference(self) -> str:
        """The stage the shares are of, as the y axis names it: the first (``electric_input``, the paper's)."""
        return self.shares[0][0] if self.shares else "electric_input"

    def png(self, painter: "Painter | None" = None) -> bytes:
        """The PNG bytes (``painter``: the figure of this layout to draw on, else a new one)."""
        figure, (powers, ratios) = (painter or Painter()).figure(("energy",), _energy_layout)
        for label, values in self.powers:
            plot_series(powers, self.t, values, linewidth=1.0, label=label)
        powers.set_xlabel("t [s]")
        powers.set_ylabel("power [W]")
        set_title(powers, "stage powers (cf. Fig. 9)" if self.powers else "no [stages] in the model: no stage powers",
                  fontsize=10)
        legend(powers, fontsize=8)
        powers.grid(True, linewidth=0.3)
        names = [name.replace("_", "\n") for name, _ in self.shares]
        positions = np.arange(len(names))
        if self.shares:
            ratios.bar(positions - 0.2, [share for _, share in self.shares], width=0.4, label="this model")
        if self.paper is not None:
            ratios.bar(positions + 0.2, self.paper, width=0.4, label="paper")
        ratios.set_xticks(positions, names, fontsize=7)
        ratios.set_ylabel(f"energy / {self.reference.replace('_', ' ')} [%]")
        set_title(ratios, "energy output ratios (cf. Fig. 10)" if self.shares else "no stages: no energy ratios",
                  fontsize=10)
        legend(ratios, fontsize=8)
        figure.suptitle(self.title, fontsize=10)
        return png(figure, DPI)



class Painter:
    """Draws plot objects (:class:`EnergyPlot`, :class:`PanelsPlot`, :class:`LinearPlot`) to PNG bytes, keeping
    the figure of each layout to draw the next plot of that layout on.

    Before each reuse the axes lose the last plot's lines, bars and legend and
    get their data limits and colour cycle back as new (titles, labels and
    ticks are set by every plot), so the bytes are those of a new figure
    (tests compare them); what a figure costs beyond its drawing, making its
    axes and their ticks, is paid once per layout: the report's eight energy
    figures took a third less time.  Use one painter per process (a forked
    worker draws on its own copy).
    """

    def __init__(self):
        self._figures: dict[tuple, tuple] = {}

    def __call__(self, plot) -> bytes:
        return plot.png(self)

    def figure(self, layout: tuple, make: Callable[[], tuple]) -> tuple:
        """``(figure, axes)`` of ``layout``: ``make()`` the first time, after that the same, emptied."""
        if layout in self._figures:
            _, axes = self._figures[layout]
            for axis in np.ravel(axes):
                _emptied(axis)
        else:
            self._figures[layout] = make()
        return self._figures[layout]


def _emptied(axis) -> None:
    """``axis`` without the last plot's lines, bars and legend, its data limits and colour cycle as new."""
    for artist in [*axis.lines, *axis.patches, *axis.collections]:
        artist.remove()
    axis.containers.clear()
    if axis.legend_ is not None:
        axis.legend_.remove()
    axis.set_prop_cycle(None)
    axis.relim()
    axis.set_autoscale_on(True)



REPORT_PANELS = 10
"""Panels of the report's Fig. 8 analogues (the built-in models' seven bond quantities, the rod force, the
position with its command and the position error: :func:`~ehspcs_sym.report.plots.fig8_signals`)."""


def prepared_painter() -> Painter:
    """A :class:`Painter` with matplotlib imported and the figures of the report's two layouts made (an energy
    figure, a Fig. 8 analogue of :data:`REPORT_PANELS` panels): what a process forked to draw does first, while
    the process that forked it imports the rest (:class:`~ehspcs_sym.report.parallel.Drawer`).  A figure made
    ahead is drawn on as any figure of its layout is the second time: the same bytes as a new one."""
    painter = Painter()
    painter.figure(("energy",), _energy_layout)
    painter.figure(("panels", REPORT_PANELS), lambda: _panels_layout(REPORT_PANELS))
    return painter


def drawing_painter() -> Painter:
    """:func:`prepared_painter` for a process of the command line that only draws or is about to end (the
    report's): matplotlib imported without the property tables of its docstrings
    (:func:`~ehspcs_sym.report.lean_imports.without_property_tables`); the same figures, byte for byte."""
    from ehspcs_sym.report.lean_imports import without_property_tables

    with without_property_tables():
        return prepared_painter()


@dataclass(frozen=True)
class LinearPlot:
    """What the Bode, pole-zero and step-response figure draws (made by
    :func:`~ehspcs_sym.report.plots.linear_plot` from a linear analysis): the frequency response of the
    analysed pair ``input -> output`` (``magnitude``, ``phase_deg`` on ``frequency_Hz``), the ``poles`` and
    ``zeros``, and the response ``step`` to a unit step of the input at the ``times``."""

    input: str
    output: str
    frequency_Hz: np.ndarray
    magnitude: np.ndarray
    phase_deg: np.ndarray
    poles: np.ndarray
    zeros: np.ndarray
    times: np.ndarray
    step: np.ndarray

    def png(self, painter: "Painter | None" = None) -> bytes:
        """The PNG bytes (one figure of its kind in a report: always a new one)."""
        figure = new_figure(12, 7, margins=(0.9, 0.25, 0.6, 0.45), space=(0.25, 0.35))
        grid = figure.add_gridspec(2, 2)
        magnitude, phase = figure.add_subplot(grid[0, 0]), figure.add_subplot(grid[1, 0], sharex=None)
        at_pole = ~np.isfinite(self.magnitude)  # infinite on a pole the pair sees: not drawn, named in a note
        magnitude.loglog(self.frequency_Hz, np.where(at_pole, np.nan, self.magnitude), linewidth=1.0)
        set_title(magnitude, f"Bode: {self.input} -> {self.output}", fontsize=10)
        if at_pole.any():
            from ehspcs_sym.analysis.linear import AT_POLE

            shown = ", ".join(f"{f:.4g}" for f in self.frequency_Hz[at_pole][:3]) + (", ..." if at_pole.sum() > 3 else "")
            magnitude.text(0.01, 0.02, f"not drawn at {shown} Hz: {AT_POLE}",
                           transform=magnitude.transAxes, fontsize=8, va="bottom")
        magnitude.set_ylabel("magnitude")
        phase.semilogx(self.frequency_Hz, self.phase_deg, linewidth=1.0)
        phase.set_ylabel("phase [deg]")
        phase.set_xlabel("frequency [Hz]")
        for axis in (magnitude, phase):
            axis.grid(True, which="both", linewidth=0.3)
            gathered_minor_ticks(axis)
        poles_zeros = figure.add_subplot(grid[0, 1])
        poles_zeros.scatter(self.poles.real, self.poles.imag, marker="x", s=40, label="poles")
        if self.zeros.size:
            poles_zeros.scatter(self.zeros.real, self.zeros.imag, marker="o", s=40, facecolors="none", edgecolors="C1",
                                label="zeros")
        poles_zeros.axhline(0.0, color="black", linewidth=0.4)
        poles_zeros.axvline(0.0, color="black", linewidth=0.4)
        set_title(poles_zeros, "poles (x) and zeros (o)", fontsize=10)
        pole_zero_scales(poles_zeros, np.concatenate([self.poles, self.zeros]))
        for axis in (magnitude, phase, poles_zeros):
            plain_log_labels(axis)
        poles_zeros.set_xlabel("real [1/s]")
        poles_zeros.set_ylabel("imaginary [1/s]")
        poles_zeros.grid(True, linewidth=0.3)
        step = figure.add_subplot(grid[1, 1])
        step.plot(self.times, self.step, linewidth=1.0)
        set_title(step, f"unit step of {self.input}: change of {self.output} (A, B, C, D from x = 0)", fontsize=10)
        step.set_xlabel("t [s]")
        step.grid(True, linewidth=0.3)
        return png(figure, DPI)


PZ_TICKS = 9
"""At most about this many major ticks on a pole-zero axis (matplotlib's symlog locator gives up to 15: their
labels ran into each other across the paper model's 17 decades)."""


def symlog_threshold(values: np.ndarray) -> float:
    """The linear range of a pole-zero axis: 1, or the decade at or below the smallest non-zero ``|value|`` when
    that is below 1, so that no pole or zero off 0 lies inside it and the ticks of the decades either side of 0
    sit at its ends (with 1 and every value within it the axis had ticks only at its ends and 0, the end's
    label over the 0's)."""
    magnitudes = np.abs(values[np.isfinite(values) & (values != 0)])
    return float(min(1.0, 10.0 ** np.floor(np.log10(magnitudes.min())))) if magnitudes.size else 1.0


def pole_zero_scales(axes, points: np.ndarray) -> None:
    """Symlog axes for the complex ``points``: the linear range by :func:`symlog_threshold`, drawn two decades
    wide (the labels either side of 0 apart), at most about :data:`PZ_TICKS` decades labelled."""
    axes.set_xscale("symlog", linthresh=symlog_threshold(points.real), linscale=2.0)
    axes.set_yscale("symlog", linthresh=symlog_threshold(points.imag), linscale=2.0)
    for axis in (axes.xaxis, axes.yaxis):
        axis.get_major_locator().set_params(numticks=PZ_TICKS)  # every other decade when there are many


