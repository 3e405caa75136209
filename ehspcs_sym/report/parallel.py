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
import signal
import sys
from collections.abc import Callable
from typing import Any

from ehspcs_sym.errors import EhspcsError


BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """Ask the BLAS libraries for one thread each (unless a variable says otherwise), before numpy loads them.

    The report's matrices are 12 x 12 and its products at most 20,000 x 12: a
    thread pool only contends with the report's own worker and the rest of the
    machine (measured on 2 busy cores: a 12 x 12 ``expm`` took 11 ms with the
    pool against 0.02 ms with one thread).  Without effect once numpy is imported.
    """
    if "numpy" not in sys.modules:
        for variable in BLAS_THREADS:
            os.environ.setdefault(variable, "1")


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


def _child(connection, function: Callable[..., Any], args: tuple) -> None:
    """The worker: call ``function(*args)``, send ``("ok", result)`` or ``("error", exception)``."""
    try:
        message = ("ok", function(*args))
    except KeyboardInterrupt:  # Ctrl-C reaches the caller too, which says so in one line: no traceback from here
        os._exit(130)
    except Exception as exc:  # handed to the caller, which raises it
        message = ("error", exc)
    try:
        connection.send(message)
    except (pickle.PicklingError, TypeError, AttributeError) as exc:  # an unpicklable result or exception
        connection.send(("error", EhspcsError(f"a worker's result could not be handed back: {exc}")))
    connection.close()


class Beside:
    """``function(*args)`` started in a forked worker now, its result taken by :meth:`result`
    (``fork``: True or False to decide, None to fork when :func:`parallel_pays`).

    Use as a context manager: leaving the block early (an error in the
    caller) ends the worker.
    """

    def __init__(self, function: Callable[..., Any], *args: Any, fork: bool | None = None):
        self._call = (function, args)
        self._process = None
        if (parallel_pays() if fork is None else fork and can_fork()):
            context = multiprocessing.get_context("fork")
            self._connection, child_end = context.Pipe(duplex=False)
            self._process = context.Process(target=_child, args=(child_end, function, args), daemon=True)
            self._process.start()
            child_end.close()

    def result(self) -> Any:
        """The function's value (computed here if no worker was started); raises what the function raised."""
        if self._process is None:
            function, args = self._call
            return function(*args)
        try:
            status, value = self._connection.recv()
        except EOFError:
            self._process.join()
            code, self._process = self._process.exitcode, None
            if code in (130, -signal.SIGINT):  # Ctrl-C reached the worker: the caller was interrupted too
                raise KeyboardInterrupt from None
            raise EhspcsError(f"a worker process of the report ended without its result (exit code {code})") from None
        finally:
            self._connection.close()
        self._process.join()
        self._process = None
        if status == "error":
            raise value
        return value

    def __enter__(self) -> "Beside":
        return self

    def __exit__(self, *exc_info) -> None:
        if self._process is not None:  # the caller failed before asking: the worker's work is not wanted
            self._process.terminate()
            self._process.join()
            self._connection.close()
            self._process = None
