"""Ctrl-C and SIGTERM during a sweep: recorded, raised where the sweep can stop cleanly, never dropped.

A sweep is stopped by ``SIGINT`` (Ctrl-C) or ``SIGTERM`` as by Ctrl-C
elsewhere in the tool: :class:`Interrupted` (a ``KeyboardInterrupt``) ends
the run, the cluster is shut down, the manifest and the finished parts stay
for ``--resume``, and the command line prints one line and exits with
128 + the signal's number (130, 143).

Three things made a plain ``KeyboardInterrupt`` unreliable there, each met
here by :class:`SweepSignals`:

- while the LocalCluster starts, SIGINT must be ignored (``SIG_IGN``) so
  that the worker processes spawned then inherit the ignored signal (a
  terminal's Ctrl-C goes to the whole process group; only the main process
  should act on it).  An ignored signal is dropped, so the main thread also
  *blocks* SIGINT then: Linux keeps a blocked signal pending even when its
  action is to ignore it, and it is delivered, to the recording handler,
  once the start is over (:meth:`SweepSignals.held`).  Every thread must
  block it: multiprocessing's resource tracker unblocks SIGINT in the thread
  that starts it, so it is started before;
- Python runs a signal's handler in whatever Python code the main thread
  runs next, which may be a garbage collector callback (distributed
  installs one) or a finaliser, where an exception is swallowed (and was
  printed, "Exception ignored in ..." with a traceback, before the sweep's
  ``sys.unraisablehook`` dropped its :class:`Interrupted`).  The handler
  records the signal before it raises, and the waiting loop asks
  :meth:`SweepSignals.check` between results, so a swallowed interrupt is
  raised again within a poll;
- a second signal while the cluster shuts down would leave worker processes
  behind: :meth:`SweepSignals.quiet` records it without raising.

Handlers are installed only in the main thread, and only over Python's
defaults (``default_int_handler`` for SIGINT, ``SIG_DFL`` for SIGTERM): a
signal the process ignores, or one a caller handles itself, is left alone.
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager

HANDLED = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A sweep stopped by ``signum`` (SIGINT or SIGTERM): the process should end with 128 + ``signum``."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = int(signum)


SILENCED_LOGGERS = ("distributed", "tornado", "tornado.application", "asyncio")
"""distributed's loggers and those of the event loops a Dask client runs on (``tornado.application``'s level too: it
is set on its own).  Once a signal stops the sweep they say nothing a user can act on, before the one line: the
callbacks it interrupts (``sync``'s cancel: "tornado.application: Exception in callback ..."), the scheduler's
broadcast to workers that a SIGTERM to the process group ended ("distributed.scheduler: broadcast to tls://...
failed: CommClosedError"), a nanny whose worker process ended while it started ("Nanny failed to start worker
process", with its traceback)."""


def silenced_names() -> list[str]:
    """:data:`SILENCED_LOGGERS` and every logger under them that has a level of its own: dask's configuration sets
    ``distributed.client`` to WARNING, so the parent's level does not reach it ("Couldn't gather 1 keys,
    rescheduling ..." when a SIGTERM to the process group ended the worker holding a result)."""
    known = [name for name in logging.root.manager.loggerDict
             if any(name.startswith(f"{parent}.") for parent in SILENCED_LOGGERS) and logging.getLogger(name).level]
    return [*SILENCED_LOGGERS, *sorted(set(known) - set(SILENCED_LOGGERS))]


def silence_distributed_logs() -> None:
    """Silence :func:`silenced_names` for the rest of this process: the sweep is ending on a signal."""
    for name in silenced_names():
        logging.getLogger(name).setLevel(logging.CRITICAL + 1)


def _quiet_interrupted(hook):
    """``sys.unraisablehook`` that drops an :class:`Interrupted` raised where Python cannot propagate it (the
    handler ran inside a garbage-collector callback of distributed's, or a ``__del__``: "Exception ignored in
    ...", a traceback on stderr beside the one line) and hands everything else to ``hook``; the signal is
    recorded, and :meth:`SweepSignals.check` raises it where it can be."""
    def quiet(unraisable) -> None:
        if not isinstance(unraisable.exc_value, Interrupted):
            hook(unraisable)
    return quiet


def raise_interrupted(signum: int, frame) -> None:
    """The SIGTERM handler of the ``sweep`` command until its :class:`SweepSignals` are installed (the model's
    derivation, its library's build): SIGTERM is then what Ctrl-C is, one line and 143, not a silent death."""
    raise Interrupted(signum)


@contextmanager
def terminated_as_interrupted() -> Iterator[None]:
    """SIGTERM raises :class:`Interrupted` while this lasts, where the process has the default (main thread only)."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield
        return
    signal.signal(signal.SIGTERM, raise_interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


class SweepSignals:
    """The SIGINT and SIGTERM handling of one sweep (see the module docstring).

    Attributes
    ----------
    received
        The first signal received, or None.
    """

    def __init__(self) -> None:
        self.received: int | None = None
        self._raising = True
        self._owned: tuple[int, ...] = ()

    def _on_signal(self, signum: int, frame) -> None:
        if self.received is None:
            self.received = signum
            silence_distributed_logs()
        if self._raising:
            raise Interrupted(signum)

    def check(self) -> None:
        """Raise :class:`Interrupted` if a signal was received (its handler's own raise may have been swallowed)."""
        if self.received is not None:
            raise Interrupted(self.received)

    @contextmanager
    def installed(self) -> Iterator["SweepSignals"]:
        """Handle SIGINT and SIGTERM for the sweep; the previous handlers are back afterwards."""
        if threading.current_thread() is not threading.main_thread():
            yield self
            return
        defaults = {signal.SIGINT: (signal.default_int_handler,), signal.SIGTERM: (signal.SIG_DFL, raise_interrupted)}
        previous = {s: signal.getsignal(s) for s in HANDLED}
        owned = tuple(s for s in HANDLED if any(previous[s] is d for d in defaults[s]))
        outer, self._owned = self._owned, owned
        for s in owned:
            signal.signal(s, self._on_signal)
        unraisable = sys.unraisablehook
        sys.unraisablehook = _quiet_interrupted(unraisable)
        try:
            yield self
            self.check()
        except Interrupted:
            raise
        except BaseException:
            # what fails once a signal came is its doing (a SIGTERM to the process group ends the worker
            # processes a nanny is starting: "RuntimeError: Nanny failed to start"): the signal's one line
            if self.received is not None:
                raise Interrupted(self.received) from None
            raise
        finally:
            for s in owned:
                signal.signal(s, previous[s])
            sys.unraisablehook = unraisable
            self._owned = outer

    @contextmanager
    def held(self) -> Iterator[None]:
        """While worker processes start: they inherit SIGINT ignored; a signal now is raised when this ends.

        The main thread blocks SIGINT before ignoring it, so that a Ctrl-C stays
        pending (Linux never drops a blocked signal) and reaches the recording
        handler when it is restored and unblocked.  Threads started meanwhile
        (distributed's event loop) inherit the blocked mask.
        """
        if signal.SIGINT not in self._owned or threading.current_thread() is not threading.main_thread():
            with self.quiet():
                yield
            self.check()
            return
        from multiprocessing import resource_tracker

        # the resource tracker's start unblocks SIGINT in the thread that starts it (resource_tracker.py): started
        # here first, the event loop thread that starts the worker processes keeps the mask it inherits
        resource_tracker.ensure_running()
        self._raising = False
        mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        if signal.SIGINT in signal.sigpending():  # arrived since the handler was set: ignoring it would drop it
            self.received = self.received or signal.SIGINT
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            yield
        finally:
            signal.signal(signal.SIGINT, self._on_signal)
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a pending SIGINT is handled (recorded) here
            self._raising = True
        self.check()

    @contextmanager
    def quiet(self) -> Iterator[None]:
        """While the cluster shuts down: a signal is recorded, not raised, so that the shutdown completes."""
        raising, self._raising = self._raising, False
        try:
            yield
        finally:
            self._raising = raising
