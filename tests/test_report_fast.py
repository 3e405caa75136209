"""The report's cheaper paths compute what the long way computes and draw what the long way draws.

Oracles: the stage powers of the steady rows against the model's own stage
expressions evaluated by sympy at those rows, and against the samples of the
whole run; the column decimation against a brute-force pass over every column
and against the picture of every sample; the jobs served by the drawing
process against their values computed directly; a figure drawn on the last plot's
figure against a new figure, byte for byte."""

from __future__ import annotations

import os

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis.energy import energy_terms, power_samples, stage_power_rows
from ehspcs_sym.errors import EhspcsError, ModelError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report.parallel import Beside, Drawer
from ehspcs_sym.simulate.run import prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def hold_run():
    system = compile_model(None)
    plant = prepare_plant(system)
    trajectory = simulate(system, SCENARIOS["hold"].with_options(load=70e3, t_end=0.05), plant=plant)
    return system, plant, trajectory


def test_the_stage_powers_of_some_rows_are_those_rows_of_the_samples(hold_run):
    """The steady means of Table 2 need the stage powers of the second half only: the same numbers, to the bit,
    as the samples of the whole run at those rows (each row's power is computed from that row alone)."""
    system, plant, trajectory = hold_run
    terms = energy_terms(system)
    samples = power_samples(system, trajectory, plant.library, terms)
    steady = trajectory.t >= trajectory.t[-1] / 2
    rows = stage_power_rows(system, trajectory.states[steady], trajectory.inputs[steady], plant.library, terms)
    assert set(rows) == {f"P_{name}" for name in system.stage_names}
    for name, values in rows.items():
        assert np.array_equal(values, samples[name][steady])


def test_the_stage_powers_equal_the_models_expressions(hold_run):
    """z^T Q z of each stage's quadratic form against the stage expression itself, lambdified by sympy."""
    system, plant, trajectory = hold_run
    table = np.hstack([trajectory.states, trajectory.inputs])[::50]
    rows = stage_power_rows(system, trajectory.states[::50], trajectory.inputs[::50], plant.library, energy_terms(system))
    values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()}
    variables = [*system.state_symbols, *system.input_symbols]
    for name, power in zip(system.stage_names, system.stage_powers):
        expected = sympy.lambdify(variables, power.xreplace(values), "numpy")(*table.T)
        scale = np.abs(expected).max()
        assert scale > 0 and np.allclose(rows[f"P_{name}"], expected, rtol=1e-12, atol=1e-12 * scale)


# ------------------------------------------------------------------ the column decimation

def _columns_brute_force(x, values):
    """Each pixel column's (lowest, highest, first, last) value, by looping over the samples."""
    found = {}
    for column, value in zip(np.floor(x).astype(int), values):
        low, high, first, _ = found.get(column, (value, value, value, value))
        found[column] = (min(low, value), max(high, value), first, value)
    return found


@pytest.mark.parametrize("n, width", [(20001, 770.3), (5000, 97.0), (123, 1000.0)])
def test_every_column_keeps_its_extremes_first_and_last(n, width):
    """The kept samples of each column have the same lowest, highest, first and last value as all the column's
    samples (so no peak is lost), in time order, the series' first and last sample among them."""
    from ehspcs_sym.report.columns import column_samples

    rng = np.random.default_rng(n)
    t = np.sort(rng.uniform(0.0, 2.0, n))
    values = np.cumsum(rng.normal(size=n)) + 80 * (np.arange(n) == n // 3)  # a one-sample spike
    values[n // 2 : n // 2 + 40] = values[n // 2]  # a flat stretch: ties keep their first sample
    x = 13.7 + t / 2.0 * width
    kept = column_samples(x, values)
    assert np.all(np.diff(kept) > 0) and kept[0] == 0 and kept[-1] == n - 1
    assert len(kept) <= 4 * (int(x[-1]) - int(x[0]) + 1)
    assert _columns_brute_force(x[kept], values[kept]) == _columns_brute_force(x, values)


def test_a_series_with_gaps_is_kept_whole():
    from ehspcs_sym.report.columns import column_samples

    values = np.sin(np.arange(1000.0))
    values[500] = np.nan
    assert np.array_equal(column_samples(np.arange(1000.0) / 50, values), np.arange(1000))


def _drawn(draw_line, t, values):
    """(pixels, axis limits, samples in the line) of one line drawn by ``draw_line(axis, t, values)`` on small axes."""
    import io

    from PIL import Image

    from ehspcs_sym.files import figure_png
    from ehspcs_sym.report.plots import new_figure

    figure = new_figure(4, 2, margins=(0.5, 0.1, 0.3, 0.1))
    axis = figure.subplots()
    line = draw_line(axis, t, values)
    limits = axis.get_xlim(), axis.get_ylim()
    return np.asarray(Image.open(io.BytesIO(figure_png(figure))).convert("RGB")).astype(int), limits, len(line.get_xdata())


def test_the_decimated_line_draws_the_picture_of_every_sample():
    """Oracle: the same axes drawn from every sample.  The limits are the same and the pixels differ only by the
    antialiasing of strokes inside a column (measured: at most 40 of 255 here, in few pixels)."""
    from ehspcs_sym.report.columns import plot_series

    t = np.linspace(0.0, 2.0, 20001)
    values = np.sin(40 * t) * np.exp(-t) + 0.3 * np.sin(900 * t) + 5 * (np.abs(t - 1.3) < 1e-4)  # a one-sample spike
    every, every_limits, _ = _drawn(lambda axis, t, v: axis.plot(t, v, linewidth=1.0)[0], t, values)
    decimated, limits, kept = _drawn(lambda axis, t, v: plot_series(axis, t, v, linewidth=1.0), t, values)
    assert limits == every_limits and kept < len(t) / 2
    difference = np.abs(decimated - every).max(axis=2)
    assert difference.max() <= 64 and (difference > 32).sum() <= 0.002 * difference.size


# ------------------------------------------------------------------ jobs served by the drawing process

def _square_job(job):
    number, _ = job
    if number == 999:
        os._exit(3)
    if number < 0:
        raise ModelError(f"job {number}: refused")
    return os.getpid(), number * number


def _squares():
    """What the drawer's worker prepares: the function that serves a job."""
    return _square_job


def _refused_preparation():
    raise ModelError("model.toml: cannot prepare to draw")


def _half_with_jobs(drawer, count):
    """A worker's half that hands jobs of its own to the drawer: its pid and their keys."""
    keys = [f"own{k}" for k in range(count)]
    for k, key in enumerate(keys):
        drawer.submit(key, (100 + k, b"x" * 200_000))
    return os.getpid(), keys


@pytest.mark.parametrize("fork", [True, False])
def test_jobs_from_the_caller_and_its_worker_are_all_done_once_with_their_values(fork):
    """Oracle: the squares, by key, from both processes, served in the drawer's own process when forked (a 200 kB
    payload each, more than a pipe holds)."""
    with Drawer(_squares, fork=fork) as drawer:
        with Beside(_half_with_jobs, drawer, 3, fork=drawer.forked) as half:
            for k in range(6):
                drawer.submit(f"mine{k}", (k, b"y" * 200_000))
            worker, theirs = half.result()
        done = drawer.results(also=theirs)
    assert (worker != os.getpid()) is fork
    assert {pid != os.getpid() for pid, _ in done.values()} == {fork}
    assert {key: square for key, (_, square) in done.items()} == {**{f"mine{k}": k * k for k in range(6)},
                                                                   **{f"own{k}": (100 + k) ** 2 for k in range(3)}}


@pytest.mark.parametrize("fork", [True, False])
def test_a_failed_job_keeps_its_type_and_message(fork):
    with pytest.raises(ModelError, match="job -2: refused"):
        with Drawer(_squares, fork=fork) as drawer:
            drawer.submit("good", (2, b""))
            drawer.submit("bad", (-2, b""))
            drawer.results()


def test_a_failed_preparation_is_the_error_of_every_job():
    with pytest.raises(ModelError, match="cannot prepare to draw"):
        with Drawer(_refused_preparation, fork=True) as drawer:
            drawer.submit("any", (1, b""))
            drawer.results()


def test_an_unpicklable_job_is_refused_where_it_is_submitted():
    with Drawer(_squares, fork=True) as drawer:
        with pytest.raises(Exception, match="pickle"):
            drawer.submit("lambda", (1, lambda: None))
        drawer.submit("one", (1, b""))
        assert {key: square for key, (_, square) in drawer.results().items() if key != "lambda"} == {"one": 1}


def test_a_drawer_that_dies_is_an_error_naming_its_exit_code():
    with pytest.raises(EhspcsError, match="exit code 3"):
        with Drawer(_squares, fork=True) as drawer:
            drawer.submit("exit", (999, b""))  # the worker ends without answering
            drawer.results()



@pytest.mark.parametrize("fork", [True, False])
def test_a_closed_drawer_ends_on_its_own_and_takes_no_more_jobs(fork):
    """:meth:`Drawer.close` after the results: the worker ends by itself (before the block is left), and a job
    submitted after it is refused in one line, the results kept."""
    with Drawer(_squares, fork=fork) as drawer:
        drawer.submit("two", (2, b""))
        assert {key: square for key, (_, square) in drawer.results().items()} == {"two": 4}
        drawer.close()
        process = drawer._process
        if fork:
            process.join(30)
            assert process.exitcode == 0
        with pytest.raises(EhspcsError, match=r"\('three'\) was submitted after the drawer was closed"):
            drawer.submit("three", (3, b""))
        drawer.close()  # a second close changes nothing
    assert drawer._process is None or not fork

# ------------------------------------------------------------------ figures drawn on the figure of the last plot

def _energy(seed, stages, paper):
    from ehspcs_sym.report.plots import EnergyPlot

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 2.0, 3001)
    powers = tuple((f"stage {k}", np.cumsum(rng.normal(size=t.size)) * 10.0 ** (seed % 3)) for k in range(stages))
    shares = tuple((f"stage_{k}", 100.0 - 9 * k * seed) for k in range(stages))
    return EnergyPlot(t, powers, shares, tuple(90.0 - 5 * k for k in range(stages)) if paper else None, f"run {seed}")


def _panels(seed, count):
    from ehspcs_sym.report.plots import PanelsPlot

    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 2001)
    panels = [(f"({k}) signal", "V", np.cumsum(rng.normal(size=t.size)) * 10.0 ** k) for k in range(count - 1)]
    panels.append(("position and command", "m", np.column_stack([np.sin(7 * t + seed), np.cos(3 * t)])))
    return PanelsPlot(t, tuple(panels), f"panels {seed}")


def test_a_figure_drawn_on_the_last_plots_figure_is_the_same_as_on_a_new_one():
    """Oracle: each plot drawn on a new figure.  One painter draws them in an order that changes the number of
    stages, the paper's bars, the scale and the panels, forwards and backwards: the same PNG bytes."""
    from ehspcs_sym.report.figures import Painter

    plots = [_energy(1, 4, True), _energy(2, 3, False), _panels(4, 3), _panels(5, 3)]
    fresh = [plot.png() for plot in plots]
    for order in (plots, plots[::-1]):
        painter = Painter()
        drawn = {id(plot): painter(plot) for plot in order}
        assert [drawn[id(plot)] for plot in plots] == fresh


def test_a_prepared_painter_draws_what_a_new_figure_draws():
    """Oracle: each plot on a new figure.  The drawing process's painter has the report's layouts made before
    its first plot (an energy figure, a Fig. 8 analogue of REPORT_PANELS panels): the same PNG bytes."""
    from ehspcs_sym.report.figures import REPORT_PANELS, prepared_painter

    plots = [_energy(3, 4, True), _panels(6, REPORT_PANELS), _energy(7, 3, False)]
    painter = prepared_painter()
    assert [painter(plot) for plot in plots] == [plot.png() for plot in plots]


_DRAWER_IMPORTS = """
import sys
import numpy as np
from ehspcs_sym.report import parallel
from ehspcs_sym.report.figures import EnergyPlot, prepared_painter

HEAVY = ("sympy", "scipy", "ehspcs_sym.simulate.run")  # (CasADi: imported by the fit when it runs, see test_report_lean_imports)

def prepare():
    painter = prepared_painter()
    return lambda plot: (painter(plot), [m for m in HEAVY if m in sys.modules], "matplotlib" in sys.modules)

t = np.linspace(0.0, 2.0, 501)
plot = EnergyPlot(t, (("electric input", np.sin(t)),), (("electric_input", 100.0),), None, "a run")
with parallel.Drawer(prepare, fork=True) as drawer:
    import ehspcs_sym.report.report  # the caller imports the rest meanwhile
    drawer.submit("energy.png", plot)
    png, imported, drawing = drawer.results()["energy.png"]
print(png == plot.png(), imported, drawing, [m for m in HEAVY if m in sys.modules] == list(HEAVY))
"""


def test_the_drawing_process_never_imports_the_derivation():
    """The drawer is forked before the caller's heavy imports and draws from numpy arrays: in a new process,
    after the caller imported the report (sympy, scipy, the simulation), the drawer has none of them,
    has matplotlib, and draws the bytes the caller draws."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _DRAWER_IMPORTS], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-500:]
    assert done.stdout.split() == ["True", "[]", "True", "True"]
