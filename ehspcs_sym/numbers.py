"""The one strict reader of the numbers a user writes (CLI options, grids, distributions, signals, table cells).

Python's ``float`` and ``int`` read far more than a decimal number: ``1_5``
(15), ``٣`` and ``１.５`` (Unicode digits), `` 1 ``, ``inf``, ``nan``,
``infinity``.  A number a user writes is read here instead: ASCII decimal or
scientific notation only (``1.5``, ``-2e-3``, ``.5``, ``7.``), and a value
that would overflow or underflow a double (``1e400``, ``1e-400``) is refused
as :func:`ehspcs_sym.units.range_problem` says, rather than rounded to
``inf`` or 0.  Counts (``--points``, ``--sample``, a grid's ``num``) are
ASCII digits only.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable

from ehspcs_sym.errors import EhspcsError

DECIMAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
"""A decimal or scientific number in ASCII (``re.ASCII``: ``\\d`` would take every Unicode digit)."""
COUNT = re.compile(r"[0-9]+", re.ASCII)
INTEGER = re.compile(r"[+-]?[0-9]+", re.ASCII)


def _lead(what: str) -> str:
    return f"{what}: " if what else ""


def read_number(text: str, what: str = "value", error: type[EhspcsError] = EhspcsError) -> float:
    """The finite double ``text`` writes, or ``error`` in one line naming ``what`` and the text.

    Parameters
    ----------
    text
        The text exactly as written (callers splitting a list strip the items first).
    what
        The option or place, e.g. ``"--t-end"`` or ``"--grid 'R_w=1,2'"``.
    error
        The :class:`EhspcsError` subclass of the caller's stage.
    """
    if isinstance(text, str) and text.lstrip("+-").lower() in ("inf", "infinity", "nan"):
        raise error(f"{_lead(what)}{text!r} is not finite (expected a decimal number such as 1.5 or 2e-3)")
    if not isinstance(text, str) or not DECIMAL.fullmatch(text):
        raise error(f"{_lead(what)}{str(text)!r} is not a number (expected a decimal number in ASCII digits, such as 1.5 or 2e-3)")
    from ehspcs_sym.units import range_problem

    if (why := range_problem(text)) is not None:  # 1e-400 is not the 0 float() makes of it
        raise error(f"{_lead(what)}{text!r} {why}")
    return float(text)


def read_count(text: str, what: str = "value", error: type[EhspcsError] = EhspcsError) -> int:
    """The whole number ``text`` writes in ASCII digits, or ``error`` in one line naming ``what`` and the text."""
    if not isinstance(text, str) or not COUNT.fullmatch(text):
        raise error(f"{_lead(what)}{str(text)!r} is not a whole number (expected ASCII digits, such as 400)")
    return int(text)


def read_integer(text: str, what: str = "value", error: type[EhspcsError] = EhspcsError) -> int:
    """A signed whole number in ASCII digits (a seed: its range is the caller's to check), or ``error``."""
    if not isinstance(text, str) or not INTEGER.fullmatch(text):
        raise error(f"{_lead(what)}{str(text)!r} is not a whole number (expected ASCII digits, such as 7)")
    return int(text)


def option_type(reader: Callable[[str, str], float | int]) -> Callable[[str], float | int]:
    """An argparse ``type=`` reading an option's text with ``reader`` (argparse names the option in its refusal)."""

    def read(text: str):
        try:
            return reader(text, "")
        except EhspcsError as exc:
            raise argparse.ArgumentTypeError(exc.problems[0]) from None

    read.__name__ = reader.__name__
    return read


number_option = option_type(read_number)
"""argparse ``type=`` for a strict, finite number."""
integer_option = option_type(read_integer)
"""argparse ``type=`` for a signed whole number in ASCII digits."""
count_option = option_type(read_count)
"""argparse ``type=`` for a whole number in ASCII digits (``int`` reads ``1_0`` and ``١٠`` as 10)."""
