"""Ctrl-C and SIGTERM stop a sweep whenever they come: one line, exit 130 or 143, a state ``--resume`` uses.

Each test runs the real command in a subprocess on a LocalCluster of one worker and signals it at a moment
it polls for: while the worker process starts (the window in which a Ctrl-C used to be dropped), or once
a batch has finished.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

INTERRUPTED = "ehspcs-gen: interrupted (a sweep continues with --resume)\n"
TERMINATED = "ehspcs-gen: terminated (a sweep continues with --resume)\n"


def _sweep(*args: str, cwd: Path, stderr=subprocess.PIPE) -> subprocess.Popen:
    environment = dict(os.environ, EHSPCS_CACHE=os.environ.get("EHSPCS_CACHE", str(cwd / "cache")))
    return subprocess.Popen([sys.executable, "-m", "ehspcs_sym.cli", *args], cwd=cwd, env=environment,
                            stdout=subprocess.PIPE, stderr=stderr, text=True)


def _children(pid: int) -> list[str]:
    """The command lines of the child processes of ``pid``."""
    lines = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for child in (task / "children").read_text().split():
            try:
                lines.append(Path(f"/proc/{child}/cmdline").read_bytes().replace(b"\0", b" ").decode())
            except OSError:
                continue
    return lines


def _wait_for(condition, process: subprocess.Popen, what: str, limit: float = 90.0) -> None:
    deadline = time.monotonic() + limit
    while not condition():
        assert process.poll() is None, f"the sweep ended before {what}: {process.communicate()}"
        assert time.monotonic() < deadline, f"no {what} within {limit:g} s"
        time.sleep(0.005)


def _recorded(manifest: Path) -> bool:
    """True once the manifest names a finished batch (a part is written before the manifest names it)."""
    try:
        return bool(json.loads(manifest.read_text())["done"])
    except (OSError, ValueError, KeyError):
        return False


def _finish(process: subprocess.Popen) -> tuple[int, str]:
    try:
        _, err = process.communicate(timeout=90)
    except subprocess.TimeoutExpired:
        process.kill()
        raise AssertionError("the sweep did not end within 90 s of the signal")
    return process.returncode, err


GRID = ["--grid", "R_w=1,2", "--t-end", "0.05", "--workers", "1", "--batch", "1"]


def test_ctrl_c_while_the_worker_process_starts_ends_the_sweep_in_one_line(tmp_path):
    """The tester's case: SIGINT while the LocalCluster spawns its worker ran every point and exited 0."""
    process = _sweep("sweep", *GRID, "--out", "rows.csv", cwd=tmp_path)
    _wait_for(lambda: any("spawn_main" in c for c in _children(process.pid)), process, "worker process")
    process.send_signal(signal.SIGINT)
    code, err = _finish(process)
    assert (code, err) == (130, INTERRUPTED)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "cache") == []  # nothing had finished


def test_ctrl_c_when_verbose_shows_the_nanny_starting_is_one_line_too(tmp_path):
    process = _sweep("-v", "sweep", *GRID, "--out", "rows.csv", cwd=tmp_path)
    seen = []
    for line in process.stderr:
        seen.append(line)
        if "Start Nanny at" in line:
            process.send_signal(signal.SIGINT)
            break
    else:
        raise AssertionError("".join(seen))
    code, err = _finish(process)
    assert code == 130, err
    assert err.count(INTERRUPTED) == 1 and err.endswith(INTERRUPTED)
    assert "Traceback" not in err and "Exception ignored" not in err and "sweep [" not in err  # no point ran
    assert not (tmp_path / "rows.csv").exists()


@pytest.mark.parametrize("signum, line, code", [(signal.SIGTERM, TERMINATED, 143), (signal.SIGINT, INTERRUPTED, 130)])
def test_a_signal_mid_sweep_keeps_the_finished_batches_for_resume(signum, line, code, tmp_path):
    grid = ["--grid", "R_w=0.2:1:3000", "--t-end", "0.3", "--workers", "1", "--batch", "5"]  # ~10 s: stopped at ~0.1
    process = _sweep("sweep", *grid, "--out", "rows.csv", cwd=tmp_path)
    parts = tmp_path / "rows.csv.parts"
    _wait_for(lambda: _recorded(tmp_path / "rows.csv.manifest.json"), process, "batch in the manifest")
    process.send_signal(signum)
    returned, err = _finish(process)
    others = [text for text in err.splitlines(keepends=True) if not text.startswith("sweep [")]  # the progress bar
    assert (returned, others) == (code, [line]), err  # no worker log, no CommClosedError, no leaked-semaphore warning
    assert (tmp_path / "rows.csv.manifest.json").is_file() and any(parts.iterdir())
    assert not (tmp_path / "rows.csv").exists()
    assert not [c for c in _children(os.getpid()) if "spawn_main" in c]  # its workers are gone with it


def _sweep_in_its_own_group(*args: str, cwd: Path) -> subprocess.Popen:
    """The command as a shell's job: its own process group, whose every process (the workers too) a
    ``kill -TERM -- -PGID`` reaches."""
    environment = dict(os.environ, EHSPCS_CACHE=os.environ.get("EHSPCS_CACHE", str(cwd / "cache")))
    return subprocess.Popen([sys.executable, "-m", "ehspcs_sym.cli", *args], cwd=cwd, env=environment,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)


def test_sigterm_to_the_process_group_while_the_cluster_starts_is_one_line(tmp_path):
    """The tester's case: the workers a nanny is starting die of the same SIGTERM; the start then failed with
    a 60-line traceback ("RuntimeError: Nanny failed to start") and exit code 1."""
    process = _sweep_in_its_own_group("sweep", *GRID, "--out", "rows.csv", cwd=tmp_path)
    _wait_for(lambda: any("spawn_main" in c for c in _children(process.pid)), process, "worker process")
    os.killpg(process.pid, signal.SIGTERM)
    assert _finish(process) == (143, TERMINATED)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "cache") == []


def _catches(pid: int, signum: int) -> bool:
    """True once the process ``pid`` has a handler for ``signum`` (``SigCgt`` of /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(line for line in status.splitlines() if line.startswith("SigCgt:")).split()[1], 16)
    return bool(caught >> (signum - 1) & 1)


@pytest.mark.parametrize("delay", [0.0, 1.0])
def test_sigterm_before_the_sweep_starts_its_cluster_is_one_line(delay, tmp_path):
    """From the first handler the process sets (the first of its imports) through the model's derivation and
    its library's build: SIGTERM ended the process silently (143, nothing on stderr) where Ctrl-C printed
    the line.  (Before that handler is the interpreter's own start.)"""
    process = _sweep_in_its_own_group("sweep", *GRID, "--out", "rows.csv", cwd=tmp_path)
    _wait_for(lambda: _catches(process.pid, signal.SIGTERM), process, "SIGTERM handler", limit=30.0)
    time.sleep(delay)
    os.killpg(process.pid, signal.SIGTERM)
    assert _finish(process) == (143, TERMINATED)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "cache") == []


@pytest.mark.parametrize("signum, line, code", [(signal.SIGTERM, TERMINATED, 143), (signal.SIGINT, INTERRUPTED, 130)])
def test_a_signal_to_the_process_group_mid_sweep_keeps_only_whole_finished_batches(signum, line, code, tmp_path):
    """SIGTERM reaches the workers too: the batches they were running fail, and must not be recorded as
    finished (error rows a --resume would keep); no distributed log line, no temporary file left."""
    import pandas

    grid = ["--grid", "R_w=0.2:1:3000", "--t-end", "0.3", "--workers", "1", "--batch", "5"]
    process = _sweep_in_its_own_group("sweep", *grid, "--out", "rows.csv", cwd=tmp_path)
    _wait_for(lambda: _recorded(tmp_path / "rows.csv.manifest.json"), process, "batch in the manifest")
    os.killpg(process.pid, signum)
    returned, err = _finish(process)
    others = [text for text in err.splitlines(keepends=True) if not text.startswith("sweep [")]
    assert (returned, others) == (code, [line]), err
    names = sorted(p.name for p in tmp_path.iterdir() if p.name != "cache")
    assert names == ["rows.csv.manifest.json", "rows.csv.parts"]
    parts = sorted((tmp_path / "rows.csv.parts").iterdir())
    assert parts and not [p.name for p in parts if not p.name.endswith(".parquet")]
    rows = pandas.concat([pandas.read_parquet(p) for p in parts])
    assert set(rows["status"]) <= {"ok", "infeasible", "oscillating"}, rows["message"].tolist()


def test_silencing_reaches_the_loggers_dask_sets_a_level_of_its_own():
    """dask's configuration sets ``distributed.client`` to WARNING, so silencing ``distributed`` left its "Couldn't
    gather 1 keys, rescheduling ..." under load, after a SIGTERM to the process group, beside the one line."""
    import logging

    import distributed  # noqa: F401 (configures its loggers)

    from ehspcs_sym.sweep.interrupts import silence_distributed_logs, silenced_names

    names = silenced_names()
    assert "distributed.client" in names
    levels = {name: logging.getLogger(name).level for name in names}
    try:
        silence_distributed_logs()
        assert not logging.getLogger("distributed.client").isEnabledFor(logging.CRITICAL)
    finally:
        for name, level in levels.items():  # setLevel, which also clears the loggers' cached answers
            logging.getLogger(name).setLevel(level)


def _worker_pids(pid: int) -> list[int]:
    """The process ids of the spawned worker processes under ``pid`` (nanny's children included)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == pid:
            continue
        try:
            if os.getpgid(int(entry.name)) == pid and b"spawn_main" in (entry / "cmdline").read_bytes():
                found.append(int(entry.name))
        except OSError:
            continue
    return found


def test_sigterm_to_the_group_of_the_console_script_is_one_line_not_one_per_worker(tmp_path):
    """``ehspcs-gen sweep ... --workers 2`` (the console script, whose module every spawned worker imports with the
    parent's argv) and ``kill -TERM -- -PGID`` once the workers run: the line came three times, main and two workers
    (the workers had the console script's SIGTERM handler)."""
    environment = dict(os.environ, EHSPCS_CACHE=os.environ.get("EHSPCS_CACHE", str(tmp_path / "cache")))
    script = Path(sys.executable).with_name("ehspcs-gen")
    grid = ["--grid", "R_w=0.2:1:3000", "--t-end", "0.3", "--workers", "2", "--batch", "5"]
    process = subprocess.Popen([str(script), "sweep", *grid, "--out", "rows.csv"], cwd=tmp_path, env=environment,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_for(lambda: len(_worker_pids(process.pid)) >= 2, process, "two worker processes")
    time.sleep(1.5)  # their imports done (the console script's among them)
    assert not [pid for pid in _worker_pids(process.pid) if _catches(pid, signal.SIGTERM)]
    os.killpg(process.pid, signal.SIGTERM)
    returned, err = _finish(process)
    others = [text for text in err.replace("\r", "\n").splitlines(keepends=True) if text.strip() and not text.startswith("sweep [")]
    assert (returned, others) == (143, [TERMINATED]), err


def test_an_interrupt_swallowed_in_a_finaliser_prints_nothing_and_is_raised_again(capsys):
    """A SIGTERM whose handler ran inside distributed's garbage-collector callback printed "Exception ignored in
    <bound method GCDiagnosis._gc_callback ...>" and a traceback beside the one line (a CI run of the console
    script test above, by chance of timing). Inside the sweep's signals an Interrupted that Python cannot
    propagate is dropped quietly (check raises it again); any other unraisable exception still reaches the hook."""
    from ehspcs_sym.sweep.interrupts import Interrupted, SweepSignals

    class Raises:
        def __init__(self, error):
            self.error = error

        def __del__(self):
            raise self.error

    reached = []
    before = sys.unraisablehook
    sys.unraisablehook = lambda unraisable: reached.append(unraisable.exc_value)  # the hook the sweep found
    try:
        recorder = sys.unraisablehook
        signals = SweepSignals()
        with pytest.raises(Interrupted):
            with signals.installed():
                signals.received = signal.SIGTERM  # as the handler records it before it raises
                Raises(Interrupted(signal.SIGTERM))  # collected at once: its __del__'s exception is unraisable
                assert reached == [] and capsys.readouterr().err == ""
                Raises(ValueError("kept"))
                assert [str(e) for e in reached] == ["kept"]
        assert sys.unraisablehook is recorder
    finally:
        sys.unraisablehook = before
