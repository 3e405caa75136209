"""inspect answered from the output cache: the same bytes as a fresh derivation, never for other inputs.

Oracle: the uncached command (``-v`` bypasses the cache) run on the same inputs.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ehspcs_sym.output_cache import installed_distributions, output_key, package_digest

REPO = Path(__file__).resolve().parents[1]
PROBE = ("import sys, runpy; sys.argv = ['ehspcs-gen', *sys.argv[1:]]; "
         "from ehspcs_sym.cli import main; code = main(); "
         "sys.stderr.write('SYMPY %s\\n' % ('sympy' in sys.modules)); raise SystemExit(code)")


def _inspect(cache: Path, *args: str, verbose: bool = False):
    env = {**os.environ, "EHSPCS_CACHE": str(cache)}
    command = [sys.executable, "-c", PROBE, *(["-v"] if verbose else []), "inspect", *args]
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=REPO)
    *stderr, probe = done.stderr.splitlines(keepends=True)
    return done.returncode, done.stdout, "".join(stderr), probe.strip() == "SYMPY True"


def _model(tmp_path: Path, resistance: str) -> Path:
    text = (REPO / "ehspcs_sym" / "data" / "ehspcs.toml").read_text(encoding="utf-8")
    path = tmp_path / "model.toml"
    old = 'R_w  = { value = 1.5,'
    assert old in text
    path.write_text(text.replace(old, f"R_w  = {{ value = {resistance},", 1), encoding="utf-8")
    return path


@pytest.mark.parametrize("args", [(), ("--json", "--sparse")])
def test_a_repeated_inspect_prints_the_same_bytes_without_sympy(tmp_path, args):
    args = (str(_model(tmp_path, "1.5")), *args)  # a copy of the built-in model: its own output is shipped (test_shipped_output.py)
    first = _inspect(tmp_path, *args)
    second = _inspect(tmp_path, *args)
    fresh = _inspect(tmp_path, *args, verbose=True)
    assert first[0] == second[0] == 0 and first[3] and not second[3] and fresh[3]
    assert first[1] == second[1] == fresh[1] and first[2] == second[2] and first[1]


def test_another_model_text_or_value_is_derived_again(tmp_path):
    model = _model(tmp_path, "1.5")
    cached = _inspect(tmp_path, str(model))
    assert _inspect(tmp_path, str(model))[1] == cached[1]
    model.write_text(model.read_text().replace("value = 1.5,", "value = 2.5,", 1))  # same path, other text
    changed = _inspect(tmp_path, str(model))
    assert changed[3] and changed[1] != cached[1] and changed[1] == _inspect(tmp_path, str(model), verbose=True)[1]
    other = _inspect(tmp_path, str(model), "--set", "R_w=7")
    assert other[3] and other[1] != changed[1]


def test_a_damaged_entry_is_never_served(tmp_path):
    model = str(_model(tmp_path, "1.5"))
    reference = _inspect(tmp_path, model)
    (entry,) = tmp_path.glob("output-*.json")
    data = json.loads(entry.read_text())
    data["body"]["stdout"] = "forged\n"
    entry.write_text(json.dumps(data))
    again = _inspect(tmp_path, model)
    assert again[3] and again[1] == reference[1]
    data["body"]["modules"] = {"sympy": [data["body"]["modules"]["sympy"][0], 1, 1]}  # a library upgraded meanwhile
    data["sha256"] = __import__("ehspcs_sym.output_cache", fromlist=["_checksum"])._checksum(data["body"])
    entry.write_text(json.dumps(data))
    assert _inspect(tmp_path, model)[3]


def test_errors_are_not_cached(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("format = 1\n")
    first, second = _inspect(tmp_path, str(bad)), _inspect(tmp_path, str(bad))
    assert first[0] == second[0] == 2 and first[2] == second[2] and not list(tmp_path.glob("output-*.json"))


def test_the_key_covers_code_and_installed_libraries(tmp_path):
    package = tmp_path / "pkg"
    package.mkdir()
    (package / "a.py").write_text("x = 1\n")
    before = package_digest(package)
    (package / "a.py").write_text("x = 2\n")
    assert package_digest(package) != before
    site = tmp_path / "site"
    site.mkdir()
    listed = installed_distributions([str(site)])
    (site / "sympy-9.9.dist-info").mkdir()
    assert installed_distributions([str(site)]) != listed
    assert output_key("inspect", None, {"set": {}}) != output_key("inspect", None, {"set": {"R_w": 1.0}})
    assert output_key("inspect", "/dev/zero", {}) is None  # not a regular file: never read, never cached


def _inspect_in(folder: Path, cache: Path, *args: str, safe_path: bool = True, verbose: bool = False):
    """inspect run from ``folder``; ``safe_path`` (``-P``) leaves the folder off ``sys.path``, as the console script does."""
    env = {**os.environ, "EHSPCS_CACHE": str(cache), "PYTHONPATH": str(REPO)}
    command = [sys.executable, *(["-P"] if safe_path else []), "-c", PROBE, *(["-v"] if verbose else []), "inspect", *args]
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=folder)
    *stderr, probe = done.stderr.splitlines(keepends=True)
    return done.returncode, done.stdout, "".join(stderr), probe.strip() == "SYMPY True"


def _folders(root: Path, *names: str) -> list[Path]:
    for name in names:
        (root / name).mkdir()
    return [root / name for name in names]


def test_the_same_inspect_from_another_folder_answers_from_the_cache(tmp_path):
    cache, first, second = _folders(tmp_path, "cache", "a", "b")
    model = str(_model(tmp_path, "3.5"))  # by its absolute path: the built-in model's own output is shipped
    derived = _inspect_in(first, cache, model)
    again = _inspect_in(second, cache, model)
    assert derived[0] == again[0] == 0 and derived[3] and not again[3] and again[1] == derived[1]
    # a relative model path names another file in another folder: its own bytes, its own entry
    _model(first, "1.5"), _model(second, "2.5")
    one, two = _inspect_in(first, cache, "model.toml"), _inspect_in(second, cache, "model.toml")
    assert one[3] and two[3] and one[1] != two[1] and one[1] != derived[1]
    repeated = _inspect_in(first, cache, "model.toml")
    assert not repeated[3] and repeated[1] == one[1]
    # a folder on sys.path (python -c puts '' there) may hold modules that shadow others: then it is part of the key
    assert _inspect_in(second, cache, model, safe_path=False)[3]


def test_a_relative_entry_of_sys_path_puts_the_folder_in_the_key(tmp_path, monkeypatch):
    from ehspcs_sym.output_cache import _imports_depend_on_folder

    monkeypatch.chdir(tmp_path)
    assert not _imports_depend_on_folder([str(tmp_path)])
    assert _imports_depend_on_folder([""]) and _imports_depend_on_folder(["."]) and _imports_depend_on_folder(["lib.zip"])
    (tmp_path / "hooked").mkdir()  # a name a hook claims, but also a folder here: the folder counts
    monkeypatch.setitem(sys.path_importer_cache, "hooked", object())
    monkeypatch.setitem(sys.path_importer_cache, "placeholder-of-a-hook", object())
    assert _imports_depend_on_folder(["hooked"]) and not _imports_depend_on_folder(["placeholder-of-a-hook"])
