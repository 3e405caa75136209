"""The command-line contract of ``ehspcs-gen sweep``: refusals in one line before any work, and no file the
sweep did not write is ever replaced or removed.

The cluster is never started here: a refusal must come before it, and where the batches must run they
run on a stand-in client that evaluates nothing (``run_batches`` replaced).
"""

from __future__ import annotations

import json
from contextlib import contextmanager

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.sweep.points import SweepError
from ehspcs_sym.sweep.store import MANIFEST_FORMAT, Manifest, output_target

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
def fake_cluster(monkeypatch):
    """A stand-in cluster whose batches are given by the test (``fake_cluster.batches = callable``)."""
    import ehspcs_sym.sweep.engine as engine

    @contextmanager
    def client(workers, scheduler, timeout=60.0):
        yield _Client()

    class Runs:
        batches = None

    def run_batches(client, spec, library, points, todo, settings, stage_names, on_result, retries=2):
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
