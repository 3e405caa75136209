"""Loading and rendering the jinja2 templates of ``templates/``.

Strict: a missing variable is an error (``StrictUndefined``), and blocks do
not leave stray newlines (``trim_blocks``, ``lstrip_blocks``).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from ehspcs_sym.codegen.runtime import runtime_digest


def templates_dir() -> Path:
    """The templates: installed beside the package (``ehspcs_sym/templates``), or the repository's ``templates/``."""
    package = Path(__file__).resolve().parents[1]
    installed = package / "templates"
    if (installed / "model.c.j2").is_file():
        return installed
    return package.parent / "templates"


def environment() -> "jinja2.Environment":
    """The templates' environment (jinja2 imported here, when a library or an output is rendered: a process whose
    compiled libraries are all in the cache never imports it, 0.02-0.03 s of the report's serial start)."""
    import jinja2

    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(templates_dir())),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
        autoescape=False,
    )


def render(name: str, context: dict) -> str:
    """Render ``templates/<name>`` with ``context``."""
    return environment().get_template(name).render(**context)


def templates_digest() -> str:
    """sha256 over every template's name and content and the C runtime's, for the generator hash."""
    digest = hashlib.sha256()
    for path in sorted(templates_dir().glob("*.j2")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(runtime_digest().encode())
    return digest.hexdigest()
