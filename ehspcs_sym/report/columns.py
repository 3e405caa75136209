"""Time series drawn through the samples their columns need (first, last, lowest and highest).

A line of 20,000 samples on axes some hundreds of pixels wide puts tens of
samples into every pixel column.  Rasterised without antialiasing, the line
inside a column is the vertical span between the column's lowest and highest
sample, joined to its neighbours through the column's first and last sample;
so those four samples of every column (the M4 aggregation of Jugel et al.,
"M4: a visualization-oriented time series data aggregation", VLDB 2014) draw
the same picture as all of them, and no peak is lost: every column keeps its
extremes exactly, the first and last sample of the series included.

An antialiased line 1.5 pixels wide also shades the neighbouring columns by
where inside its column each stroke runs, so the columns here are a quarter
of a pixel wide (:data:`SUBCOLUMNS`).  Measured on the report's figures
against drawing every sample: whole pixels give a largest difference of 164
of 255 in a channel (3,891 pixels above 32), quarter pixels 42 (174 pixels,
the dense oscillations' antialiasing), keeping 22 % of the samples.  The
columns are those of the axes' own transform at the figure's resolution,
once the axes have their final limits (which the kept samples do not
change: they hold the series' first, last, lowest and highest value).
"""

from __future__ import annotations

import numpy as np


def column_samples(x: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Indices, ascending, of the first, last, lowest and highest sample of every pixel column.

    ``x`` is the pixel abscissa of each sample (non-decreasing, as a time
    axis draws it) and pixel column ``c`` holds ``c <= x < c + 1``.  A tie
    keeps its first sample.  Values that are not all finite are kept whole
    (a gap in a line is drawn where it is).
    """
    values = np.asarray(values, dtype=float)
    n = len(values)
    if n <= 4 or not np.isfinite(values).all() or not np.isfinite(x).all():
        return np.arange(n)
    columns = np.floor(x).astype(np.int64)
    first = np.flatnonzero(np.r_[True, columns[1:] != columns[:-1]])
    last = np.r_[first[1:] - 1, n - 1]
    counts = last - first + 1
    kept = np.zeros(n, dtype=bool)
    kept[first] = kept[last] = True
    for extreme in (np.minimum, np.maximum):  # each column's extreme, then its first sample equal to it
        reached = np.flatnonzero(values == np.repeat(extreme.reduceat(values, first), counts))
        kept[reached[np.searchsorted(reached, first)]] = True
    return np.flatnonzero(kept)


SUBCOLUMNS = 4
"""Columns per pixel: the samples kept are those of columns a quarter of a pixel wide."""


def pixel_abscissae(axis, t: np.ndarray) -> np.ndarray:
    """The display (pixel) x of each time in ``t`` on ``axis`` with its current limits, at the figure's dpi."""
    points = np.column_stack([np.asarray(t, dtype=float), np.zeros(len(t))])
    return axis.transData.transform(points)[:, 0]


def plot_series(axis, t: np.ndarray, values: np.ndarray, **style):
    """``axis.plot(t, values, **style)`` through :func:`column_samples` of columns :data:`SUBCOLUMNS` to the
    pixel: at most four samples a column.  The axes must have their figure's final size and dpi; their limits
    are taken as autoscaling gives them with the whole series (first, last and extremes are kept, so they stay)."""
    (line,) = axis.plot(t, values, **style)
    if len(t) > 4 * SUBCOLUMNS * axis.bbox.width:  # four samples a column or fewer: nothing to gain
        axis.get_xlim()  # autoscale now, with the whole series
        kept = column_samples(SUBCOLUMNS * pixel_abscissae(axis, t), values)
        line.set_data(np.asarray(t)[kept], np.asarray(values)[kept])
    return line
