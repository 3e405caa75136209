"""The built-in models' files, found without reading them (no sympy: the command line asks before any work).

``ehspcs`` is the paper's model (eq. (15) with Table 1's values), ``ehspcs_rig`` the real machine; a
model given by name anywhere resolves to one of these files (:func:`ehspcs_sym.model.format.resolve_model`).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

DEFAULT_MODEL = "ehspcs.toml"


def default_model_path() -> Path:
    """The built-in paper model (eq. (15) with Table 1's values)."""
    return Path(str(resources.files("ehspcs_sym") / "data" / DEFAULT_MODEL))


def builtin_models() -> dict[str, Path]:
    """The built-in models by name (``ehspcs``: the paper's; ``ehspcs_rig``: the real machine)."""
    folder = resources.files("ehspcs_sym") / "data"
    return {Path(str(entry)).stem: Path(str(entry)) for entry in sorted(folder.iterdir(), key=str) if str(entry).endswith(".toml")}
