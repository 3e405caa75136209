"""Figures of a sweep's table: heat maps over a 2-D grid, curves over a 1-D grid, a scatter matrix with histograms.

They draw the table they are handed (only its rows with status ``ok``,
``infeasible``, ``oscillating`` or ``unsettled``, the runs that ran to the end; failed points are crossed cells or left out, a NaN metric
of a point that ran a hatched cell that says what the NaN means) and
compute nothing else.
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ehspcs_sym.files import figure_png, write_files
from ehspcs_sym.sweep.points import SweepError

logger = logging.getLogger(__name__)
DRAWN = ("ok", "infeasible", "oscillating", "unsettled")  # the rows that ran to the end: their metrics are the run's


def _save(figure, path: Path) -> tuple[Path, bytes]:
    return path, figure_png(figure)


def _panels(count: int, margins: tuple[float, float, float, float] = (0.75, 0.2, 0.6, 0.45)):
    """Panels on an Agg figure with fixed margins in inches (no pyplot, no tight_layout)."""
    from ehspcs_sym.report.figures import new_figure

    columns = min(count, 3)
    rows = math.ceil(count / columns)
    figure = new_figure(4.6 * columns, 3.6 * rows, margins=margins, space=(0.4, 0.55))
    axes = figure.subplots(rows, columns, squeeze=False)
    for extra in axes.flat[count:]:
        extra.set_visible(False)
    return figure, axes.flat


def _check_metrics(frame, metrics: Sequence[str]) -> None:
    unknown = [m for m in metrics if m not in frame.columns]
    if unknown:
        raise SweepError(f"--metric {unknown[0]}: not a column (valid: {', '.join(frame.columns)})")


# what a NaN metric of a point that ran means (a failed point has every metric NaN, and is said as failed)
NAN_MEANING = {"settle_time_s": "never settled"}
_FAILED_STYLE = {"facecolor": "0.85", "hatch": "xx", "edgecolor": "0.55"}
_NAN_STYLE = {"facecolor": "white", "hatch": "//", "edgecolor": "0.55"}


def nan_meaning(metric: str) -> str:
    """What a NaN of ``metric`` at a point that ran means: ``never settled`` for the settle time, else ``no value``."""
    return NAN_MEANING.get(metric, "no value")


def empty_metric_notes(frame, metrics: Sequence[str]) -> list[str]:
    """One line for each plotted metric with no finite value at any point that ran (its panel has no colour scale).

    Nothing when no point ran: every cell is then a failed point, which the sweep's summary already says.
    """
    drawn = frame[frame["status"].isin(DRAWN)]
    if drawn.empty:
        return []
    return [f"--metric {metric}: {nan_meaning(metric)} at all {len(drawn)} points that ran, so its panel is empty"
            for metric in metrics if not np.isfinite(drawn[metric].to_numpy(dtype=float)).any()]


def plot_heatmaps(frame, names: Sequence[str], metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """One heat map per metric over the two swept parameters (cells by grid index, labelled with the values).

    A blank cell says why it is blank: a failed point (grey, crossed) or a
    point that ran whose metric is NaN (white, hatched: ``never settled`` for
    the settle time, ``no value`` otherwise), each named in the panel's title.
    A metric with no finite value gets no colour bar, only that statement.
    """
    from matplotlib.patches import Rectangle

    first, second = names
    rows, cols = np.unique(frame[first]), np.unique(frame[second])
    figure, axes = _panels(len(metrics), margins=(0.9, 0.2, 0.9, 0.75))  # rotated value labels below, titles above
    drawn = frame["status"].isin(DRAWN)
    for axis, metric in zip(axes, metrics):
        grid = np.full((len(rows), len(cols)), np.nan)
        failed, ran = np.zeros(grid.shape, dtype=bool), np.zeros(grid.shape, dtype=bool)
        for r, c, value, keep in zip(frame[first], frame[second], frame[metric], drawn):
            cell = np.searchsorted(rows, r), np.searchsorted(cols, c)
            (ran if keep else failed)[cell] = True
            if keep:
                grid[cell] = value
        empty = ran & ~np.isfinite(grid)
        kinds = [text for text, where in ((f"hatched: {nan_meaning(metric)}", empty), ("crossed: failed", failed)) if where.any()]
        if np.isfinite(grid).any():
            image = axis.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap="viridis")
            figure.colorbar(image, ax=axis)
        else:
            axis.set_xlim(-0.5, len(cols) - 0.5)
            axis.set_ylim(-0.5, len(rows) - 0.5)
            why = f"{nan_meaning(metric)} at every point that ran" if ran.any() else "every point failed"
            axis.text(0.5, 0.5, f"{why}:\nno colour scale", transform=axis.transAxes, ha="center", va="center",
                      fontsize=8, bbox={"facecolor": "white", "edgecolor": "0.55"})
        for (r, c), is_failed in np.ndenumerate(failed):
            if is_failed or empty[r, c]:
                axis.add_patch(Rectangle((c - 0.5, r - 0.5), 1, 1, **(_FAILED_STYLE if is_failed else _NAN_STYLE)))
        axis.set_xticks(range(len(cols)), [f"{v:.3g}" for v in cols], rotation=45, fontsize=7)
        axis.set_yticks(range(len(rows)), [f"{v:.3g}" for v in rows], fontsize=7)
        axis.set_xlabel(second)
        axis.set_ylabel(first)
        axis.set_title("\n".join([metric, *(["; ".join(kinds)] if kinds else [])]), fontsize=9)
    figure.suptitle(f"sweep over {first} x {second}")
    return _save(figure, path)


def plot_curves(frame, name: str, metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """Each metric against the one swept parameter (a metric with no finite value says why its panel is empty)."""
    figure, axes = _panels(len(metrics))
    drawn = frame[frame["status"].isin(DRAWN)].sort_values(name)
    for axis, metric in zip(axes, metrics):
        axis.plot(drawn[name], drawn[metric], "o-", markersize=3)
        if not np.isfinite(drawn[metric].to_numpy(dtype=float)).any():
            why = f"{nan_meaning(metric)} at every point that ran" if len(drawn) else "every point failed"
            axis.text(0.5, 0.5, why, transform=axis.transAxes, ha="center", va="center", fontsize=8)
        axis.set_xlabel(name)
        axis.set_title(metric, fontsize=9)
        axis.grid(True, alpha=0.3)
    return _save(figure, path)


def _limits(values: np.ndarray) -> tuple[float, float] | None:
    """Axis limits for a column: its finite range with a margin, a band around a constant, None if nothing is finite
    (so a constant column never asks matplotlib for equal low and high limits)."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return None
    low, high = float(finite.min()), float(finite.max())
    pad = 0.05 * (high - low) if high > low else (0.05 * abs(low) or 1.0)
    return low - pad, high + pad


def plot_scatter_matrix(frame, names: Sequence[str], metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """Every pair of sampled parameters and metrics, with each column's histogram on the diagonal, in one figure.

    Only the points that ran are drawn (the title says how many of all); a
    constant column is drawn in a band around its value, a column with no
    finite value (a metric the model does not define) as an empty panel.
    """
    from ehspcs_sym.report.figures import new_figure

    columns = [*names, *metrics]
    count = len(columns)
    drawn = frame[frame["status"].isin(DRAWN)]
    data = {c: drawn[c].to_numpy(dtype=float) for c in columns}
    limits = {c: _limits(data[c]) for c in columns}
    side = max(1.5, min(2.2, 14.0 / count))
    figure = new_figure(side * count + 1.0, side * count + 0.9, margins=(0.8, 0.2, 0.7, 0.5), space=(0.15, 0.15))
    axes = figure.subplots(count, count, squeeze=False)
    for i, row in enumerate(columns):
        for j, column in enumerate(columns):
            axis = axes[i, j]
            x = data[column]
            if i == j:
                finite = x[np.isfinite(x)]
                if finite.size:
                    axis.hist(finite, bins=min(50, max(5, int(np.sqrt(finite.size) + 1))), range=limits[column])
            else:
                both = np.isfinite(x) & np.isfinite(data[row])
                axis.scatter(x[both], data[row][both], s=6, alpha=0.5)
                if limits[row] is not None:
                    axis.set_ylim(*limits[row])
            if limits[column] is not None:
                axis.set_xlim(*limits[column])
            axis.tick_params(labelsize=6)
            if i < count - 1:
                axis.tick_params(labelbottom=False)
            else:
                axis.set_xlabel(column, fontsize=7)
            if j > 0 or i == 0:
                axis.tick_params(labelleft=False)
            if j == 0 and i > 0:
                axis.set_ylabel(row, fontsize=7)
    axes[0, 0].set_ylabel(f"{columns[0]} (count)", fontsize=7)
    figure.suptitle(f"{len(drawn)} of {len(frame)} points ran: each column's histogram on the diagonal")
    return _save(figure, path)


def plot_sweep(frame, names: Sequence[str], kind: str, metrics: Sequence[str], path: Path) -> list[Path]:
    """Write :func:`sweep_figures` (all or none); returns the files written."""
    return write_files(sweep_figures(frame, names, kind, metrics, path))


def sweep_figures(frame, names: Sequence[str], kind: str, metrics: Sequence[str], path: Path) -> list[tuple[Path, bytes]]:
    """The figure that suits the sweep, as one (file, PNG bytes) pair in a list, for the one writer.

    A 2-D grid gives heat maps, a 1-D grid curves, Monte Carlo (or a grid of
    more dimensions) a scatter matrix with histograms on its diagonal: always
    the one file ``path``.  The plotting libraries' own warnings (a degenerate
    axis, say) are logged at INFO level, never printed.
    """
    import matplotlib

    matplotlib.use("Agg")
    _check_metrics(frame, metrics)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if kind == "grid" and len(names) == 2:
            figure = plot_heatmaps(frame, names, metrics, path)
        elif kind == "grid" and len(names) == 1:
            figure = plot_curves(frame, names[0], metrics, path)
        else:
            figure = plot_scatter_matrix(frame, names, metrics, path)
    for warning in caught:
        logger.info("%s: while drawing: %s", path, warning.message)
    return [figure]
