"""Which options a command line's run uses: the others are refused, not ignored.

Some subcommands run in more than one way (``simulate --input`` runs the
open loop, ``analyse --freq`` takes explicit frequencies instead of the log
grid; ``sweep`` refuses its own, :mod:`ehspcs_sym.sweep.command`).  Each way is a
:class:`RunType` naming the options it has no use for; an option the user
gave (spelled on the command line, even at its default value) that the run
does not use is a usage error, one line for all of them.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ehspcs_sym.errors import EhspcsError


class UnusedOptionError(EhspcsError):
    """An option the command line's run does not use (a usage error, exit 2)."""


@dataclass(frozen=True)
class RunType:
    """One way ``command`` runs (``applies(args)``), and the options it does not use."""

    command: str
    applies: Callable[[argparse.Namespace], bool]
    description: str
    unused: tuple[str, ...]


RUN_TYPES = (
    RunType("simulate", lambda args: bool(args.input), "an --input run (the open loop: no controller, no scenario; "
            "drive the load with --input F=SIGNAL)", ("scenario", "load", "controller", "u_max", "json")),
    # --outputs without --input: the closed loop refuses it, a model without inputs runs its open loop with it
    # (cli._cmd_simulate, once the model is read)
    RunType("simulate", lambda args: not args.plot, "a run without --plot (--outputs chooses the plotted outputs "
            "of an open-loop run)", ("outputs",)),
    RunType("draw", lambda args: args.json and not args.out, "--json without --out (the scenario only sets the "
            "SVG's bond widths)", ("scenario", "load")),
    RunType("draw", lambda args: not args.scenario, "a drawing without --scenario (--load is the load of the scenario "
            "the bond widths are run with)", ("load",)),
    RunType("analyse", lambda args: args.freq is not None, "--freq (the explicit frequencies replace the log grid)",
            ("fmin", "fmax", "points")),
    RunType("report", lambda args: bool(args.model), "the report of a MODEL (the result cache is the paper's study's)",
            ("no_cache",)),
)


def given_options(argv: Sequence[str]) -> list[str]:
    """The destinations of the long options spelled in ``argv`` (``--u-max 3``, ``--u-max=3``), in order,
    up to a ``--``.  Every option of this command line is a long one whose destination is its name."""
    given = []
    for token in argv:
        if token == "--":
            break
        if token.startswith("--"):
            name = token[2:].split("=", 1)[0].replace("-", "_")
            if name not in given:
                given.append(name)
    return given


def unused_options(args: argparse.Namespace, argv: Sequence[str]) -> str | None:
    """The usage error for the options in ``argv`` that the run ``args`` asks for does not use, or None."""
    given = given_options(argv)
    for run in RUN_TYPES:
        if run.command == args.command and run.applies(args):
            unused = [name for name in given if name in run.unused]
            if unused:
                flags = ["--" + name.replace("_", "-") for name in unused]
                listed = flags[0] if len(flags) == 1 else ", ".join(flags[:-1]) + " and " + flags[-1]
                return f"{listed} {'does' if len(flags) == 1 else 'do'} not apply to {run.description}"
    return None


def refuse_unused(args: argparse.Namespace, argv: Sequence[str]) -> None:
    """Raise :class:`UnusedOptionError` for the options of ``argv`` the run ``args`` does not use."""
    message = unused_options(args, argv)
    if message is not None:
        raise UnusedOptionError(message)
