"""The ``ehspcs-gen`` console script, and ``python -m ehspcs_sym.cli``: Ctrl-C is one line from the first import.

The command line (:mod:`ehspcs_sym.cli`) answers Ctrl-C with one line and
exit code 130, but only once its own ``try`` runs: an interrupt while its
modules are still being imported (argparse, numpy, the first ~0.15 s) would
print Python's traceback.  This module imports nothing of the package, so
the window before :func:`entry` takes over is only the interpreter's own
start: while the command line is imported, SIGINT ends the process at once
with the same one line (nothing has been written yet, so nothing is left
half-written), and the usual handling is restored before the command runs.
"""

from __future__ import annotations

import os
import signal

EXIT_INTERRUPTED = 130
"""128 + SIGINT, as a shell reports it (:data:`ehspcs_sym.cli.EXIT_INTERRUPTED`)."""
INTERRUPTED = "ehspcs-gen: interrupted\n"


def _end_quietly(signum: int | None = None, frame=None) -> None:
    """Write the one line and end with exit code 130 (before any output exists: nothing to undo or flush)."""
    os.write(2, INTERRUPTED.encode())
    os._exit(EXIT_INTERRUPTED)


def entry() -> None:
    """Import the command line with SIGINT ending the process quietly, then run it with the usual handling.

    A SIGINT that the process inherited as ignored (a non-interactive
    background job) stays ignored.
    """
    quiet = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    if quiet:
        signal.signal(signal.SIGINT, _end_quietly)
    from ehspcs_sym.cli import entry as run

    if quiet:
        signal.signal(signal.SIGINT, signal.default_int_handler)  # the command turns Ctrl-C into its own line
    try:
        run()
    except KeyboardInterrupt:  # between the command's own handling and the end of the process
        _end_quietly()
