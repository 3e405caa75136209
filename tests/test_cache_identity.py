"""A cache entry is used only for the key it was built for.

Two models that differ in one nonlinear law (same name, so the same prefix and
symbols) have two entries; swapping, copying or re-recording them between the
two stems must never make one model run the other's library: the record names
the key and the library carries it (``<prefix>_library_key``), checked before
loading and again after, before any call.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.codegen.build import CompiledModel, build_library, library_key, library_stem
from ehspcs_sym.codegen.cache import library_identity
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.output_cache import CommandOutput, _entry_name, load_output, store_output
from tests.conftest import compile_text
from tests.entry_points import console_command

MODEL = """\
format = "ehspcs-bondgraph/1"
name = "swapped"
bonds = ["S -> j1", "j1 -> R1", "j1 -> j0", "j0 -> C", "j0 -> R2"]
[parameters]
R1 = 1.0
C = 0.1
G = 0.5
G3 = 0.2
[inputs]
U = {}
[elements]
S = { kind = "Se", input = "U" }
j1 = { kind = "1" }
R1 = { kind = "R", value = "R1" }
j0 = { kind = "0" }
C = { kind = "C", value = "C", state = "q" }
R2 = { kind = "R", flow = "LAW" }
[outputs]
v = "e(C)"
"""
LAWS = {"a": "G*e(R2) + G3*e(R2)**3", "b": "G*e(R2) + 10*G3*e(R2)**3"}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("EHSPCS_CACHE", str(folder))
    return folder


def _text(name: str) -> str:
    return MODEL.replace("LAW", LAWS[name])


def _stem(name: str) -> str:
    system = compile_text(_text(name))
    return library_stem("swapped", library_key(system, "swapped"))


def _simulate(path: Path) -> str:
    """The summary of ``simulate`` in a new process (a process that has loaded a library path keeps what it
    loaded there, so only a new one shows which library an entry holds)."""
    done = subprocess.run([*console_command("ehspcs-gen"), "simulate", str(path), "--input", "U=5", "--t-end", "0.5"],
                          capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    return done.stdout.strip().splitlines()[-1]


def _swap(cache: Path, first: str, second: str) -> None:
    for suffix in (".so", ".sha256"):  # renames only, as a user tidying the folder would
        (cache / f"{first}{suffix}").rename(cache / f"swap{suffix}")
        (cache / f"{second}{suffix}").rename(cache / f"{first}{suffix}")
        (cache / f"swap{suffix}").rename(cache / f"{second}{suffix}")


def _replace(path: Path, data: bytes) -> None:
    """A copy under ``path`` as a new file (cp onto a library this process has loaded would change its pages)."""
    staged = path.with_name(path.name + ".new")
    staged.write_bytes(data)
    os.chmod(staged, 0o600)
    os.replace(staged, path)


def test_swapped_entries_are_rebuilt_and_each_model_prints_its_own_numbers(cache, tmp_path):
    paths = {}
    for name in LAWS:
        paths[name] = tmp_path / f"{name}.toml"
        paths[name].write_text(_text(name))
    before = {name: _simulate(path) for name, path in paths.items()}
    assert before["a"] != before["b"]  # the laws differ at U = 5
    stems = {name: _stem(name) for name in LAWS}
    assert sorted(p.name for p in cache.glob("*.so")) == sorted(f"{s}.so" for s in stems.values())
    _swap(cache, stems["a"], stems["b"])
    after = {name: _simulate(path) for name, path in paths.items()}
    assert after == before
    for name, stem in stems.items():  # rebuilt: each entry carries its own key again
        key = library_key(compile_text(_text(name)), "swapped")
        assert library_identity(key).encode() in (cache / f"{stem}.so").read_bytes()
        assert key in (cache / f"{stem}.sha256").read_text()


def test_a_library_copied_under_another_key_is_rebuilt_even_with_a_recomputed_record(cache):
    systems = {name: compile_text(_text(name)) for name in LAWS}
    x, u = np.array([0.3]), np.array([5.0])
    expected = {name: build_library(system).rhs(x, u) for name, system in systems.items()}
    assert not np.allclose(expected["a"], expected["b"])
    key_a = library_key(systems["a"], "swapped")
    stem_a, stem_b = _stem("a"), _stem("b")
    foreign = (cache / f"{stem_b}.so").read_bytes()
    for record in (hashlib.sha256(foreign).hexdigest(),  # the old record: the bytes' hash only
                   f"ehspcs-library-cache/2 key={key_a} sha256={hashlib.sha256(foreign).hexdigest()}"):  # a's key, b's bytes
        _replace(cache / f"{stem_a}.so", foreign)
        _replace(cache / f"{stem_a}.sha256", (record + "\n").encode())
        compiled = build_library(systems["a"])
        np.testing.assert_array_equal(compiled.rhs(x, u), expected["a"])
        assert library_identity(key_a).encode() in compiled.path.read_bytes()


def test_a_loaded_library_whose_compiled_in_key_differs_is_refused_before_any_call(cache):
    system_a, system_b = (compile_text(_text(name)) for name in LAWS)
    library_b = build_library(system_b).path
    with pytest.raises(CodegenError, match="built for another model") as caught:
        CompiledModel(system_a, library_b, "swapped", library_key(system_a, "swapped"))
    assert "\n" not in caught.value.summary()


def test_swapped_output_cache_entries_are_misses(cache):
    keys = [hashlib.sha256(name.encode()).hexdigest() for name in "ab"]
    for key, text in zip(keys, ("a\n", "b\n")):
        store_output(key, CommandOutput(text))
    assert [load_output(key).stdout for key in keys] == ["a\n", "b\n"]
    first, second = (cache / _entry_name(key) for key in keys)
    first.rename(cache / "swap")
    second.rename(first)
    (cache / "swap").rename(second)
    assert [load_output(key) for key in keys] == [None, None]  # each entry names its own key
