"""Pieces of the report computed in forked worker processes while the caller goes on.

The report's runs fall into two halves that share nothing but imports: the
rig (``ehspcs_rig``, a nonlinear plant whose Radau loop and energy replay are
most of the report's C time) and everything on the paper's model.  On a
machine with two or more CPUs, one of them free (the load average), the
rig's half runs in a child process forked
from the caller (so it starts with every module already imported) and hands
back its results, pickled, through a pipe; the numbers are the same as in
one process, the child computing exactly what the caller would have.
Where a second process cannot pay (one CPU, a busy machine, no ``fork``, or
inside a daemon worker) the function is simply called when its result is
asked for.

Its figures are drawn by a third process, the :class:`Drawer`, forked before
the report's heavy imports: it imports matplotlib (a third of a second) on
the CPU those imports leave idle, and draws each figure as it is handed one,
from the caller or the rig's worker, while both still compute.  Where the
rig's half runs in the caller, so are the figures drawn.

A failure in a child is raised in the caller as it was raised (an
:class:`~ehspcs_sym.errors.EhspcsError` keeps its type and message); a child
that dies without answering is an ``EhspcsError`` naming its exit code,
except on Ctrl-C, which reaches both and is raised in the caller as
``KeyboardInterrupt`` (no traceback from the worker).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import queue
import signal
from collections.abc import Callable
from typing import Any

from ehspcs_sym.errors import EhspcsError


def _cpus() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # no affinity call on this platform
        return os.cpu_count() or 1


def can_fork() -> bool:
    """True where a forked worker can be started at all: ``fork`` exists and this is not a daemon worker."""
    return "fork" in multiprocessing.get_all_start_methods() and not multiprocessing.current_process().daemon


def _running_others() -> int | None:
    """Processes runnable on the machine now, this one left out (``/proc/loadavg``'s fourth field, which
    counts the reader), or None where there is no such file."""
    try:
        with open("/proc/loadavg", encoding="ascii") as file:
            running = int(file.read().split()[3].split("/")[0])
    except (OSError, ValueError, IndexError):
        return None
    return max(running - 1, 0)


def parallel_pays() -> bool:
    """True when a forked worker can run beside the caller on a CPU of its own: two or more usable CPUs and a
    load average (one minute) that leaves one of them free for it, or, below a load of every CPU, no other
    process runnable now; on a busy machine two processes only share the same cores, and the forking costs.

    The one-minute average lags: a report run right after another sees about 1 on two CPUs from its own
    predecessor, and ran in one process (3.8 s against 2.3 s); what is runnable now tells that apart from a
    job that keeps a CPU busy."""
    cpus = _cpus()
    if cpus < 2 or not can_fork():
        return False
    load = os.getloadavg()[0]
    return load <= cpus - 1 or (load < cpus and _running_others() == 0)


_STOP = b""
"""The job queue's end: no job pickles to empty bytes."""
_POLL_S = 0.01


def _pickled(message: tuple) -> bytes:
    """``message`` pickled here, where a failure can still be caught and said (a queue pickles in a thread)."""
    try:
        return pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:  # an unpicklable result or exception
        return pickle.dumps(message[:-2] + ("error", EhspcsError(f"a worker's result could not be handed back: {exc}")))


def _outcome(call: Callable[[], Any]) -> tuple[str, Any]:
    """``("ok", value)`` or ``("error", exception)`` of ``call()`` in the worker; Ctrl-C ends the worker quietly."""
    try:
        return "ok", call()
    except KeyboardInterrupt:  # Ctrl-C reaches the caller too, which says so in one line: no traceback from here
        os._exit(130)
    except Exception as exc:  # handed to the caller, which raises it
        return "error", exc


def _next_job(jobs, caller: int) -> bytes:
    """The next queued job, or the end of the queue once the caller is gone (no worker outlives it)."""
    while True:
        try:
            return jobs.get(timeout=1.0)
        except queue.Empty:
            if os.getppid() != caller:
                return _STOP


def _child(results, function: Callable[..., Any], args: tuple) -> None:
    """The worker of :class:`Beside`: ``function(*args)``, its value sent as ``(status, value)``."""
    results.put(_pickled(_outcome(lambda: function(*args))))
    results.close()
    results.join_thread()  # everything sent before the worker ends


def _died(process, what: str) -> EhspcsError:
    """The error of a worker that ended without answering (``KeyboardInterrupt`` raised for Ctrl-C)."""
    process.join()
    code = process.exitcode
    if code in (130, -signal.SIGINT):  # Ctrl-C reached the worker: the caller was interrupted too
        raise KeyboardInterrupt from None
    return EhspcsError(f"a worker process of the report ended without {what} (exit code {code})")


def _ended(process, *channels) -> None:
    """``process`` ended (if it still runs) and its queues let go, nothing left to send."""
    if process.is_alive():
        process.terminate()
    process.join()
    for channel in channels:
        channel.cancel_join_thread()
        channel.close()


class Beside:
    """``function(*args)`` started in a forked worker now, its value taken by :meth:`result`
    (``fork``: True or False to decide, None to fork when :func:`parallel_pays`).

    Use as a context manager: leaving the block early (an error in the
    caller) ends the worker.
    """

    def __init__(self, function: Callable[..., Any], *args: Any, fork: bool | None = None):
        self._call = (function, args)
        self._process = None
        self._value: tuple[str, Any] | None = None
        if (parallel_pays() if fork is None else fork and can_fork()):
            context = multiprocessing.get_context("fork")
            self._results = context.Queue()
            self._process = context.Process(target=_child, args=(self._results, function, args), daemon=True)
            self._process.start()

    def result(self) -> Any:
        """The function's value (computed here if no worker was started); raises what the function raised."""
        if self._process is None and self._value is None:
            function, args = self._call
            self._value = ("ok", function(*args))
        while self._value is None:
            try:
                self._value = pickle.loads(self._results.get(timeout=_POLL_S))
            except queue.Empty:
                if not self._process.is_alive() and self._results.empty():
                    error = _died(self._process, "its result")
                    self._end()
                    raise error from None
        if self._process is not None:
            self._process.join()
            self._process = None
        status, value = self._value
        if status == "error":
            raise value
        return value

    def _end(self) -> None:
        if self._process is not None:
            _ended(self._process, self._results)
            self._process = None

    def __enter__(self) -> "Beside":
        return self

    def __exit__(self, *exc_info) -> None:
        self._end()  # the caller failed before asking: the worker's work is not wanted


def _drawing(jobs, results, prepare: Callable[[], Callable[[Any], Any]], caller: int) -> None:
    """The worker of :class:`Drawer`: ``serve = prepare()``, then each job answered ``(key, status, value)``
    until the end of the queue (every job answered with ``prepare``'s error if it failed)."""
    try:
        status, serve = _outcome(prepare)
        while (item := _next_job(jobs, caller)) != _STOP:
            key, job = pickle.loads(item)
            results.put(_pickled((key, *(_outcome(lambda: serve(job)) if status == "ok" else (status, serve)))))
        results.close()
        results.join_thread()  # every answer sent before the worker ends
    except KeyboardInterrupt:  # Ctrl-C while waiting for a job: the caller says so, in one line
        os._exit(130)


class Drawer:
    """Jobs served in a forked worker of their own, started now (``fork``), or in the caller.

    ``prepare`` runs in the worker as soon as it starts and returns the
    function that serves a job (:func:`~ehspcs_sym.report.figures.prepared_painter`:
    matplotlib imported, a painter that draws a figure to PNG bytes): while
    the caller imports and computes, the worker gets ready and then serves
    each job as it comes.  :meth:`submit` may be called from the caller and
    from any process forked from it after the drawer started (the rig's
    :class:`Beside` worker); :meth:`results` waits in the caller for the
    values of the keys it names.  Without a worker each job is served in the
    caller as it is submitted.  Jobs and their values must pickle (they are
    pickled where they are made, so a failure is raised there).

    Use as a context manager: leaving the block ends the worker.
    """

    def __init__(self, prepare: Callable[[], Callable[[Any], Any]], fork: bool):
        self._prepare, self._serve = prepare, None
        self._process = None
        self._done: dict = {}
        self._submitted: list = []  # the keys of the jobs submitted by this process
        self._closed = False  # True once the end of the job queue is sent (close)
        if fork and can_fork():
            context = multiprocessing.get_context("fork")
            self._jobs, self._results = context.Queue(), context.Queue()
            self._process = context.Process(target=_drawing, args=(self._jobs, self._results, prepare, os.getpid()),
                                            daemon=True)
            self._process.start()

    @property
    def forked(self) -> bool:
        """True when the jobs are served in a worker (a process forked from the caller may submit them too)."""
        return self._process is not None

    def submit(self, key: Any, job: Any) -> None:
        """A job for the worker (served here at once without one); refused after :meth:`close`."""
        if self._closed:
            raise EhspcsError(f"a drawing job ({key!r}) was submitted after the drawer was closed")
        if self._process is None:
            self._serve = self._serve or self._prepare()
            self._done[key] = self._serve(job)
        else:
            self._jobs.put(pickle.dumps((key, job), protocol=pickle.HIGHEST_PROTOCOL))
        self._submitted.append(key)

    def results(self, also=()) -> dict:
        """The values of every job this process submitted and of the keys ``also`` (submitted by a process forked
        from it), by key, waiting for them; raises what a job raised."""
        keys = [*self._submitted, *also]
        while any(key not in self._done for key in keys):
            try:
                key, status, value = pickle.loads(self._results.get(timeout=_POLL_S))
            except queue.Empty:
                if not self._process.is_alive() and self._results.empty():
                    error = _died(self._process, "drawing every figure")
                    self._end()
                    raise error from None
                continue
            if status == "error":
                self._end()
                raise value
            self._done[key] = value
        return {key: self._done[key] for key in keys}

    def close(self) -> None:
        """No more jobs: the worker, once it has answered every job, ends on its own while the caller goes on
        (leaving the block then waits less for it); a job submitted after it is refused, with a worker or
        without one."""
        if self._process is not None and not self._closed:
            self._jobs.put(_STOP)
        self._closed = True

    def _end(self, wait: float = 0.0) -> None:
        """The worker told to end, given ``wait`` seconds to do so, then ended (if it still runs)."""
        if self._process is not None:
            if wait and self._process.is_alive():
                if not self._closed:
                    self._jobs.put(_STOP)
                self._process.join(wait)
            _ended(self._process, self._jobs, self._results)
            self._process = None

    def __enter__(self) -> "Drawer":
        return self

    def __exit__(self, exc_type, *exc_info) -> None:
        self._end(wait=1.0 if exc_type is None else 0.0)  # after an error in the caller its figures are not wanted
