"""The content hash of the generated output: exactly the inputs that determine it.

``content hash = sha256(model file, --set overrides, prefix, generator digest)``
and the generator digest is the sha256 of

- the Python modules that turn a model file into the output: the package's
  ``__init__``, :mod:`ehspcs_sym.pipeline`, :mod:`ehspcs_sym.codegen.output`
  and :mod:`ehspcs_sym.codegen.fmu`, and every ``ehspcs_sym`` module they
  import, transitively (read from their import statements, nothing is
  imported); a module outside that closure (the report, the analyses, the
  CLI) changes nothing;
- the templates (``templates/*.j2``) and the hand-written C runtime
  (``ehspcs_sym/runtime/*.c``, ``*.h``);
- the versions of the libraries that print the output: sympy, casadi, jinja2.

This module imports none of them, so ``generate`` can tell that its output
is current (:func:`unchanged_output`) before it parses or derives anything.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import stat
import tomllib
from collections.abc import Mapping
from pathlib import Path

PRINTING_LIBRARIES = ("sympy", "casadi", "jinja2")
ROOT_MODULES = ("ehspcs_sym", "ehspcs_sym.pipeline", "ehspcs_sym.codegen.output", "ehspcs_sym.codegen.fmu")
_PACKAGE = Path(__file__).resolve().parents[1]
_FROM = re.compile(r"^[ \t]*from[ \t]+(\.+[\w.]*|ehspcs_sym(?:\.\w+)*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]+)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+(ehspcs_sym(?:\.\w+)*)", re.M)
_HASH = re.compile(r"content hash ([0-9a-f]{64})")
_VERSIONS = re.compile(r"\(((?:[\w-]+ [^\s,;()]+(?:, )?)+)\); content hash")
MODEL_SIZE_LIMIT = 64 << 20


def _module_file(package: Path, module: str) -> Path | None:
    relative = Path(*module.split(".")[1:])
    for candidate in (package / relative / "__init__.py", (package / relative).with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None


def _module_name(package: Path, path: Path) -> str:
    parts = list(path.relative_to(package).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(["ehspcs_sym", *parts])


def _imports(package: Path, path: Path) -> set[str]:
    """The ``ehspcs_sym`` modules that ``path`` imports (and the submodules named in ``from X import``)."""
    text = path.read_text(encoding="utf-8")
    name = _module_name(package, path)
    own_package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set(_IMPORT.findall(text))
    for module, names in _FROM.findall(text):
        if module.startswith("."):
            dots = len(module) - len(module.lstrip("."))
            base = own_package.split(".")[: len(own_package.split(".")) - dots + 1]
            module = ".".join(base + ([module.lstrip(".")] if module.lstrip(".") else []))
        found.add(module)
        for item in names.strip("()").replace("\n", " ").split(","):
            word = item.split("#")[0].split(" as ")[0].strip()
            if word.isidentifier():
                found.add(f"{module}.{word}")
    return {m for m in found if m == "ehspcs_sym" or m.startswith("ehspcs_sym.")}


def generator_modules(package: Path = _PACKAGE, roots: tuple[str, ...] = ROOT_MODULES) -> list[Path]:
    """The source files of the generator: the closure of ``roots`` under import, with every package ``__init__``."""
    located: dict[str, Path | None] = {}  # each module name looked up on disk once

    def locate(module: str) -> Path | None:
        if module not in located:
            located[module] = _module_file(package, module)
        return located[module]

    pending = [f for f in (locate(m) for m in roots) if f is not None]
    seen: set[Path] = set()
    while pending:
        path = pending.pop()
        if path in seen:
            continue
        seen.add(path)
        for module in _imports(package, path):
            parts = module.split(".")
            for depth in range(1, len(parts) + 1):  # importing a.b.c runs a/__init__ and a/b/__init__ too
                found = locate(".".join(parts[:depth]))
                if found is not None and found not in seen:
                    pending.append(found)
    return sorted(seen)


def library_versions() -> dict[str, str]:
    """The installed versions of the printing libraries, read from their metadata (nothing imported)."""
    versions = {}
    for name in PRINTING_LIBRARIES:
        spec = importlib.util.find_spec(name)
        found = []
        if spec is not None and spec.origin:
            site = Path(spec.origin).parent.parent
            found = [p.name[len(name) + 1 : -len(".dist-info")] for p in site.glob(f"{name}-*.dist-info")]
        if len(found) == 1:
            versions[name] = found[0]
            continue
        from importlib import metadata  # slower: only where the layout is not the usual one

        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "missing"
    return versions


def versions_text(versions: Mapping[str, str]) -> str:
    """``sympy 1.14.0, casadi 3.8.2, jinja2 3.1.6``: how the banner records them."""
    return ", ".join(f"{name} {version}" for name, version in versions.items())


def _templates_dir(package: Path) -> Path:
    installed = package / "templates"
    return installed if (installed / "model.c.j2").is_file() else package.parent / "templates"


def generator_digest(package: Path = _PACKAGE, versions: Mapping[str, str] | None = None) -> str:
    """sha256 of the generator's modules, templates, C runtime and printing libraries' versions."""
    digest = hashlib.sha256(b"ehspcs-generator/2\0")
    files = [(p, str(p.relative_to(package))) for p in generator_modules(package)]
    files += [(p, f"templates/{p.name}") for p in sorted(_templates_dir(package).glob("*.j2"))]
    runtime = package / "runtime"
    files += [(p, f"runtime/{p.name}") for p in sorted(runtime.glob("*")) if p.suffix in (".c", ".h")] if runtime.is_dir() else []
    for path, name in files:
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(versions_text(versions or library_versions()).encode())
    return digest.hexdigest()


def input_hash(model_digest: str, overrides: Mapping[str, float], prefix: str, generator: str | None = None) -> str:
    """The content hash of one output: model text, overrides, prefix, generator."""
    digest = hashlib.sha256()
    digest.update(model_digest.encode())
    digest.update(repr(sorted(overrides.items())).encode())
    digest.update(prefix.encode())
    digest.update((generator or generator_digest()).encode())
    return digest.hexdigest()


def model_text_digest(text: bytes) -> str:
    """sha256 of a model file as the reader hashes it (its UTF-8 text, newlines as they are)."""
    return hashlib.sha256(text.decode("utf-8").encode("utf-8")).hexdigest()


def recorded_banner(outdir: Path, prefix: str) -> str | None:
    """The first 2000 characters of an existing ``<prefix>.h`` (a regular file, not a link), if any."""
    header = Path(outdir) / f"{prefix}.h"
    try:
        if header.is_symlink() or not header.is_file():
            return None
        with header.open("rb") as handle:
            return handle.read(2000).decode("utf-8", "replace")
    except OSError:
        return None


def hash_on_disk(outdir: Path, prefix: str) -> str | None:
    """The content hash recorded in an existing ``<prefix>.h``, if any."""
    match = _HASH.search(recorded_banner(outdir, prefix) or "")
    return match.group(1) if match else None


def versions_on_disk(outdir: Path, prefix: str) -> dict[str, str] | None:
    """The printing libraries' versions recorded in an existing ``<prefix>.h``, if any."""
    match = _VERSIONS.search(recorded_banner(outdir, prefix) or "")
    if not match:
        return None
    return dict(item.split(" ", 1) for item in match.group(1).split(", "))


def default_model_file() -> Path:
    """The built-in model's file (as :func:`ehspcs_sym.model.format.default_model_path`)."""
    return _PACKAGE / "data" / "ehspcs.toml"


def unchanged_output(model: str | os.PathLike | None, overrides: Mapping[str, float], prefix: str | None, out: str | os.PathLike | None) -> Path | None:
    """The output folder if it is current for these inputs, else None (then derive and write as usual).

    Current means: the input hash (from the file's bytes, nothing parsed
    but the model's name) equals the hash in ``<prefix>.h``, and every file
    of the folder's manifest is on disk with its recorded SHA-256.
    """
    from ehspcs_sym.files import manifest_matches

    path = Path(model) if model is not None else default_model_file()
    try:
        status = os.stat(path)
        if not stat.S_ISREG(status.st_mode) or status.st_size > MODEL_SIZE_LIMIT:
            return None
        data = path.read_bytes()
        name = tomllib.loads(data.decode("utf-8").removeprefix("\ufeff")).get("name")  # as model.source.toml_text reads it
        digest = model_text_digest(data)
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):  # the full path refuses it
        return None
    if not isinstance(name, str) or not name.isidentifier():
        return None
    prefix = prefix or name
    outdir = Path(out) if out is not None else Path("generated") / name
    if hash_on_disk(outdir, prefix) != input_hash(digest, overrides, prefix) or not manifest_matches(outdir):
        return None
    return outdir
