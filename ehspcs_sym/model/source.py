"""Model files as input: a regular file of bounded size, read with a bound, and its name made safe to show.

A model path that is a directory, FIFO, device or socket, or a file over
:data:`MAX_MODEL_BYTES`, is refused at once without reading it (a FIFO or
``/dev/zero`` never blocks the reader).  :func:`display_path` is the form of a
file name that may appear in messages and generated files.
"""

from __future__ import annotations

import os
import stat
import unicodedata
from pathlib import Path

from ehspcs_sym.errors import ModelError
from ehspcs_sym.units import range_problem

MAX_MODEL_BYTES = 64 * 2**20
"""Largest model file read (64 MiB); larger files are refused before reading."""


def display_path(path: str | Path) -> str:
    """``path`` as it may appear in messages and generated files.

    Bytes that are not UTF-8 become ``\\xNN``, and control, format and
    other invisible characters ``\\xNN`` / ``\\uNNNN``, so a file name never
    carries them raw into a terminal, a C comment or XML.
    """
    raw = os.fsencode(path).decode("utf-8", errors="backslashreplace")
    return "".join(_escape_character(ch) for ch in raw)


def _escape_character(ch: str) -> str:
    if unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"):
        return f"\\x{ord(ch):02x}" if ord(ch) < 256 else f"\\u{ord(ch):04x}"
    return ch


def read_model_text(path: Path, source: str, noun: str = "model") -> str:
    """The UTF-8 text of a regular model file, read with a bound (see :func:`load_model`).

    ``noun`` names the file in messages (``"table"`` for a signal's CSV file, read the same way).
    """
    try:
        info = os.stat(path)
        _check_regular(info, source, noun)
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as exc:
        raise ModelError(f"{source}: cannot read {noun} file: {exc.strerror or exc}") from None
    try:
        _check_regular(os.fstat(descriptor), source, noun)  # the file opened is the one checked
        chunks, size = [], 0
        while size <= MAX_MODEL_BYTES:
            chunk = os.read(descriptor, min(1 << 20, MAX_MODEL_BYTES + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise ModelError(f"{source}: cannot read {noun} file: {exc.strerror or exc}") from None
    finally:
        os.close(descriptor)
    if size > MAX_MODEL_BYTES:
        raise ModelError(f"{source}: {noun} file is larger than {MAX_MODEL_BYTES // 2**20} MiB")
    data = b"".join(chunks)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelError(f"{source}: {noun} file is not UTF-8 text (byte {data[exc.start]:#04x} at offset {exc.start})") from None


BYTE_ORDER_MARK = "\ufeff"
"""U+FEFF, which editors on Windows write at the start of a UTF-8 file (TOML 1.0 does not allow it)."""


def toml_text(text: str) -> str:
    """The model text TOML reads: ``text`` without a leading UTF-8 byte-order mark.

    Only the parser's view drops it: the model's content hash stays that of
    the file's bytes, the mark included (:func:`~ehspcs_sym.model.format.parse_model`).
    Positions in TOML's messages are then those an editor shows, which hides the mark.
    """
    return text[1:] if text.startswith(BYTE_ORDER_MARK) else text


def _check_regular(info: os.stat_result, source: str, noun: str = "model") -> None:
    """Refuse anything but a regular file of bounded size, before reading it."""
    mode = info.st_mode
    if not stat.S_ISREG(mode):
        what = ("a directory" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode)
                else "a device" if stat.S_ISCHR(mode) or stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
                else "not a regular file")
        raise ModelError(f"{source}: the {noun} path is {what}, not a regular file")
    if info.st_size > MAX_MODEL_BYTES:
        raise ModelError(f"{source}: {noun} file is larger than {MAX_MODEL_BYTES // 2**20} MiB ({info.st_size} bytes)")


class OutOfRangeLiteral(float):
    """A TOML float whose written value is outside the normal double range (``1e-400``, ``1e-310``, ``1e400``).

    It is the double ``float`` makes of it (0, a subnormal, ``inf``) and keeps
    the text as written, so the reader can say the value underflows or
    overflows instead of reporting the 0 or ``inf`` it became.
    """

    text: str

    def __new__(cls, text: str) -> "OutOfRangeLiteral":
        literal = super().__new__(cls, text)
        literal.text = str(text)
        return literal


def toml_float(text: str) -> float:
    """``parse_float`` for :func:`tomllib.loads`: a plain float, or an :class:`OutOfRangeLiteral`."""
    return OutOfRangeLiteral(text) if range_problem(text) is not None else float(text)
