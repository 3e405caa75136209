"""Input signals of an open-loop run: ``--input NAME=SIGNAL``.

=========  ==========================================  ===========================================
signal     form                                        value at time t
=========  ==========================================  ===========================================
constant   ``VALUE``                                   ``VALUE``
step       ``step(t0, amplitude)``                     ``amplitude`` for ``t >= t0``, else 0
ramp       ``ramp(t0, slope)``                         ``slope * (t - t0)`` for ``t >= t0``, else 0
sine       ``sine(amplitude, frequency_Hz[, phase])``  ``amplitude * sin(2 pi f t + phase_deg)``
chirp      ``chirp(amplitude, f0_Hz, f1_Hz)``          ``amplitude * sin(2 pi (f0 t + (f1 - f0) t^2 / (2 T)))``,
                                                       a linear sweep over the run's duration ``T``
table      ``table(FILE.csv[, linear|held])``          columns ``t`` and ``value``: linear
                                                       interpolation (default) or the last value
                                                       held; constant beyond the ends
=========  ==========================================  ===========================================
"""

from __future__ import annotations

import csv
import io
import logging
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ehspcs_sym.errors import EhspcsError, ModelError
from ehspcs_sym.model.source import read_model_text
from ehspcs_sym.numbers import read_number

logger = logging.getLogger(__name__)
_CALL = re.compile(r"^\s*([a-z]+)\s*\((.*)\)\s*$", re.S)
_ARITY = {"step": (2, 2), "ramp": (2, 2), "sine": (2, 3), "chirp": (3, 3), "table": (1, 2)}


class SignalError(EhspcsError):
    """A signal string that does not parse, or a table file that cannot be read."""


@dataclass(frozen=True)
class Signal:
    """One parsed input signal (see the module docstring for the forms)."""

    kind: str
    arguments: tuple[float, ...] = ()
    times: tuple[float, ...] = ()  # a table's t column
    values: tuple[float, ...] = ()  # a table's value column
    held: bool = False
    text: str = ""

    def at(self, t: np.ndarray, duration: float) -> np.ndarray:
        """The signal sampled at the times ``t`` of a run lasting ``duration`` seconds."""
        t = np.asarray(t, dtype=float)
        a = self.arguments
        if self.kind == "constant":
            return np.full(t.shape, a[0])
        if self.kind in ("step", "ramp"):  # a sample time k*h equal to t0 up to rounding is t0's sample
            tolerance = 1e-12 * max(1.0, abs(a[0]))
        if self.kind == "step":  # on from t0's sample
            return np.where(t >= a[0] - tolerance, a[1], 0.0)
        if self.kind == "ramp":  # exactly 0 up to t0's sample (k (t - t0) there is a rounding residue such as -2e-19)
            return np.where(t > a[0] + tolerance, a[1] * (t - a[0]), 0.0)
        if self.kind == "sine":
            phase = math.radians(a[2]) if len(a) > 2 else 0.0
            return a[0] * np.sin(2 * math.pi * a[1] * t + phase)
        if self.kind == "chirp":
            return a[0] * np.sin(2 * math.pi * (a[1] * t + (a[2] - a[1]) * t * t / (2 * duration)))
        times, values = np.array(self.times), np.array(self.values)
        if self.held:
            index = np.clip(np.searchsorted(times, t, side="right") - 1, 0, len(times) - 1)
            return values[index]
        return np.interp(t, times, values)


    def aliasing(self, h: float) -> str | None:
        """Why samples ``h`` apart misrepresent this signal (a frequency at or above Nyquist, ``1/(2h)``), or None."""
        frequencies = {"sine": self.arguments[1:2], "chirp": self.arguments[1:3]}.get(self.kind, ())
        nyquist = 0.5 / h
        if not frequencies or max(frequencies) < nyquist:
            return None
        shown = " to ".join(f"{f:g} Hz" for f in frequencies)
        return f"{self.kind} at {shown} is at or above the Nyquist frequency {nyquist:g} Hz of the step {h:g} s: it is aliased"


def warn_aliased(signals: Mapping[str, Signal], h: float) -> None:
    """One warning line (stderr, through logging) per input whose signal the sample step ``h`` aliases."""
    for name, signal in signals.items():
        if (why := signal.aliasing(h)) is not None:
            logger.warning("input %s = %s: %s", name, signal.text, why)


def _number(text: str, where: str) -> float:
    """A number of a signal or a table cell, read strictly (:func:`ehspcs_sym.numbers.read_number`)."""
    return read_number(text.strip(), where, SignalError)


def parse_signal(text: str, base: Path | None = None) -> Signal:
    """Parse one signal string; a table's file is read now, relative to ``base`` (default: cwd).

    Raises
    ------
    SignalError
        Naming the form expected.
    """
    where = f"signal {text!r}"
    match = _CALL.match(text)
    if match is None:
        try:
            return Signal("constant", (_number(text, where),), text=text)
        except SignalError:
            raise SignalError(f"{where}: expected a number or one of {', '.join(f'{k}(...)' for k in _ARITY)}") from None
    kind, inner = match.groups()
    if kind not in _ARITY:
        import difflib

        close = difflib.get_close_matches(kind, list(_ARITY), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise SignalError(f"{where}: unknown signal {kind!r}{hint} (valid: {', '.join(_ARITY)})")
    parts = [p.strip() for p in inner.split(",")] if inner.strip() else []
    low, high = _ARITY[kind]
    if not low <= len(parts) <= high:
        forms = {"step": "step(t0, amplitude)", "ramp": "ramp(t0, slope)", "sine": "sine(amplitude, frequency_Hz[, phase_deg])",
                 "chirp": "chirp(amplitude, f0_Hz, f1_Hz)", "table": "table(FILE.csv[, linear|held])"}
        raise SignalError(f"{where}: expected {forms[kind]}")
    if kind == "table":
        return _table(parts, base, where, text)
    arguments = tuple(_number(p, where) for p in parts)
    if kind == "sine" and arguments[1] <= 0:
        raise SignalError(f"{where}: the frequency must be > 0 Hz")
    if kind == "chirp" and (min(arguments[1:]) < 0 or max(arguments[1:]) == 0):  # the sweep's phase is defined from 0 Hz
        raise SignalError(f"{where}: the frequencies must be >= 0 Hz, and not both 0")
    return Signal(kind, arguments, text=text)


def _table(parts: list[str], base: Path | None, where: str, text: str) -> Signal:
    mode = parts[1] if len(parts) > 1 else "linear"
    if mode not in ("linear", "held"):
        raise SignalError(f"{where}: the interpolation must be 'linear' or 'held', not {mode!r}")
    path = Path(parts[0])
    if base is not None and not path.is_absolute():
        path = base / path
    try:  # a regular file of bounded size, read with a bound: a FIFO or /dev/zero never blocks
        text_of_file = read_model_text(path, str(path), noun="table")
        rows = _table_rows(text_of_file, f"{where}: {path}")
    except ModelError as exc:
        raise SignalError(f"{where}: {exc}") from None
    times = [_number(r["t"], f"{where}: {path} line {line}") for line, r in rows]
    values = [_number(r["value"], f"{where}: {path} line {line}") for line, r in rows]
    if any(b <= a for a, b in zip(times, times[1:])):
        raise SignalError(f"{where}: {path}: the t column must be strictly increasing")
    return Signal("table", (), tuple(times), tuple(values), held=mode == "held", text=text)


def _table_rows(text: str, where: str) -> list[tuple[int, dict[str, str]]]:
    """The rows of a ``table()`` CSV, strictly: a header of exactly the columns ``t`` and ``value`` (in
    either order, a UTF-8 byte-order mark allowed), every row with exactly as many fields; blank lines skipped.

    Returns ``(line number, {column: field})`` pairs.
    """
    try:
        records = [(reader.line_num, row) for reader in [csv.reader(io.StringIO(text.removeprefix("\ufeff"), newline=""),
                                                                     strict=True)] for row in reader]
    except csv.Error as exc:
        raise SignalError(f"{where} is not a CSV file ({exc})") from None
    records = [(line, row) for line, row in records if any(field.strip() for field in row)]
    header = [name.strip() for name in records[0][1]] if records else []
    if sorted(header) != ["t", "value"] or len(records) < 2:
        found = f"found {', '.join(header) or 'nothing'}" if sorted(header) != ["t", "value"] else "found no rows"
        raise SignalError(f"{where} needs a header of exactly the columns t and value and at least one row ({found})")
    rows = []
    for line, row in records[1:]:
        if len(row) != len(header):
            raise SignalError(f"{where} line {line}: {len(row)} fields under the {len(header)} columns {','.join(header)}")
        rows.append((line, dict(zip(header, row))))
    return rows


def parse_inputs(items: list[str] | None, valid: tuple[str, ...]) -> dict[str, Signal]:
    """``NAME=SIGNAL`` items -> signals by input name (names checked, with a suggestion)."""
    from ehspcs_sym.analysis.linear import did_you_mean

    signals: dict[str, Signal] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise SignalError(f"--input {item!r}: expected NAME=SIGNAL")
        if not valid:  # its sources are constants: the open loop runs without --input
            raise SignalError(f"--input {name}: the model has no inputs (its sources are constant values); "
                              "simulate without --input runs its open loop")
        if name not in valid:
            raise SignalError(did_you_mean(name, valid, "input").summary())
        if name in signals:
            raise SignalError(f"--input {name}: given twice")
        try:
            signals[name] = parse_signal(text)
        except SignalError as exc:  # the option and the input it drives, then the signal's own message
            raise SignalError(f"--input {name}: {exc.problems[0]}") from None
    return signals
