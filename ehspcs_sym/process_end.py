"""Ending the ``ehspcs-gen`` process once its work is done, without tearing down its heap.

A normal interpreter exit frees every object one by one: after a report
(sympy's caches, the derived systems, matplotlib's figures) that took
0.4 s of CPU, serial, after the last file was written.  The operating system
reclaims the memory and the descriptors of a process that ends anyway, so
:func:`end_process` does what an exit must do and then ends at once
(``os._exit``):

- the ``atexit`` handlers run, in their usual order (logging's flush,
  multiprocessing's join of its children, ``weakref.finalize`` objects such
  as temporary folders);
- every file object still open for writing is flushed (a leaked one would
  otherwise lose its buffer), standard output and error last.

Where an exit must do more than that it is left to the interpreter: while a
non-daemon thread other than the main one runs (the interpreter joins those
first, and one may hold data not yet written), or on an interpreter without
``atexit._run_exitfuncs``.  Daemon threads (a multiprocessing queue's
feeder, which its ``atexit`` finaliser joins) end as they would at any exit.
"""

from __future__ import annotations

import atexit
import gc
import io
import itertools
import os
import sys
import threading
from typing import NoReturn


def _flush_writers() -> None:
    """Flush every open file object that can be written (standard output and error last)."""
    last = [sys.stdout, sys.stderr]
    objects = gc.get_objects()
    files = {kind for kind in set(map(type, objects)) if _file_type(kind)}  # one subclass check per type, not an ABC
    # instance check per object (0.1 s over a report's heap), in C loops; the types are taken twice rather than kept
    # in a list as long as the heap (a million entries after a report: a quarter of the walk's time)
    for stream in [*itertools.compress(objects, map(files.__contains__, map(type, objects))), *last]:
        try:
            if stream is not None and not stream.closed and stream.writable():
                stream.flush()
        except (OSError, ValueError):  # a closed pipe, a detached buffer: as a normal exit, nothing more to write
            pass


def _file_type(kind: type) -> bool:
    """``issubclass(kind, io.IOBase)``, asked only of a type with the three methods the flush calls.

    ``io.IOBase`` is an abstract base class: the first check of each type walks its registry and its
    subclasses' (about 35 us a type, 0.02 s for the 600 types of a report's heap, serial at its end).  A
    type without ``closed``, ``writable`` and ``flush`` could not be flushed anyway; attribute look-ups on
    a type are its MRO's dictionaries, a fraction of that."""
    return hasattr(kind, "flush") and hasattr(kind, "writable") and hasattr(kind, "closed") and issubclass(kind, io.IOBase)


def _threads_to_join() -> bool:
    """True while a non-daemon thread other than the main one is alive (an interpreter exit would join it)."""
    main = threading.main_thread()
    return any(t is not main and t.is_alive() and not t.daemon for t in threading.enumerate())


def end_process(code: int) -> NoReturn:
    """End the process with exit status ``code`` after the ``atexit`` handlers and a flush of every writer.

    Falls back to ``SystemExit(code)`` (the interpreter's own exit) while a
    non-daemon thread is alive or where ``atexit._run_exitfuncs`` is missing.
    """
    run_handlers = getattr(atexit, "_run_exitfuncs", None)
    if run_handlers is None or _threads_to_join():
        raise SystemExit(code)
    run_handlers()  # they run once: the interpreter's own exit, if it still comes, finds none left
    if _threads_to_join():  # a handler started one: the interpreter joins it
        raise SystemExit(code)
    _flush_writers()
    os._exit(code)
