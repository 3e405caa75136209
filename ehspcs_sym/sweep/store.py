"""Where a sweep's rows go: the output table, and the manifest that lets ``--resume`` skip finished batches.

Beside ``FILE.parquet`` (or ``FILE.csv``) a running sweep keeps
``FILE.parquet.manifest.json``, which names the sweep (a fingerprint of the
model text, the fixed values, the scenario, the options, the points and the
batch size) and lists the finished batches, and ``FILE.parquet.parts/``, one
Parquet file per finished batch.  Each part is written before the manifest
names it, both by rename (:func:`ehspcs_sym.files.write_file`), so an interrupted sweep leaves a consistent pair.
The output itself is written once, complete, by rename; the manifest and
the parts are then removed.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
from dataclasses import dataclass
from pathlib import Path

from ehspcs_sym.files import write_file
from ehspcs_sym.sweep.points import SweepError

FORMATS = {".parquet": "parquet", ".csv": "csv"}
MANIFEST_FORMAT = "ehspcs-sweep-manifest/1"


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
    """Validate the output path: a ``.parquet`` or ``.csv`` file (missing folders are created)."""
    target = Path(path)
    kind = FORMATS.get(target.suffix.lower())
    if kind is None:
        raise SweepError(f"--out {path}: must end in .parquet or .csv")
    return OutputTarget(target, kind)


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

    @classmethod
    def start(cls, target: OutputTarget, sweep_id: str, batch_count: int, resume: bool) -> "Manifest":
        """A fresh manifest, or with ``resume`` the one on disk (which must describe the same sweep)."""
        manifest = cls(target, sweep_id, batch_count)
        if resume and target.manifest.is_file():
            try:
                recorded = json.loads(target.manifest.read_text())
            except (OSError, ValueError) as exc:
                raise SweepError(f"{target.manifest}: cannot read the manifest: {exc}") from None
            if recorded.get("format") != MANIFEST_FORMAT or recorded.get("sweep") != sweep_id:
                raise SweepError(
                    f"{target.manifest}: describes a different sweep (model, values, scenario, points or batch size "
                    "changed); run without --resume to start again"
                )
            manifest.done = {int(k): name for k, name in recorded.get("done", {}).items() if (target.parts / name).is_file()}
        else:
            shutil.rmtree(target.parts, ignore_errors=True)
            target.manifest.unlink(missing_ok=True)
        target.parts.mkdir(exist_ok=True)
        return manifest

    def record(self, batch_index: int, frame) -> None:
        """Write a finished batch's rows as a part, then name it in the manifest."""
        name = f"batch-{batch_index:06d}.parquet"
        write_file(self.target.parts / name, _parquet_bytes(frame))
        self.done[batch_index] = name
        text = json.dumps({"format": MANIFEST_FORMAT, "sweep": self.sweep_id, "batches": self.batch_count,
                           "done": {str(k): v for k, v in sorted(self.done.items())}}, indent=1)
        write_file(self.target.manifest, text)

    def finished_frames(self) -> dict[int, object]:
        """The rows of the batches already finished, by batch index."""
        import pandas

        return {k: pandas.read_parquet(self.target.parts / name) for k, name in self.done.items()}

    def remove(self) -> None:
        shutil.rmtree(self.target.parts, ignore_errors=True)
        self.target.manifest.unlink(missing_ok=True)


def write_table(frame, target: OutputTarget) -> None:
    """Write the whole table at once (Parquet or CSV with round-trip floats), by rename."""
    if target.format == "parquet":
        write_file(target.path, _parquet_bytes(frame))
    else:
        write_file(target.path, frame.to_csv(index=False, float_format="%.17g"))
