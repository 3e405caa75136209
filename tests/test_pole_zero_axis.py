"""The pole-zero panel's symlog axes: every pole and zero off 0 on the logarithmic part, tick labels apart."""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.report.figures import pole_zero_scales, symlog_threshold
from ehspcs_sym.report.rendering import plain_log_labels


def test_threshold_values():
    assert symlog_threshold(np.array([-0.125, 0.0])) == pytest.approx(0.1)
    assert symlog_threshold(np.array([-3e-3, -2e5, np.nan])) == pytest.approx(1e-3)
    assert symlog_threshold(np.array([-3.0, -2e5])) == 1.0
    assert symlog_threshold(np.array([0.0, 0.0])) == 1.0 and symlog_threshold(np.array([])) == 1.0


@pytest.mark.parametrize("real", [[-0.125], [-0.125, -0.5], [-1e-4, -3e-3], [-2.0, -1e3, 0.0], [-0.3, 0.02],
                                  [-2e6, -1e5, -1e3, -30.0, -20.0, -0.03, 0.0]])  # the last: the paper model's span
def test_tick_labels_of_the_real_axis_do_not_overlap(real):
    """With the old linear range of 1 a single pole at -1/8 gave ticks only at the axis' ends and 0, the right
    end's label over the 0's."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(6.3, 3.5), dpi=100)
    FigureCanvasAgg(figure)
    axes = figure.subplots()
    figure.subplots_adjust(left=0.08, right=0.92)  # axes 5.3 in wide, as the report's panel
    axes.scatter(real, np.zeros(len(real)))
    axes.axvline(0.0)
    pole_zero_scales(axes, np.asarray(real, dtype=complex))
    plain_log_labels(axes)  # as the report's panel
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    low, high = axes.get_xlim()
    boxes = [t.get_window_extent(renderer) for t, x in zip(axes.get_xticklabels(), axes.get_xticks())
             if t.get_text() and low <= x <= high]
    assert len(boxes) >= 2
    for a, b in zip(boxes, boxes[1:]):
        assert a.x1 < b.x0, [t.get_text() for t in axes.get_xticklabels()]
