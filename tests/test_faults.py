"""File-system faults (issue 11.10): devices, FIFOs, links, read-only and full disks, closed pipes, kills, concurrency.

Each test states the fault and what a user must see: one line and exit 2, or
the right output, and never a damaged or half-written file.  The kill tests
stop a real writer process at named points of the swap (the test-only hook
``EHSPCS_TEST_PAUSE``) and at random instants, ``kill -9`` it, and check that
the folder holds exactly the previous or the new complete output.
"""

from __future__ import annotations

import json
import os
import random
import shutil
import signal
import stat
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from ehspcs_sym import files
from ehspcs_sym.cli import main
from ehspcs_sym.errors import OutputError
from tests.test_textbook import RLC

REPO = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
FAST = {**ENV, "EHSPCS_TEST_NO_FSYNC": "1"}  # kill -9 keeps the page cache: fsync matters only for power cuts
COUNT = 12

# a writer of a whole folder: N files whose content names the version, through the one writer
WRITER = """
import sys
from ehspcs_sym.files import write_tree
out, version, count = sys.argv[1], sys.argv[2], int(sys.argv[3])
write_tree({f"sub/f{i:03d}.txt" if i % 3 else f"f{i:03d}.txt": f"{version} {i}\\n" * 50 for i in range(count)}, out, "test")
"""


def write_version(out: Path, version: str, count: int = COUNT) -> files.TreeResult:
    """What WRITER does, in this process (only the runs to be killed need processes of their own)."""
    content = {f"sub/f{i:03d}.txt" if i % 3 else f"f{i:03d}.txt": f"{version} {i}\n" * 50 for i in range(count)}
    return files.write_tree(content, out, "test")


@pytest.fixture(autouse=True)
def _no_fsync(monkeypatch):
    monkeypatch.setenv("EHSPCS_TEST_NO_FSYNC", "1")


def version_on_disk(out: Path, count: int = COUNT) -> str:
    """The one version the folder holds, complete, or an AssertionError."""
    manifest = json.loads((out / files.MANIFEST_NAME).read_text())
    assert len(manifest["files"]) == count
    versions = {(out / name).read_text().split()[0] for name in manifest["files"]}
    assert len(versions) == 1, f"a mix of versions {versions}"
    assert files.manifest_matches(out)
    return versions.pop()


def leftovers(out: Path) -> list[str]:
    stale = [p.name for p in out.parent.iterdir() if ".ehspcs-stage-" in p.name]
    return stale + [str(p) for p in out.rglob("*") if ".ehspcs-tmp-" in p.name or p.name == ".ehspcs-journal.json"]


def user_files(out: Path) -> dict:
    """The user's entries of the folder: inode, mode, content or link target."""
    (out / "mine.txt").write_text("my notes\n")
    os.chmod(out / "mine.txt", 0o600)
    os.symlink("nowhere", out / "link")
    os.mkfifo(out / "pipe", 0o640)
    (out / "empty").mkdir(mode=0o700)
    return snapshot_user(out)


def snapshot_user(out: Path) -> dict:
    entries = {}
    for name in ("mine.txt", "link", "pipe", "empty"):
        info = os.lstat(out / name)
        entries[name] = (stat.S_IFMT(info.st_mode), stat.S_IMODE(info.st_mode))
    entries["mine.txt inode"] = os.lstat(out / "mine.txt").st_ino
    entries["mine.txt text"] = (out / "mine.txt").read_text()
    entries["link target"] = os.readlink(out / "link")
    return entries


def may_mount() -> str | None:
    """Why mount tests cannot run here, or None (root with ``unshare -m``: private, auto-cleaned mounts)."""
    if os.geteuid() != 0:
        return "needs root to mount a tmpfs in a private mount namespace"
    if shutil.which("unshare") is None or subprocess.run(["unshare", "-m", "true"]).returncode != 0:
        return "unshare -m is not available"
    return None


def in_tmpfs(tmp_path: Path, options: str, script: str) -> subprocess.CompletedProcess:
    """Run ``script`` (sh) with a tmpfs mounted at tmp_path/mnt, in a private mount namespace."""
    mount = tmp_path / "mnt"
    mount.mkdir()
    shell = f"mount -t tmpfs -o {options} tmpfs {mount} && cd {mount} && {script}"
    return subprocess.run(["unshare", "-m", "sh", "-c", shell], env=ENV, capture_output=True, text=True, timeout=120)


def cli(*argv: str) -> str:
    return " ".join([sys.executable, "-m", "ehspcs_sym.cli", *argv])


# ---------------------------------------------------------------- single files


def test_a_character_device_is_written_through_not_replaced(tmp_path):
    files.write_file("/dev/null", "t,x\n0,1\n")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    with pytest.raises(OutputError, match="No space left on device"):
        files.write_file("/dev/full", "x" * 10000)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert not list(Path("/dev").glob(".full.ehspcs-tmp-*"))


def test_a_fifo_is_written_through(tmp_path):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    files.write_file(fifo, "through the pipe\n")
    reader.join(10)
    assert received == [b"through the pipe\n"] and stat.S_ISFIFO(os.stat(fifo).st_mode)


def test_dev_stdout_writes_to_the_process_stdout_in_order(tmp_path):
    """``--csv /dev/stdout``: through the descriptor, after what was printed before, in a pipe and in a file."""
    code = ("import sys; from ehspcs_sym.files import write_file; print('before'); "
            "write_file('/dev/stdout', 't,x\\n0,1\\n'); print('after')")
    piped = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True, timeout=60)
    assert piped.returncode == 0 and piped.stdout == "before\nt,x\n0,1\nafter\n", piped
    redirected = tmp_path / "out.txt"
    with redirected.open("w") as handle:
        subprocess.run([sys.executable, "-c", code], env=ENV, stdout=handle, timeout=60, check=True)
    assert redirected.read_text() == "before\nt,x\n0,1\nafter\n"


def test_dangling_links_and_file_parents_are_refused(tmp_path):
    (tmp_path / "dangling").symlink_to(tmp_path / "elsewhere" / "x.csv")
    with pytest.raises(OutputError, match="dangling symlink"):
        files.write_file(tmp_path / "dangling", "data")
    (tmp_path / "gen").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(OutputError, match="dangling symlink"):
        files.write_tree({"a.c": "int a;\n"}, tmp_path / "gen", "test")
    (tmp_path / "file").write_text("a file")
    with pytest.raises(OutputError, match="is not a folder"):
        files.write_file(tmp_path / "file" / "x.csv", "data")
    with pytest.raises(OutputError, match="trailing slash"):
        files.write_file(f"{tmp_path}/out/", "data")
    with pytest.raises(OutputError, match="is a folder"):
        files.write_file(tmp_path, "data")
    assert not (tmp_path / "elsewhere").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling", "file", "gen"]


def test_a_link_to_a_file_is_refused_and_both_are_kept(tmp_path):
    """The file a link names may be anyone's: never replaced through the link (tests/test_output_links.py: every writer)."""
    (tmp_path / "real.csv").write_text("old")
    (tmp_path / "link.csv").symlink_to("real.csv")
    with pytest.raises(OutputError, match=r"link\.csv: cannot write: a symbolic link \(to real\.csv\)"):
        files.write_file(tmp_path / "link.csv", "new")
    assert (tmp_path / "link.csv").is_symlink() and (tmp_path / "real.csv").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.csv", "real.csv"]  # no temporary left


def test_missing_parents_are_created_for_csv_and_plots(tmp_path):
    target = tmp_path / "a" / "b" / "run.csv"
    files.write_file(target, "t\n0\n")
    assert target.read_text() == "t\n0\n"
    with pytest.raises(OutputError, match="does not exist"):
        files.write_file(tmp_path / "c" / "run.csv", "t\n", make_parents=False)


@pytest.mark.skipif(may_mount() is not None, reason=str(may_mount()))
def test_read_only_file_system_is_one_line_and_exit_2(tmp_path):
    """A tmpfs mounted read-only: every writer fails in one line, with nothing written."""
    model = tmp_path / "rlc.toml"
    model.write_text(RLC)
    write = "from ehspcs_sym.files import write_file; write_file('run.csv', 't\\n')"
    script = (f"{sys.executable} -c \"{write}\"; echo rc=$?; {cli('generate', str(model), '--out', 'gen')}; echo rc=$?; ls -A")
    result = in_tmpfs(tmp_path, "ro,size=1m", script)
    assert result.stdout.count("rc=") == 2 and result.stdout.split("rc=")[2].startswith("2"), result.stdout + result.stderr
    assert "Read-only file system" in result.stderr and "OutputError" in result.stderr  # the writer's own exception
    errors = [line for line in result.stderr.strip().splitlines() if line.startswith("ehspcs-gen")]
    assert len(errors) == 1 and "gen: cannot" in errors[0] and "Read-only file system" in errors[0], result.stderr
    assert result.stdout.strip().endswith("rc=2")  # nothing listed: no file, folder or temporary was made


@pytest.mark.skipif(may_mount() is not None, reason=str(may_mount()))
def test_full_disk_keeps_the_previous_output_and_leaves_no_temporaries(tmp_path):
    """A 64 kB tmpfs: the first small tree fits, the generated C (about 100 kB) does not; the first stays complete."""
    model = tmp_path / "rlc.toml"
    model.write_text(RLC)
    code = ("from ehspcs_sym.files import write_tree; import sys\n"
            "write_tree({'a.txt': 'small'}, 'out', 'ehspcs-gen generate')\n"
            "from ehspcs_sym.cli import main\n"
            f"sys.exit(main(['generate', '{model}', '--out', 'out']))\n")
    script = f"{sys.executable} -c \"{code}\"; echo rc=$?; cat out/a.txt; echo; ls -A . out"
    result = in_tmpfs(tmp_path, "size=64k", script)
    assert "rc=2" in result.stdout, result.stdout + result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and "No space left on device" in result.stderr
    assert "small" in result.stdout  # the previous output is intact
    listing = result.stdout.split("small", 1)[1].split()
    assert sorted(listing) == sorted([".:", "out", "out:", "a.txt", files.MANIFEST_NAME]), listing


def test_permission_denied_is_one_line(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("running as root: permission bits do not stop root (the read-only mount test covers EROFS)")
    folder = tmp_path / "locked"
    folder.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="Permission denied"):
        files.write_file(folder / "x.csv", "data")
    assert list(folder.iterdir()) == []


# ---------------------------------------------------------------- standard output


def test_a_closed_pipe_ends_quietly():
    process = subprocess.Popen([sys.executable, "-m", "ehspcs_sym.cli", "--help"], env=ENV,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # the reader went away, as `| true` does
    _, err = process.communicate(timeout=60)
    assert err == b"" and process.returncode == 141


def test_closed_stdout_and_dev_full_are_one_line():
    for redirect in (">&-", ">/dev/full"):
        result = subprocess.run(["sh", "-c", f"{cli('--help')} {redirect}"], env=ENV, capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1 and "standard output" in result.stderr


# ---------------------------------------------------------------- kills and concurrency


def kill_at(out: Path, point: str, tmp_path: Path, swap: str = "") -> None:
    """Run the writer of version B, pause it at ``point`` (the test hook), and kill -9 it there."""
    signal_file = tmp_path / f"paused-{point}"
    env = {**FAST, "EHSPCS_TEST_PAUSE": f"{point}:{signal_file}", "EHSPCS_TEST_SWAP": swap}
    process = subprocess.Popen([sys.executable, "-c", WRITER, str(out), "B", str(COUNT)], env=env, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 30
    while not signal_file.exists():
        assert process.poll() is None, process.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.005)
    process.send_signal(signal.SIGKILL)
    process.wait()
    signal_file.unlink()


POINTS = [("stage-file#0", ""), ("stage-file#6", ""), ("stage-file#12", ""), ("before-exchange", ""),
          ("after-exchange", ""), ("between-renames#0", "inplace"), ("between-renames#6", "inplace"),
          ("between-renames#12", "inplace")]  # file 12 is the manifest, written last


@pytest.mark.parametrize("point, swap", POINTS)
def test_kill_at_a_point_of_the_swap_leaves_one_complete_version(tmp_path, point, swap):
    out = tmp_path / "out"
    write_version(out, "A")
    before = user_files(out)
    kill_at(out, point, tmp_path, swap)
    after_kill = version_on_disk(out) if swap != "inplace" or not (out / ".ehspcs-journal.json").exists() else None
    if swap != "inplace":  # the exchange: the previous version until the exchange, the new one after it
        assert after_kill == ("B" if point == "after-exchange" else "A")
    assert snapshot_user(out) == before
    write_version(out, "B")  # the next run recovers and cleans up
    assert version_on_disk(out) == "B" and snapshot_user(out) == before and leftovers(out) == []


def test_kill_at_random_instants_never_leaves_none_or_a_mix(tmp_path):
    out = tmp_path / "out"
    write_version(out, "A", 60)
    before = user_files(out)
    rng = random.Random(11)
    for attempt in range(6):
        version = "B" if attempt % 2 == 0 else "A"
        process = subprocess.Popen([sys.executable, "-c", WRITER, str(out), version, "60"], env=FAST)
        time.sleep(rng.uniform(0.02, 0.2))
        process.send_signal(signal.SIGKILL)
        process.wait()
        version_on_disk(out, 60)  # asserts one complete version
        assert snapshot_user(out) == before
    write_version(out, "C", 60)
    assert version_on_disk(out, 60) == "C" and leftovers(out) == [] and snapshot_user(out) == before


def test_concurrent_writers_of_one_folder_are_serialised(tmp_path):
    out = tmp_path / "out"
    for _ in range(2):
        processes = [subprocess.Popen([sys.executable, "-c", WRITER, str(out), v, "40"], env=FAST, stderr=subprocess.PIPE,
                                      text=True) for v in "ABCD"]
        results = [(p.wait(timeout=60), p.stderr.read()) for p in processes]
        assert all(code == 0 for code, _ in results), results
        assert version_on_disk(out, 40) in "ABCD" and leftovers(out) == []


def test_two_concurrent_generate_runs_both_succeed(tmp_path):
    out = tmp_path / "gen"
    model = tmp_path / "rlc.toml"
    model.write_text(RLC)
    argv = [sys.executable, "-m", "ehspcs_sym.cli", "generate", str(model), "--out", str(out)]
    processes = [subprocess.Popen(argv, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(p.wait(timeout=120), p.stdout.read(), p.stderr.read()) for p in processes]
    assert [code for code, _, _ in results] == [0, 0], results
    assert sorted(out.split(": ")[1].split(" (")[0].strip() for _, out, _ in results) == ["up to date", "written"]
    assert files.manifest_matches(out) and leftovers(out) == []


def test_kill_a_real_generate_between_build_and_exchange(tmp_path):
    """``ehspcs-gen generate`` itself, killed with its new tree complete but not yet swapped in."""
    model, out, signal_file = tmp_path / "rlc.toml", tmp_path / "gen", tmp_path / "paused"
    model.write_text(RLC)
    argv = [sys.executable, "-m", "ehspcs_sym.cli", "generate", str(model), "--out", str(out)]
    assert main(argv[3:]) == 0  # in this process: only the killed run needs a process of its own
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    env = {**FAST, "EHSPCS_TEST_PAUSE": f"before-exchange:{signal_file}"}
    process = subprocess.Popen([*argv, "--set", "R=7.5"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not signal_file.exists():
        assert process.poll() is None and time.monotonic() < deadline, process.stderr.read()
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before and files.manifest_matches(out)
    assert len(leftovers(out)) == 1  # the staging folder, removed by the next run
    assert main([*argv[3:], "--set", "R=7.5"]) == 0
    assert "p->R = 7.5;" in (out / "rlc_series.c").read_text() and leftovers(out) == [] and files.manifest_matches(out)


def test_a_reader_leaving_mid_output_is_exit_141(tmp_path):
    """The reader takes part of a large output and leaves (``inspect BIG | head -1``): the kernel took part of the
    one write, the buffered stream reported it whole and the run ended 0; each write now goes to the descriptor
    itself, whose next write meets the closed pipe.  (A 200-lump line's ``inspect --json``: one write of about
    1.5 MB, far beyond a pipe's 64 KiB.)"""
    from benchmarks.lumped_line import lumped_line_model

    model = tmp_path / "line.toml"
    model.write_text(lumped_line_model(200))
    process = subprocess.Popen([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(model), "--json"],
                               env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    first = process.stdout.read(100)  # the first line or so, then the reader leaves
    process.stdout.close()
    _, err = process.communicate(timeout=300)
    assert first.startswith(b"{") and process.returncode == 141, (process.returncode, err)
    assert b"Traceback" not in err


@pytest.mark.parametrize("redirect", ["2>&-", "2>/dev/full"])
def test_a_closed_or_full_standard_error_keeps_the_exit_code(tmp_path, redirect):
    """A refusal with nowhere to write its line ended with 1 (what ``generate --check`` says for a difference):
    the line is dropped, the exit code is 2 (3 for check's findings, 0 for a run)."""
    bad = tmp_path / "bad.toml"
    bad.write_text("garbage\n")
    for arguments, code in ((f"inspect {bad}", 2), ("inspect --bogus", 2), ("simulate --t-end 0.001", 0)):
        result = subprocess.run(["sh", "-c", f"{cli(arguments)} >/dev/null {redirect}"], env=ENV, capture_output=True,
                                text=True, timeout=300)
        assert result.returncode == code, (arguments, result.returncode)
