"""Sweeps on real Dask clusters: a LocalCluster of 2 worker processes, and a scheduler and worker reached by address.

Every ``ok`` row must equal the serial ``ehspcs-gen energy --set ...`` run of
the same point (the CLI, in this process, on a freshly derived model) to
1e-9; an invalid point must be one ``error`` row among ``ok`` ones.  Every
cluster is bounded in time and stopped by the test.
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import distributed
import pandas
import pytest
from distributed.diagnostics.plugin import WorkerPlugin

from ehspcs_sym.cli import main
from ehspcs_sym.sweep.api import SweepOptions, sweep
from ehspcs_sym.sweep.points import SweepError
from ehspcs_sym.sweep.store import Manifest, output_target


HOLD = ["--scenario", "hold", "--load", "1000", "--t-end", "0.05"]
OPTIONS = SweepOptions(load=1000.0, t_end=0.05, batch=1)
RAN = "unsettled"  # a 0.05 s hold of 1 kN: the load still pushes the piston back, the drive on its rail
ENERGY = ("energy_in_J", "energy_out_J", "energy_dissipated_J", "balance_residual")


def serial_energy(point: dict, capsys) -> dict:
    """The serial run: ``ehspcs-gen energy --json --set NAME=VALUE ...``."""
    capsys.readouterr()
    sets = [flag for name, value in point.items() for flag in ("--set", f"{name}={value!r}")]
    assert main(["energy", "--json", *HOLD, *sets]) == 0
    return json.loads(capsys.readouterr().out)


def assert_rows_equal_serial(frame: pandas.DataFrame, names, capsys) -> None:
    for _, row in frame[frame.status == RAN].iterrows():
        serial = serial_energy({n: row[n] for n in names}, capsys)
        for column in ENERGY:
            assert row[column] == pytest.approx(serial[column], rel=1e-9, abs=1e-9 * abs(serial["energy_in_J"])), column
        for stage in serial["stages"]:
            assert row[f"efficiency_{stage['name']}"] == pytest.approx(stage["efficiency"], rel=1e-9, abs=1e-15)


@pytest.fixture(scope="module")
def local_client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = distributed.Client(cluster, timeout=60)
    try:
        client.wait_for_workers(2, timeout=60)
        yield client
    finally:
        client.close()
        cluster.close(timeout=30)


def test_grid_on_two_local_workers_equals_the_serial_runs(local_client, capsys):
    import ehspcs_sym

    frame = ehspcs_sym.sweep(None, "hold", grid={"R_w": [1.5, 3.0], "I_c": [150.0, 300.0]}, client=local_client, options=OPTIONS)
    assert len(local_client.nthreads()) == 2
    assert frame.columns[:4].tolist() == ["R_w", "I_c", "sample", "status"]
    assert frame[["R_w", "I_c"]].values.tolist() == [[1.5, 150], [1.5, 300], [3.0, 150], [3.0, 300]]
    assert frame.status.tolist() == [RAN] * 4 and frame["sample"].tolist() == [0, 1, 2, 3]
    assert frame.energy_in_J.nunique() == 4  # the values reached the runs
    assert_rows_equal_serial(frame, ["R_w", "I_c"], capsys)


def test_an_invalid_point_is_one_error_row_and_the_rest_succeed(local_client):
    frame = sweep(None, "hold", grid={"R_g1": [9.17e6, -1.0e6, 4.0e6]}, client=local_client, options=OPTIONS)
    assert frame.status.tolist() == [RAN, "error", RAN]
    bad = frame.iloc[1]
    assert "(hydraulic_line 'line_hp': flow resistance) must not be negative" in bad.message and math.isnan(bad.energy_in_J) and math.isnan(bad.max_p_Pa)
    assert frame.energy_in_J[[0, 2]].notna().all() and frame.energy_in_J[0] != frame.energy_in_J[2]


def test_fixed_values_of_one_sweep_do_not_leak_into_the_next_on_the_same_workers(local_client, capsys):
    """Same structure, same library, other --set values: each sweep's rows are its own serial runs."""
    plain = sweep(None, "hold", grid={"R_w": [2.0]}, client=local_client, options=OPTIONS)
    heavy = sweep(None, "hold", grid={"R_w": [2.0]}, client=local_client,
                  options=SweepOptions(set={"I_c": 600.0}, load=1000.0, t_end=0.05, batch=1))
    assert plain.energy_in_J[0] != heavy.energy_in_J[0]
    capsys.readouterr()
    assert main(["energy", "--json", *HOLD, "--set", "I_c=600", "--set", "R_w=2.0"]) == 0
    serial = json.loads(capsys.readouterr().out)
    assert heavy.energy_in_J[0] == pytest.approx(serial["energy_in_J"], rel=1e-9)


def test_every_point_failing_is_one_error(local_client):
    with pytest.raises(SweepError, match="all 2 points failed"):
        sweep(None, "hold", grid={"R_w": [-1.0, -2.0]}, client=local_client, options=OPTIONS)


def test_resume_skips_the_batches_the_manifest_marks_done(local_client, tmp_path):
    from ehspcs_sym.sweep import api

    out = tmp_path / "rows.parquet"
    options = SweepOptions(load=1000.0, t_end=0.05, batch=1, out=out)
    first = sweep(None, "hold", grid={"R_w": [1.5, 2.0, 2.5]}, client=local_client, options=options)
    assert pandas.read_parquet(out).equals(first)
    target = output_target(out)
    assert not target.manifest.exists() and not target.parts.exists()
    # an interrupted sweep: batch 1 finished (marked by a message no run writes), the others not
    sweep_id = api.sweep_id_of(None, "hold", {"R_w": [1.5, 2.0, 2.5]}, None, options, batch=1)
    manifest = Manifest.start(target, sweep_id, 3, resume=False)
    done = first.iloc[[1]].copy()
    done["message"] = "from the manifest"
    manifest.record(1, done)
    resumed = sweep(None, "hold", grid={"R_w": [1.5, 2.0, 2.5]}, client=local_client,
                    options=SweepOptions(load=1000.0, t_end=0.05, batch=1, out=out, resume=True))
    assert resumed.message.tolist() == [first.message[0], "from the manifest", first.message[2]]
    assert resumed.drop(columns="message").equals(first.drop(columns="message"))


def test_a_value_beyond_double_precision_is_one_error_row_with_the_serial_message(local_client, capsys):
    """A chamber compliance of 1e-40 m^3/Pa (a stiffness no double can step at 1e-4 s: its exact transition
    would need over a hundred squarings) is refused, in the sweep's row as by ``energy --set``; the
    neighbouring points run."""
    frame = sweep(None, "hold", grid={"C_c1": [8.97e-14, 1e-40, 1.2e-13]}, client=local_client, options=OPTIONS)
    assert frame.status.tolist() == [RAN, "error", RAN]
    bad = frame.iloc[1]
    assert math.isnan(bad.energy_in_J) and math.isnan(bad.max_abs_i_A) and math.isnan(bad.settle_time_s)
    capsys.readouterr()
    assert main(["energy", "--json", *HOLD, "--set", "C_c1=1e-40"]) == 2
    serial = capsys.readouterr().err.strip()
    assert serial == f"ehspcs-gen: error: {bad.message}" and "squarings" in bad.message
    assert frame.energy_in_J[[0, 2]].notna().all() and frame.energy_in_J[0] != frame.energy_in_J[2]


def test_values_the_laws_refuse_are_error_rows_with_the_message_of_set(local_client, capsys):
    """B_m < 0 passes the element checks but its law generates power: --set refuses it (a damping is not negative),
    so must the sweep, in --set's words but for where the value came from (the point's --grid values)."""
    from ehspcs_sym.sweep.values import POINT

    frame = sweep(None, "hold", grid={"B_m": [0.0, -1e3]}, client=local_client, options=OPTIONS)
    assert frame.status.tolist() == [RAN, "error"]
    capsys.readouterr()
    assert main(["energy", "--json", *HOLD, "--set", "B_m=-1000.0"]) == 2
    assert capsys.readouterr().err.strip() == f"ehspcs-gen: error: {frame.message[1]}".replace(POINT, "--set")
    assert POINT in frame.message[1]
    assert "(pmsm 'motor': viscous damping of the rotor) must not be negative" in frame.message[1]


class KillOnce(WorkerPlugin):
    """SIGKILLs its worker when the sweep task of batch ``batch`` starts executing, once (a marker file)."""

    def __init__(self, marker: Path, batch: int):
        self.marker, self.batch = marker, batch

    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and str(key).startswith("ehspcs-sweep-") and str(key).endswith(f"-{self.batch}"):
            try:
                descriptor = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return
            os.write(descriptor, str(os.getpid()).encode())
            os.close(descriptor)
            os.kill(os.getpid(), signal.SIGKILL)


def test_a_worker_killed_mid_batch_is_replaced_and_its_batch_rerun(local_client, tmp_path):
    grid = {"R_w": [1.2, 1.5, 1.8, 2.1, 2.4, 2.7, 3.0, 3.3]}
    reference = sweep(None, "hold", grid=grid, client=local_client, options=OPTIONS)
    pids = set(local_client.run(os.getpid).values())
    marker = tmp_path / "killed"
    local_client.register_plugin(KillOnce(marker, batch=3), name="kill-once")
    result: dict = {}

    def run() -> None:
        result["frame"] = sweep(None, "hold", grid=grid, client=local_client, options=OPTIONS)

    try:
        runner = threading.Thread(target=run, daemon=True)
        runner.start()
        runner.join(timeout=120)
        assert not runner.is_alive(), "the sweep did not finish within 120 s of a worker's death"
    finally:
        local_client.unregister_worker_plugin("kill-once")
    killed = int(marker.read_text())
    assert killed in pids  # a worker of this cluster died while running batch 3
    frame = result["frame"]
    assert frame.status.tolist() == [RAN] * len(grid["R_w"])
    assert frame.drop(columns="message").equals(reference.drop(columns="message"))  # batch 3 was run again, elsewhere
    assert killed not in set(local_client.run(os.getpid).values())  # it is gone (its nanny starts a new one)


def _start(module: str, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", module, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _stop(process: subprocess.Popen) -> None:
    process.terminate()
    try:
        process.wait(timeout=15)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=15)


def test_cli_sweep_on_a_scheduler_reached_by_address(tmp_path, capsys):
    scheduler_file = tmp_path / "scheduler.json"
    scheduler = _start("distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                       "--scheduler-file", str(scheduler_file))
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists():
            assert time.monotonic() < deadline and scheduler.poll() is None, "the scheduler did not start"
            time.sleep(0.1)
        time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = _start("distributed.cli.dask_worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard",
                        "--local-directory", str(tmp_path / "worker"))
        with distributed.Client(address, timeout=30) as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "rows.csv"
        code = main(["sweep", *HOLD, "--grid", "R_w=1.5,2.5", "--grid", "R_p=1e9", "--scheduler", address,
                     "--batch", "1", "--out", str(out)])
        assert code == 0, capsys.readouterr().err
        assert f"{out}: 2 points (0 ok, 0 infeasible, 0 oscillating, 2 unsettled" in capsys.readouterr().out
        frame = pandas.read_csv(out, keep_default_na=False, na_values=["NaN", "nan", ""])
        assert frame.status.tolist() == [RAN] * 2 and frame.R_p.tolist() == [1e9, 1e9]
        assert_rows_equal_serial(frame, ["R_w", "R_p"], capsys)
    finally:
        if worker is not None:
            _stop(worker)
        _stop(scheduler)
