"""The command-line contract of ``ehspcs-gen sweep``: refusals in one line before any work, and no file the
sweep did not write is ever replaced or removed.

The cluster is never started here: a refusal must come before it, and where the batches must run they
run on a stand-in client that evaluates nothing (``run_batches`` replaced).
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.sweep.points import SweepError
from ehspcs_sym.sweep.store import MANIFEST_FORMAT, Manifest, output_target
from tests.test_textbook import RLC  # the README's model: no input U, no outputs x and v

GRID = ["sweep", "--grid", "R_w=1,2", "--t-end", "0.01", "--workers", "1"]


class _Client:
    """Stands in for a distributed.Client: one worker thread, nothing else."""

    def nthreads(self):
        return {"worker": 1}


@pytest.fixture
def no_work(monkeypatch):
    """Any step past the refusals (deriving the model, starting the cluster) fails the test."""
    import ehspcs_sym.sweep.api as api
    import ehspcs_sym.sweep.engine as engine

    def started(*args, **kwargs):
        raise AssertionError("the sweep started work before refusing")

    monkeypatch.setattr(api, "_plan", started)
    monkeypatch.setattr(engine, "dask_client", started)


@pytest.fixture
def no_cluster(monkeypatch):
    """Starting the cluster (or any point) fails the test: the model may be derived, nothing run."""
    import ehspcs_sym.sweep.engine as engine

    def started(*args, **kwargs):
        raise AssertionError("the sweep started its cluster before refusing")

    monkeypatch.setattr(engine, "dask_client", started)


@pytest.fixture
def fake_cluster(monkeypatch):
    """A stand-in cluster whose batches are given by the test (``fake_cluster.batches = callable``)."""
    import ehspcs_sym.sweep.engine as engine

    @contextmanager
    def client(workers, scheduler, **options):
        yield _Client()

    class Runs:
        batches = None

    def run_batches(client, spec, library, points, todo, settings, stage_names, on_result, retries=2, **options):
        Runs.batches(points, todo, stage_names, on_result)

    monkeypatch.setattr(engine, "dask_client", client)
    monkeypatch.setattr(engine, "run_batches", run_batches)
    return Runs


def _one_line_refusal(capsys, fragment: str) -> str:
    captured = capsys.readouterr()
    assert fragment in captured.err, captured.err
    assert captured.err.count("\n") == 1 and "Traceback" not in captured.err
    return captured.err


# --- 1. a parts folder or manifest the sweep did not write --------------------------------------------

def test_a_users_parts_folder_is_refused_and_kept(tmp_path, capsys, no_work):
    parts = tmp_path / "up.parquet.parts"
    parts.mkdir()
    (parts / "notes.txt").write_text("precious\n")
    assert main([*GRID, "--out", str(tmp_path / "up.parquet")]) == 2
    _one_line_refusal(capsys, "up.parquet.parts: not written by a sweep")
    assert (parts / "notes.txt").read_text() == "precious\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["up.parquet.parts"]


def test_a_users_manifest_is_refused_and_kept(tmp_path, capsys, no_work):
    manifest = tmp_path / "up2.parquet.manifest.json"
    manifest.write_text('{"mine":1}\n')
    assert main([*GRID, "--out", str(tmp_path / "up2.parquet")]) == 2
    _one_line_refusal(capsys, "up2.parquet.manifest.json: not written by a sweep")
    assert manifest.read_text() == '{"mine":1}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["up2.parquet.manifest.json"]


def test_a_users_file_among_the_sweeps_own_parts_is_refused(tmp_path):
    import pandas

    target = output_target(tmp_path / "rows.parquet")
    Manifest.start(target, "sweep-a", 2, resume=False).record(0, pandas.DataFrame({"sample": [0]}))
    (target.parts / "mine.txt").write_text("keep")
    for resume in (False, True):
        with pytest.raises(SweepError, match="mine.txt, which are not part files"):
            Manifest.start(target, "sweep-a", 2, resume=resume)
    assert (target.parts / "mine.txt").read_text() == "keep" and (target.parts / "batch-000000.parquet").is_file()


def test_the_sweeps_own_leftovers_are_replaced(tmp_path):
    """A manifest with the sweep's marker and its parts are the sweep's own: a new run starts afresh."""
    import pandas

    target = output_target(tmp_path / "rows.parquet")
    Manifest.start(target, "sweep-a", 2, resume=False).record(1, pandas.DataFrame({"sample": [1]}))
    assert json.loads(target.manifest.read_text())["format"] == MANIFEST_FORMAT
    fresh = Manifest.start(target, "sweep-b", 2, resume=False)
    assert fresh.done == {} and list(target.parts.iterdir()) == []
    assert json.loads(target.manifest.read_text())["sweep"] == "sweep-b"
    fresh.remove()
    assert not target.parts.exists() and not target.manifest.exists()


def test_an_empty_parts_folder_without_manifest_is_taken_over(tmp_path):
    target = output_target(tmp_path / "rows.csv")
    target.parts.mkdir()
    Manifest.start(target, "sweep-a", 1, resume=False).remove()
    assert list(tmp_path.iterdir()) == []


def test_a_symlinked_parts_folder_is_refused(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "rows.csv.parts").symlink_to(elsewhere)
    with pytest.raises(SweepError, match="symlink or not a folder"):
        output_target(tmp_path / "rows.csv")


# --- 18. an interrupted sweep leaves nothing when nothing can be resumed --------------------------

def test_ctrl_c_before_any_batch_leaves_no_manifest_and_no_parts(tmp_path, capsys, fake_cluster):
    def interrupted(points, todo, stage_names, on_result):
        assert (tmp_path / "rows.parquet.manifest.json").is_file()  # the manifest is written first
        raise KeyboardInterrupt

    fake_cluster.batches = interrupted
    assert main([*GRID, "--batch", "1", "--out", str(tmp_path / "rows.parquet")]) == 130
    assert list(tmp_path.iterdir()) == []


def test_ctrl_c_after_a_batch_keeps_what_resume_uses(tmp_path, capsys, fake_cluster):
    from ehspcs_sym.sweep.engine import failed_batch

    def interrupted(points, todo, stage_names, on_result):
        on_result(todo[0], failed_batch(points, todo[0], stage_names, "stand-in"))
        raise KeyboardInterrupt

    fake_cluster.batches = interrupted
    assert main([*GRID, "--batch", "1", "--out", str(tmp_path / "rows.parquet")]) == 130
    recorded = json.loads((tmp_path / "rows.parquet.manifest.json").read_text())
    assert recorded["done"] == {"0": "batch-000000.parquet"}
    assert [p.name for p in (tmp_path / "rows.parquet.parts").iterdir()] == ["batch-000000.parquet"]


# --- 4. --out naming a folder ---------------------------------------------------------------------

def test_out_with_a_trailing_slash_is_refused(tmp_path, capsys, no_work):
    assert main([*GRID, "--out", str(tmp_path / "out.parquet") + "/"]) == 2
    _one_line_refusal(capsys, "a trailing slash names a folder")
    assert list(tmp_path.iterdir()) == []


# --- 2, 3, 5, 8. refused before any point runs ---------------------------------------------------

def test_a_metric_that_is_no_column_is_refused_before_any_point(tmp_path, capsys, no_cluster):
    out, plot = tmp_path / "b2.csv", tmp_path / "b2.png"
    assert main(["sweep", "--sample", "3", "--dist", "R_w=uniform(1,2)", "--t-end", "0.01", "--out", str(out),
                 "--plot", str(plot), "--metric", "energy_in_J", "--metric", "nonexistent"]) == 2
    err = _one_line_refusal(capsys, "--metric nonexistent: not a metric column")
    assert "efficiency_pump_output" in err  # the valid ones, with the model's stages
    assert list(tmp_path.iterdir()) == []


def test_out_and_plot_naming_one_file_are_refused_at_once(tmp_path, capsys, no_work):
    same = tmp_path / "same.csv"
    with pytest.raises(SystemExit) as exited:  # a usage error, from the parser's check of simulate and energy
        main([*GRID, "--out", str(same), "--plot", str(same)])
    assert exited.value.code == 2
    _one_line_refusal(capsys, f"--out and --plot name the same file {str(same)!r}")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("count", ["0", "00"])
def test_a_batch_of_no_points_is_refused(count, tmp_path, capsys, no_work):
    assert main([*GRID, "--batch", count, "--out", str(tmp_path / "b.parquet")]) == 2
    _one_line_refusal(capsys, "--batch 0: needs at least one point per task")
    assert list(tmp_path.iterdir()) == []




def test_a_model_the_scenario_cannot_run_is_refused_as_simulate_refuses_it(tmp_path, capsys, no_cluster):
    model = tmp_path / "rlc.toml"
    model.write_text(RLC)
    assert main(["simulate", str(model)]) == 2
    expected = capsys.readouterr().err
    assert "missing: U, x, v" in expected  # the oracle: simulate's own refusal
    assert main(["sweep", str(model), "--grid", "R=1,2", "--out", str(tmp_path / "q.csv")]) == 2
    assert _one_line_refusal(capsys, "missing: U, x, v") == expected
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rlc.toml"]



# --- 12, 15. the figures: one named file, no library warnings -----------------------------------------

def _rows_with_nan(column: str):
    """A stand-in for the cluster's batches: ``ok`` rows whose metrics are constant, ``column`` NaN at every point
    (a metric the model would not define, or a run that never settles)."""
    def batches(points, todo, stage_names, on_result):
        from ehspcs_sym.sweep.evaluate import metric_columns

        for batch in todo:
            count = batch.stop - batch.start
            table = {n: list(points.values[batch.start:batch.stop, j]) for j, n in enumerate(points.names)}
            table.update(sample=list(range(batch.start, batch.stop)), status=["ok"] * count, message=[""] * count)
            table.update({c: [1.5] * count for c in metric_columns(stage_names)})
            table[column] = [float("nan")] * count
            on_result(batch, table)
    return batches


def test_monte_carlo_figures_go_to_the_one_named_file(tmp_path, capsys, fake_cluster):
    fake_cluster.batches = _rows_with_nan("max_p_Pa")
    (tmp_path / "m_scatter.png").write_text("userdata")
    assert main(["sweep", "--sample", "3", "--dist", "R_w=uniform(1,2)", "--t-end", "0.01", "--workers", "1",
                 "--out", str(tmp_path / "m.csv"), "--plot", str(tmp_path / "m.png"), "--metric", "energy_in_J"]) == 0
    assert (tmp_path / "m_scatter.png").read_text() == "userdata"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv", "m.png", "m_scatter.png"]
    assert (tmp_path / "m.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {tmp_path / 'm.png'}" in capsys.readouterr().err


@pytest.mark.parametrize("kind, names", [("samples", ["R_w"]), ("grid", ["R_w"]), ("grid", ["R_w", "I_c"])])
def test_constant_and_empty_columns_draw_without_library_warnings(kind, names, tmp_path):
    import warnings

    import pandas

    from ehspcs_sym.report.sweep_plots import sweep_figures

    frame = pandas.DataFrame({"R_w": [1.0, 1.0, 2.0, 2.0], "I_c": [100.0, 200.0, 100.0, 200.0], "status": ["ok"] * 4,
                              "energy_in_J": [3.0] * 4, "final_error_m": [0.0] * 4, "max_p_Pa": [float("nan")] * 4})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning of pandas or matplotlib fails the test
        pairs = sweep_figures(frame, names, kind, ["energy_in_J", "final_error_m", "max_p_Pa"], tmp_path / "f.png")
    assert [path for path, _ in pairs] == [tmp_path / "f.png"]
    assert pairs[0][1][:8] == b"\x89PNG\r\n\x1a\n"


def test_a_metric_nan_at_every_point_is_said_once_and_not_as_failed_points(tmp_path, capsys, fake_cluster):
    """The tester's 2x2 grid whose runs never settle: all 4 points ok, settle_time_s NaN at each."""
    fake_cluster.batches = _rows_with_nan("settle_time_s")
    assert main(["sweep", "--grid", "R_w=1,2", "--grid", "B=0,1", "--t-end", "0.01", "--workers", "1",
                 "--out", str(tmp_path / "pl2.csv"), "--plot", str(tmp_path / "pl2.png"), "--metric", "settle_time_s",
                 "--metric", "energy_in_J"]) == 0
    err = capsys.readouterr().err
    assert "ehspcs-gen: warning: --metric settle_time_s: never settled at all 4 points that ran, so its panel is empty\n" in err
    assert err.count("warning") == 1  # energy_in_J has values


def _heatmap_figure(monkeypatch, frame, metrics):
    import ehspcs_sym.report.sweep_plots as sweep_plots

    drawn = []
    monkeypatch.setattr(sweep_plots, "_save", lambda figure, path: drawn.append(figure) or (path, b""))
    sweep_plots.sweep_figures(frame, ["R_w", "B"], "grid", metrics, Path("f.png"))
    return drawn[0]


def test_heat_map_cells_say_failed_or_never_settled_and_an_empty_metric_has_no_colour_bar(monkeypatch):
    import pandas

    nan = float("nan")
    frame = pandas.DataFrame({"R_w": [1.0, 1.0, 2.0, 2.0], "B": [0.0, 1.0, 0.0, 1.0], "status": ["ok", "ok", "error", "ok"],
                              "settle_time_s": [0.2, nan, nan, 0.3], "max_p_Pa": [nan] * 4})
    figure = _heatmap_figure(monkeypatch, frame, ["settle_time_s", "max_p_Pa"])
    settle, pressure, *bars = figure.axes
    assert len(bars) == 1  # the colour bar of settle_time_s only: max_p_Pa has no value to scale
    assert settle.get_title() == "settle_time_s\nhatched: never settled; crossed: failed"
    assert pressure.get_title() == "max_p_Pa\nhatched: no value; crossed: failed"
    assert [t.get_text() for t in pressure.texts] == ["no value at every point that ran:\nno colour scale"]
    assert sorted(p.get_hatch() for p in settle.patches) == ["//", "xx"] and len(pressure.patches) == 4
    assert "blank: failed points" not in figure.get_suptitle()
    all_failed = frame.assign(status="error")
    figure = _heatmap_figure(monkeypatch, all_failed, ["settle_time_s"])
    assert [t.get_text() for t in figure.axes[0].texts] == ["every point failed:\nno colour scale"]
    assert figure.axes[0].get_title() == "settle_time_s\ncrossed: failed" and len(figure.axes) == 1


# --- a scheduler that does not answer ---------------------------------------------------------------

def test_connecting_to_a_scheduler_is_said_at_once_and_its_timeout_is_in_the_help(capsys):
    from ehspcs_sym.cli import build_parser
    from ehspcs_sym.sweep import SCHEDULER_TIMEOUT_S
    from ehspcs_sym.sweep.engine import dask_client

    with pytest.raises(SweepError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:1"):
        with dask_client(None, "tcp://127.0.0.1:1", timeout=0.5, announce=True):
            pass
    assert capsys.readouterr().err == "ehspcs-gen: connecting to the Dask scheduler at tcp://127.0.0.1:1 (waiting up to 0.5 s)\n"
    sweep = next(a for a in build_parser()._subparsers._group_actions[0].choices.values() if a.prog.endswith("sweep"))
    assert f"waits up to {SCHEDULER_TIMEOUT_S:g} s" in " ".join(sweep.format_help().split())


# --- a swept parameter named like a result column -------------------------------------------------

@pytest.mark.parametrize("name, flag", [
    ("efficiency_friction", "--grid"),  # a column of this model's stages only
    ("energy_in_J", "--grid"),
    ("max_p_Pa", "--dist"),
])
def test_a_swept_parameter_named_like_a_result_column_is_refused_before_any_point(name, flag, tmp_path, capsys,
                                                                                 no_cluster):
    import re

    text = (Path(__file__).parent / "data" / "models" / "motor_screw_tanh.toml").read_text()
    model = tmp_path / "coll.toml"
    model.write_text(re.sub(r"\bFc\b", name, text))
    points = ["--grid", f"{name}=10,20"] if flag == "--grid" else ["--sample", "2", "--dist", f"{name}=uniform(10,20)"]
    assert main(["sweep", str(model), *points, "--workers", "1", "--t-end", "0.3", "--out", str(tmp_path / "c.csv")]) == 2
    err = _one_line_refusal(capsys, f"{flag} {name}: the parameter {name!r} has the name of a result column")
    assert "efficiency_friction" in err and "efficiency_electric" in err  # the columns of this model's stages
    assert sorted(p.name for p in tmp_path.iterdir()) == ["coll.toml"]


def test_a_parameter_named_like_another_models_stage_column_still_sweeps(tmp_path, fake_cluster, capsys):
    """``efficiency_friction`` is a result column only of a model with a stage ``friction``."""
    import re

    from ehspcs_sym.sweep.engine import failed_batch

    text = (Path(__file__).parent / "data" / "models" / "motor_screw_tanh.toml").read_text()
    model = tmp_path / "other.toml"
    model.write_text(re.sub(r"\bFc\b", "efficiency_pump", text))
    fake_cluster.batches = lambda points, todo, stages, on_result: [
        on_result(b, failed_batch(points, b, stages, "stand-in")) for b in todo]
    code = main(["sweep", str(model), "--grid", "efficiency_pump=10,20", "--workers", "1", "--t-end", "0.3",
                 "--out", str(tmp_path / "o.csv")])
    assert "has the name of a result column" not in capsys.readouterr().err and code == 2  # all failed: stand-in rows
    assert (tmp_path / "o.csv").is_file()


@pytest.mark.parametrize("flags, fragment", [
    (["--controller", "lqr"], "unknown controller 'lqr' (valid: smc, pi)"),
    (["--scenario", "ramp"], "unknown scenario 'ramp'"),
])
def test_a_bad_run_option_is_refused_before_the_cluster_and_any_file(flags, fragment, tmp_path, capsys, no_cluster):
    """The tester's ``--controller lqr``: the cluster started, every point ran, an all-error table replaced the file."""
    out = tmp_path / "a.csv"
    out.write_text("the user's\n")
    assert main([*GRID, *flags, "--out", str(out)]) == 2
    _one_line_refusal(capsys, fragment)
    assert out.read_text() == "the user's\n" and sorted(p.name for p in tmp_path.iterdir()) == ["a.csv"]


PRODUCT_MODEL = """
format = "ehspcs-bondgraph/1"
name = "mini_product"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> Bm", "jm -> P",
         "P -> n", "n -> Ch", "n -> Rl", "n -> Cy", "Cy -> jx", "jx -> M", "jx -> c", "jx -> SF"]
[parameters]
R1 = { value = 0.5, unit = "ohm" }
R2 = { value = 1.0, unit = "1" }
L_a = { value = 2.0, unit = "mH" }
K_t = { value = 0.3, unit = "N*m/A" }
J = { value = 1e-3, unit = "kg*m^2" }
B_m = { value = 1e-4, unit = "N*m*s/rad" }
D = { value = 2e-6, unit = "m^3/rad" }
C_h = { value = 1e-12, unit = "m^3/Pa" }
R_l = { value = 1e11, unit = "Pa*s/m^3" }
A = { value = 10.0, unit = "cm^2" }
M = { value = 50.0, unit = "kg" }
c = { value = 500.0, unit = "N*s/m" }
[inputs]
U = { unit = "V" }
F = { unit = "N" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R1*R2" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_t" }
jm = { kind = "1" }
Jm = { kind = "I", value = "J", state = "h" }
Bm = { kind = "R", value = "B_m" }
P = { kind = "TF", value = "D" }
n = { kind = "0" }
Ch = { kind = "C", value = "C_h", state = "V" }
Rl = { kind = "R", value = "R_l" }
Cy = { kind = "TF", value = "1/A" }
jx = { kind = "1" }
M = { kind = "I", value = "M", state = "pM" }
c = { kind = "R", value = "c" }
SF = { kind = "Se", input = "F" }
[integrators]
x = "f(jx)"
[outputs]
x = "x"
v = "f(jx)"
"""


def test_fixed_values_are_checked_with_each_points_values_not_the_files(tmp_path, capsys, monkeypatch):
    """The tester's ``--set R2=-1 --grid R1=-1,1`` on Ra = R1*R2 was refused for Ra = -0.5 (the file's R1 = 0.5,
    which no point runs): the point R1 = -1 (Ra = 1) runs, the point R1 = 1 is an error row."""
    import pandas

    import ehspcs_sym.sweep.engine as engine
    from ehspcs_sym.sweep.evaluate import evaluate_batch, prepare

    @contextmanager
    def client(workers, scheduler, **options):
        yield _Client()

    def run_batches(client, spec, library, points, todo, settings, stage_names, on_result, retries=2, **options):
        prepared = prepare(spec.system())  # as a worker: from the spec it was shipped
        for batch in todo:
            on_result(batch, evaluate_batch(prepared, points.names, points.values[batch.start:batch.stop], batch.start, settings))

    monkeypatch.setattr(engine, "dask_client", client)
    monkeypatch.setattr(engine, "run_batches", run_batches)
    model, out = tmp_path / "mini_product.toml", tmp_path / "combo.csv"
    model.write_text(PRODUCT_MODEL)
    flags = ["sweep", str(model), "--scenario", "hold", "--load", "2000", "--t-end", "0.02", "--workers", "1"]
    assert main([*flags, "--set", "R2=-1", "--grid", "R1=-1,1", "--out", str(out)]) == 0, capsys.readouterr().err
    rows = pandas.read_csv(out)
    assert list(rows["status"]) == ["unsettled", "error"]  # 0.02 s of a 2 kN hold: not settled
    assert "element 'Ra': resistance must be not negative (0 allowed: it sets its effort, e = R*f), got -1" in rows["message"][1]
    # a fixed value that is invalid whatever the swept one is refused up front, in one line, nothing written
    capsys.readouterr()
    assert main([*flags, "--set", "R_l=-1", "--grid", "R1=-1,1", "--out", str(tmp_path / "other.csv")]) == 2
    _one_line_refusal(capsys, "element 'Rl': resistance must be positive, got -1")
    assert not (tmp_path / "other.csv").exists()


def test_the_help_says_swept_values_are_si_whatever_the_files_unit():
    """The tester: a model writing R_w in mohm takes --grid R_w=1.5 as 1.5 ohm; only docs/units.md said so, for --set."""
    from ehspcs_sym.cli import build_parser

    sweep = next(a for a in build_parser()._subparsers._group_actions[0].choices.values() if a.prog.endswith("sweep"))
    text = " ".join(sweep.format_help().split())
    assert text.count("in SI units, whatever unit the model file writes") == 2  # --grid and --dist
    docs = " ".join((Path(__file__).parents[1] / "docs" / "sweep.md").read_text().split())
    assert "`--grid` and `--dist` values (as `--set` values) are SI numbers, whatever unit the model file writes" in docs
    assert "| `oscillating` |" in docs
