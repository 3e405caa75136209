"""The one writer: every file ehspcs-gen writes goes through this module.

Public API (use nothing else to write output):

``write_file(path, content, *, make_parents=True) -> Path``
    One file (CSV, JSON, Markdown, PNG bytes, an FMU).  A regular file is
    written to a temporary in the same folder, flushed and renamed over the
    target, so the target is always either the old or the new complete file.
    A character device or FIFO (``/dev/stdout``, ``/dev/null``, a named pipe)
    is written through, never renamed over; ``-``, ``/dev/stdout``,
    ``/dev/stderr`` and ``/dev/fd/N`` write to the process's own descriptor.
    A symlink to a device or FIFO writes through it.  Refused in one line
    (:class:`~ehspcs_sym.errors.OutputError`): a symlink to a file (the file it
    names may be anyone's, anywhere: name the file itself to replace it), a
    dangling symlink, a directory, a path with a trailing slash, a parent that
    is a file.  Missing parent folders are created (``make_parents=False``
    refuses them instead).

``write_files([(path, content), ...]) -> list[Path]``
    The several outputs of one command, all or none: every target checked
    and every regular file staged as its temporary before any is renamed
    over its target; streams, devices and FIFOs are written through last.
    ``check_output(path)`` refuses a bad target (and creates its parents)
    before the work that fills it; ``is_standard_output(path)`` tells the CLI
    to send its human summary to standard error.  A closed pipe on a stream
    or FIFO is a ``BrokenPipeError`` (exit 141, as on standard output).

``write_tree(files, outdir, owner) -> TreeResult``
    A whole output folder (``generate``, ``report``) that the tool *owns*: it
    records the files it wrote, with their SHA-256, in ``MANIFEST_NAME``
    (written with the files).  A folder is refused unless it is missing,
    empty, or holds a manifest.  A regeneration replaces or deletes only files
    listed in the manifest; every other entry (the user's files, symlinks,
    FIFOs, empty folders) is kept with its inode, content and mode.  A listed
    file the new output no longer contains is deleted only if it is as the
    tool wrote it (its recorded SHA-256); one edited since is kept with its
    inode, content and mode and dropped from the manifest (it is the user's
    now: ``TreeResult.kept``, for one warning line naming it).  A listed file
    the new output rewrites is replaced even if edited (``TreeResult.edited``,
    for one warning line): its name is the output's.
    ``tree_differences`` compares ``files`` (and the manifest they imply)
    with a folder, for ``--check``.

``figure_png(figure, dpi) -> bytes``
    A matplotlib figure rendered in memory, for ``write_file``/``write_tree``.

``json_text(data) -> tuple[str, list[str]]``
    JSON with every NaN or infinity written as ``null``; the second item
    names each replaced value (print it as a warning).

Every ``OSError`` (permission, read-only file system, no space, is a
directory, ...) becomes one ``OutputError`` line naming the path, and no
temporary file is left behind.

Crash safety of a folder (issue 11.5).  Writers of one folder are serialised
by ``fcntl.flock`` on its parent folder.  The new tree is built in a sibling
staging folder: new files, plus the folder's other entries carried over
without copying (hard links for files, recreated symlinks, FIFOs and
folders with their modes).  ``renameat2(RENAME_EXCHANGE)`` then swaps the
two folders in one step, so the output path always exists and always holds
one complete version; the old version, now at the staging name, is removed.
A symlink flip (``out -> out.v2``) would give the same guarantee but changes
what git sees (a tracked folder becomes a link), so it is not used.  Where
the exchange or the carrying is not possible (a file system without
``RENAME_EXCHANGE``, a file that cannot be hard-linked, a socket or device in
the folder) the files are replaced one by one in place after a journal of
the renames is written; a run killed in the middle leaves the journal, and
the next run completes it before anything else.  The next run also removes
stale staging folders and temporaries.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import fcntl
import glob
import hashlib
import json
import math
import os
import secrets
import shutil
import stat
import struct
import sys
import time
import zlib
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ehspcs_sym.errors import OutputError

Content = str | bytes
MANIFEST_NAME = "ehspcs-manifest.json"
MANIFEST_FORMAT = "ehspcs-manifest/1"
_JOURNAL = ".ehspcs-journal.json"
_STAGE_TAG = ".ehspcs-stage-"
_TEMP_TAG = ".ehspcs-tmp-"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100
_STD_STREAMS = {"-": 1, "/dev/stdout": 1, "/dev/stderr": 2}


# ---------------------------------------------------------------- test hooks

def _pause_point(point: str, index: int = 0) -> None:
    """Test hook: ``EHSPCS_TEST_PAUSE=POINT[#INDEX]:SIGNAL_FILE`` creates SIGNAL_FILE and sleeps at that point.

    ``INDEX`` picks one hit of a point met once per file (``stage-file``,
    ``between-renames``); the kill tests ``kill -9`` the paused process.
    """
    wanted, _, signal_file = os.environ.get("EHSPCS_TEST_PAUSE", "").partition(":")
    name, _, number = wanted.partition("#")
    if name == point and int(number or 0) == index:
        Path(signal_file).write_text(str(os.getpid()))
        time.sleep(60)


def _durable() -> bool:
    """Test hook: ``EHSPCS_TEST_NO_FSYNC=1`` skips fsync (a kill -9 test does not need it; a power cut would)."""
    return os.environ.get("EHSPCS_TEST_NO_FSYNC", "") != "1"


def _exchange_allowed() -> bool:
    """Test hook: ``EHSPCS_TEST_SWAP=inplace`` forces the in-place fallback."""
    return os.environ.get("EHSPCS_TEST_SWAP", "") != "inplace"


# ---------------------------------------------------------------- small helpers

def _bytes(content: Content) -> bytes:
    return content.encode() if isinstance(content, str) else content


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _error(path: Path | str, exc: OSError, doing: str = "cannot write") -> OutputError:
    reason = exc.strerror or str(exc)
    return OutputError(f"{path}: {doing}: {reason}")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(directory: Path) -> None:
    if not _durable():
        return
    with contextlib.suppress(OSError):
        fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _check_parent(path: Path, make_parents: bool | None) -> None:
    """Refuse a parent that is a file or a dangling link; create missing parents (or refuse them; None: leave
    them missing)."""
    for ancestor in reversed(path.parents):
        if os.path.lexists(ancestor) and not ancestor.is_dir():
            what = "a dangling symlink" if ancestor.is_symlink() and not ancestor.exists() else "not a folder"
            raise OutputError(f"{path}: cannot write: {ancestor} is {what}")
    if make_parents is not None and not path.parent.is_dir():
        if not make_parents:
            raise OutputError(f"{path}: cannot write: folder {path.parent} does not exist")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _error(path.parent, exc, "cannot create folder") from None


@contextlib.contextmanager
def _locked(directory: Path) -> Iterator[None]:
    """An exclusive ``flock`` on ``directory`` (serialises writers of outputs in it)."""
    try:
        fd = os.open(directory, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:  # a folder we may write but not read: no lock, and the write itself reports what fails
        yield
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _write_new(path: Path, data: bytes, mode: int) -> None:
    """Create ``path`` exclusively with ``data`` and ``mode``, flushed to disk."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    try:
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view):]
        os.fchmod(fd, mode)
        if _durable():
            os.fsync(fd)
    finally:
        os.close(fd)


def _write_through(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _std_descriptor(text: str) -> int | None:
    if text in _STD_STREAMS:
        return _STD_STREAMS[text]
    for stem in ("/dev/fd/", "/proc/self/fd/"):
        if text.startswith(stem) and text[len(stem):].isdigit():
            return int(text[len(stem):])
    return None


# ---------------------------------------------------------------- one file

def write_file(path: str | os.PathLike, content: Content, *, make_parents: bool = True) -> Path:
    """Write one output file atomically (or through, for a device or FIFO).

    Parameters
    ----------
    path
        The target.  See the module docstring for what is refused.
    content
        Text (written as UTF-8) or bytes.
    make_parents
        Create missing parent folders (else refuse them).

    Returns
    -------
    Path
        The path written.

    Raises
    ------
    OutputError
        One line naming the path and the reason; nothing is left behind.
    """
    return write_files([(path, content)], make_parents=make_parents)[0]


def write_files(outputs: Sequence[tuple[str | os.PathLike, Content]], *, make_parents: bool = True) -> list[Path]:
    """Write the several outputs of one command all or none.

    Every target is checked first and every regular file is written to its
    temporary; only when all of them are there are they renamed over their
    targets, so an output that cannot be written (a permission, a full disk)
    leaves every existing output as it was.  Streams, devices and FIFOs,
    which cannot be staged, are written through last.

    Raises
    ------
    OutputError
        One line naming the path and the reason; no temporary is left behind
        and no target was replaced.  A closed pipe on a stream or FIFO is a
        :class:`BrokenPipeError` (the command exits 141, as for standard output).
    """
    plans = [_plan_output(path, _bytes(content), make_parents) for path, content in outputs]
    files = [plan for plan in plans if plan.mode is not None]
    parents = sorted({plan.target.parent for plan in files})
    with contextlib.ExitStack() as locks:
        for parent in parents:  # sorted: two multi-file writers never wait on each other crosswise
            locks.enter_context(_locked(parent))
        temporaries: list[Path] = []
        try:
            for plan in files:
                temporaries.append(_stage_file(plan.target, plan.data, plan.mode))
            for plan, temporary in zip(files, temporaries):
                _rename(temporary, plan.target)
        finally:
            for temporary in temporaries:
                with contextlib.suppress(OSError):
                    os.unlink(temporary)
        for parent in parents:
            _fsync_dir(parent)
    for plan in plans:
        if plan.mode is None:
            _write_stream(plan)
    return [plan.target for plan in plans]


@dataclass(frozen=True)
class _PlannedOutput:
    """One checked target: a regular file (``mode`` set) or a stream/device (``descriptor``, or a path to open)."""

    target: Path
    data: bytes
    mode: int | None = None
    descriptor: int | None = None


def _plan_output(path: str | os.PathLike, data: bytes, make_parents: bool) -> _PlannedOutput:
    text = os.fspath(path)
    if not text:
        raise OutputError("an empty output path")
    descriptor = _std_descriptor(text)
    if descriptor is not None:
        return _PlannedOutput(Path(text), data, descriptor=descriptor)
    target, info = _checked_target(text, make_parents)
    if info is not None and (stat.S_ISCHR(info.st_mode) or stat.S_ISFIFO(info.st_mode)):
        return _PlannedOutput(target, data)
    mode = stat.S_IMODE(info.st_mode) if info is not None else 0o666 & ~_umask()
    return _PlannedOutput(target, data, mode=mode)


def check_output(path: str | os.PathLike, *, make_parents: bool = True) -> Path:
    """Check an output path before the work that fills it (and create its missing parent folders).

    Refuses what :func:`write_file` refuses, in one line; returns the path
    that will be written (a symlink's device or FIFO).  Whether the folder can be written
    is known only when the file is: use :func:`write_files` for all or none.
    """
    text = os.fspath(path)
    if not text:
        raise OutputError("an empty output path")
    if _std_descriptor(text) is not None:
        return Path(text)
    return _checked_target(text, make_parents)[0]


def check_output_early(path: str | os.PathLike) -> None:
    """Refuse, before the work that fills it, an output path the writer would refuse, creating nothing.

    What :func:`write_file` refuses is refused here in the same line (a
    trailing slash, a folder, a link to a file, a dangling link, a parent
    that is a file), and so is a path whose nearest existing folder cannot
    be written (the file is staged beside its target): a long run is not
    spent on an output that cannot be written.  Missing parent folders are
    not made here (a run refused later leaves nothing behind): the writer
    makes them.
    """
    text = os.fspath(path)
    if not text:
        raise OutputError("an empty output path")
    if _std_descriptor(text) is not None:
        return
    target, _ = _checked_target(text, make_parents=None)
    folder = target.parent
    while not folder.is_dir():  # the first folder that exists: the missing ones will be made in it
        folder = folder.parent
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{target}: cannot write: folder {folder} is not writable")


def is_standard_output(path: str | os.PathLike | None) -> bool:
    """Whether an output path writes to this process's standard output (``-``, ``/dev/stdout``, ``/dev/fd/1``,
    or a path naming the same file or pipe as descriptor 1)."""
    if path is None:
        return False
    text = os.fspath(path)
    if _std_descriptor(text) == 1:
        return True
    try:  # a device (a terminal, /dev/null) may be shared by outputs; a file or pipe may not
        stdout = os.fstat(1)
        return bool(text) and not stat.S_ISCHR(stdout.st_mode) and os.path.samestat(os.stat(text), stdout)
    except (OSError, ValueError):
        return False


def _checked_target(text: str, make_parents: bool | None) -> tuple[Path, os.stat_result | None]:
    if text.endswith("/"):
        raise OutputError(f"{text}: cannot write: a trailing slash names a folder, not a file")
    target = Path(text)
    if target.is_symlink():
        if not target.exists():
            raise OutputError(f"{target}: cannot write: a dangling symlink (to {os.readlink(target)})")
        if target.is_file():  # the file a link names is not the path the user gave: never replaced through it
            raise OutputError(f"{target}: cannot write: a symbolic link (to {os.readlink(target)}); a file is never "
                              "replaced through a link: give the file itself, or remove the link")
        target = Path(os.path.realpath(target))
    _check_parent(target, make_parents)
    try:
        info = target.stat() if target.exists() else None
    except OSError as exc:
        raise _error(target, exc) from None
    if info is not None and stat.S_ISDIR(info.st_mode):
        raise OutputError(f"{target}: cannot write: is a folder")
    if info is not None and not (stat.S_ISREG(info.st_mode) or stat.S_ISCHR(info.st_mode) or stat.S_ISFIFO(info.st_mode)):
        raise OutputError(f"{target}: cannot write: not a regular file, device or FIFO")
    return target, info


def _write_stream(plan: _PlannedOutput) -> None:
    """Write through to a standard stream, a device or a FIFO (a closed pipe stays a BrokenPipeError)."""
    if plan.descriptor is not None:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
    try:
        fd = plan.descriptor if plan.descriptor is not None else os.open(plan.target, os.O_WRONLY)
        try:
            _write_through(fd, plan.data)
        finally:
            if plan.descriptor is None:
                os.close(fd)
    except BrokenPipeError:
        raise
    except OSError as exc:
        raise _error(plan.target, exc) from None


def _stage_file(target: Path, data: bytes, mode: int) -> Path:
    """The new content in a temporary beside ``target`` (stale temporaries of killed runs removed first)."""
    for stale in target.parent.glob(f".{glob.escape(target.name)}{_TEMP_TAG}*"):
        with contextlib.suppress(OSError):
            stale.unlink()
    temporary = target.with_name(f".{target.name}{_TEMP_TAG}{secrets.token_hex(4)}")
    try:
        _write_new(temporary, data, mode)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise _error(target, exc) from None
    except BaseException:  # Ctrl-C (or a sweep's SIGTERM) while it is written or flushed: no temporary left behind
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    return temporary


def _rename(temporary: Path, target: Path) -> None:
    try:
        os.replace(temporary, target)
    except OSError as exc:
        raise _error(target, exc) from None


def _replace_file(target: Path, data: bytes, mode: int) -> None:
    temporary = _stage_file(target, data, mode)
    try:
        _rename(temporary, target)
    finally:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
    _fsync_dir(target.parent)


# ---------------------------------------------------------------- manifests

@dataclass(frozen=True)
class Manifest:
    """The files a tool wrote into a folder, with their SHA-256."""

    owner: str
    files: Mapping[str, str]

    def text(self) -> str:
        body = {"format": MANIFEST_FORMAT, "owner": self.owner, "files": dict(sorted(self.files.items()))}
        return json.dumps(body, indent=1) + "\n"


def manifest_for(files: Mapping[str, Content], owner: str) -> Manifest:
    """The manifest that ``write_tree(files, ..., owner)`` writes."""
    return Manifest(owner, {name: _sha256(_bytes(content)) for name, content in files.items()})


def read_manifest(outdir: Path) -> Manifest | None:
    """The manifest of ``outdir``, or None if it has none.

    Raises
    ------
    OutputError
        If the manifest is unreadable or malformed.
    """
    path = Path(outdir) / MANIFEST_NAME
    if not os.path.lexists(path):
        return None
    try:
        if path.is_symlink() or not path.is_file():
            raise OutputError(f"{path}: not a regular file; refusing to use it as the manifest")
        body = json.loads(path.read_bytes()[:16 << 20])
    except (OSError, ValueError) as exc:
        raise OutputError(f"{path}: unreadable manifest: {getattr(exc, 'strerror', None) or exc}") from None
    files = body.get("files") if isinstance(body, dict) else None
    if body.get("format") != MANIFEST_FORMAT if isinstance(body, dict) else True:
        raise OutputError(f"{path}: not an {MANIFEST_FORMAT} manifest")
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
        raise OutputError(f"{path}: malformed manifest (files)")
    for name in files:
        if name.startswith("/") or ".." in Path(name).parts or name == MANIFEST_NAME:
            raise OutputError(f"{path}: manifest lists a path outside the folder: {name!r}")
    return Manifest(str(body.get("owner", "")), files)


def manifest_matches(outdir: Path) -> bool:
    """Whether every file the manifest of ``outdir`` lists is on disk with its recorded hash."""
    try:
        manifest = read_manifest(outdir)
    except OutputError:
        return False
    if manifest is None or not manifest.files:
        return False
    for name, digest in manifest.files.items():
        path = Path(outdir) / name
        try:
            if path.is_symlink() or _sha256(path.read_bytes()) != digest:
                return False
        except OSError:
            return False
    return True


def tree_differences(files: Mapping[str, Content], outdir: Path, owner: str) -> list[str]:
    """Relative paths (the manifest included) whose content in ``outdir`` differs from ``files``."""
    expected = {**files, MANIFEST_NAME: manifest_for(files, owner).text()}
    changed = []
    for name, content in sorted(expected.items()):
        path = Path(outdir) / name
        try:
            same = not path.is_symlink() and path.is_file() and path.read_bytes() == _bytes(content)
        except OSError:
            same = False
        if not same:
            changed.append(name)
    return changed


# ---------------------------------------------------------------- whole folders

@dataclass(frozen=True)
class TreeResult:
    """What ``write_tree`` did: the files it changed and removed, and how it swapped; ``edited``, the files it
    rewrote that were not as the tool had written them (on disk, their bytes differ from the old manifest's hash,
    or they were missing): the user's edits it replaced; ``kept``, the files the old manifest listed that the new
    output no longer contains and that were edited since the tool wrote them: left in the folder as they were
    and dropped from the manifest (the user's files now)."""

    outdir: Path
    changed: tuple[str, ...]
    removed: tuple[str, ...]
    method: str
    edited: tuple[str, ...] = ()
    kept: tuple[str, ...] = ()


def _validate_names(files: Mapping[str, Content]) -> None:
    for name in files:
        parts = Path(name).parts
        if not name or name.startswith("/") or ".." in parts or name == MANIFEST_NAME or name.endswith("/"):
            raise OutputError(f"internal: output file name {name!r} is not a relative path inside the folder")


def _is_plain_file(path: Path) -> bool:
    return not path.is_symlink() and path.is_file()


def _owned(outdir: Path, owner: str) -> Manifest:
    """The manifest of an existing folder the tool may write, or refuse the folder."""
    manifest = read_manifest(outdir)
    if manifest is not None:
        if manifest.owner and manifest.owner != owner:
            raise OutputError(f"{outdir}: written by {manifest.owner!r}, not {owner!r}; refusing to write into it")
        return manifest
    entries = [p.name for p in outdir.iterdir()]
    if entries:
        raise OutputError(
            f"{outdir}: refusing to write into a folder that ehspcs-gen does not own (no {MANIFEST_NAME}; "
            f"it holds {', '.join(sorted(entries)[:3])}{', ...' if len(entries) > 3 else ''}); "
            f"choose another folder, or move it away if it is an old output"
        )
    return Manifest("", {})


def _check_targets(outdir: Path, files: Mapping[str, Content], old: Manifest) -> None:
    """Refuse to replace anything that is not the tool's regular file."""
    for name in files:
        path = outdir / name
        for ancestor in reversed(Path(name).parents[:-1] if len(Path(name).parts) > 1 else []):
            folder = outdir / ancestor
            if os.path.lexists(folder) and (folder.is_symlink() or not folder.is_dir()):
                raise OutputError(f"{folder}: in the way of {name} and not a folder ehspcs-gen made; refusing")
        if not os.path.lexists(path):
            continue
        if name not in old.files:
            raise OutputError(f"{path}: not written by ehspcs-gen (not in {MANIFEST_NAME}); refusing to replace it")
        if path.is_symlink() or not path.is_file():
            raise OutputError(f"{path}: listed in {MANIFEST_NAME} but no longer a regular file; refusing to replace it")


def _cleanup_stale(outdir: Path) -> None:
    """Remove staging folders and temporaries left by killed runs (caller holds the lock)."""
    for stale in outdir.parent.glob(f".{glob.escape(outdir.name)}{_STAGE_TAG}*"):
        if stale.is_dir() and not stale.is_symlink():
            shutil.rmtree(stale, ignore_errors=True)
    if outdir.is_dir() and not (outdir / _JOURNAL).exists():
        for temporary in outdir.rglob(f".*{_TEMP_TAG}*"):
            with contextlib.suppress(OSError):
                temporary.unlink()


def _tree_folder(outdir: str | os.PathLike) -> Path:
    """The folder an output tree goes to (a symlink's target), refusing a dangling symlink or a non-folder."""
    outdir = Path(os.path.abspath(outdir))
    if outdir.is_symlink():
        if not outdir.exists():
            raise OutputError(f"{outdir}: a dangling symlink (to {os.readlink(outdir)}); refusing to write through it")
        outdir = Path(os.path.realpath(outdir))
    if os.path.lexists(outdir) and not outdir.is_dir():
        raise OutputError(f"{outdir}: exists and is not a folder")
    return outdir


def check_tree(outdir: str | os.PathLike, owner: str) -> None:
    """Refuse, before the work that fills it, an output folder :func:`write_tree` would refuse for ``owner``
    (not a folder, a dangling symlink, a folder another command or nobody owns); writes nothing."""
    outdir = _tree_folder(outdir)
    try:
        if outdir.is_dir():
            _owned(outdir, owner)
    except OSError as exc:
        raise _error(outdir, exc, "cannot read") from None


def write_tree(files: Mapping[str, Content], outdir: str | os.PathLike, owner: str) -> TreeResult:
    """Make the tool's files in ``outdir`` exactly ``files``, crash-safely, keeping every other entry.

    Parameters
    ----------
    files
        ``{relative path: content}``, the complete output.
    outdir
        The output folder (created if missing, with missing parents).
    owner
        The command that owns the folder (recorded in the manifest).

    Returns
    -------
    TreeResult
        The files changed and removed, and those rewritten over an edit
        (``edited``) or left in place because they were edited and the new
        output no longer has them (``kept``: no longer in the manifest).

    Raises
    ------
    OutputError
        For a folder the tool does not own, an entry in the way, or any OSError.
    """
    _validate_names(files)
    outdir = _tree_folder(outdir)
    if not outdir.exists():
        _check_parent(outdir, make_parents=True)
    manifest = manifest_for(files, owner)
    with _locked(outdir.parent):
        try:
            return _write_tree_locked(files, outdir, manifest)
        except OSError as exc:
            raise _error(outdir, exc) from None


def _edited(outdir: Path, changed: tuple[str, ...], old: Manifest) -> tuple[str, ...]:
    """The files of ``changed`` (or of those the new output drops) the old manifest lists that are not on disk as
    it recorded them (edited, replaced or removed since the tool wrote them)."""
    edited = []
    for name in changed:
        if name not in old.files:
            continue
        path = outdir / name
        try:
            same = _is_plain_file(path) and _sha256(path.read_bytes()) == old.files[name]
        except OSError:
            same = False
        if not same:
            edited.append(name)
    return tuple(edited)


def _write_tree_locked(files: Mapping[str, Content], outdir: Path, manifest: Manifest) -> TreeResult:
    if outdir.is_dir():
        _recover_journal(outdir)
    _cleanup_stale(outdir)
    old = _owned(outdir, manifest.owner) if outdir.is_dir() else Manifest("", {})
    _check_targets(outdir, files, old)
    changed = tuple(n for n in tree_differences(files, outdir, manifest.owner) if n != MANIFEST_NAME)
    dropped = tuple(sorted(n for n in old.files if n not in files and _is_plain_file(outdir / n)))
    kept = _edited(outdir, dropped, old)  # edited since the tool wrote them: the user's now, never deleted
    removed = tuple(n for n in dropped if n not in kept)
    if not changed and not dropped and old.files == manifest.files:
        return TreeResult(outdir, (), (), "unchanged")
    if not outdir.exists():
        stage = _build_stage(files, manifest, outdir, None, old)
        os.rename(stage, outdir)
        _fsync_dir(outdir.parent)
        return TreeResult(outdir, changed, removed, "created")
    edited = _edited(outdir, changed, old)
    if _exchange_allowed():
        try:
            stage = _build_stage(files, manifest, outdir, outdir, old, kept)
        except _CannotCarry:
            stage = None
        if stage is not None:
            try:
                exchanged = _exchange(stage, outdir)
                if exchanged:
                    _pause_point("after-exchange")
                    _fsync_dir(outdir.parent)
            finally:
                shutil.rmtree(stage, ignore_errors=True)
            if exchanged:
                return TreeResult(outdir, changed, removed, "exchange", edited, kept)
    _replace_in_place(files, manifest, outdir, old, kept)
    return TreeResult(outdir, changed, removed, "in place", edited, kept)


class _CannotCarry(Exception):
    """An entry of the old folder cannot be carried into the staging folder without copying it."""


def _build_stage(files, manifest: Manifest, outdir: Path, old_dir: Path | None, old: Manifest,
                 kept: tuple[str, ...] = ()) -> Path:
    """A sibling folder holding the new files, the manifest and (from ``old_dir``) every foreign entry (the
    files ``kept``, listed by the old manifest but edited since, among them)."""
    stage = outdir.parent / f".{outdir.name}{_STAGE_TAG}{secrets.token_hex(4)}"
    mask = _umask()
    os.mkdir(stage, 0o700)
    try:
        os.chmod(stage, stat.S_IMODE(outdir.stat().st_mode) if old_dir is not None else 0o777 & ~mask)
        if old_dir is not None:
            _carry(old_dir, stage, Path(), (set(files) | set(old.files) | {MANIFEST_NAME, _JOURNAL}) - set(kept))
        for index, (name, content) in enumerate(sorted({**files, MANIFEST_NAME: manifest.text()}.items())):
            target = stage / name
            for folder in reversed(target.relative_to(stage).parents[:-1]):
                if not (stage / folder).is_dir():
                    os.mkdir(stage / folder, 0o777 & ~mask)
            previous = (old_dir / name) if old_dir is not None else None
            mode = stat.S_IMODE(previous.stat().st_mode) if previous is not None and previous.is_file() else 0o666 & ~mask
            _write_new(target, _bytes(content), mode)
            _pause_point("stage-file", index)
        _fsync_dir(stage)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return stage


def _carry(source: Path, stage: Path, relative: Path, owned: set[str]) -> None:
    """Recreate the foreign entries of ``source/relative`` in ``stage`` without copying any file."""
    for entry in sorted(os.scandir(source / relative), key=lambda e: e.name):
        name = relative / entry.name
        key = name.as_posix()
        info = entry.stat(follow_symlinks=False)
        target = stage / name
        if key in owned and stat.S_ISREG(info.st_mode):
            continue
        if stat.S_ISDIR(info.st_mode):
            if not target.is_dir():
                os.mkdir(target)
            _carry(source, stage, name, owned)
            os.chmod(target, stat.S_IMODE(info.st_mode))
        elif stat.S_ISREG(info.st_mode):
            try:
                os.link(entry.path, target, follow_symlinks=False)
            except OSError as exc:
                raise _CannotCarry(key) from exc
        elif stat.S_ISLNK(info.st_mode):
            os.symlink(os.readlink(entry.path), target)
        elif stat.S_ISFIFO(info.st_mode):
            os.mkfifo(target, stat.S_IMODE(info.st_mode))
            os.chmod(target, stat.S_IMODE(info.st_mode))
        else:
            raise _CannotCarry(key)
        if os.geteuid() == 0 and (info.st_uid, info.st_gid) != (0, 0):
            os.chown(target, info.st_uid, info.st_gid, follow_symlinks=False)


def _exchange(stage: Path, outdir: Path) -> bool:
    """Swap two folders atomically with ``renameat2(RENAME_EXCHANGE)``; False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    _pause_point("before-exchange")
    if renameat2(_AT_FDCWD, os.fsencode(stage), _AT_FDCWD, os.fsencode(outdir), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.EBUSY):
        return False
    raise OSError(code, os.strerror(code), str(outdir))


def _replace_in_place(files, manifest: Manifest, outdir: Path, old: Manifest, kept: tuple[str, ...] = ()) -> None:
    """Fallback: temporaries beside each target, a journal of the renames and removals (never of a file
    ``kept``), then the renames."""
    mask = _umask()
    renames: list[tuple[str, str]] = []
    try:
        for name, content in sorted({**files, MANIFEST_NAME: manifest.text()}.items()):
            target = outdir / name
            for folder in reversed(Path(name).parents[:-1]):
                if not (outdir / folder).is_dir():
                    os.mkdir(outdir / folder, 0o777 & ~mask)
            temporary = target.with_name(f".{target.name}{_TEMP_TAG}{secrets.token_hex(4)}")
            mode = stat.S_IMODE(target.stat().st_mode) if target.is_file() else 0o666 & ~mask
            _write_new(temporary, _bytes(content), mode)
            renames.append((str(temporary.relative_to(outdir)), name))
    except BaseException:
        for temporary, _ in renames:
            with contextlib.suppress(OSError):
                os.unlink(outdir / temporary)
        raise
    removals = sorted(n for n in old.files if n not in files and n not in kept)
    journal = {"renames": renames, "remove": removals}
    _replace_file(outdir / _JOURNAL, json.dumps(journal).encode(), 0o600)
    _apply_journal(outdir, journal)


def _apply_journal(outdir: Path, journal: dict) -> None:
    for index, (temporary, name) in enumerate(journal["renames"]):
        if os.path.lexists(outdir / temporary):
            os.replace(outdir / temporary, outdir / name)
            _pause_point("between-renames", index)
    for name in journal["remove"]:
        path = outdir / name
        if os.path.lexists(path) and not path.is_symlink() and path.is_file():
            os.unlink(path)
    _fsync_dir(outdir)
    os.unlink(outdir / _JOURNAL)


def _recover_journal(outdir: Path) -> None:
    """Complete the renames of a run killed during an in-place replacement."""
    path = outdir / _JOURNAL
    if not path.is_file() or path.is_symlink():
        return
    try:
        journal = json.loads(path.read_text())
        valid = all(isinstance(pair, list) and len(pair) == 2 for pair in journal["renames"])
    except (OSError, ValueError, KeyError, TypeError):
        valid = False
    if not valid:
        raise OutputError(f"{path}: a damaged journal of an interrupted run; inspect the folder and remove it")
    _apply_journal(outdir, journal)


# ---------------------------------------------------------------- content helpers

def figure_png(figure, dpi: int = 110) -> bytes:
    """A matplotlib figure (on an Agg canvas) as PNG bytes, rendered in memory and written by the caller.

    The canvas' pixels are encoded by :func:`png_bytes`: the same pixels as
    ``savefig(format="png")``, in about a third of the time."""
    import numpy as np

    if figure.dpi != dpi:
        figure.set_dpi(dpi)
    figure.canvas.draw()
    return png_bytes(np.asarray(figure.canvas.buffer_rgba()))


def png_bytes(pixels, software: str = "ehspcs-gen") -> bytes:
    """An 8-bit RGBA image (height x width x 4, ``uint8``) as PNG bytes, RGB when every pixel is opaque.

    Every row is encoded with the PNG 'Up' filter (each byte minus the byte
    above it, modulo 256; PNG specification, section 9.2, filter type 2) and
    compressed by zlib at level 1.  Pillow's encoder chooses a filter per row
    by trying all five, which was most of its time; 'Up' alone suits figures
    (rows of one background colour crossed by thin lines), and the files are
    no larger than Pillow's at level 1.
    """
    import numpy as np

    pixels = np.ascontiguousarray(pixels, dtype=np.uint8)
    height, width, channels = pixels.shape
    words = pixels.reshape(height * width * 4).view("<u4")  # one pixel a word, its alpha the most significant byte
    opaque = bool((words >= 0xFF000000).all())  # alpha 255 everywhere: a contiguous pass, not a strided one
    if opaque:
        pixels, channels = _rgb(pixels), 3
    rows = pixels.reshape(height, width * channels)
    filtered = np.empty((height, width * channels + 1), dtype=np.uint8)
    filtered[:, 0] = 2
    filtered[0, 1:] = rows[0]  # the row above the first is zeros
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", width, height, 8, 2 if opaque else 6, 0, 0, 0)
    return b"".join((b"\x89PNG\r\n\x1a\n", chunk(b"IHDR", header), chunk(b"tEXt", b"Software\x00" + software.encode("latin-1")),
                     chunk(b"IDAT", zlib.compress(filtered, 1)), chunk(b"IEND", b"")))


def _rgb(pixels):
    """The red, green and blue planes of the RGBA ``pixels`` as a contiguous height x width x 3 array.

    Copied one plane at a time: numpy's single strided copy of three bytes out of every four
    (``pixels[:, :, :3]`` made contiguous) took twice as long, 3 ms of a report figure's 10 ms encoding."""
    import numpy as np

    rgb = np.empty(pixels.shape[:2] + (3,), dtype=np.uint8)
    for channel in range(3):
        rgb[:, :, channel] = pixels[:, :, channel]
    return rgb


def json_text(data, indent: int | None = 1) -> tuple[str, list[str]]:
    """``json.dumps`` that writes ``null`` for NaN and infinities, and names each one replaced; a zero is
    written ``0.0`` whatever its sign.

    Returns
    -------
    (text, warnings)
        The JSON text (with a final newline) and one warning per replaced value.
    """
    replaced: list[str] = []

    def clean(value, where: str):
        if isinstance(value, float) and not math.isfinite(value):
            replaced.append(f"{where or 'value'} is {float(value)!r}; written as null")
            return None
        if isinstance(value, float) and value == 0.0:  # -0.0 (e.g. -B_m/I_m at B_m = 0) is written 0.0
            return 0.0
        if isinstance(value, dict):
            return {k: clean(v, f"{where}.{k}" if where else str(k)) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v, f"{where}[{i}]") for i, v in enumerate(value)]
        if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
            return clean(value.tolist(), where)
        return value

    text = json.dumps(clean(data, ""), indent=indent, allow_nan=False)
    return text + "\n", replaced
