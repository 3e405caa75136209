"""The cheap plotting path: the envelope decimation and the step response drawn in the linear plots.

Oracles: the envelope against a brute-force min/max per bucket; the step
response against python-control's ``step_response`` on the same model.
"""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.report.plots import envelope, new_figure, step_response


def test_a_short_series_is_drawn_as_it_is():
    t = np.arange(100.0)
    values = np.sin(t)
    kept_t, kept = envelope(t, values, buckets=50)
    assert kept_t is t and kept is values


@pytest.mark.parametrize("n", [20001, 4001, 12345])
def test_the_envelope_keeps_every_buckets_extrema_in_time_order(n):
    rng = np.random.default_rng(n)
    t = np.linspace(0.0, 2.0, n)
    values = np.cumsum(rng.normal(size=n)) + 50 * (np.arange(n) == n // 3)  # a one-sample spike
    kept_t, kept = envelope(t, values, buckets=500)
    assert len(kept) <= 2 * 500 + 2 < n
    assert np.all(np.diff(kept_t) > 0) and kept_t[0] == t[0] and kept_t[-1] == t[-1]
    assert kept.max() == values.max() and kept.min() == values.min()
    size = -(-n // 500)
    for start in range(0, n, size):  # brute force: each bucket's min and max are among the kept samples
        chunk = slice(start, min(start + size, n))
        inside = (kept_t >= t[chunk][0]) & (kept_t <= t[chunk][-1])
        assert kept[inside].max() == values[chunk].max() and kept[inside].min() == values[chunk].min()


def test_the_step_response_equals_python_controls():
    import control

    from ehspcs_sym.analysis.operating_point import linearise_at

    numeric = linearise_at(None).numeric
    times = np.linspace(0.0, 2.0, 2001)
    ours = step_response(numeric, "U", "v", times)
    i, j = numeric.outputs.index("v"), numeric.inputs.index("U")
    reference = control.step_response(control.ss(numeric.A, numeric.B[:, [j]], numeric.C[[i]], numeric.D[[i]][:, [j]]), T=times)
    expected = np.squeeze(reference.outputs)
    np.testing.assert_allclose(ours, expected, rtol=1e-6, atol=1e-9 * np.abs(expected).max())
    assert np.abs(expected).max() > 0


def test_a_figure_needs_no_pyplot():
    import subprocess
    import sys

    code = ("import sys; from ehspcs_sym.report.plots import new_figure, envelope; import numpy as np; "
            "f = new_figure(4, 3); f.subplots().plot(*envelope(np.arange(9.0), np.arange(9.0))); "
            "from ehspcs_sym.files import figure_png; assert figure_png(f)[:4] == b'\\x89PNG'; "
            "print('matplotlib.pyplot' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"
    assert new_figure(4, 3).get_size_inches().tolist() == [4.0, 3.0]


def test_the_envelope_of_several_lines_keeps_the_extrema_of_each():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 1.0, 9001)
    values = np.column_stack([np.cumsum(rng.normal(size=9001)), np.sin(40 * t)])
    kept_t, kept = envelope(t, values, buckets=300)
    assert kept.shape[1] == 2 and len(kept_t) == len(kept) < 9001
    assert np.array_equal(kept.max(axis=0), values.max(axis=0)) and np.array_equal(kept.min(axis=0), values.min(axis=0))
    rows = np.searchsorted(t, kept_t)
    assert np.array_equal(values[rows], kept)  # the kept rows are samples, unchanged
