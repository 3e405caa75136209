"""Labelled alternative readings of the paper's tables, shipped as parameter-set files with their rationale.

Each file in ``ehspcs_sym/data/readings/`` states a ``label``, its
``rationale``, the parameter values it changes (``[set]``, applied to the
built-in paper model), a ``load_scale`` for Table 2's loads and, optionally,
a ``command_speed`` [m/s]: the holds then move the piston at that speed
against the load instead of holding it still.  They are
readings to test, never defaults: the report runs each one beside the paper
and says which of the paper's trends it reproduces.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources

from ehspcs_sym.errors import ModelError


@dataclass(frozen=True)
class Reading:
    name: str
    label: str
    rationale: str
    load_scale: float
    parameters: dict = field(default_factory=dict)
    command_speed: float = 0.0
    model: str | None = None  # None: the built-in paper model


def readings() -> tuple[Reading, ...]:
    """The shipped readings, Table 1 as printed first."""
    folder = resources.files("ehspcs_sym") / "data" / "readings"
    found = []
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if not entry.name.endswith(".toml"):
            continue
        try:
            data = tomllib.loads(entry.read_text(encoding="utf-8"))
            found.append(Reading(entry.name[:-5], str(data["label"]), str(data["rationale"]), float(data["load_scale"]),
                                 {k: float(v) for k, v in data.get("set", {}).items()}, float(data.get("command_speed", 0.0))))
        except (tomllib.TOMLDecodeError, KeyError, TypeError, ValueError) as exc:
            raise ModelError(f"readings/{entry.name}: not a reading file ({exc})") from None
    return tuple(sorted(found, key=lambda r: (r.name != "table1_as_printed", r.name)))
