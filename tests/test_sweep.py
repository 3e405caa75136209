"""Sweeps without a cluster: the points, one point's evaluation against the physics, the store, the plots, the CLI's refusals."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import stats

from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, metric_columns, prepare, settle_time
from ehspcs_sym.sweep.points import (
    Distribution, MonteCarlo, SweepError, grid_points, parse_axis, parse_distribution, sample_points,
)
from ehspcs_sym.sweep.store import Manifest, output_target, write_table

HOLD = scenario("hold").with_options(load=1000.0, t_end=0.05)
HOLD_STATUS = "unsettled"  # at 0.05 s the 1 kN load still pushes the piston back, the drive on its rail


@pytest.fixture(scope="module")
def prepared():
    return prepare(ModelSpec.from_file().system())


# --- points ---------------------------------------------------------------------------------------

def test_axis_lists_ranges_and_log_ranges():
    assert parse_axis("R_w=1,2.5,4") == ("R_w", (1.0, 2.5, 4.0))
    assert parse_axis("R_w=0:1:5") == ("R_w", (0.0, 0.25, 0.5, 0.75, 1.0))
    name, values = parse_axis("R_p=1e8:1e11:4:log")
    assert name == "R_p" and np.allclose(values, [1e8, 1e9, 1e10, 1e11], rtol=1e-14)


@pytest.mark.parametrize("text, fragment", [
    ("R_w", "expected NAME="), ("R_w=1,x", "not a number"), ("R_w=1:2", "start:stop:num"),
    ("R_w=-1:2:3:log", "positive"), ("R_w=1:2:0", "at least 1"), ("status=1,2", "column of the result"),
    ("R_w=1,inf", "not finite"),
])
def test_bad_axes_are_refused_naming_the_flag(text, fragment):
    with pytest.raises(SweepError, match=fragment) as error:
        parse_axis(text)
    assert "--grid" in str(error.value)


def test_grid_is_the_cartesian_product_first_axis_slowest():
    points = grid_points({"a": [1, 2], "b": [10, 20, 30]})
    assert points.values.tolist() == [[1, 10], [1, 20], [1, 30], [2, 10], [2, 20], [2, 30]]
    assert points.axes == ((1.0, 2.0), (10.0, 20.0, 30.0)) and len(points) == 6


def test_distributions_parse_and_refuse():
    assert parse_distribution("R_w=uniform(1, 2)") == ("R_w", Distribution("uniform", 1.0, 2.0))
    assert parse_distribution("I_c=lognormal(5,0.1)")[1].kind == "lognormal"
    for text in ("R_w=uniform(2,1)", "R_w=normal(0,0)", "R_w=beta(1,2)", "R_w=uniform(1)"):
        with pytest.raises(SweepError):
            parse_distribution(text)


def test_latin_hypercube_puts_one_point_in_every_stratum_of_every_parameter():
    """Stratification, checked with scipy.stats' own distribution functions (an oracle independent of ndtri)."""
    plan = {"a": Distribution("uniform", 2.0, 5.0), "b": Distribution("normal", 1.0, 0.5),
            "c": Distribution("lognormal", 0.3, 0.2)}
    n = 64
    points = sample_points(MonteCarlo(n, plan, seed=7, method="lhs"))
    cdfs = [stats.uniform(2.0, 3.0).cdf, stats.norm(1.0, 0.5).cdf, stats.lognorm(0.2, scale=math.exp(0.3)).cdf]
    for j, cdf in enumerate(cdfs):
        strata = np.floor(cdf(points.values[:, j]) * n).astype(int)
        assert sorted(strata) == list(range(n))
    again = sample_points(MonteCarlo(n, plan, seed=7, method="lhs"))
    assert np.array_equal(points.values, again.values)


def test_random_sampling_follows_the_distribution_and_the_seed():
    plan = {"a": Distribution("normal", 3.0, 2.0)}
    points = sample_points(MonteCarlo(4000, plan, seed=1))
    assert stats.kstest(points.values[:, 0], stats.norm(3.0, 2.0).cdf).pvalue > 1e-3
    assert not np.array_equal(points.values, sample_points(MonteCarlo(4000, plan, seed=2)).values)


# --- one point ------------------------------------------------------------------------------------

def test_a_plant_prepared_at_other_values_gives_the_same_run():
    """The compiled library and state space are per structure: a run takes its values from its own system."""
    base = compile_model()
    changed = compile_model(None, {"R_w": 2.5, "I_c": 300.0})
    shared = simulate(changed, HOLD, SimulateOptions(), prepare_plant(base))
    alone = simulate(changed, HOLD)
    assert np.array_equal(shared.states, alone.states) and np.array_equal(shared.inputs, alone.inputs)
    default = simulate(base, HOLD)
    assert not np.allclose(default.states, alone.states)


def test_an_invalid_point_is_an_error_row_with_nan_metrics(prepared):
    row = evaluate_point(prepared, {"R_g1": -1.0}, RunSettings(HOLD))
    assert row["status"] == "error" and "'R_g1' (hydraulic_line 'line_hp': flow resistance) must not be negative" in row["message"]
    assert all(math.isnan(row[c]) for c in metric_columns(prepared.stage_names))


def test_a_controller_that_cannot_be_designed_is_an_error_row_not_unstable(prepared):
    """I_w = 10 H: the reduced velocity model is not damped; simulate says so at t = 0, the run never starts."""
    row = evaluate_point(prepared, {"I_w": 10.0}, RunSettings(HOLD))
    assert row["status"] == "error" and "cannot be designed" in row["message"]
    assert math.isnan(row["energy_in_J"])


def test_a_point_whose_powers_overflow_is_an_error_row_in_the_words_of_energy(prepared, capsys):
    """I_c = 1e300: the run finishes, but its powers overflow; energy --set refuses it, so the row is no ok row
    with NaN energies (it was: energy_supplied_J 0, every other energy NaN)."""
    short = scenario("step").with_options(t_end=0.05)
    row = evaluate_point(prepared, {"I_c": 1e300}, RunSettings(short))
    assert row["status"] == "error" and row["message"].startswith("numbers overflow or go non-finite (")
    assert math.isnan(row["energy_supplied_J"])
    assert main(["energy", "--set", "I_c=1e300", "--t-end", "0.05"]) == 2
    assert capsys.readouterr().err == f"ehspcs-gen: error: {row['message']}\n"
    assert evaluate_point(prepared, {"I_c": 150.0}, RunSettings(short))["status"] == "ok"


def test_current_and_pressure_maxima_are_those_of_the_states(prepared):
    """Motor current = flux linkage / inductance (P1/I_w); chamber pressures = volume / capacitance."""
    values = {"R_w": 2.0, "C_c1": 1.2e-13}
    row = evaluate_point(prepared, values, RunSettings(HOLD))
    system = compile_model(None, values)
    trajectory = simulate(system, HOLD)
    p = system.graph.parameter_values
    names = [s.name for s in system.states]
    state = {n: trajectory.states[:, names.index(n)] for n in names}
    assert row["status"] == HOLD_STATUS
    assert row["max_abs_i_A"] == pytest.approx(np.abs(state["P1"] / p["I_w"]).max(), rel=1e-12)
    pressures = [state["V2"] / p["C_a"], state["V3"] / p["C_c1"], state["V4"] / p["C_b"], state["V5"] / p["C_c2"]]
    assert row["max_p_Pa"] == pytest.approx(np.max(pressures), rel=1e-12)
    assert row["max_abs_U_V"] == pytest.approx(np.abs(trajectory.input("U")).max(), rel=1e-15)
    assert row["final_error_m"] == pytest.approx(trajectory.x_ref[-1] - trajectory.output("x")[-1], rel=1e-12)


def test_settle_time_is_when_the_error_enters_the_band_for_good(prepared):
    step = scenario("step").with_options(t_end=1.5)
    trajectory = simulate(compile_model(), step)
    settled = settle_time(trajectory)
    band = 0.02 * step.x_step
    error = np.abs(trajectory.x_ref - trajectory.output("x"))
    after = trajectory.t >= step.t_step + settled - 1e-12
    assert 0 < settled < 0.75 and np.all(error[after] <= band)
    assert error[np.flatnonzero(after)[0] - 1] > band


def test_a_run_that_ends_before_the_step_has_no_settle_time_and_says_why(prepared):
    """The tester's --t-end 0.5 with the step at 0.75 s: settle_time_s was 0 ("settled at once")."""
    row = evaluate_point(prepared, {"R_w": 1.5}, RunSettings(scenario("step").with_options(t_end=0.3)))
    assert row["status"] == "ok" and math.isnan(row["settle_time_s"])
    assert "settle_time_s is NaN: the run ends at 0.3 s, before the command's step at 0.75 s" in row["message"]


def test_a_run_whose_error_oscillates_and_grows_is_not_ok(prepared):
    """The tester's R_w = 0: the row's own message said "unstable: the position error oscillates and grows"
    under status ok; the loop-health verdict now makes it ``oscillating``, with the run's metrics."""
    row = evaluate_point(prepared, {"R_w": 0.0}, RunSettings(scenario("step")))
    assert row["status"] == "oscillating" and "oscillates and grows" in row["message"]
    assert math.isfinite(row["energy_in_J"])
    settled = evaluate_point(prepared, {"R_w": 1.5}, RunSettings(scenario("step").with_options(t_end=1.5)))
    assert settled["status"] == "ok"


def test_the_interval_gramian_gives_every_power_of_a_run_at_once():
    """sum_k z_k^T W_Q z_k = sum(Q * X): against the per-form weights and a fine quadrature of X itself."""
    from scipy.integrate import simpson
    from scipy.linalg import expm

    from ehspcs_sym.analysis.energy import interval_gramian, interval_weights

    generator = np.array([[-2.0e4, 3.0e3, 1.0], [-3.0e3, -1.0, 0.5], [0.0, 0.0, 0.0]])
    z = np.random.default_rng(3).normal(size=(50, 3))
    gram, h = z.T @ z, 1e-3
    x = interval_gramian(generator, gram, h)
    grid = np.linspace(0.0, h, 20001)
    reference = simpson(np.array([expm(generator * t) @ gram @ expm(generator.T * t) for t in grid]), x=grid, axis=0)
    np.testing.assert_allclose(x, reference, rtol=1e-7, atol=1e-12 * np.abs(reference).max())
    forms = [np.array([[1.0, 0.2, 0.0], [0.2, 3.0, 0.1], [0.0, 0.1, 0.5]]), np.diag([0.0, 0.0, 1.0])]
    for q, w in zip(forms, interval_weights(generator, forms, h)):
        assert np.sum(q * x) == pytest.approx(np.einsum("ki,ij,kj->", z, w, z), rel=1e-12)


# --- store, plots, CLI ----------------------------------------------------------------------------

def test_output_target_and_a_csv_round_trip(tmp_path):
    import pandas

    with pytest.raises(SweepError, match="parquet or .csv"):
        output_target(tmp_path / "rows.txt")
    frame = pandas.DataFrame({"R_w": [0.1, 1 / 3], "status": ["ok", "error"], "energy_in_J": [math.pi, math.nan]})
    for suffix in (".csv", ".parquet"):
        target = output_target(tmp_path / f"rows{suffix}")
        write_table(frame, target)
        back = pandas.read_csv(target.path) if suffix == ".csv" else pandas.read_parquet(target.path)
        assert back["R_w"].tolist() == [0.1, 1 / 3] and back["energy_in_J"][0] == math.pi
        assert math.isnan(back["energy_in_J"][1])


def test_a_manifest_of_another_sweep_is_refused(tmp_path):
    import pandas

    target = output_target(tmp_path / "rows.parquet")
    manifest = Manifest.start(target, "sweep-a", 3, resume=False)
    manifest.record(0, pandas.DataFrame({"sample": [0]}))
    assert Manifest.start(target, "sweep-a", 3, resume=True).done == {0: "batch-000000.parquet"}
    with pytest.raises(SweepError, match="different sweep"):
        Manifest.start(target, "sweep-b", 3, resume=True)
    assert Manifest.start(target, "sweep-a", 3, resume=False).done == {}


def test_plots_for_grids_and_samples(tmp_path):
    import pandas

    from ehspcs_sym.report.sweep_plots import plot_sweep

    points = grid_points({"R_w": [1, 2, 3], "I_c": [100, 200]})
    frame = pandas.DataFrame({"R_w": points.values[:, 0], "I_c": points.values[:, 1],
                              "status": ["ok"] * 5 + ["error"], "energy_in_J": np.arange(6.0)})
    written = plot_sweep(frame, ["R_w", "I_c"], "grid", ["energy_in_J"], tmp_path / "grid.png")
    written += plot_sweep(frame[frame.I_c == 100], ["R_w"], "grid", ["energy_in_J"], tmp_path / "line.png")
    written += plot_sweep(frame, ["R_w", "I_c"], "samples", ["energy_in_J"], tmp_path / "mc.png")
    assert [p.name for p in written] == ["grid.png", "line.png", "mc.png"]
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in written)
    with pytest.raises(SweepError, match="not a column"):
        plot_sweep(frame, ["R_w", "I_c"], "grid", ["nope"], tmp_path / "x.png")


@pytest.mark.parametrize("flags, fragment", [
    (["--grid", "R_w=1,2", "--sample", "3", "--dist", "R_w=uniform(1,2)"], "either --grid"),
    (["--sample", "3"], "at least one --dist"),
    (["--grid", "nope=1,2"], "not a parameter"),
    (["--grid", "R_w=1,2", "--lhs"], "go with --sample"),
    (["--grid", "R_w=1", "--grid", "R_w=2"], "--grid R_w: given twice"),
    (["--sample", "3", "--dist", "R_w=uniform(1,2)", "--dist", "R_w=uniform(1,3)"], "--dist R_w: given twice"),
])
def test_cli_refuses_bad_sweeps_in_one_line_before_starting_workers(flags, fragment, tmp_path, capsys):
    assert main(["sweep", *flags, "--out", str(tmp_path / "rows.csv")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "rows.csv").exists()


def test_drive_limits_without_their_outputs_are_refused_up_front_as_energy_refuses_them(tmp_path, capsys):
    """No i_max value gives the model the outputs i and omega: refused before the cluster starts, in energy's
    words (every point was an error row)."""
    from pathlib import Path

    text = (Path(__file__).parent / "data" / "models" / "pump_cylinder_limits.toml").read_text()
    model = tmp_path / "pc_noout.toml"
    model.write_text("".join(line for line in text.splitlines(keepends=True) if not line.startswith(("i = ", "omega = "))))
    assert main(["energy", str(model), "--t-end", "0.05"]) == 2
    refusal = capsys.readouterr().err
    assert "need the measured outputs i (motor current) and omega (motor speed)" in refusal
    assert main(["sweep", str(model), "--grid", "i_max=5,10", "--t-end", "0.05", "--workers", "1",
                 "--out", str(tmp_path / "rows.csv")]) == 2
    assert capsys.readouterr().err == refusal
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pc_noout.toml"]


# --- the worker plugin, without a cluster ---------------------------------------------------------

class _Worker:
    def __init__(self, directory):
        self.local_directory = str(directory)


def _library_of(system, platform=None):
    import hashlib

    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.sweep.engine import CompiledLibrary, platform_tag

    compiled = build_library(system)
    data = compiled.path.read_bytes()
    return CompiledLibrary(hashlib.sha256(data).hexdigest(), compiled.prefix, platform or platform_tag(), data)


def test_the_plugin_loads_the_shipped_library_bytes(tmp_path):
    from ehspcs_sym.sweep.engine import ModelPlugin

    spec = ModelSpec.from_file()
    plugin = ModelPlugin(spec, _library_of(spec.system()))
    plugin.setup(_Worker(tmp_path))
    prepared = plugin.prepared()
    assert prepared.plant.library.path.parent.parent == tmp_path / "ehspcs"
    assert prepared.plant.library.path.read_bytes() == plugin.library.data
    assert plugin.prepared() is prepared  # once per worker
    assert evaluate_point(prepared, {"R_w": 2.0}, RunSettings(HOLD))["status"] == HOLD_STATUS


def test_a_worker_of_another_platform_compiles_the_library_itself(tmp_path):
    from ehspcs_sym.sweep.engine import ModelPlugin

    spec = ModelSpec.from_file()
    library = replace(_library_of(spec.system(), platform="other-os-arch-libc"), data=b"not a library")
    plugin = ModelPlugin(spec, library)
    plugin.setup(_Worker(tmp_path))
    prepared = plugin.prepared()
    assert not (tmp_path / "ehspcs").exists()  # the shipped bytes were not used
    assert evaluate_point(prepared, {"R_w": 2.0}, RunSettings(HOLD))["status"] == HOLD_STATUS


def test_progress_goes_to_stderr(capsys):
    from ehspcs_sym.sweep.engine import Progress

    progress = Progress(20, enabled=True)
    for _ in range(4):
        progress.advance(5, 1)
    err = capsys.readouterr().err
    assert err.splitlines()[-1].endswith("100% 20/20 points, 4 failed") and capsys.readouterr().out == ""


def test_a_grid_table_as_an_xarray_dataset():
    import pandas

    from ehspcs_sym.sweep.api import grid_dataset

    points = grid_points({"R_w": [1.0, 2.0], "I_c": [100.0, 200.0, 300.0]})
    frame = pandas.DataFrame({"R_w": points.values[:, 0], "I_c": points.values[:, 1], "sample": range(6),
                              "status": ["ok"] * 6, "message": [""] * 6, "energy_in_J": np.arange(6.0)})
    dataset = grid_dataset(frame, ["R_w", "I_c"])
    assert dict(dataset.sizes) == {"R_w": 2, "I_c": 3}
    assert dataset["energy_in_J"].sel(R_w=2.0, I_c=100.0).item() == 3.0
    assert "message" not in dataset
    with pytest.raises(SweepError, match="not a grid"):
        grid_dataset(pandas.concat([frame, frame]), ["R_w", "I_c"])


def test_a_row_that_settled_into_the_band_does_not_say_not_settled():
    """tests/data/models/motor_friction_nonlinear.toml, vc = 0.01, --load 200 --t-end 1.1: settle_time_s 0.306 (the 2 %
    band, 60 um) while the error at the end is 1.91 um; the row said "not settled: ... (more than 1 um)"."""
    prepared = prepare(ModelSpec.from_file("tests/data/models/motor_friction_nonlinear.toml").system())
    row = evaluate_point(prepared, {"vc": 0.01}, RunSettings(scenario("step").with_options(load=200.0, t_end=1.1)))
    assert row["settle_time_s"] == pytest.approx(0.3061, abs=2e-3) and abs(row["final_error_m"]) > 1e-6
    assert "not settled" not in row["message"]
    assert row["message"].startswith("settled into the 2 % band at 0.306 s (settle_time_s); the error at the end, 1.91 um, "
                                     "is more than the 1 um of a held position"), row["message"]


def test_an_out_whose_manifest_cannot_be_written_is_refused_naming_the_out_path(capsys):
    """--out /proc/x.parquet: the refusal named /proc/x.parquet.manifest.json, a file the user never gave."""
    assert main(["sweep", "--grid", "R_w=1.5", "--t-end", "0.01", "--workers", "1", "--out", "/proc/x.parquet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("ehspcs-gen: error: /proc/x.parquet: cannot write: "), err
    assert err.count("\n") == 1
