"""The shipped derivation: ``inspect`` of the built-in model, written by ``generate`` and installed with the package.

``ehspcs-gen generate`` of the built-in model (no ``MODEL``, no ``--set``)
writes, beside the generated C, ``ehspcs-inspect.json``: what ``inspect`` and
``inspect --json`` print for that model, derived in that run, with the key of
everything the printed text depends on:

- the built-in model file's bytes (sha256);
- every file of the ``ehspcs_sym`` package (code, built-in models, schema,
  runtime; :func:`source_digest`), so any change to the tool is a miss;
- the interpreter (implementation, major and minor version) and the platform
  (system and machine: the numbers went through its floating-point library);
- the versions of the distributions the derivation imports
  (:data:`DISTRIBUTIONS`: sympy does the algebra and the printing, mpmath its
  numbers, numpy holds the values, jsonschema and its helpers accept the
  model), each read from the ``*.dist-info`` beside the module that would be
  imported, nothing imported.  The optional format checkers that ``import
  jsonschema`` loads when they happen to be installed (idna, jsonpointer,
  rfc3339-validator, ...) are not in the key: the model's validator has no
  format checker, so their code decides nothing printed.

The file is package data (``pyproject.toml`` installs ``generated/ehspcs/`` as
``ehspcs_sym/shipped/``), so ``pip install .`` ships it.  ``inspect`` answers
from it (:func:`shipped_output`) only for the built-in model with no option
that changes the output (no ``--set``, ``--at``, ``--latex``, ``--sparse``,
``--two-ports``, ``--energy``, ``-v``), not when ``sys.path`` reads modules from
the working folder (``python -c``, ``python -m``: a module there may shadow one
the derivation imports), only when the file is sound (its format and checksum)
and only when every part of its key equals the one computed now;
anything else is a miss, never an error: the output is derived as usual.
``generate --check`` compares the file byte for byte with a fresh derivation,
so a stale one fails the check.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import stat
import sys
from collections.abc import Mapping
from pathlib import Path

FORMAT = "ehspcs-shipped-inspect/1"
ARTIFACT = "ehspcs-inspect.json"
FORMS = {"text": ("inspect",), "json": ("inspect", "--json")}
"""The outputs shipped: the readable form and ``--json``, each by the command line that prints it."""
DISTRIBUTIONS = {  # distribution -> its top-level module
    "sympy": "sympy", "mpmath": "mpmath", "numpy": "numpy", "jsonschema": "jsonschema", "referencing": "referencing",
    "rpds-py": "rpds", "attrs": "attrs", "jsonschema-specifications": "jsonschema_specifications",
    "typing-extensions": "typing_extensions",
}
"""Every third-party distribution whose code runs in the derivation (``tests/test_shipped_output.py`` checks the list)."""
_PACKAGE = Path(__file__).resolve().parent
_MAPPED = ("templates", "shipped")  # folders that exist in the package only once installed (package-dir mappings)
_APPLIES = {"set": {}, "at": {}, "latex": False, "sparse": False, "two_ports": False, "energy": False}


def source_digest(package: Path = _PACKAGE) -> str:
    """sha256 of every file of the package (relative names and bytes), ``__pycache__`` and the installed-only
    mapped folders (``templates/``, ``shipped/``) left out: a checkout and its installation give the same digest."""
    from ehspcs_sym.output_cache import package_digest

    return package_digest(package, exclude=_MAPPED)


def installed_versions(distributions: Mapping[str, str] = DISTRIBUTIONS) -> dict[str, str] | None:
    """``{distribution: version}`` from the ``*.dist-info`` beside each module that an import would load, or None
    when one is missing or ambiguous (no dist-info, or several)."""
    versions, listings = {}, {}
    for name, module in distributions.items():
        try:
            spec = importlib.util.find_spec(module)
        except (ImportError, ValueError):
            return None
        if spec is None or not spec.origin:
            return None
        origin = Path(spec.origin)
        site = origin.parent.parent if spec.submodule_search_locations is not None else origin.parent
        stem = name.replace("-", "_").lower()
        if site not in listings:  # each folder read once (they are usually all one site-packages)
            try:
                listings[site] = [entry for entry in os.listdir(site) if entry.endswith(".dist-info")]
            except OSError:
                return None
        found = [entry[len(stem) + 1:-len(".dist-info")] for entry in listings[site] if entry.lower().startswith(stem + "-")]
        if len(found) != 1:
            return None
        versions[name] = found[0]
    return versions


def platform_name() -> str:
    """``linux x86_64``: the system and machine, whose floating-point library the numbers went through (a pure-Python
    wheel installs anywhere; its shipped numbers are claimed for the platform that derived them only)."""
    return f"{sys.platform} {os.uname().machine if hasattr(os, 'uname') else 'unknown'}"


def model_file() -> Path:
    """The built-in model's file (as :func:`ehspcs_sym.model.format.default_model_path` resolves it)."""
    return _PACKAGE / "data" / "ehspcs.toml"


def shipped_key(package: Path = _PACKAGE, versions: Mapping[str, str] | None = None) -> dict[str, object] | None:
    """The key of the shipped derivation as it is now, or None when a part of it cannot be read (a miss)."""
    versions = installed_versions() if versions is None else dict(versions)
    try:
        model = hashlib.sha256((package / "data" / "ehspcs.toml").read_bytes()).hexdigest()
        source = source_digest(package)
    except OSError:
        return None
    if versions is None:
        return None
    python = f"{sys.implementation.name} {sys.version_info.major}.{sys.version_info.minor}"
    return {"model_sha256": model, "package_sha256": source, "platform": platform_name(), "python": python, "versions": versions}


def _checksum(body: Mapping[str, object]) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()


def artifact_text(key: Mapping[str, object], outputs: Mapping[str, tuple[str, tuple[str, ...]]]) -> str:
    """The file: format, key, each form's standard output and standard-error lines, and the checksum of all of it."""
    body = {"format": FORMAT, "key": dict(key),
            "outputs": {form: {"stdout": stdout, "stderr": list(stderr)} for form, (stdout, stderr) in outputs.items()}}
    return json.dumps({**body, "sha256": _checksum(body)}, sort_keys=True, indent=1) + "\n"


def derive_artifact() -> str:
    """Derive every shipped form now, exactly as the command line prints it (a new derivation, no cache)."""
    from ehspcs_sym.cli import _inspect_options, _inspect_output, build_parser
    from ehspcs_sym.errors import EhspcsError

    key = shipped_key()
    if key is None:
        raise EhspcsError("the shipped inspect output cannot be keyed: a library's version cannot be read "
                          f"(one *.dist-info each of {', '.join(DISTRIBUTIONS)})")
    outputs = {}
    for form, argv in FORMS.items():
        args = build_parser().parse_args(list(argv))
        output = _inspect_output(args, _inspect_options(args))
        outputs[form] = (output.stdout, output.stderr)
    return artifact_text(key, outputs)


def read_artifact(path: Path) -> dict | None:
    """The body of the file at ``path`` if it is sound (format, checksum, fields); None otherwise."""
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)  # a FIFO does not block
        try:
            if not stat.S_ISREG(os.fstat(descriptor).st_mode):
                return None
            data = os.read(descriptor, 1 << 20)  # the file is about 10 kB; a longer one is cut and refused
        finally:
            os.close(descriptor)
        entry = json.loads(data.decode("utf-8"))
        body = {name: entry[name] for name in ("format", "key", "outputs")}
        if body["format"] != FORMAT or entry["sha256"] != _checksum(body):
            return None
        for form in FORMS:
            output = body["outputs"][form]
            if not isinstance(output["stdout"], str) or not all(isinstance(s, str) for s in output["stderr"]):
                return None
        return body
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return None


def artifact_path(package: Path = _PACKAGE) -> Path:
    """Where the shipped file is: ``ehspcs_sym/shipped/`` once installed, ``generated/ehspcs/`` in a source tree."""
    installed = package / "shipped" / ARTIFACT
    if installed.is_file() or not (package.parent / "pyproject.toml").is_file():
        return installed
    return package.parent / "generated" / "ehspcs" / ARTIFACT


def applies(model: str | None, options: Mapping[str, object], verbose: bool = False) -> str | None:
    """The shipped form that answers this ``inspect`` (``"text"`` or ``"json"``), or None: another model, an option
    that changes the output, or ``-v`` (which shows the derivation's progress)."""
    if model is not None or verbose or any(options.get(name) != value for name, value in _APPLIES.items()):
        return None
    return "json" if options.get("json") else "text"


def working_folder_on_path(path: list[str] | None = None) -> bool:
    """Whether ``sys.path`` reads modules from the working folder: a relative entry (``python -c`` puts ``''``) or
    the folder itself (``python -m`` puts its absolute name)."""
    from ehspcs_sym.output_cache import _imports_depend_on_folder

    path = sys.path if path is None else path
    if _imports_depend_on_folder(path):
        return True
    try:
        here = os.path.realpath(os.getcwd())
    except OSError:
        return True
    return any(os.path.isabs(entry) and os.path.realpath(entry) == here for entry in path)


def shipped_output(model: str | None, options: Mapping[str, object], verbose: bool = False,
                   package: Path = _PACKAGE, versions: Mapping[str, str] | None = None):
    """The shipped output of this ``inspect`` as a :class:`~ehspcs_sym.output_cache.CommandOutput`, or None (a miss:
    the command derives it). Nothing is imported from sympy."""
    form = applies(model, options, verbose)
    if form is None:
        return None
    from ehspcs_sym.output_cache import CommandOutput

    if working_folder_on_path():  # python -c, -m: modules may come from the working folder, which no key covers
        return None
    body = read_artifact(artifact_path(package))
    if body is None or body["key"] != shipped_key(package, versions):
        return None
    output = body["outputs"][form]
    return CommandOutput(output["stdout"], tuple(output["stderr"]))


def artifact_current(outdir: Path) -> bool:
    """Whether ``outdir`` holds a sound shipped file whose key is the one computed now (``generate``'s quick check)."""
    body = read_artifact(Path(outdir) / ARTIFACT)
    return body is not None and body["key"] == shipped_key()


def other_versions(outdir: Path) -> str | None:
    """For ``generate --check``: what differs when the shipped file in ``outdir`` was derived under other library
    versions or another interpreter than the installed ones (its bytes cannot match then), else None."""
    body = read_artifact(Path(outdir) / ARTIFACT)
    now = shipped_key()
    if body is None or now is None:
        return None
    recorded = {**body["key"].get("versions", {}), "python": body["key"].get("python"), "platform": body["key"].get("platform")}
    installed = {**now["versions"], "python": now["python"], "platform": now["platform"]}
    differing = sorted(name for name in recorded.keys() | installed.keys() if recorded.get(name) != installed.get(name))
    if not differing:
        return None
    shown = lambda versions: ", ".join(f"{name} {versions.get(name, 'missing')}" for name in differing)  # noqa: E731
    return f"{ARTIFACT} derived under {shown(recorded)}, installed: {shown(installed)}"


def ships(model: str | None, overrides: Mapping[str, float]) -> bool:
    """Whether ``generate`` of this model writes the shipped file: the built-in model (no ``MODEL``, its name, or its
    file), without ``--set``; resolved as :func:`ehspcs_sym.model.format.resolve_model` does (a path that exists wins)."""
    if overrides:
        return False
    if model is None:
        return True
    path = Path(model)
    if not (path.exists() or path.suffix):
        return str(model) == model_file().stem
    try:
        return path.is_file() and os.path.samefile(path, model_file())
    except OSError:
        return False


def shipped_files(model: str | None, overrides: Mapping[str, float]) -> dict[str, str]:
    """What ``generate`` adds to its output for the shipped derivation: the file for the built-in model without
    ``--set`` (:func:`ships`), nothing for any other."""
    return {ARTIFACT: derive_artifact()} if ships(model, overrides) else {}
