"""The compiled-library cache: code we load, so it is treated as such.

The cache folder is ``$EHSPCS_CACHE`` (empty or unset: ``$XDG_CACHE_HOME/ehspcs_sym``, else ``~/.cache/ehspcs_sym``;
``~`` expanded; a relative path refused).  Like ssh with its keys, the
folder must belong to the user and be writable by nobody else; it is created
with mode 0700.  Each entry is a library ``<stem>.so`` and its record
``<stem>.sha256``, which names the entry's key and the SHA-256 of the bytes
this tool compiled; the library itself carries its key (the text
:func:`library_identity` gives, compiled in as a constant), so a library and
record swapped or copied between entries, or a library copied with a record
recomputed for it, is refused for any other key:

- nothing in the folder is followed through a symbolic link (every open is
  ``O_NOFOLLOW``, relative to the opened folder);
- a library is built in a private scratch folder, copied into a file created
  exclusively in the cache (``mkstemp``) and renamed into place, under a lock;
- before every load the entry must be a regular file of the user, writable by
  nobody else, non-empty, hash to its record, and both record and library must
  name the key asked for; anything else (no record, a mismatch, another key, a
  truncated or empty file, a link) is rebuilt, never loaded;
- an entry that passes these checks but that its loader refuses after loading
  it (:class:`~ehspcs_sym.codegen.build.CompiledModel` reads the key back from
  the library's own constant) is removed with :func:`evict`, under the lock and
  only while its bytes are those refused, and built again.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import re
import stat
from collections.abc import Callable, Iterator
from pathlib import Path

from ehspcs_sym.errors import EhspcsError

VARIABLE = "EHSPCS_CACHE"
_OPEN_FILE = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC  # a FIFO planted in the cache: opened, not waited on
_LOCK_NAME = ".lock"
RECORD_FORMAT = "ehspcs-library-cache/2"
IDENTITY_TAG = "ehspcs-library-key/1:"
_KEY = re.compile(r"[0-9a-f]{64}")


class CacheError(EhspcsError):
    """The cache folder cannot be trusted or used."""


def _where(path: Path, from_variable: bool) -> str:
    return f"{VARIABLE}={str(path)!r}" if from_variable else f"cache folder {str(path)!r} (set {VARIABLE} to use another)"


def default_folder() -> Path:
    """``$XDG_CACHE_HOME/ehspcs_sym``, or ``~/.cache/ehspcs_sym`` where that variable is unset, empty or not
    absolute (the XDG Base Directory rule: a relative value is ignored)."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    return (Path(base) if base and os.path.isabs(base) else Path.home() / ".cache") / "ehspcs_sym"


def _configured() -> tuple[Path, str]:
    """The cache folder the environment names and how to name it in a message; a relative path or a dangling
    link is refused."""
    text = os.environ.get(VARIABLE, "")
    from_variable = bool(text.strip())
    path = Path(os.path.expanduser(text)) if from_variable else default_folder()
    where = _where(path, from_variable)
    if not path.is_absolute():
        raise CacheError(f"{where}: a relative path is refused; give an absolute folder")
    if path.is_symlink() and not path.exists():
        raise CacheError(f"{where}: a dangling symbolic link")
    return path, where


def check_setting() -> None:
    """Refuse a cache setting :func:`cache_folder` would refuse, before any work and without creating the folder
    (every command calls it: a bad ``EHSPCS_CACHE`` is a user error wherever it would be read).

    Raises
    ------
    CacheError
        As :func:`cache_folder`, for a folder that exists or a path that cannot be one.
    """
    path, where = _configured()
    if os.path.lexists(path):
        check_folder(path, where)


def cache_folder() -> Path:
    """The cache folder, created (mode 0700) if missing, after the ssh-like checks.

    Raises
    ------
    CacheError
        One line naming the variable: a relative path, a file, a dangling link,
        a folder of another user, writable by group or others, or read-only.
    """
    path, where = _configured()
    if not path.exists():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            os.mkdir(path, 0o700)
        except FileExistsError:
            pass
        except OSError as exc:
            raise CacheError(f"{where}: cannot create the folder: {exc.strerror or exc}") from None
    check_folder(path, where)
    return path


def check_folder(path: Path, where: str) -> None:
    """Refuse a cache folder that is not a folder of the user, private to the user and writable."""
    try:
        status = os.stat(path)
    except OSError as exc:
        raise CacheError(f"{where}: {exc.strerror or exc}") from None
    if not stat.S_ISDIR(status.st_mode):
        raise CacheError(f"{where}: not a folder")
    mode = stat.S_IMODE(status.st_mode)
    if status.st_uid != os.getuid():
        raise CacheError(f"{where}: bad owner: the folder belongs to uid {status.st_uid}, not to you (uid {os.getuid()})")
    if mode & 0o022:
        raise CacheError(f"{where}: bad permissions {mode:04o}: writable by group or others; run chmod 700 on it")
    if not mode & 0o200 or not os.access(path, os.W_OK | os.X_OK):
        raise CacheError(f"{where}: the folder is read-only")


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _read_private(folder_fd: int, name: str) -> bytes | None:
    """The bytes of ``name`` if it is a non-empty regular file of the user that nobody else can write; else None."""
    try:
        fd = os.open(name, _OPEN_FILE, dir_fd=folder_fd)
    except OSError:  # missing, or a symbolic link (ELOOP)
        return None
    try:
        status = os.fstat(fd)
        if not stat.S_ISREG(status.st_mode) or status.st_uid != os.getuid() or status.st_mode & 0o022 or status.st_size == 0:
            return None
        chunks = []
        while chunk := os.read(fd, 1 << 20):
            chunks.append(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def library_identity(key: str) -> str:
    """The text a library built for ``key`` must carry in its bytes, NUL-terminated (a C string constant).

    Raises
    ------
    ValueError
        For a key that is not 64 lower-case hexadecimal digits (a SHA-256).
    """
    if not _KEY.fullmatch(key):
        raise ValueError(f"a cache key is a SHA-256 in hexadecimal, not {key!r}")
    return IDENTITY_TAG + key


def _carries(library: bytes, key: str) -> bool:
    return (library_identity(key) + "\0").encode() in library


def _record(key: str, library: bytes) -> bytes:
    """The record of an entry: its format, its key and the SHA-256 of its library."""
    return f"{RECORD_FORMAT} key={key} sha256={_sha256(library)}\n".encode()


def verified(folder: Path, stem: str, key: str) -> Path | None:
    """The path of ``<stem>.so`` if its record ``<stem>.sha256`` names ``key`` and the library's SHA-256, and the
    library carries ``key`` (:func:`library_identity`); None otherwise (rebuild it)."""
    found = _verified_entry(folder, stem, key)
    return None if found is None else found[0]


def _verified_entry(folder: Path, stem: str, key: str) -> tuple[Path, str] | None:
    """:func:`verified`'s path and the SHA-256 of the library's bytes it checked, or None."""
    library_identity(key)  # a bad key is refused before anything is read
    folder_fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
    try:
        record = _read_private(folder_fd, f"{stem}.sha256")
        library = _read_private(folder_fd, f"{stem}.so")
    finally:
        os.close(folder_fd)
    if record is None or library is None or record != _record(key, library) or not _carries(library, key):
        return None
    return folder / f"{stem}.so", _sha256(library)


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """The cache's lock (``.lock``, ``flock``): one process at a time builds, installs or removes an entry."""
    where = _where(folder, bool(os.environ.get(VARIABLE, "").strip()))
    try:
        lock_fd = os.open(folder / _LOCK_NAME, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, 0o600)
    except OSError as exc:
        raise CacheError(f"{where}: cannot open its lock file {_LOCK_NAME}: {exc.strerror or exc}") from None
    try:
        fcntl.flock(lock_fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(lock_fd)


def evict(stem: str, digest: str) -> bool:
    """Remove the entry ``<stem>`` (library and record) if its library's bytes still have the SHA-256 ``digest``
    (the bytes a loader refused); an entry another process has rebuilt meanwhile is left.  Returns whether the
    entry is gone (removed now, or already missing).

    Raises
    ------
    CacheError
        If the folder cannot be trusted, or the entry cannot be removed (the message names its files).
    """
    folder = cache_folder()
    with _locked(folder):
        folder_fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        try:
            library = _read_private(folder_fd, f"{stem}.so")
            if library is not None and _sha256(library) != digest:
                return False
            for name in (f"{stem}.so", f"{stem}.sha256"):
                try:
                    os.unlink(name, dir_fd=folder_fd)  # removes a link itself, never its target
                except FileNotFoundError:
                    pass
                except OSError as exc:
                    raise CacheError(f"{folder / name}: cannot remove a cache entry that failed its check: "
                                     f"{exc.strerror or exc}; delete it") from None
        finally:
            os.close(folder_fd)
    return True


def _install(folder: Path, name: str, data: bytes) -> None:
    """Write ``data`` to a file created exclusively in ``folder`` and rename it over ``name`` (never through a link)."""
    import tempfile  # here, not at the top: every command imports this module for check_setting

    fd, temporary = tempfile.mkstemp(prefix=".tmp-", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.rename(temporary, folder / name)  # replaces a link itself, never its target
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def cached_library(stem: str, key: str, build: Callable[[Path], Path]) -> Path:
    """The verified library ``<stem>.so`` of ``key``, built with ``build(scratch_folder) -> library`` if needed.

    ``build`` must compile the text of :func:`library_identity` of ``key`` into the library as a string
    constant: an entry is used only for the key its record and its own bytes name.

    Raises
    ------
    CacheError
        If the folder cannot be trusted, or the build gives no library or one that does not carry ``key``.
    """
    return cached_entry(stem, key, build)[0]


def cached_entry(stem: str, key: str, build: Callable[[Path], Path]) -> tuple[Path, str]:
    """:func:`cached_library`'s path and the SHA-256 of the bytes verified there (for :func:`evict`)."""
    folder = cache_folder()
    found = _verified_entry(folder, stem, key)
    if found is not None:
        return found
    where = _where(folder, bool(os.environ.get(VARIABLE, "").strip()))
    with _locked(folder):
        found = _verified_entry(folder, stem, key)  # another process may have built it meanwhile
        if found is not None:
            return found
        import tempfile

        with tempfile.TemporaryDirectory(prefix="ehspcs-build-") as scratch:
            built = build(Path(scratch))
            data = built.read_bytes() if built.is_file() and not built.is_symlink() else b""
        if not data:
            raise CacheError(f"the C compiler exited 0 but wrote no library for {stem}; nothing was cached")
        if not _carries(data, key):
            raise CacheError(f"the library built for {stem} does not carry its key; nothing was cached")
        for name, content in ((f"{stem}.so", data), (f"{stem}.sha256", _record(key, data))):
            try:
                _install(folder, name, content)
            except OSError as exc:  # a folder in the entry's place is not removed: the cache did not make it
                hint = "; something the cache did not make is in its place: remove it" if (folder / name).is_dir() else ""
                raise CacheError(f"{where}: cannot write its entry {name}: {exc.strerror or exc}{hint}") from None
    found = _verified_entry(folder, stem, key)
    if found is None:
        raise CacheError(f"{folder}: the library {stem}.so changed while it was installed; run again")
    return found
