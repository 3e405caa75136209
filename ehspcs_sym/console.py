"""The ``ehspcs-gen`` console script, and ``python -m ehspcs_sym.cli``: Ctrl-C is one line from the first import.

The command line (:mod:`ehspcs_sym.cli`) answers Ctrl-C with one line and
exit code 130, but only once its own ``try`` runs: an interrupt while its
modules are still being imported (argparse, numpy, the first ~0.15 s) would
print Python's traceback.  Importing this module starts the command line: it
imports nothing of the package and, as its first statements, makes SIGINT end
the process at once with the same one line (nothing has been written yet, so
nothing is left half-written); :func:`entry` restores the usual handling once
the command line is imported, before the command runs.  What is left before
it is the interpreter's own start (``site`` and its ``.pth`` files, the look-up
of the package), which is Python's.  For ``sweep``, which answers SIGTERM as
Ctrl-C (exit code 143, docs/sweep.md "Interrupts"), SIGTERM is handled the same
way from here on, and each line carries the sweep's ``--resume`` words.  Not a
module to import for anything else.
"""

from __future__ import annotations

import os
import sys

# the C module under ``signal``: importing it runs no Python code, so no Ctrl-C can land before the handler is set
# (``signal`` itself is a Python module built on it, whose own import was such a window)
import _signal as signal

EXIT_INTERRUPTED = 130
"""128 + SIGINT, as a shell reports it (:data:`ehspcs_sym.cli.EXIT_INTERRUPTED`)."""
INTERRUPTED = "ehspcs-gen: interrupted\n"
_SWEEP = next((word for word in sys.argv[1:] if not word.startswith("-")), None) == "sweep"
"""A sweep answers SIGTERM as Ctrl-C, with its own words (:func:`ehspcs_sym.cli._interrupted_message`)."""
_SWEEP_LINES = {signal.SIGINT: "ehspcs-gen: interrupted (a sweep continues with --resume)\n",
                signal.SIGTERM: "ehspcs-gen: terminated (a sweep continues with --resume)\n"}


def _end_quietly(signum: int | None = None, frame=None) -> None:
    """Write the one line and end with exit code 128 + the signal's number, 130 for Ctrl-C (before any output
    exists: nothing to undo or flush)."""
    signum = signal.SIGINT if signum is None else signum
    os.write(2, (_SWEEP_LINES[signum] if _SWEEP else INTERRUPTED).encode())
    os._exit(128 + signum)


_WORKER = "multiprocessing.spawn" in sys.modules or "--multiprocessing-fork" in getattr(sys, "orig_argv", ())
"""This module runs as part of a spawned process's copy of the console script (a sweep's Dask worker: multiprocessing
imports the parent's ``__main__`` in it, under the parent's ``sys.argv``): it installs nothing there, so a SIGTERM to
the process group ends the workers silently and only the main process prints the line (it printed once per worker)."""
# a SIGINT the process inherited as ignored (a non-interactive background job) stays ignored
_QUIET_WHILE_IMPORTING = not _WORKER and signal.getsignal(signal.SIGINT) is signal.default_int_handler
if _QUIET_WHILE_IMPORTING:  # the console script runs more lines (sys.argv[0] = re.sub(...)) before entry()
    signal.signal(signal.SIGINT, _end_quietly)
_TERM_WHILE_IMPORTING = not _WORKER and _SWEEP and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
if _TERM_WHILE_IMPORTING:
    signal.signal(signal.SIGTERM, _end_quietly)


def entry() -> None:
    """Import the command line (SIGINT still ending the process quietly), then run it with the usual handling."""
    from ehspcs_sym.cli import entry as run

    if _TERM_WHILE_IMPORTING:  # the sweep's SIGTERM as its Ctrl-C (ehspcs_sym.sweep.interrupts)
        from ehspcs_sym.sweep.interrupts import raise_interrupted

        signal.signal(signal.SIGTERM, raise_interrupted)
    if _QUIET_WHILE_IMPORTING:
        signal.signal(signal.SIGINT, signal.default_int_handler)  # the command turns Ctrl-C into its own line
    try:
        run()
    except KeyboardInterrupt as exc:  # between the command's own handling and the end of the process
        _end_quietly(getattr(exc, "signum", None))
