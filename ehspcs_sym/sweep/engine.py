"""The sweep engine: batches of points as dask.distributed tasks.

The model's C library is compiled once, on the client, for the structure
(its content hash does not depend on the parameter values), and reaches each
worker as bytes inside a :class:`ModelPlugin` (``Client.upload_file`` ships
only Python files).  A worker whose platform differs from the client's
compiles the library itself.  Each worker prepares the per-structure work
once (:func:`~ehspcs_sym.sweep.evaluate.prepare`), on its first batch, and
keeps it in the plugin; a task then evaluates a batch of points, many per
task, because a task costs the scheduler 0.2-1 ms.  A point's failure is a
row, never an exception; a task that still fails after its retries (or
whose workers keep dying: dask re-runs the tasks of a lost worker elsewhere)
becomes ``error`` rows for its points.  Progress goes to stderr.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import platform
import stat
import sys
import sysconfig
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import dask
import numpy as np
from distributed.diagnostics.plugin import WorkerPlugin

from ehspcs_sym.sweep.evaluate import ModelSpec, PreparedModel, RunSettings, evaluate_batch, metric_columns, prepare
from ehspcs_sym.sweep import SCHEDULER_TIMEOUT_S
from ehspcs_sym.sweep.interrupts import SweepSignals, silence_distributed_logs, silenced_names
from ehspcs_sym.sweep.points import SweepError, SweepPoints

logger = logging.getLogger(__name__)

MAX_BATCH = 200
TASKS_PER_WORKER = 4


def platform_tag() -> str:
    """What a compiled library needs to load: OS, architecture, C library."""
    libc = "-".join(platform.libc_ver()) or "unknown-libc"
    return f"{sysconfig.get_platform()}-{platform.machine()}-{libc}"


@dataclass(frozen=True)
class CompiledLibrary:
    """The shared library of one structure, as bytes, with what is needed to load it."""

    digest: str
    prefix: str
    platform: str
    data: bytes
    key: str | None = None
    """The cache key it was built for (its compiled-in ``<prefix>_library_key``, checked on loading)."""


@dataclass(frozen=True)
class Batch:
    """Points ``start`` to ``stop - 1`` of the sweep, run as one task."""

    index: int
    start: int
    stop: int


def batches(count: int, size: int) -> list[Batch]:
    """Consecutive batches of ``size`` points covering ``count`` points."""
    return [Batch(k, start, min(start + size, count)) for k, start in enumerate(range(0, count, size))]


def default_batch_size(points: int, workers: int) -> int:
    """About :data:`TASKS_PER_WORKER` tasks per worker, at most :data:`MAX_BATCH` points each."""
    return max(1, min(MAX_BATCH, math.ceil(points / (TASKS_PER_WORKER * max(workers, 1)))))


class ModelPlugin(WorkerPlugin):
    """Carries the model and its compiled library to every worker, and keeps the worker's prepared model.

    Parameters
    ----------
    spec
        The model file's text and fixed values, from which the worker derives the system.
    library
        The compiled library; loaded from these bytes when the worker's
        platform is the client's, else compiled on the worker.
    """

    idempotent = True

    def __init__(self, spec: ModelSpec, library: CompiledLibrary):
        self.spec, self.library = spec, library

    def setup(self, worker) -> None:
        self.root = Path(worker.local_directory) / "ehspcs"
        self.directory = self.root / self.library.digest[:24]
        self._lock = threading.Lock()
        self._prepared: PreparedModel | None = None

    def prepared(self) -> PreparedModel:
        """The per-structure work, done on this worker's first batch."""
        with self._lock:
            if self._prepared is None:
                self._prepared = self._prepare()
            return self._prepared

    def _prepare(self) -> PreparedModel:
        from ehspcs_sym.codegen.build import CompiledModel
        from ehspcs_sym.simulate.run import Plant
        from ehspcs_sym.statespace import linearise

        system = self.spec.system()
        if self.library.platform != platform_tag():
            logger.info("worker platform %s differs from %s: compiling here", platform_tag(), self.library.platform)
            return prepare(system)
        target = stage_library(self.root, self.directory, self.library)
        return prepare(system, Plant(linearise(system), CompiledModel(system, target, self.library.prefix, self.library.key)))


def _private_folder(path: Path) -> None:
    """Make ``path`` (mode 0700) or accept it only as a real folder of this user that no one else can enter."""
    try:
        path.mkdir(mode=0o700)
    except FileExistsError:
        pass
    status = os.lstat(path)
    if not stat.S_ISDIR(status.st_mode) or status.st_uid != os.getuid() or status.st_mode & 0o077:
        raise SweepError(f"{path}: not a private folder of this user (a link, another owner, or open to others): "
                         "refusing to load a library from it")


def _digest_of(path: Path) -> str | None:
    """The SHA-256 of the regular file ``path`` of this user, read without following a link; None if there is none."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)  # a FIFO: opened, refused below
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise SweepError(f"{path}: cannot be read as the sweep's library: {exc.strerror or exc}") from None
    with os.fdopen(descriptor, "rb") as file:
        status = os.fstat(file.fileno())
        if not stat.S_ISREG(status.st_mode) or status.st_uid != os.getuid():
            raise SweepError(f"{path}: not a regular file of this user: refusing to load it")
        return hashlib.sha256(file.read()).hexdigest()


def stage_library(root: Path, directory: Path, library: CompiledLibrary) -> Path:
    """The library's file in ``directory`` under ``root`` (a worker's scratch space), checked before it is loaded.

    The bytes must have the SHA-256 the client computed (``library.digest``); both folders are private
    (0700, this user's, no links); the file is written by exclusive create without following links and
    renamed into place, and a file already there is loaded only when its SHA-256 is the library's.
    Anything else is refused (the batch's task fails, its points become ``error`` rows).
    """
    if hashlib.sha256(library.data).hexdigest() != library.digest:
        raise SweepError("the library the client shipped does not match its SHA-256: refusing to load it")
    for folder in (root, directory):
        _private_folder(folder)
    target = directory / f"lib{library.prefix}.so"
    found = _digest_of(target)
    if found is None:
        staged = directory / f".{target.name}.{os.getpid()}.{os.urandom(4).hex()}"
        descriptor = os.open(staged, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
        with os.fdopen(descriptor, "wb") as file:
            file.write(library.data)
        os.replace(staged, target)
        found = _digest_of(target)
    if found != library.digest:
        raise SweepError(f"{target}: its SHA-256 is not that of the library the client shipped: refusing to load it")
    return target


def plugin_key(spec: ModelSpec, library: CompiledLibrary) -> str:
    """Names the plugin by everything it carries: a worker keeps the first plugin of a name
    (``idempotent``), so a sweep of the same structure with other fixed values needs its own."""
    digest = hashlib.sha256(spec.text.encode())
    digest.update(repr((sorted(spec.overrides.items()), sorted(spec.base.items()), spec.source, library.digest,
                        library.platform)).encode())
    return digest.hexdigest()


def run_batch(plugin_name: str, names: tuple[str, ...], values: np.ndarray, first: int, settings: RunSettings) -> dict:
    """The task: evaluate one batch of points on this worker's prepared model."""
    from distributed import get_worker

    plugin = get_worker().plugins[plugin_name]
    return evaluate_batch(plugin.prepared(), names, values, first, settings)


def failed_batch(points: SweepPoints, batch: Batch, stage_names, message: str) -> dict[str, list]:
    """``error`` rows for every point of a batch whose task failed for good."""
    count = batch.stop - batch.start
    table: dict[str, list] = {n: list(points.values[batch.start : batch.stop, j]) for j, n in enumerate(points.names)}
    table["sample"] = list(range(batch.start, batch.stop))
    table["status"], table["message"] = ["error"] * count, [message[:500]] * count
    table.update({c: [float("nan")] * count for c in metric_columns(stage_names)})
    return table


class Progress:
    """A progress bar on stderr: a redrawn line on a terminal, a line per tenth otherwise."""

    def __init__(self, total: int, enabled: bool):
        self.total, self.enabled, self.done, self.failed = total, enabled, 0, 0
        self._tty = sys.stderr.isatty()
        self._last_tenth = -1

    def advance(self, points: int, failed: int) -> None:
        self.done += points
        self.failed += failed
        if not self.enabled:
            return
        fraction = self.done / self.total if self.total else 1.0
        width = 30
        bar = "#" * int(width * fraction) + "." * (width - int(width * fraction))
        text = f"sweep [{bar}] {100 * fraction:3.0f}% {self.done}/{self.total} points, {self.failed} failed"
        if self._tty:
            sys.stderr.write("\r" + text + ("\n" if self.done >= self.total else ""))
        elif int(10 * fraction) > self._last_tenth:
            self._last_tenth = int(10 * fraction)
            sys.stderr.write(text + "\n")
        sys.stderr.flush()


def worker_environment() -> dict:
    """Dask's environment for new worker processes, without ``MALLOC_TRIM_THRESHOLD_``.

    Dask sets it to hand memory back to the system; setting it at all turns
    off glibc's adaptive mmap threshold, so every array of a run (a few
    hundred kB each) is mapped and unmapped afresh: about 60 % more CPU per
    point, measured.  A sweep holds little memory, so the default serves.
    One BLAS thread per worker stays.
    """
    environment = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}))
    environment.pop("MALLOC_TRIM_THRESHOLD_", None)
    return environment


@contextmanager
def dask_client(workers: int | None, scheduler: str | None, timeout: float = SCHEDULER_TIMEOUT_S,
                announce: bool = False, signals: SweepSignals | None = None) -> Iterator[object]:
    """A client of the scheduler at ``scheduler``, else of a new LocalCluster of ``workers`` processes (one thread each).

    The LocalCluster is the tool's own: it talks TLS with certificates made for it in memory
    (``Security.temporary()``, both sides authenticated), so no other process, local user or not, can
    connect to its scheduler, nanny or workers and run code there; it serves no dashboard and its HTTP
    servers no pages (:data:`OWN_CLUSTER_CONFIG`).  A
    ``scheduler`` is the user's cluster and is used as its address and Dask's configuration say.
    With ``announce``, a line on stderr says that it is connecting to ``scheduler`` (which may take ``timeout`` s).
    ``signals`` holds a Ctrl-C or SIGTERM while the cluster starts and keeps its shutdown from being
    cut short (:class:`~ehspcs_sym.sweep.interrupts.SweepSignals`); on such an interrupt distributed's
    log lines are silenced while the cluster closes.
    """
    if signals is None:  # on its own (not inside sweep()): it handles the signals itself
        signals = SweepSignals()
        with signals.installed(), dask_client(workers, scheduler, timeout, announce, signals) as client:
            yield client
        return
    from distributed import Client, LocalCluster

    if not logger.isEnabledFor(logging.INFO):  # dask logs its start and stop at INFO; -v shows them
        logging.getLogger("distributed").setLevel(logging.ERROR)
    if scheduler is not None:
        if announce:
            sys.stderr.write(f"ehspcs-gen: connecting to the Dask scheduler at {scheduler} (waiting up to {timeout:g} s)\n")
            sys.stderr.flush()
        try:
            client = Client(scheduler, timeout=timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield client
        finally:
            with signals.quiet(), _silenced_if(signals):
                client.close()
        return
    count = workers or os.cpu_count() or 1
    if count < 1:
        raise SweepError(f"--workers {count}: needs at least one worker")
    security = own_cluster_security()
    cluster = None
    try:
        with dask.config.set(OWN_CLUSTER_CONFIG | {"distributed.nanny.pre-spawn-environ": worker_environment()}), \
                signals.held():
            cluster = LocalCluster(
                n_workers=count, threads_per_worker=1, processes=True, dashboard_address=None,
                scheduler_kwargs=OWN_SCHEDULER_OPTIONS,
                silence_logs=logging.ERROR, security=security, protocol="tls://", host="127.0.0.1",
            )
        client = Client(cluster, timeout=timeout)
        try:
            yield client
        finally:
            with signals.quiet(), _silenced_if(signals):
                if signals.received is not None:  # the workers' own log lines while they are stopped mid-task
                    client.run(silence_distributed_logs, on_error="ignore")
                client.close()
    finally:
        if cluster is not None:
            with signals.quiet(), _silenced_if(signals):
                cluster.close()


OWN_CLUSTER_CONFIG = {"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}
"""The HTTP servers that every scheduler and worker starts serve nothing (only 404): besides the dashboard
(``dashboard_address=None``) their default routes are plain HTTP, readable by any local process: task and
worker pages, JSON, Prometheus metrics and a proxy."""


OWN_SCHEDULER_OPTIONS = {"dashboard": False, "dashboard_address": "127.0.0.1:0"}
"""No dashboard, and the scheduler's HTTP server (which it opens whatever ``dashboard_address`` says: None means
its default port 8787) on a free port the system picks: with 8787 taken (another cluster on the machine) the
scheduler would otherwise move to another port and warn on stderr that it is "Hosting the HTTP server" there."""


def own_cluster_security():
    """The TLS settings of the tool's own LocalCluster: a key and certificate made now, in memory only.

    Every connection is TLS with both sides showing that certificate (``require_encryption``), so a
    process that does not hold the key cannot connect.  Needs the ``cryptography`` package.
    """
    from distributed.security import Security

    try:
        return Security.temporary()
    except ImportError:
        raise SweepError("the local cluster secures its connections with TLS, which needs the cryptography "
                         "package: python -m pip install cryptography") from None




@contextmanager
def _silenced_if(signals: SweepSignals) -> Iterator[None]:
    """distributed's loggers silent while a cluster closes after an interrupt (its workers' log lines and
    ``CommClosedError`` tracebacks say nothing a user can act on then); as they were otherwise."""
    if signals.received is None:
        yield
        return
    levels = {name: logging.getLogger(name).level for name in silenced_names()}
    silence_distributed_logs()
    try:
        yield
    finally:
        for name, level in levels.items():
            logging.getLogger(name).setLevel(level)


def worker_count(client) -> int:
    """The number of workers (threads) the client's scheduler has now."""
    return max(1, sum(client.nthreads().values()))


def run_batches(
    client, spec: ModelSpec, library: CompiledLibrary, points: SweepPoints, todo: list[Batch], settings: RunSettings,
    stage_names, on_result: Callable[[Batch, dict], None], retries: int = 2, signals: SweepSignals | None = None,
) -> None:
    """Run the batches ``todo`` on ``client``'s workers; ``on_result(batch, table)`` as each finishes.

    ``signals`` is asked between results whether an interrupt arrived whose ``KeyboardInterrupt`` was
    swallowed (raised inside a garbage collector callback): the wait polls every :data:`POLL_S`.
    """
    from distributed import as_completed

    plugin_name = f"ehspcs-sweep-{plugin_key(spec, library)[:16]}"
    client.register_plugin(ModelPlugin(spec, library), name=plugin_name)
    token = os.urandom(6).hex()
    futures = {}
    for batch in todo:
        future = client.submit(
            run_batch, plugin_name, points.names, points.values[batch.start : batch.stop], batch.start, settings,
            key=f"ehspcs-sweep-{token}-{batch.index}", retries=retries, pure=False,
        )
        futures[future] = batch
    for future in _finished(as_completed(list(futures)), signals or SweepSignals()):
        batch = futures.pop(future)
        error = None if future.status == "finished" else future.exception()  # waits if a lost result is recomputed
        if error is None:
            table = future.result()
        else:
            message = f"the task of points {batch.start}-{batch.stop - 1} failed: {type(error).__name__}: {error}"
            logger.warning(message)
            table = failed_batch(points, batch, stage_names, " ".join(message.split()))
        future.release()
        on_result(batch, table)


POLL_S = 0.05
"""How often the wait for results looks for an interrupt that was swallowed (20 wake-ups a second: no measurable CPU)."""


def _finished(pending, signals: SweepSignals) -> Iterator[object]:
    """The futures of ``pending`` (a ``distributed.as_completed``) as they finish, checking ``signals`` meanwhile."""
    while True:
        signals.check()
        ready = pending.next_batch(block=False)
        for future in ready:  # none recorded once a signal came (a worker it ended fails its batch)
            signals.check()
            yield future
        if ready:
            continue
        if pending.is_empty():
            return
        else:
            time.sleep(POLL_S)
