"""Figures of a sweep's table: heat maps over a 2-D grid, curves over a 1-D grid, histograms and a scatter matrix.

They draw the table they are handed (only its rows with status ``ok`` or
``infeasible``; failed points are blank cells or left out) and compute
nothing else.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ehspcs_sym.files import figure_png, write_files
from ehspcs_sym.sweep.points import SweepError

DRAWN = ("ok", "infeasible")


def _save(figure, path: Path) -> tuple[Path, bytes]:
    return path, figure_png(figure)


def _panels(count: int, margins: tuple[float, float, float, float] = (0.75, 0.2, 0.6, 0.45)):
    """Panels on an Agg figure with fixed margins in inches (no pyplot, no tight_layout)."""
    from ehspcs_sym.report.plots import new_figure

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


def plot_heatmaps(frame, names: Sequence[str], metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """One heat map per metric over the two swept parameters (cells by grid index, labelled with the values)."""
    first, second = names
    rows, cols = np.unique(frame[first]), np.unique(frame[second])
    figure, axes = _panels(len(metrics), margins=(0.9, 0.2, 0.9, 0.6))  # rotated value labels below, a title above
    drawn = frame["status"].isin(DRAWN)
    for axis, metric in zip(axes, metrics):
        grid = np.full((len(rows), len(cols)), np.nan)
        for r, c, value, keep in zip(frame[first], frame[second], frame[metric], drawn):
            if keep:
                grid[np.searchsorted(rows, r), np.searchsorted(cols, c)] = value
        image = axis.imshow(np.ma.masked_invalid(grid), origin="lower", aspect="auto", cmap="viridis")
        figure.colorbar(image, ax=axis)
        axis.set_xticks(range(len(cols)), [f"{v:.3g}" for v in cols], rotation=45, fontsize=7)
        axis.set_yticks(range(len(rows)), [f"{v:.3g}" for v in rows], fontsize=7)
        axis.set_xlabel(second)
        axis.set_ylabel(first)
        axis.set_title(metric, fontsize=9)
    figure.suptitle(f"sweep over {first} x {second} (blank: failed points)")
    return _save(figure, path)


def plot_curves(frame, name: str, metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """Each metric against the one swept parameter."""
    figure, axes = _panels(len(metrics))
    drawn = frame[frame["status"].isin(DRAWN)].sort_values(name)
    for axis, metric in zip(axes, metrics):
        axis.plot(drawn[name], drawn[metric], "o-", markersize=3)
        axis.set_xlabel(name)
        axis.set_title(metric, fontsize=9)
        axis.grid(True, alpha=0.3)
    return _save(figure, path)


def plot_histograms(frame, metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """The distribution of each metric over the points that ran."""
    figure, axes = _panels(len(metrics), margins=(0.75, 0.2, 0.6, 0.6))
    drawn = frame[frame["status"].isin(DRAWN)]
    for axis, metric in zip(axes, metrics):
        values = drawn[metric].to_numpy(dtype=float)
        axis.hist(values[np.isfinite(values)], bins=min(50, max(5, int(np.sqrt(len(values)) + 1))))
        axis.set_title(metric, fontsize=9)
    figure.suptitle(f"{len(drawn)} of {len(frame)} points ran")
    return _save(figure, path)


def plot_scatter_matrix(frame, names: Sequence[str], metrics: Sequence[str], path: Path) -> tuple[Path, bytes]:
    """Every pair of sampled parameters and metrics (pandas' scatter matrix), histograms on the diagonal."""
    import pandas.plotting

    drawn = frame[frame["status"].isin(DRAWN)][[*names, *metrics]]
    size = 2.0 * (len(names) + len(metrics))
    axes = pandas.plotting.scatter_matrix(drawn, figsize=(size, size), s=6, alpha=0.5, diagonal="hist")
    figure = axes.flat[0].figure  # pandas draws through pyplot: close its figure after rendering
    for axis in axes.flat:
        axis.xaxis.label.set_size(7)
        axis.yaxis.label.set_size(7)
    from matplotlib import pyplot as plt

    try:
        data = figure_png(figure)
    finally:
        plt.close(figure)
    return path, data


def plot_sweep(frame, names: Sequence[str], kind: str, metrics: Sequence[str], path: Path) -> list[Path]:
    """Write :func:`sweep_figures` (all or none); returns the files written."""
    return write_files(sweep_figures(frame, names, kind, metrics, path))


def sweep_figures(frame, names: Sequence[str], kind: str, metrics: Sequence[str], path: Path) -> list[tuple[Path, bytes]]:
    """The figures that suit the sweep, as (file, PNG bytes) pairs, for the one writer.

    A 2-D grid gives heat maps in ``path``; a 1-D grid curves; Monte Carlo (or a
    grid of more dimensions) histograms in ``path`` and the scatter matrix in
    ``<stem>_scatter<suffix>``.
    """
    import matplotlib

    matplotlib.use("Agg")
    _check_metrics(frame, metrics)
    if kind == "grid" and len(names) == 2:
        return [plot_heatmaps(frame, names, metrics, path)]
    if kind == "grid" and len(names) == 1:
        return [plot_curves(frame, names[0], metrics, path)]
    scatter = path.with_name(f"{path.stem}_scatter{path.suffix}")
    return [plot_histograms(frame, metrics, path), plot_scatter_matrix(frame, names, metrics, scatter)]
