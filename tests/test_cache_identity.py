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
    key_a, key_b = (library_key(system, "swapped") for system in (system_a, system_b))
    with pytest.raises(CodegenError, match=f"not the library of key {key_a[:32]} \\(its swapped_library_key names "
                                           f"the key {key_b[:32]}, of another build\\); it is not used") as caught:
        CompiledModel(system_a, library_b, "swapped", key_a)
    assert "\n" not in caught.value.summary()


def _plant(path: Path, key: str) -> None:
    """A library that carries the key's text (so the record and byte checks pass) but not as ``swapped_library_key``,
    with its record recomputed: what the load-time check alone refuses."""
    from ehspcs_sym.codegen.build import compile_shared

    source = {"planted.c": f'const char ident[] = "{library_identity(key)}";\nint planted(void) {{ return 1; }}\n'}
    built = compile_shared(source, path.with_name("planted.so"))
    data = built.read_bytes()
    built.unlink()
    _replace(path, data)
    _replace(path.with_suffix(".sha256"), f"ehspcs-library-cache/2 key={key} sha256={hashlib.sha256(data).hexdigest()}\n".encode())


def test_a_planted_library_refused_after_loading_is_evicted_and_rebuilt_with_one_warning(cache, tmp_path):
    """It used to be refused on every run, 'built for another model', 'run again to rebuild it', and never was."""
    model = tmp_path / "a.toml"
    model.write_text(_text("a"))
    good = _simulate(model)  # in a new process: this one has not loaded the entry's path
    stem = _stem("a")
    library = cache / f"{stem}.so"
    _plant(library, library_key(compile_text(_text("a")), "swapped"))
    command = [*console_command("ehspcs-gen"), "simulate", str(model), "--input", "U=5", "--t-end", "0.5"]
    first = subprocess.run(command, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert first.stdout.strip().splitlines()[-1] == good
    assert first.stderr == (f"ehspcs-gen: warning: {library}: not the library of key {stem[-32:]} (it defines no "
                            "swapped_library_key); it is not used; its cache entry was removed and built again\n")
    assert b"swapped_library_key" in library.read_bytes()
    assert _simulate(model) == good  # and the next run says nothing


def test_a_refused_library_is_unloaded_so_that_this_process_loads_the_one_built_again(cache, tmp_path, caplog):
    system = compile_text(_text("a"))
    key = library_key(system, "swapped")
    x, u = np.array([0.3]), np.array([5.0])
    model = tmp_path / "a.toml"
    model.write_text(_text("a"))
    _simulate(model)  # fills the entry from another process: this one has never loaded its path
    _plant(cache / f"{library_stem('swapped', key)}.so", key)
    compiled = build_library(system)
    assert compiled.rhs(x, u).shape == (1,)
    assert [r.getMessage().endswith("its cache entry was removed and built again") for r in caplog.records] == [True]


def test_a_library_refused_again_after_its_rebuild_says_to_delete_it(cache, monkeypatch):
    """Advice that works: a rebuild that is refused too (here a build whose key constant has another name) stops
    with the files to delete, not 'run again'."""
    from ehspcs_sym.codegen import build

    real = build.library_sources

    def misnamed(system, prefix, key):
        sources = real(system, prefix, key)
        sources[f"{prefix}_library_key.c"] = sources[f"{prefix}_library_key.c"].replace(f"{prefix}_library_key", "misnamed_key")
        return sources

    monkeypatch.setattr(build, "library_sources", misnamed)
    system = compile_text(_text("b"))
    stem = library_stem("swapped", library_key(system, "swapped"))
    with pytest.raises(CodegenError) as caught:
        build_library(system)
    assert caught.value.summary() == (f"{cache / stem}.so: not the library of key {stem[-32:]} (it defines no swapped_library_key); "
                                      f"it is not used (it was built again and is still refused); delete {cache / stem}.so and "
                                      f"{cache / stem}.sha256, and run again")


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
