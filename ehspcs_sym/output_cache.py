"""Cached command output, keyed by the content hash of everything that determines it.

``inspect`` of an unchanged model prints exactly what it printed before, so the
CLI can answer from a cache entry without importing sympy or deriving anything.
The key is the sha256 of

- the command and its normalised options (``--set``, ``--at``, the output form);
- the model argument as given and the model file's bytes (a model path that is
  not a regular file of at most 64 MiB is never cached); the working directory
  only when ``sys.path`` has an entry read relative to it (``python -c``:
  modules are then found from it).  A relative model path is otherwise covered by its text and
  bytes (a model reads no other file, and messages name it as given), so the
  same command in another folder answers from the same entry;
- every file of the installed ``ehspcs_sym`` package (code, built-in models,
  schema), the interpreter's version and ``sys.path``;
- the name and version of every distribution installed on ``sys.path`` (its
  ``*.dist-info`` / ``*.egg-info`` folder names) and the ``EHSPCS_*`` variables.

Each entry also records the file, size and modification time of every
third-party module the computation imported (sympy, numpy, ...), checked again
before the entry is used, and the SHA-256 of its own content.  An entry that
does not match in every respect, or cannot be read safely, is a miss: the
output is computed as usual and the entry replaced.  Only successful runs
(exit 0) are stored; errors are always computed afresh.  The folder is the
compiled-library cache's (:mod:`ehspcs_sym.codegen.cache`: private, checked
like ssh's, nothing followed through a link); a folder that fails those checks
is refused (``CacheError``, one line), as by the library cache, never skipped.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

FORMAT = "ehspcs-output-cache/1"
MAX_MODEL_BYTES = 64 << 20
_PACKAGE = Path(__file__).resolve().parent


@dataclass(frozen=True)
class CommandOutput:
    """What a successful command printed: its standard output and its standard-error lines."""

    stdout: str
    stderr: tuple[str, ...] = ()


def package_digest(package: Path = _PACKAGE, exclude: tuple[str, ...] = ()) -> str:
    """sha256 of every file of the package (relative names and bytes; ``__pycache__`` and the top-level folders
    named in ``exclude`` left out)."""
    digest = hashlib.sha256(b"ehspcs-package/1\0")
    files = sorted(p for p in package.rglob("*") if "__pycache__" not in p.parts and p.is_file()
                   and p.relative_to(package).parts[0] not in exclude)
    for path in files:
        digest.update(str(path.relative_to(package)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def installed_distributions(path: list[str] | None = None) -> list[str]:
    """The ``*.dist-info`` and ``*.egg-info`` names (name and version) of every folder on ``sys.path``."""
    found = []
    for entry in path if path is not None else sys.path:
        try:
            names = os.listdir(entry or ".")
        except OSError:
            continue
        found += [f"{entry}/{name}" for name in names if name.endswith((".dist-info", ".egg-info"))]
    return sorted(found)


def _model_digest(model: str | None) -> str | None:
    """sha256 of the model file's bytes; ``"-"`` for a name that is no file (a built-in model, hashed with the
    package); None for a path that must not be read here (not a regular file, or too large)."""
    if model is None or not os.path.lexists(model):
        return "-"
    try:
        info = os.stat(model)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MAX_MODEL_BYTES:
            return None
        descriptor = os.open(model, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
        try:
            if not stat.S_ISREG(os.fstat(descriptor).st_mode):
                return None
            chunks = []
            while chunk := os.read(descriptor, 1 << 20):
                chunks.append(chunk)
        finally:
            os.close(descriptor)
    except OSError:
        return None
    return hashlib.sha256(b"".join(chunks)).hexdigest()


def _imports_depend_on_folder(path: list[str] | None = None) -> bool:
    """Whether ``sys.path`` has an entry read relative to the working directory (``''`` or ``.`` with ``python -c``).

    A relative entry that names nothing on disk and is claimed by a path hook of its own (an editable install's
    finder) is no folder; any other relative entry (a folder, a zip file, one no finder has claimed yet) counts as
    the working directory.
    """
    from importlib.machinery import FileFinder
    from zipimport import zipimporter

    for entry in path if path is not None else sys.path:
        if os.path.isabs(entry):
            continue
        finder = sys.path_importer_cache.get(entry)
        if finder is None or isinstance(finder, (FileFinder, zipimporter)) or os.path.lexists(entry):
            return True
    return False


def output_key(command: str, model: str | None, options: Mapping[str, object]) -> str | None:
    """The cache key of one command's output, or None when it must not be cached."""
    model_digest = _model_digest(model)
    if model_digest is None:
        return None
    where = ""
    if _imports_depend_on_folder():
        try:
            where = os.getcwd()
        except OSError:
            return None
    environment = sorted((k, v) for k, v in os.environ.items() if k.startswith("EHSPCS_"))
    parts = [FORMAT, command, repr(sorted(options.items())), repr(model), where, model_digest, package_digest(),
             sys.version, repr(sys.path), repr(installed_distributions()), repr(environment)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def _imported_modules() -> dict[str, list]:
    """File, size and mtime of the top-level third-party modules imported now (what an upgrade rewrites)."""
    standard = getattr(sys, "stdlib_module_names", frozenset())
    modules = {}
    for name, module in list(sys.modules.items()):
        if "." in name or name in standard or name.startswith(("ehspcs_sym", "_")):
            continue
        origin = getattr(module, "__file__", None)
        if not origin:
            continue
        try:
            info = os.stat(origin)
        except OSError:
            continue
        modules[name] = [origin, info.st_size, info.st_mtime_ns]
    return dict(sorted(modules.items()))


def _modules_unchanged(modules: Mapping[str, list]) -> bool:
    for origin, size, mtime in modules.values():
        try:
            info = os.stat(origin)
        except OSError:
            return False
        if (info.st_size, info.st_mtime_ns) != (size, mtime):
            return False
    return True


def _checksum(body: Mapping[str, object]) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def _entry_name(key: str) -> str:
    return f"output-{key[:40]}.json"


def read_entry(name: str, key: str, format_: str = FORMAT) -> dict | None:
    """The body of the cache entry ``name`` if it is sound (its format, key and checksum) and still current
    (every third-party module it recorded unchanged); None otherwise (a miss)."""
    from ehspcs_sym.codegen.cache import _read_private, cache_folder

    folder = cache_folder()  # a folder that cannot be trusted is refused (CacheError), as by the library cache
    try:
        folder_fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    except OSError:
        return None
    try:
        data = _read_private(folder_fd, name)
    finally:
        os.close(folder_fd)
    if data is None:
        return None
    try:
        entry = json.loads(data.decode("utf-8"))
        body, checksum = entry["body"], entry["sha256"]
        if body["format"] != format_ or body["key"] != key or checksum != _checksum(body):
            return None
        return body if _modules_unchanged(body["modules"]) else None
    except (UnicodeDecodeError, ValueError, KeyError, TypeError, AttributeError):
        return None


def write_entry(name: str, key: str, content: Mapping[str, object], format_: str = FORMAT) -> None:
    """Record ``content`` as the entry ``name`` with its format, key, the imported modules and a checksum
    (exclusive temporary file, renamed into place); a cache that cannot be written is left alone."""
    from ehspcs_sym.codegen.cache import CacheError, _install, cache_folder

    body = {"format": format_, "key": key, "modules": _imported_modules(), **content}
    data = json.dumps({"body": body, "sha256": _checksum(body)}).encode()
    folder = cache_folder()  # refused (CacheError) as in read_entry; a folder that then fails to take the entry:
    try:  # left alone, the output was computed
        _install(folder, name, data)
    except (CacheError, OSError):
        return


def load_output(key: str) -> CommandOutput | None:
    """The cached output of ``key`` if its entry is sound and still current; None otherwise (a miss)."""
    body = read_entry(_entry_name(key), key)
    if body is None:
        return None
    stdout, stderr = body.get("stdout"), body.get("stderr")
    if not isinstance(stdout, str) or not (isinstance(stderr, list) and all(isinstance(s, str) for s in stderr)):
        return None
    return CommandOutput(stdout, tuple(stderr))


def store_output(key: str, output: CommandOutput) -> None:
    """Record ``output`` under ``key``; a cache that cannot be written is left alone (the output was computed,
    so nothing is lost)."""
    write_entry(_entry_name(key), key, {"stdout": output.stdout, "stderr": list(output.stderr)})


def cached_output(command: str, model: str | None, options: Mapping[str, object],
                  compute: Callable[[], CommandOutput], enabled: bool = True) -> CommandOutput:
    """``compute()``'s output, from the cache when an entry for exactly these inputs is current.

    After computing, the entry is stored only if the model file still has the
    bytes it had before (a file rewritten meanwhile is not cached).
    """
    key = output_key(command, model, options) if enabled else None
    if key is not None and (found := load_output(key)) is not None:
        return found
    output = compute()
    if key is not None and output_key(command, model, options) == key:
        store_output(key, output)
    return output
