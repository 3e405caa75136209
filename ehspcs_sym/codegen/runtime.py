"""The hand-written C runtime (``ehspcs_sym/runtime/``), copied into every generated output.

The runtime holds the parts of the generated C that do not depend on the
model: the LU factorisation, the Radau IIA/Newton step, the zero-order-hold
transition, the position controllers, the evaluator of the table form of
large models and the FMI glue.  Its files are plain
C99 that compile and are tested on their own (``tests/test_runtime.py``).
Every identifier, file name and header guard of the runtime starts with the
namespace ``ehspcs_rt``; an output for the prefix ``P`` gets copies with
``ehspcs_rt`` spelled ``P_rt``, so the runtimes of two models link into one
program and an output folder is self-contained.
"""

from __future__ import annotations

import enum
import hashlib
import re
from pathlib import Path

NAMESPACE = "ehspcs_rt"
_TOKEN = re.compile(rf"\b{NAMESPACE}")


class RuntimeModule(str, enum.Enum):
    """One ``.c``/``.h`` pair of the runtime."""

    CORE = ""  # status codes and finiteness checks: ehspcs_rt.{c,h}
    LU = "lu"
    RADAU = "radau"
    ZOH = "zoh"
    CONTROL = "control"
    FMI = "fmi"
    TABLE = "table"

    @property
    def stem(self) -> str:
        return NAMESPACE + (f"_{self.value}" if self.value else "")


STEP_STATUS = {
    -1: "the Newton iteration did not converge",
    -2: "the Newton matrix is singular",
    -3: "a state, input, the Jacobian or a result is not finite",
    -4: "the step size is not a positive finite number",
}
"""The failures of ``<prefix>_step`` (``ehspcs_rt.h``), by status code."""

LIBRARY_MODULES = (RuntimeModule.CORE, RuntimeModule.LU, RuntimeModule.RADAU, RuntimeModule.ZOH, RuntimeModule.CONTROL,
                   RuntimeModule.TABLE)
"""What ``<prefix>.c`` and ``<prefix>_loop.c`` call."""


def runtime_dir() -> Path:
    """The runtime sources, inside the package (installed as package data)."""
    return Path(__file__).resolve().parents[1] / "runtime"


def runtime_sources() -> list[Path]:
    """Every runtime file, sorted by name."""
    return sorted(p for p in runtime_dir().iterdir() if p.suffix in (".c", ".h"))


def runtime_digest() -> str:
    """sha256 over every runtime file's name and content, for the generator hash."""
    digest = hashlib.sha256()
    for path in runtime_sources():
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def spell(text: str, prefix: str) -> str:
    """``text`` with the runtime namespace spelled for ``prefix`` (``ehspcs_rt`` -> ``<prefix>_rt``)."""
    return _TOKEN.sub(f"{prefix}_rt", text)


def render_runtime(prefix: str, modules: tuple[RuntimeModule, ...], banner: str) -> dict[str, str]:
    """``{file name: content}`` of the runtime modules for ``prefix``, each under the banner line."""
    files = {}
    for module in modules:
        for suffix in (".h", ".c"):
            source = runtime_dir() / f"{module.stem}{suffix}"
            name = spell(source.name, prefix)
            files[name] = f"/* {banner} */\n" + spell(source.read_text(), prefix)
    return files
