"""Options a command would silently ignore, and outputs written all or none (a tester's findings)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.errors import OutputError


@pytest.mark.parametrize("flags, fragment", [
    (["--grid", "R_w=1.5,3", "--set", "R_w=100"], "'R_w' is also swept"),
    (["--sample", "2", "--dist", "R_w=uniform(1,2)", "--set", "R_w=100"], "'R_w' is also swept"),
    (["--grid", "R_w=1.5,3", "--seed", "7"], "--seed: --dist, --lhs and --seed go with --sample"),
    (["--grid", "R_w=1.5,3", "--metric", "energy_in_J"], "needs --plot"),
    (["--sample", "2", "--dist", "R_w=uniform(1,2)", "--seed", "-1"], "--seed -1: must be an integer from 0"),
    (["--sample", "2", "--dist", "R_w=uniform(1,2)", "--seed", str(2**64)], "must be an integer from 0"),
])
def test_sweep_refuses_a_flag_it_would_ignore_in_one_line(flags, fragment, tmp_path, capsys):
    assert main(["sweep", *flags, "--out", str(tmp_path / "rows.csv")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "rows.csv").exists()


# --- several outputs of one command: all or none ----------------------------------------------------------

@pytest.fixture()
def rlc_model(tmp_path):
    """A textbook RLC circuit driven by E (an open-loop run takes milliseconds), copied beside the outputs."""
    model = tmp_path / "rlc.toml"
    model.write_text((Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text())
    return model


def _open_loop(model, *flags):
    return main(["simulate", str(model), "--input", "E=step(0,1)", "--t-end", "0.01", *flags])


def test_an_unwritable_second_output_leaves_the_first_untouched(rlc_model, tmp_path, capsys):
    previous = tmp_path / "prev.csv"
    previous.write_text("precious\n")
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert _open_loop(rlc_model, "--csv", str(previous), "--plot", str(blocker / "x.png")) == 2
    assert previous.read_text() == "precious\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "prev.csv", "rlc.toml"]  # no temporary left


def test_a_write_that_fails_while_staging_replaces_no_output(rlc_model, tmp_path, monkeypatch, capsys):
    import errno

    import ehspcs_sym.files as files

    previous, plot = tmp_path / "prev.csv", tmp_path / "prev.png"
    previous.write_text("precious\n")
    plot.write_bytes(b"old png")
    real = files._write_new

    def full_disk(path, data, mode):
        if ".prev.png" in path.name:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, data, mode)

    monkeypatch.setattr(files, "_write_new", full_disk)
    assert _open_loop(rlc_model, "--csv", str(previous), "--plot", str(plot)) == 2
    assert "prev.png: cannot write: No space left on device" in capsys.readouterr().err
    assert previous.read_text() == "precious\n" and plot.read_bytes() == b"old png"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["prev.csv", "prev.png", "rlc.toml"]


def test_a_sweep_table_and_its_figures_are_written_all_or_none(tmp_path):
    import pandas

    from ehspcs_sym.sweep.store import output_target, write_table

    table = tmp_path / "prev2.csv"
    table.write_text("precious\n")
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    frame = pandas.DataFrame({"R_w": [1.0], "status": ["ok"]})
    with pytest.raises(OutputError):
        write_table(frame, output_target(table), [(blocker / "p.png", b"png")])
    assert table.read_text() == "precious\n"
    write_table(frame, output_target(table), [(tmp_path / "p.png", b"png")])
    assert pandas.read_csv(table)["R_w"].tolist() == [1.0] and (tmp_path / "p.png").read_bytes() == b"png"


def test_a_sweep_output_in_a_missing_folder_gets_its_folder(tmp_path):
    import pandas

    from ehspcs_sym.sweep.store import Manifest, output_target

    target = output_target(tmp_path / "sw" / "sub" / "a.csv")
    manifest = Manifest.start(target, "sweep-a", 2, resume=False)
    manifest.record(0, pandas.DataFrame({"sample": [0]}))
    assert (tmp_path / "sw" / "sub" / "a.csv.parts" / "batch-000000.parquet").is_file()


# --- a data output on standard output: the summary goes to standard error -------------------------------

@pytest.mark.parametrize("where", ["-", "/dev/stdout"])
def test_a_csv_on_standard_output_holds_only_the_table(where, rlc_model, capfd):
    assert _open_loop(rlc_model, "--csv", where) == 0
    out, err = capfd.readouterr()
    rows = out.splitlines()
    assert rows[0].startswith("t,") and len(rows) == 1 + 101
    assert {row.count(",") for row in rows} == {rows[0].count(",")}
    assert "samples" in err or "step" in err


def test_two_outputs_on_standard_output_are_refused_in_one_line(tmp_path, capfd):
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", "--t-end", "0.001", "--csv", "-", "--json"])
    assert exit_.value.code == 2
    out, err = capfd.readouterr()
    assert out == "" and err.count("\n") == 1 and "--csv and --json" in err


def test_a_closed_pipe_on_a_file_output_is_exit_141_without_a_message(rlc_model):
    process = subprocess.Popen([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(rlc_model), "--input", "E=step(0,1)",
                                "--t-end", "0.01", "--csv", "-"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # the reader is gone before the first byte
    err = process.stderr.read()
    assert process.wait(timeout=120) == 141 and b"error" not in err and b"Traceback" not in err


# --- the table() CSV reader: strict ----------------------------------------------------------------------

@pytest.mark.parametrize("text, fragment", [
    ("t,value\n0,0,5\n", "line 2: 3 fields under the 2 columns"),
    ("t,value\n0\n", "line 2: 1 fields"),
    ("t,value,t\n0,1,5\n", "exactly the columns t and value"),
    ("t,value,extra\n0,1,zz\n", "found t, value, extra"),
    ("t;value\n0;1\n", "found t;value"),
    ("t,value\n", "found no rows"),
])
def test_a_table_with_other_columns_or_ragged_rows_is_refused(text, fragment, tmp_path):
    from ehspcs_sym.simulate.signals import SignalError, parse_signal

    (tmp_path / "u.csv").write_text(text)
    with pytest.raises(SignalError, match=fragment.replace("(", r"\(")):
        parse_signal("table(u.csv)", base=tmp_path)


def test_a_table_with_a_byte_order_mark_crlf_and_blank_lines_reads_its_numbers(tmp_path):
    from ehspcs_sym.simulate.signals import parse_signal

    (tmp_path / "u.csv").write_bytes("\ufeffvalue,t\r\n0,0\r\n\r\n10,0.001\r\n".encode())  # Excel's "CSV UTF-8"
    signal = parse_signal("table(u.csv)", base=tmp_path)
    assert signal.at(np.array([0.0, 0.0005, 0.001]), 1).tolist() == [0.0, 5.0, 10.0]


# --- --resume trusts a part only when its bytes and rows are the ones the manifest recorded ----------------

def _interrupted_sweep(tmp_path):
    import pandas

    from ehspcs_sym.sweep.store import Manifest, output_target

    target = output_target(tmp_path / "rows.csv")
    manifest = Manifest.start(target, "sweep-a", 3, resume=False)
    for k in range(3):
        manifest.record(k, pandas.DataFrame({"sample": [k], "energy_in_J": [10.0 * k]}))
    return target


def test_resume_recomputes_a_part_copied_over_another_or_garbled(tmp_path, caplog):
    import shutil

    from ehspcs_sym.sweep.store import Manifest

    target = _interrupted_sweep(tmp_path)
    expected = {k: range(k, k + 1) for k in range(3)}
    assert sorted(Manifest.start(target, "sweep-a", 3, resume=True).finished_frames(expected)) == [0, 1, 2]
    shutil.copyfile(target.parts / "batch-000000.parquet", target.parts / "batch-000001.parquet")  # sample 0 twice
    (target.parts / "batch-000002.parquet").write_bytes(b"garbage")
    frames = Manifest.start(target, "sweep-a", 3, resume=True).finished_frames(expected)
    assert sorted(frames) == [0] and frames[0]["energy_in_J"].tolist() == [0.0]
    assert caplog.text.count("the batch runs again") == 2


def test_resume_refuses_parts_of_a_manifest_without_checksums(tmp_path):
    import json

    from ehspcs_sym.sweep.store import Manifest

    target = _interrupted_sweep(tmp_path)
    recorded = json.loads(target.manifest.read_text())
    del recorded["parts"]  # a manifest of an older version, or edited
    target.manifest.write_text(json.dumps(recorded))
    assert Manifest.start(target, "sweep-a", 3, resume=True).done == {}


def test_resume_recomputes_a_part_whose_rows_are_not_its_batch(tmp_path):
    from ehspcs_sym.sweep.store import Manifest

    target = _interrupted_sweep(tmp_path)
    manifest = Manifest.start(target, "sweep-a", 3, resume=True)
    assert sorted(manifest.finished_frames({0: range(0, 1), 1: range(5, 6), 2: range(2, 3)})) == [0, 2]


def test_sweep_workers_start_with_interrupts_blocked_so_a_ctrl_c_reaches_only_the_main_process():
    """Bit 2 of /proc/PID/status SigIgn is SIGINT: set in every worker; the main process has its handler back."""
    import os
    import signal

    from ehspcs_sym.sweep.engine import dask_client

    def ignored(pid: int) -> int:
        line = next(l for l in open(f"/proc/{pid}/status") if l.startswith("SigIgn:"))
        return int(line.split()[1], 16)

    with dask_client(1, None) as client:
        workers = client.run(os.getpid)
        assert workers and all(ignored(pid) & (1 << (signal.SIGINT - 1)) for pid in workers.values())
        handler = signal.getsignal(signal.SIGINT)  # the sweep's own, which raises KeyboardInterrupt
        assert callable(handler) and handler is not signal.default_int_handler
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # Python's again after the cluster


def test_a_figure_on_standard_output_sends_the_text_to_standard_error(rlc_model, capfdbinary):
    assert main(["sensitivity", str(rlc_model), "--wrt", "R", "--plot", "-"]) == 0
    out, err = capfdbinary.readouterr()
    assert out.startswith(b"\x89PNG\r\n\x1a\n") and out.endswith(b"IEND\xaeB`\x82")  # the PNG and nothing after it
    assert b"R" in err


@pytest.mark.parametrize("edit", [
    lambda m: m.update(done={"0": "../rows.csv.manifest.json"}),  # a part outside the parts folder
    lambda m: m.update(done={"x": "batch-000000.parquet"}),
    lambda m: m.update(done=["batch-000000.parquet"], parts=[]),
])
def test_resume_trusts_no_entry_of_a_garbled_manifest(edit, tmp_path):
    import json

    from ehspcs_sym.sweep.store import Manifest

    target = _interrupted_sweep(tmp_path)
    recorded = json.loads(target.manifest.read_text())
    edit(recorded)
    target.manifest.write_text(json.dumps(recorded))
    assert Manifest.start(target, "sweep-a", 3, resume=True).done == {}


def test_resume_of_a_manifest_that_is_not_an_object_is_one_error(tmp_path):
    from ehspcs_sym.sweep.points import SweepError
    from ehspcs_sym.sweep.store import Manifest

    target = _interrupted_sweep(tmp_path)
    target.manifest.write_text("[1, 2]")
    with pytest.raises(SweepError, match="not written by a sweep of ehspcs-gen"):  # not the sweep's: left alone
        Manifest.start(target, "sweep-a", 3, resume=True)
    assert target.manifest.read_text() == "[1, 2]"


def test_a_figure_refused_after_the_run_writes_nothing_and_keeps_what_resume_uses(tmp_path):
    """The table and its figures all or none: a figure that fails after the run writes neither, and the
    manifest stays, so --resume writes both without running a point again (a --metric that is no column is
    refused before the run: tests/test_sweep_contract.py)."""
    import pandas
    from distributed import Client

    from ehspcs_sym.report.sweep_plots import sweep_figures
    from ehspcs_sym.sweep.api import SweepOptions, sweep
    from ehspcs_sym.sweep.points import SweepError
    from ehspcs_sym.sweep.store import output_target

    out = tmp_path / "rows.csv"
    options = SweepOptions(load=1000.0, t_end=0.05, out=out)
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as client:
        with pytest.raises(SweepError, match="--metric nope: not a column"):
            sweep(None, "hold", grid={"R_w": [1.5]}, client=client, options=options,
                  figures=lambda frame: sweep_figures(frame, ["R_w"], "grid", ["nope"], tmp_path / "p.png"))
        assert not out.exists() and not (tmp_path / "p.png").exists()
        assert output_target(out).manifest.is_file()
        resumed = sweep(None, "hold", grid={"R_w": [1.5]}, client=client, options=SweepOptions(
            load=1000.0, t_end=0.05, out=out, resume=True), figures=lambda frame: [(tmp_path / "p.png", b"png")])
    assert pandas.read_csv(out)["R_w"].tolist() == [1.5] == resumed["R_w"].tolist()
    assert (tmp_path / "p.png").read_bytes() == b"png" and not output_target(out).manifest.exists()


def test_energy_csv_on_standard_output_holds_only_the_table(capfd):
    assert main(["energy", "--t-end", "0.001", "--csv", "/dev/stdout"]) == 0
    out, err = capfd.readouterr()
    rows = out.splitlines()
    assert len(rows) == 1 + 11 and {row.count(",") for row in rows} == {rows[0].count(",")}
    assert "Balance:" in err  # the Markdown summary
