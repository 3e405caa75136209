"""One independent piece of the report computed in a forked worker process while the caller goes on.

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

A failure in the child is raised in the caller as it was raised (an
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


def parallel_pays() -> bool:
    """True when a forked worker can run beside the caller on a CPU of its own: two or more usable CPUs and a
    load average (one minute) that leaves one of them free for it; on a busy machine two processes only
    share the same cores, and the forking costs."""
    cpus = _cpus()
    return cpus >= 2 and can_fork() and os.getloadavg()[0] <= cpus - 1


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


def _child(results, jobs, function: Callable[..., Any], args: tuple, serve: Callable[[Any], Any] | None, caller: int) -> None:
    """The worker: ``function(*args)``, its value sent as ``("value", count, status, value)``; with ``serve``, the
    function's own jobs queued first (``count`` of them), then jobs served until the end of the queue, each
    answered ``("job", key, status, value)``."""
    status, value = _outcome(lambda: function(*args))
    own = {}
    if status == "ok" and serve is not None:
        value, own = value
        for key, job in own.items():
            jobs.put(pickle.dumps((key, job), protocol=pickle.HIGHEST_PROTOCOL))
    results.put(_pickled(("value", len(own), status, value)))
    while serve is not None and status == "ok" and (item := _next_job(jobs, caller)) != _STOP:
        key, job = pickle.loads(item)
        results.put(_pickled(("job", key, *_outcome(lambda: serve(job)))))
    results.close()
    results.join_thread()  # everything sent before the worker ends


class Beside:
    """``function(*args)`` started in a forked worker now, its value taken by :meth:`result`
    (``fork``: True or False to decide, None to fork when :func:`parallel_pays`).

    With ``serve`` (a function of one job, e.g. drawing a figure), jobs are
    shared between the two processes: ``function`` returns ``(value, jobs)``
    (a dict of jobs by key, queued where they were made), :meth:`submit`
    queues the caller's, the worker serves jobs once ``function`` is done
    and the caller does too while it waits in :meth:`result` and
    :meth:`job_results`, so whichever process is free takes the next one.
    Without a worker each job is served in the caller.  Jobs and their
    values must pickle (they are pickled where they are made, so a failure
    is raised there).

    Use as a context manager: leaving the block early (an error in the
    caller) ends the worker.
    """

    def __init__(self, function: Callable[..., Any], *args: Any, fork: bool | None = None,
                 serve: Callable[[Any], Any] | None = None):
        self._call, self._serve = (function, args), serve
        self._process = None
        self._value: tuple[str, Any] | None = None
        self._done: dict = {}
        self._expected = 0  # jobs whose values are owed: the caller's, then the worker's as it says how many
        if (parallel_pays() if fork is None else fork and can_fork()):
            context = multiprocessing.get_context("fork")
            self._results, self._jobs = context.Queue(), context.Queue()
            self._process = context.Process(target=_child, args=(self._results, self._jobs, function, args, serve, os.getpid()),
                                            daemon=True)
            self._process.start()

    def submit(self, key: Any, job: Any) -> None:
        """A job for ``serve``, done by whichever process is free (here at once without a worker)."""
        if self._process is None:
            self._done[key] = self._serve(job)
            return
        self._jobs.put(pickle.dumps((key, job), protocol=pickle.HIGHEST_PROTOCOL))
        self._expected += 1

    def result(self) -> Any:
        """The function's value (computed here if no worker was started); raises what the function raised."""
        if self._process is None and self._value is None:
            function, args = self._call
            value = function(*args)
            if self._serve is not None:
                value, own = value
                for key, job in own.items():
                    self.submit(key, job)
            self._value = ("ok", value)
        while self._value is None:
            self._step()
        status, value = self._value
        if status == "error":
            self._end()
            raise value
        return value

    def job_results(self) -> dict:
        """Every job's value by key, the caller serving jobs until all are done; raises what a job raised."""
        self.result()
        while self._process is not None and len(self._done) < self._expected:
            self._step()
        if self._process is not None:
            self._jobs.put(_STOP)
            self._process.join()
            self._process = None
        return self._done

    def _step(self) -> None:
        """Take the worker's next message; if there is none, serve one queued job here, or wait a little."""
        try:
            message = pickle.loads(self._results.get(timeout=0 if self._serve else _POLL_S))
        except queue.Empty:
            message = None
        if message is not None:
            self._take(message)
            return
        if self._serve is not None:
            try:
                key, job = pickle.loads(self._jobs.get(timeout=_POLL_S))
            except queue.Empty:
                pass
            else:
                self._done[key] = self._serve(job)
                return
        if not self._process.is_alive() and self._results.empty():
            self._died()

    def _take(self, message: tuple) -> None:
        if message[0] == "value":
            _, count, status, value = message
            self._value, self._expected = (status, value), self._expected + count
            return
        _, key, status, value = message
        if status == "error":
            self._end()
            raise value
        self._done[key] = value

    def _died(self) -> None:
        self._process.join()
        code = self._process.exitcode
        self._end()
        if code in (130, -signal.SIGINT):  # Ctrl-C reached the worker: the caller was interrupted too
            raise KeyboardInterrupt from None
        raise EhspcsError(f"a worker process of the report ended without its result (exit code {code})") from None

    def _end(self) -> None:
        """The worker ended (if it still runs) and the queues let go, nothing left to send."""
        if self._process is None:
            return
        if self._process.is_alive():
            self._process.terminate()
        self._process.join()
        for channel in (self._results, self._jobs):
            channel.cancel_join_thread()
            channel.close()
        self._process = None

    def __enter__(self) -> "Beside":
        return self

    def __exit__(self, *exc_info) -> None:
        self._end()  # the caller failed before asking: the worker's work is not wanted
