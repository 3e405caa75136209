"""The one exception family of ehspcs_sym.

Every stage raises a subclass of :class:`EhspcsError`; the CLI turns it into a
single line on stderr and exit code 2.  Validators collect all the problems
they find, each naming the file and the element, bond or line concerned, and
raise once.
"""

from __future__ import annotations

from collections.abc import Iterable


class EhspcsError(Exception):
    """Base class: a problem with user input, reported as one line.

    Parameters
    ----------
    problems
        One message, or several; each should name the file and the element,
        bond or line it is about.
    advice
        ``(option, phrase)`` pairs: what the user can do with a command-line
        option, each phrase spelled to follow the first problem (``", or use
        --integrator radau"``).  Only a command that has the option prints its
        phrase (:meth:`lines`): a message never suggests an option the command
        lacks.  The problems themselves name no option.
    """

    def __init__(self, problems: str | Iterable[str], advice: Iterable[tuple[str, str]] = ()):
        if isinstance(problems, str):
            problems = [problems]
        self.problems: tuple[str, ...] = tuple(problems)
        self.advice: tuple[tuple[str, str], ...] = tuple(advice)
        super().__init__(self.summary())

    def lines(self, options: Iterable[str] = ()) -> tuple[str, ...]:
        """The problems as the CLI prints them: the first followed by the advice whose option is in ``options``."""
        options = set(options)
        problems = list(dict.fromkeys(self.problems)) or ["unknown error"]  # a problem found twice is said once
        problems[0] += "".join(phrase for option, phrase in self.advice if option in options)
        return tuple(problems)

    def summary(self, options: Iterable[str] = ()) -> str:
        """The first problem, with a count of the others, on one line (with the advice of ``options``, as
        :meth:`lines` gives it: a sweep's row carries its command's first line word for word)."""
        first = " ".join(self.lines(options)[0].split()) if self.problems else "unknown error"
        rest = len(self.problems) - 1
        return first if rest <= 0 else f"{first} (and {rest} more problem{'s' * (rest > 1)})"


def non_finite_refusal(error: FloatingPointError) -> str:
    """The line that refuses a computation numpy stopped under ``errstate(..., "raise")`` (``energy``'s powers,
    a sweep point's): a value overflowed or went non-finite."""
    return f"numbers overflow or go non-finite ({error}); check the parameter values"


def did_you_mean(name: str, known) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known`` names, or ``""``."""
    import difflib

    known = list(known)
    same_case = [k for k in known if k.lower() == name.lower()]
    close = same_case or difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


class ModelError(EhspcsError):
    """The model file is malformed or inconsistent."""


class CausalityError(EhspcsError):
    """Causality cannot be assigned, or the causal graph cannot be solved."""


class CodegenError(EhspcsError):
    """An expression or model cannot be turned into code."""


class OutputError(EhspcsError):
    """An output cannot be written where it was asked for (see ``ehspcs_sym.files``)."""


class Problems:
    """Collects validation problems, all prefixed with the model's source.

    Parameters
    ----------
    source
        The file name (or ``<string>``) prefixed to every message.
    """

    def __init__(self, source: str):
        self.source = source
        self.items: list[str] = []

    def add(self, where: str, what: str) -> None:
        """Record one problem at ``where`` (e.g. ``element 'R1'``)."""
        self.items.append(f"{self.source}: {where}: {what}" if where else f"{self.source}: {what}")

    def __bool__(self) -> bool:
        return bool(self.items)

    def raise_if_any(self, error: type[EhspcsError] = ModelError) -> None:
        """Raise ``error`` with every collected problem, if there are any."""
        if self.items:
            raise error(self.items)
