"""The shipped derivation (``ehspcs_sym/shipped_output.py``): ``inspect`` of the built-in model answered from the
file ``generate`` writes beside the generated C, only when every part of its key matches.

The oracle is a new derivation: the shipped text must equal it byte for byte, and any change to what the
derivation depends on (a source file, a library's version, the file itself) must send ``inspect`` back to it.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from fnmatch import fnmatch
from pathlib import Path

import pytest

from ehspcs_sym import cli, shipped_output
from ehspcs_sym.codegen.output import OWNER
from ehspcs_sym.files import manifest_matches, read_manifest, write_tree
from ehspcs_sym.shipped_output import ARTIFACT, DISTRIBUTIONS, applies, artifact_path, read_artifact, shipped_key

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "ehspcs_sym"
SHIPPED = REPO / "generated" / "ehspcs" / ARTIFACT
PLAIN = {"set": {}, "at": {}, "json": False, "latex": False, "sparse": False, "two_ports": False, "energy": False}


def test_the_shipped_file_is_a_new_derivation_byte_for_byte():
    """Derived now, in this process, the file's every byte (key and both forms) is the committed one's."""
    assert artifact_path() == SHIPPED
    assert shipped_output.derive_artifact() == SHIPPED.read_text(encoding="utf-8")
    body = read_artifact(SHIPPED)
    assert body is not None and body["key"] == shipped_key()
    assert body["outputs"]["text"]["stdout"].startswith("model ehspcs (ehspcs.toml): 10 states, 2 inputs, 2 outputs")
    assert json.loads(body["outputs"]["json"]["stdout"])["model"] == "ehspcs"


def _copy_package(tmp_path: Path) -> Path:
    """The package as installed: its files, with the shipped file in ``shipped/``."""
    package = tmp_path / "ehspcs_sym"
    shutil.copytree(PACKAGE, package, ignore=shutil.ignore_patterns("__pycache__"))
    (package / "shipped").mkdir()
    shutil.copy(SHIPPED, package / "shipped" / ARTIFACT)
    return package


def test_a_changed_source_file_or_library_version_is_a_miss(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # pytest puts the checkout on sys.path: elsewhere, it is not the working folder
    package = _copy_package(tmp_path)
    versions = shipped_output.installed_versions()
    hit = shipped_output.shipped_output(None, PLAIN, package=package, versions=versions)
    assert hit is not None and hit.stdout == read_artifact(SHIPPED)["outputs"]["text"]["stdout"]
    assert shipped_output.shipped_output(None, {**PLAIN, "json": True}, package=package, versions=versions).stdout.startswith("{")
    for name in ("sympy", "mpmath", "numpy"):  # another version string of a library the derivation runs
        assert shipped_output.shipped_output(None, PLAIN, package=package, versions={**versions, name: versions[name] + ".post1"}) is None
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions={k: v for k, v in versions.items() if k != "sympy"}) is None
    with pytest.MonkeyPatch.context() as patch:  # another machine (its floating-point library)
        patch.setattr(shipped_output, "platform_name", lambda: "linux riscv64")
        assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None
    display = package / "display.py"
    display.write_text(display.read_text() + "\n# one comment more\n")  # the text printed would not change: still a miss
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None
    display.write_text(display.read_text().removesuffix("\n# one comment more\n"))
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is not None
    (package / "data" / "ehspcs.toml").write_bytes((PACKAGE / "data" / "ehspcs.toml").read_bytes() + b"\n")  # the model's bytes
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None


def test_an_unsound_shipped_file_is_a_miss(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # pytest puts the checkout on sys.path: elsewhere, it is not the working folder
    package = _copy_package(tmp_path)
    versions = shipped_output.installed_versions()
    target = package / "shipped" / ARTIFACT
    text = SHIPPED.read_text()
    target.write_text(text.replace("A[P1, P1] = -R_w/I_w = -600", "A[P1, P1] = -R_w/I_w = -601"))  # checksum no longer holds
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None
    for broken in ("", "{", "[]", text.replace(shipped_output.FORMAT, "ehspcs-shipped-inspect/0")):
        target.write_text(broken)
        assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None
    target.unlink()
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None
    os.mkfifo(target)  # not a regular file: refused without blocking on it
    assert shipped_output.shipped_output(None, PLAIN, package=package, versions=versions) is None


@pytest.mark.parametrize("argv", [["inspect", "ehspcs"], ["inspect", str(PACKAGE / "data" / "ehspcs.toml")], ["inspect", "--set", "R_w=3"],
                                  ["inspect", "--at", "P1=0"], ["inspect", "--latex"], ["inspect", "--json", "--sparse"],
                                  ["inspect", "--two-ports"], ["inspect", "--energy"], ["-v", "inspect"]])
def test_other_models_and_options_take_the_derived_path(argv):
    args = cli.build_parser().parse_args(argv)
    assert applies(args.model, cli._inspect_options(args), args.verbose) is None
    assert applies(None, PLAIN) == "text" and applies(None, {**PLAIN, "json": True}) == "json"


_RUN = """
import io, json, sys
from ehspcs_sym import cli
sys.stdout, real = io.StringIO(), sys.stdout
try:
    code = cli.main(sys.argv[1:])
except SystemExit as exit:  # --help
    code = exit.code
text, sys.stdout = sys.stdout.getvalue(), real
print(json.dumps({"code": code, "text": text, "modules": sorted(sys.modules)}))
"""


def _run(tmp_path: Path, code: str, *argv: str) -> dict:
    cache = tmp_path / f"cache{len(list(tmp_path.iterdir()))}"
    cache.mkdir(mode=0o700)
    done = subprocess.run([sys.executable, "-P", "-c", code, *argv], capture_output=True, text=True, cwd=tmp_path, check=True,
                          env={"EHSPCS_CACHE": str(cache), "PATH": "/usr/bin:/bin"})
    return json.loads(done.stdout)


def _inspect(tmp_path: Path, *argv: str) -> dict:
    return _run(tmp_path, _RUN, *argv)


def _distributions(modules) -> set[str]:
    """The installed distributions that own the third-party top-level modules among ``modules``."""
    from importlib.metadata import packages_distributions

    owners = packages_distributions()
    third_party = {m.split(".")[0] for m in modules} - set(sys.stdlib_module_names)
    return {owner.lower().replace("_", "-") for module in third_party for owner in owners.get(module, ())} - {"ehspcs-sym", "setuptools"}


def _required(distribution: str, extras: bool) -> set[str]:
    """What ``distribution`` requires: its plain requirements, or (``extras``) only those of its extras."""
    from importlib.metadata import requires

    names = set()
    for line in requires(distribution) or ():
        if ("extra ==" in line) == extras:
            names.add(re.split(r"[ ;<>=!~\[]", line, maxsplit=1)[0].lower().replace("_", "-"))
    return names


def _with_requirements(names: set[str]) -> set[str]:
    """``names`` and, transitively, the plain requirements of each one installed."""
    from importlib.metadata import PackageNotFoundError

    found, todo = set(), set(names)
    while todo:
        name = todo.pop()
        found.add(name)
        try:
            todo |= _required(name, extras=False) - found
        except PackageNotFoundError:
            pass
    return found


def test_a_new_process_answers_from_the_shipped_file_without_sympy(tmp_path):
    """A new process, an empty cache folder: the shipped text, no sympy, numpy or jsonschema imported; the same bytes
    as ``-v`` (which derives).  Every distribution the derivation imports is in the key (:data:`DISTRIBUTIONS`), except
    those the interpreter imports before any of ours (a ``.pth`` hook) and the optional format checkers that
    ``import jsonschema`` loads when they are installed: the model's validator has no format checker, so their code
    decides nothing printed."""
    from ehspcs_sym.model import schema

    shipped, derived = _inspect(tmp_path, "inspect"), _inspect(tmp_path, "-v", "inspect")
    assert shipped["code"] == derived["code"] == 0 and shipped["text"] == derived["text"]
    assert not {"sympy", "numpy", "jsonschema"} & set(shipped["modules"])
    assert "sympy" in derived["modules"]
    probe = "import json, sys\n{}\nprint(json.dumps(sorted(sys.modules)))"
    at_start = _distributions(_run(tmp_path, probe.format("")))
    by_jsonschema = _distributions(_run(tmp_path, probe.format("import jsonschema"))) - at_start
    assert schema._validator().format_checker is None
    format_checkers = by_jsonschema & _with_requirements(_required("jsonschema", extras=True))
    assert _required("jsonschema", extras=False) <= set(DISTRIBUTIONS)
    ran = _distributions(derived["modules"]) - at_start - format_checkers
    assert ran <= set(DISTRIBUTIONS), f"the derivation imports distributions missing from DISTRIBUTIONS: {ran - set(DISTRIBUTIONS)}"


def test_help_and_an_unchanged_generate_import_no_heavy_library(tmp_path):
    """``--help`` and ``generate`` of an output that is up to date (its C and its shipped file) import none of the
    libraries a derivation needs; the oracle is the same probe on a derivation, which sees sympy (test above)."""
    out = tmp_path / "out"
    shutil.copytree(REPO / "generated" / "ehspcs", out)
    heavy = {"sympy", "numpy", "jsonschema", "scipy", "casadi", "jinja2"}
    generate = _inspect(tmp_path, "generate", "--out", str(out))
    assert generate["code"] == 0 and generate["text"] == f"{out}: up to date\n"
    assert not heavy & set(generate["modules"]) and not heavy & set(_inspect(tmp_path, "--help")["modules"])


def test_a_working_folder_on_sys_path_is_a_miss(tmp_path, monkeypatch):
    """``python -c`` and ``python -m`` read modules from the working folder, which the key does not cover: derived."""
    monkeypatch.chdir(tmp_path)
    assert shipped_output.working_folder_on_path([""]) and shipped_output.working_folder_on_path([str(tmp_path)])
    assert not shipped_output.working_folder_on_path([str(PACKAGE.parent), str(tmp_path / "elsewhere")])
    monkeypatch.setattr(sys, "path", ["", *sys.path])
    assert shipped_output.shipped_output(None, PLAIN) is None
    monkeypatch.setattr(sys, "path", sys.path[1:])
    assert shipped_output.shipped_output(None, PLAIN) is not None


def test_generate_ships_the_file_for_the_built_in_model_only(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    builtin = PACKAGE / "data" / "ehspcs.toml"
    assert shipped_output.ships(None, {}) and shipped_output.ships("ehspcs", {}) and shipped_output.ships(str(builtin), {})
    (tmp_path / "link.toml").symlink_to(builtin)
    assert shipped_output.ships("link.toml", {})
    shutil.copy(builtin, tmp_path / "copy.toml")  # the same bytes, but another file (inspect names it by its own name)
    assert not shipped_output.ships("copy.toml", {}) and not shipped_output.ships(None, {"R_w": 2.0})
    assert not shipped_output.ships("ehspcs_rig", {}) and not shipped_output.ships("missing.toml", {})
    (tmp_path / "ehspcs").write_text("a file named as the model: it wins")
    assert not shipped_output.ships("ehspcs", {})


def _installed_patterns() -> list[str]:
    """What ``pip install .`` puts in ``ehspcs_sym/`` (from ``pyproject.toml``): each package's ``*.py`` and the package data."""
    setup = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapped = setup["package-dir"]
    assert mapped["ehspcs_sym.shipped"] == "generated/ehspcs" and "ehspcs-inspect.json" in setup["package-data"]["ehspcs_sym.shipped"]
    patterns = [str(Path(*name.split(".")[1:], "*.py")) for name in setup["packages"] if name not in mapped]
    return patterns + list(setup["package-data"]["ehspcs_sym"])


def test_the_hashed_files_are_the_installed_files():
    """The key's package digest reads every file of the package; each of them is installed, so an installed copy
    gives the digest its checkout gave (else the shipped file would always miss once installed)."""
    patterns = _installed_patterns()
    hashed = [p.relative_to(PACKAGE) for p in PACKAGE.rglob("*") if p.is_file() and "__pycache__" not in p.parts]
    assert [str(p) for p in hashed if not any(fnmatch(str(p), pattern) and len(Path(pattern).parts) == len(p.parts)
                                              for pattern in patterns)] == []


def _stale(out: Path, part: str, value) -> None:
    """The shipped file in ``out`` with one part of the committed one's key changed, listed in the manifest with its own
    hash (the folder looks intact)."""
    stale = json.loads(SHIPPED.read_text())
    key = stale["key"]
    (key["versions"] if part in key["versions"] else key)[part] = value
    files = {name: (out / name).read_bytes() for name in read_manifest(out).files}
    files[ARTIFACT] = shipped_output.artifact_text(key, {f: (o["stdout"], tuple(o["stderr"])) for f, o in stale["outputs"].items()})
    write_tree(files, out, OWNER)
    assert manifest_matches(out)


def test_generate_check_fails_on_a_stale_shipped_file_and_generate_rewrites_it(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    shutil.copytree(REPO / "generated" / "ehspcs", out)
    assert cli.main(["generate", "--check", "--out", str(out)]) == 0
    manifest = (out / "ehspcs-manifest.json").read_text()
    _stale(out, "sympy", "1.13.0")  # derived under another sympy: no byte comparison can hold (as for the C: exit 3)
    capsys.readouterr()
    assert cli.main(["generate", "--check", "--out", str(out)]) == cli.EXIT_PROBLEMS
    assert f"{ARTIFACT} derived under sympy 1.13.0, installed: sympy " in capsys.readouterr().err
    _stale(out, "package_sha256", "0" * 64)  # derived from other sources
    assert cli.main(["generate", "--check", "--out", str(out)]) == 1
    assert f"is out of date: {ARTIFACT}" in capsys.readouterr().err
    assert cli.main(["generate", "--out", str(out)]) == 0  # not "up to date": the shipped file's key is checked first
    assert "written (1 files changed)" in capsys.readouterr().out
    assert (out / ARTIFACT).read_bytes() == SHIPPED.read_bytes() and (out / "ehspcs-manifest.json").read_text() == manifest
    assert cli.main(["generate", "--out", str(out)]) == 0 and "up to date" in capsys.readouterr().out
