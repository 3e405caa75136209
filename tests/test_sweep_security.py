"""The sweep's own cluster and its workers trust only the sweep: TLS with credentials made for the run, no
dashboard, and a worker loads the shipped library only after checking its bytes and where it lies."""

from __future__ import annotations

import hashlib
import os
import stat
import subprocess
import sys
import urllib.error
import urllib.request
from dataclasses import replace

import pytest
from distributed.security import Security

from ehspcs_sym.sweep import engine
from ehspcs_sym.sweep.engine import ModelPlugin, dask_client
from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, prepare
from ehspcs_sym.sweep.points import SweepError
from tests.test_sweep import HOLD, _library_of, _Worker


STRANGER = """
import gc, os, sys
import dask, distributed
from distributed.security import Security

address = sys.argv[1]
for where, security in [(address, None), (address.replace("tls://", "tcp://"), None), (address, Security.temporary())]:
    try:
        with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
            client = distributed.Client(where, security=security, timeout=2)
        print("ran in a worker:", client.submit(os.getpid, pure=False).result(timeout=5), flush=True)
    except Exception as exc:
        print("refused", flush=True)
    gc.collect()  # a failed client collected later, inside the next one's start, deadlocks distributed
os._exit(0)
"""


def _ran_in_a_worker() -> int:
    return os.getpid()


def test_the_own_cluster_accepts_no_client_without_its_credentials():
    with dask_client(1, None) as client:
        address = client.scheduler.address
        assert address.startswith("tls://127.0.0.1:")
        for port in client.scheduler_info().get("services", {}).values():  # its HTTP server serves no page
            for page in ("json/identity.json", "info/main/workers.html", "health", "metrics", "status"):
                with pytest.raises(urllib.error.HTTPError, match="404"):
                    urllib.request.urlopen(f"http://127.0.0.1:{port}/{page}", timeout=5)
        assert client.submit(_ran_in_a_worker, pure=False).result(timeout=30) in client.run(os.getpid).values()
        # another process, as the tester's: a plain client, one without TLS, one with certificates of its own
        stranger = subprocess.run([sys.executable, "-c", STRANGER, address], capture_output=True, text=True, timeout=60)
        assert stranger.stdout.splitlines() == ["refused"] * 3, stranger.stdout + stranger.stderr
        for worker in client.scheduler_info()["workers"]:  # nor are the workers' own ports open to it
            assert worker.startswith("tls://")


def test_a_sweep_on_the_own_cluster_gives_the_rows_of_the_serial_runs():
    from ehspcs_sym.sweep.api import SweepOptions, sweep

    frame = sweep(None, "hold", grid={"R_w": [1.5, 2.5]}, options=SweepOptions(load=1000.0, t_end=0.05, batch=1, workers=1))
    prepared = prepare(ModelSpec.from_file().system())
    settings = RunSettings(HOLD)
    for _, row in frame.iterrows():
        serial = evaluate_point(prepared, {"R_w": row["R_w"]}, settings)
        assert row["status"] == serial["status"] == "unsettled"  # a 0.05 s hold of 1 kN: still pushed back
        assert row["energy_in_J"] == pytest.approx(serial["energy_in_J"], rel=1e-12)
        assert row["max_p_Pa"] == pytest.approx(serial["max_p_Pa"], rel=1e-12)


# --- the worker's copy of the library ----------------------------------------------------------------

@pytest.fixture(scope="module")
def library():
    return _library_of(ModelSpec.from_file().system())


def test_the_library_is_staged_in_private_folders_and_checked(tmp_path, library):
    root = tmp_path / "ehspcs"
    target = engine.stage_library(root, root / library.digest[:24], library)
    assert target.read_bytes() == library.data
    for folder in (root, target.parent):
        assert stat.S_IMODE(os.lstat(folder).st_mode) & 0o077 == 0
    assert engine.stage_library(root, root / library.digest[:24], library) == target  # the copy there, checked, is used


def test_bytes_that_are_not_the_shipped_librarys_are_refused(tmp_path, library):
    with pytest.raises(SweepError, match="does not match its SHA-256"):
        engine.stage_library(tmp_path / "a", tmp_path / "a" / "b", replace(library, data=library.data + b"\0"))


def test_a_file_already_there_with_other_bytes_is_not_loaded(tmp_path, library):
    root = tmp_path / "ehspcs"
    directory = root / library.digest[:24]
    directory.mkdir(parents=True, mode=0o700)
    root.chmod(0o700)
    planted = directory / f"lib{library.prefix}.so"
    planted.write_bytes(b"someone else's code")
    plugin = ModelPlugin(ModelSpec.from_file(), library)
    plugin.setup(_Worker(tmp_path))
    with pytest.raises(SweepError, match="SHA-256 is not that of the library"):
        plugin.prepared()
    assert planted.read_bytes() == b"someone else's code"


def test_a_link_in_place_of_the_library_or_a_folder_open_to_others_is_refused(tmp_path, library):
    root = tmp_path / "ehspcs"
    directory = root / library.digest[:24]
    directory.mkdir(parents=True, mode=0o700)
    root.chmod(0o700)
    elsewhere = tmp_path / "elsewhere.so"
    elsewhere.write_bytes(library.data)
    (directory / f"lib{library.prefix}.so").symlink_to(elsewhere)
    with pytest.raises(SweepError, match="cannot be read as the sweep's library"):
        engine.stage_library(root, directory, library)
    (directory / f"lib{library.prefix}.so").unlink()
    directory.chmod(0o755)
    with pytest.raises(SweepError, match="not a private folder"):
        engine.stage_library(root, directory, library)
    directory.chmod(0o700)
    linked = root / "linked"
    linked.symlink_to(directory)
    with pytest.raises(SweepError, match="not a private folder"):
        engine.stage_library(root, linked, library)
    assert hashlib.sha256(elsewhere.read_bytes()).hexdigest() == library.digest  # untouched


def test_the_own_cluster_says_nothing_when_port_8787_is_taken():
    """The tester's stderr: with 8787 in use the scheduler's HTTP server moved and warned "Hosting the HTTP server
    on port ... instead"; it now takes a free port itself, without a dashboard and without a word."""
    import socket
    import warnings

    holder = socket.socket()
    try:
        holder.bind(("127.0.0.1", 8787))  # taken already (another cluster): the case the tester met
        holder.listen(1)
    except OSError:
        pass
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with dask_client(1, None) as client:
                services = client.scheduler_info().get("services", {})
    finally:
        holder.close()
    assert not [w for w in caught if "already in use" in str(w.message)], [str(w.message) for w in caught]
    assert services.get("dashboard") != 8787
