"""Console entry points run by this interpreter, so the tests never need the venv on PATH."""

from __future__ import annotations

import importlib.metadata
import sys


def console_command(name: str) -> list[str]:
    """The argv that runs the installed console script ``name`` with ``sys.executable``."""
    (entry,) = importlib.metadata.entry_points(group="console_scripts", name=name)
    module, function = entry.value.split(":")
    return [sys.executable, "-c", f"import sys; from {module} import {function}; sys.exit({function}())"]
