"""Where a sweep's rows go: the output table, and the manifest that lets ``--resume`` skip finished batches.

Beside ``FILE.parquet`` (or ``FILE.csv``) a running sweep keeps
``FILE.parquet.manifest.json``, which names the sweep (a fingerprint of the
model text, the fixed values, the scenario, the options, the points and the
batch size) and lists the finished batches, and ``FILE.parquet.parts/``, one
Parquet file per finished batch.  Each part is written before the manifest
names it, both by rename (:func:`ehspcs_sym.files.write_file`), and the
manifest is written before the folder is made, so an interrupted sweep
leaves a consistent pair (or, when no batch had finished, nothing).
The output itself is written once, complete, by rename; the manifest and
the parts are then removed.

Only the sweep's own leftovers are ever replaced or removed
(:func:`check_leftovers`): a manifest carrying :data:`MANIFEST_FORMAT`, and a
parts folder holding nothing but part files (or their temporaries) beside
such a manifest, or empty.  Anything else of that name is the user's, and
the sweep is refused before any work.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from ehspcs_sym.errors import OutputError
from ehspcs_sym.files import _TEMP_TAG, check_output, write_file, write_files
from ehspcs_sym.sweep.points import SweepError

logger = logging.getLogger(__name__)
FORMATS = {".parquet": "parquet", ".csv": "csv"}
MANIFEST_FORMAT = "ehspcs-sweep-manifest/1"
_PART_FILE = re.compile(r"batch-[0-9]{6}\.parquet")
_PART_TEMPORARY = re.compile(r"\.batch-[0-9]{6}\.parquet" + re.escape(_TEMP_TAG) + r"[0-9a-f]+")


@dataclass(frozen=True)
class OutputTarget:
    """The output file and its format (from the suffix)."""

    path: Path
    format: str

    @property
    def manifest(self) -> Path:
        return self.path.with_name(self.path.name + ".manifest.json")

    @property
    def parts(self) -> Path:
        return self.path.with_name(self.path.name + ".parts")


def output_target(path: str | Path) -> OutputTarget:
    """Validate the output path: a ``.parquet`` or ``.csv`` file (missing folders are created, by the one writer)."""
    check_output(os.fspath(path))  # the path as given: a trailing slash names a folder, refused
    target = Path(path)
    kind = FORMATS.get(target.suffix.lower())
    if kind is None:
        raise SweepError(f"--out {path}: must end in .parquet or .csv")
    chosen = OutputTarget(target, kind)
    check_leftovers(chosen)
    return chosen


def _refuse_foreign(path: Path, what: str) -> None:
    raise SweepError(f"{path}: not written by a sweep of ehspcs-gen ({what}); refusing to replace or remove it: "
                     "move it away, or choose another --out")


def own_manifest(target: OutputTarget) -> dict | None:
    """The manifest beside ``target`` if the sweep wrote it (it carries :data:`MANIFEST_FORMAT`), None if there is none.

    Raises
    ------
    SweepError
        When something else has the manifest's name (a symlink, a folder, a file without the marker).
    """
    path = target.manifest
    if not os.path.lexists(path):
        return None
    if path.is_symlink() or not path.is_file():
        _refuse_foreign(path, "it is a symlink or not a regular file")
    try:
        body = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        body = None
    if not isinstance(body, dict) or body.get("format") != MANIFEST_FORMAT:
        _refuse_foreign(path, f'it has no "format": "{MANIFEST_FORMAT}"')
    return body


def _is_own_part(entry: Path) -> bool:
    return (_PART_FILE.fullmatch(entry.name) or _PART_TEMPORARY.fullmatch(entry.name)) is not None and (
        not entry.is_symlink() and entry.is_file())


def check_leftovers(target: OutputTarget) -> dict | None:
    """Refuse, before any work, a manifest or parts folder beside ``target`` that the sweep did not write.

    The sweep's own: a manifest with :data:`MANIFEST_FORMAT`; a parts folder
    (not a symlink) that is empty, or holds only part files
    (``batch-NNNNNN.parquet`` and the writer's temporaries of them) beside
    such a manifest.  Returns the manifest's body (None if there is none).
    """
    manifest = own_manifest(target)
    parts = target.parts
    if not os.path.lexists(parts):
        return manifest
    if parts.is_symlink() or not parts.is_dir():
        _refuse_foreign(parts, "it is a symlink or not a folder")
    try:
        entries = sorted(parts.iterdir())
    except OSError as exc:
        raise SweepError(f"{parts}: cannot read the folder: {exc.strerror or exc}") from None
    foreign = [e.name for e in entries if manifest is None or not _is_own_part(e)]
    if foreign:
        held = ", ".join(foreign[:3]) + (", ..." if len(foreign) > 3 else "")
        why = "which are not part files" if manifest is not None else "and no sweep manifest is beside it"
        _refuse_foreign(parts, f"it holds {held}, {why}")
    return manifest


def remove_leftovers(target: OutputTarget) -> None:
    """Remove the sweep's own part files, its parts folder if that leaves it empty, and its manifest."""
    if target.parts.is_dir() and not target.parts.is_symlink():
        for entry in target.parts.iterdir():
            if _is_own_part(entry):
                entry.unlink(missing_ok=True)
        try:
            target.parts.rmdir()
        except OSError:  # something appeared in it meanwhile: not ours to remove
            logger.warning("%s: left in place: it holds files that are not the sweep's parts", target.parts)
    if own_manifest(target) is not None:
        target.manifest.unlink(missing_ok=True)


def fingerprint(description: dict, values_bytes: bytes) -> str:
    """sha256 naming one sweep: its description (JSON) and the bytes of its points."""
    digest = hashlib.sha256(json.dumps(description, sort_keys=True, default=repr).encode())
    digest.update(values_bytes)
    return digest.hexdigest()


def _parquet_bytes(frame) -> bytes:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False)
    return buffer.getvalue()


class Manifest:
    """The finished batches of one sweep, on disk beside its output."""

    def __init__(self, target: OutputTarget, sweep_id: str, batch_count: int):
        self.target, self.sweep_id, self.batch_count = target, sweep_id, batch_count
        self.done: dict[int, str] = {}
        self.checks: dict[int, dict] = {}  # per part: its SHA-256 and the sample indices of its rows

    @classmethod
    def start(cls, target: OutputTarget, sweep_id: str, batch_count: int, resume: bool) -> "Manifest":
        """A fresh manifest, or with ``resume`` the one on disk (which must describe the same sweep)."""
        manifest = cls(target, sweep_id, batch_count)
        recorded = check_leftovers(target)
        if resume and recorded is not None:
            if recorded.get("sweep") != sweep_id:
                raise SweepError(
                    f"{target.manifest}: describes a different sweep (model, values, scenario, points or batch size "
                    "changed); run without --resume to start again"
                )
            entries = _recorded_parts(recorded, target.parts)
            manifest.done = {k: name for k, (name, _) in entries.items()}
            manifest.checks = {k: check for k, (_, check) in entries.items()}
        else:
            remove_leftovers(target)
        try:
            manifest._write()  # before the folder: a parts folder never stands without its manifest
            target.parts.mkdir(exist_ok=True)
        except (OutputError, OSError) as exc:  # the first file written beside --out: named by the path the user gave
            raise _beside_out_error(target, exc) from None
        return manifest

    def _write(self) -> None:
        text = json.dumps({"format": MANIFEST_FORMAT, "sweep": self.sweep_id, "batches": self.batch_count,
                           "done": {str(k): v for k, v in sorted(self.done.items())},
                           "parts": {str(k): v for k, v in sorted(self.checks.items())}}, indent=1)
        write_file(self.target.manifest, text)

    def record(self, batch_index: int, frame) -> None:
        """Write a finished batch's rows as a part, then name it in the manifest."""
        name = _part_name(batch_index)
        data = _parquet_bytes(frame)
        write_file(self.target.parts / name, data)
        self.done[batch_index] = name
        self.checks[batch_index] = {"sha256": hashlib.sha256(data).hexdigest(), "samples": _sample_runs(frame["sample"])}
        self._write()

    def finished_frames(self, samples: Mapping[int, Sequence[int]] | None = None) -> dict[int, object]:
        """The rows of the batches already finished, by batch index: only the parts whose bytes have the
        SHA-256 the manifest recorded and whose rows are the recorded samples (and ``samples[k]``, the
        points batch ``k`` must hold).  Any other part is left out, with a warning, and so is recomputed."""
        frames = {}
        for k, name in sorted(self.done.items()):
            frame = self._checked_part(k, name, samples.get(k) if samples is not None else None)
            if frame is not None:
                frames[k] = frame
        return frames

    def _checked_part(self, batch_index: int, name: str, expected: Sequence[int] | None):
        import pandas

        path, check = self.target.parts / name, self.checks.get(batch_index, {})
        try:
            data = path.read_bytes()
        except OSError as exc:
            return _distrusted(path, exc.strerror or str(exc))
        if hashlib.sha256(data).hexdigest() != check.get("sha256"):
            return _distrusted(path, "its SHA-256 is not the one the manifest recorded")
        frame = pandas.read_parquet(io.BytesIO(data))
        rows = _sample_runs(frame["sample"]) if "sample" in frame.columns else None
        if rows != check.get("samples") or (expected is not None and rows != _sample_runs(expected)):
            return _distrusted(path, "its rows are not the samples of its batch")
        return frame

    def remove(self) -> None:
        """Remove the manifest and the parts (the output is complete, or nothing can be resumed)."""
        remove_leftovers(self.target)


def _beside_out_error(target: OutputTarget, exc: OutputError | OSError) -> OutputError:
    """The refusal of the manifest or parts folder a sweep writes first, beside ``--out``, in the words of the
    ``--out`` path (``/proc/x.parquet: cannot write: No such file or directory``), the file it was writing after."""
    if isinstance(exc, OutputError):
        reason = exc.problems[0]
        for written in (f"{target.manifest}: ", f"{target.parts}: "):
            reason = reason.removeprefix(written)
    else:
        reason = f"cannot write: {exc.strerror or exc}"
    return OutputError(f"{target.path}: {reason} (writing the sweep's manifest or parts folder beside it, "
                       f"{target.manifest.name}, {target.parts.name})")


def _part_name(batch_index: int) -> str:
    return f"batch-{batch_index:06d}.parquet"


def _recorded_parts(recorded: dict, parts: Path) -> dict[int, tuple[str, dict]]:
    """The manifest's finished batches that name their own part file, present, with a recorded check."""
    done, checks = recorded.get("done"), recorded.get("parts")
    if not isinstance(done, dict) or not isinstance(checks, dict):
        return {}
    entries = {}
    for key, name in done.items():
        index = int(key) if isinstance(key, str) and key.isdigit() else None
        if index is not None and name == _part_name(index) and isinstance(checks.get(key), dict) and (parts / name).is_file():
            entries[index] = (name, checks[key])
    return entries


def _sample_runs(samples) -> list[list[int]]:
    """Sample indices as ``[first, last]`` runs of consecutive integers (a batch is one run: the manifest stays small)."""
    runs: list[list[int]] = []
    for value in (int(v) for v in samples):
        if runs and value == runs[-1][1] + 1:
            runs[-1][1] = value
        else:
            runs.append([value, value])
    return runs


def _distrusted(path: Path, why: str) -> None:
    logger.warning("%s: %s; the batch runs again", path, why)
    return None


def write_table(frame, target: OutputTarget, others=()) -> None:
    """Write the whole table at once (Parquet or CSV with round-trip floats), by rename, with ``others``
    (``(path, content)`` pairs: the figures) all or none."""
    table = _parquet_bytes(frame) if target.format == "parquet" else frame.to_csv(index=False, float_format="%.17g")
    write_files([(target.path, table), *others])
