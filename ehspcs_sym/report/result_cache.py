"""The report's files, cached by the content hash of everything that determines them.

``ehspcs-gen report`` on an unchanged installation writes exactly the files it
wrote before (the report is deterministic to the byte), so a repeated run can
write them from a cache entry without importing sympy or running anything.
The key is the sha256 of

- every file of the installed ``ehspcs_sym`` package (code, built-in models,
  readings, schema) and the generator's digest (templates, C runtime, the
  printing libraries' versions), the interpreter's version and ``sys.path``;
- the name and version of every distribution on ``sys.path``, the
  ``EHSPCS_*`` variables and the BLAS thread variables (the thread count
  changes the order of a sum);
- the C compiler (resolved executable, size, mtime), its flags, and the
  machine and CPU model and flags (the kernels numpy's BLAS picks).

Each entry also records the file, size and modification time of every
third-party module the run imported (checked again before use, as the output
cache of ``inspect`` does, :mod:`ehspcs_sym.output_cache`) and the SHA-256 of
its own content.  Anything that does not match, or cannot be read safely,
is a miss: the report is computed as usual and the entry replaced.  The
folder is the compiled-library cache's (:mod:`ehspcs_sym.codegen.cache`).
"""

from __future__ import annotations

import base64
import hashlib
import os
import platform
import shutil
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

from ehspcs_sym.output_cache import installed_distributions, package_digest, read_entry, write_entry

FORMAT = "ehspcs-report-cache/1"
_BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

Files = Mapping[str, "bytes | str"]


def _cpu() -> str:
    """The CPU's model name and flags as the kernel states them (empty where it does not)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as info:
            lines = [line.strip() for line in info.read(1 << 20).splitlines()]
    except OSError:
        return ""
    keep = [line for line in lines if line.startswith(("model name", "flags", "Features", "CPU part"))]
    return "\n".join(dict.fromkeys(keep))


def _compiler() -> str:
    """``$CC`` as given and the file its command resolves to (path, size, mtime); the flags are in the package."""
    text = os.environ.get("CC", "").strip() or "cc"
    words = text.split() or ["cc"]
    executable = os.path.realpath(shutil.which(words[0]) or words[0])
    try:
        status = os.stat(executable)
    except OSError:
        return repr((text, executable))
    return repr((text, executable, status.st_size, status.st_mtime_ns))


def report_key() -> str:
    """The cache key of the report's files for this installation, interpreter, environment and machine
    (light: nothing heavier than hashing the package's files is imported or run)."""
    from ehspcs_sym.codegen.digest import generator_digest

    environment = sorted((k, v) for k, v in os.environ.items() if k.startswith("EHSPCS_") or k in _BLAS_VARIABLES)
    parts = [FORMAT, package_digest(), generator_digest(), sys.version, repr(sys.path), repr(installed_distributions()),
             repr(environment), _compiler(), platform.machine(), _cpu()]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def _entry_name(key: str) -> str:
    return f"report-{key[:40]}.json"


def _encode(files: Files) -> dict[str, list[str]]:
    return {name: ["text", content] if isinstance(content, str) else ["bytes", base64.b64encode(content).decode("ascii")]
            for name, content in files.items()}


def _decode(encoded: Mapping[str, list]) -> dict[str, bytes | str]:
    files: dict[str, bytes | str] = {}
    for name, (kind, content) in encoded.items():
        if not (isinstance(name, str) and isinstance(content, str) and kind in ("text", "bytes")):
            raise ValueError("not a report entry")
        files[name] = content if kind == "text" else base64.b64decode(content.encode("ascii"), validate=True)
    return files


def load_report(key: str) -> dict[str, bytes | str] | None:
    """The cached files of ``key`` if the entry is sound and still current; None otherwise (a miss)."""
    body = read_entry(_entry_name(key), key, FORMAT)
    try:
        return None if body is None else _decode(body["files"])
    except (ValueError, KeyError, TypeError, AttributeError):
        return None


def store_report(key: str, files: Files) -> None:
    """Record ``files`` under ``key``; a cache that cannot be written is left alone (the report was computed,
    so nothing is lost)."""
    write_entry(_entry_name(key), key, {"files": _encode(files)}, FORMAT)


def cached_report(compute: Callable[[], Files], enabled: bool = True) -> tuple[Files, bool]:
    """``(files, from_cache)``: ``compute()``'s files, from the cache when an entry for exactly this installation
    is current.  After computing, the entry is stored only if the key is still the same (no file of the package
    or the environment changed meanwhile)."""
    key = report_key() if enabled else None
    if key is not None and (found := load_report(key)) is not None:
        return found, True
    files = compute()
    if key is not None and report_key() == key:
        store_report(key, files)
    return files, False


def _compute() -> Files:
    """The report's files, its drawing process (where a worker pays) forked before the heavy imports, so that it
    imports matplotlib while this process imports sympy and the rest (:class:`~ehspcs_sym.report.parallel.Drawer`).

    The collector stays paused until the files are made; then every object that survived is moved to the
    oldest generation (``gc.freeze`` and ``gc.unfreeze``), where a collection that had run would have
    promoted it: otherwise the collector's first young-generation pass after the pause walks the whole heap
    of the report (0.06-0.11 s of CPU, serial, before the files are written) to find almost nothing.
    """
    import gc

    from ehspcs_sym.collection import paused_collection
    from ehspcs_sym.report import parallel
    from ehspcs_sym.report.figures import drawing_painter
    from ehspcs_sym.report.lean_imports import without_numpy_tools

    with paused_collection():  # imports leave no cyclic garbage: no walks of the growing heap while they run
        with parallel.Drawer(drawing_painter, fork=parallel.parallel_pays()) as drawer:
            with without_numpy_tools():  # scipy's namespace and lambdify's would load numpy.f2py and numpy.testing
                from ehspcs_sym.report.report import report_files

                files = report_files(drawer)  # its lambdify calls, in this process and in the rig's worker
        gc.freeze()
        gc.unfreeze()
    return files


def write_cached_report(out: Path, enabled: bool = True) -> tuple[Path, bool, tuple[str, ...], tuple[str, ...]]:
    """``ehspcs-gen report``: write the report's files to ``out`` (through :func:`ehspcs_sym.files.write_tree`),
    from the cache when it holds them for this installation; returns the report's path, whether it was cached,
    the files it rewrote that were not as the report had written them (edited since: ``TreeResult.edited``) and
    the edited files it no longer writes, left in the folder (``TreeResult.kept``)."""
    from ehspcs_sym.files import write_tree

    files, from_cache = cached_report(_compute, enabled)
    written = write_tree(files, out, "ehspcs-gen report")
    return out / "report.md", from_cache, written.edited, written.kept
