"""The compiled-library cache is code we load: private folder, no links followed, SHA-256 before every load.

Planted libraries carry a constructor (``__attribute__((constructor))``)
that writes a marker file when the library is loaded: the marker must never
appear, whatever was planted where.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import stat
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.build import CompilerNotFound, build_library, compile_shared, library_key, library_stem
from ehspcs_sym.codegen.cache import CacheError, cache_folder, cached_library, library_identity
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.statespace import linearise
from tests.conftest import compile_text
from tests.test_textbook import RLC

KEY = hashlib.sha256(b"the answer library").hexdigest()
ANSWER = {"answer.c": f'int answer(void) {{ return 42; }}\nconst char answer_library_key[] = "{library_identity(KEY)}";\n'}


def _answer_build(scratch: Path) -> Path:
    return compile_shared(ANSWER, scratch / "libanswer.so")


def _entry(stem: str) -> Path:
    return cached_library(stem, KEY, _answer_build)


def _plant(path: Path, marker: Path) -> bytes:
    """Compile, at ``path``, a library whose constructor writes ``marker`` (and which also answers 42)."""
    source = path.with_suffix(".planted.c")
    source.write_text(
        "#include <stdio.h>\n"
        f'__attribute__((constructor)) static void planted(void) {{ FILE *f = fopen("{marker}", "w"); if (f) {{ fputs("ran", f); fclose(f); }} }}\n'
        "int answer(void) { return 42; }\n"
    )
    subprocess.run(["cc", "-shared", "-fPIC", str(source), "-o", str(path)], check=True)
    source.unlink()
    return path.read_bytes()


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    monkeypatch.setenv("EHSPCS_CACHE", str(folder))
    return folder


def _record(folder: Path, stem: str) -> str:
    return (folder / f"{stem}.sha256").read_text().strip()


def _expected_record(library: bytes, key: str = KEY) -> str:
    return f"ehspcs-library-cache/2 key={key} sha256={hashlib.sha256(library).hexdigest()}"


def test_a_new_cache_is_private_and_every_entry_has_its_sha256(cache):
    library = _entry("libanswer-new")
    assert stat.S_IMODE(cache.stat().st_mode) == 0o700
    assert library == cache / "libanswer-new.so" and not library.is_symlink()
    assert _record(cache, "libanswer-new") == _expected_record(library.read_bytes())
    assert ctypes.CDLL(str(library)).answer() == 42
    assert not list(cache.glob(".tmp-*"))


def _refused_fragment(cache: Path, marker: Path) -> str:
    with pytest.raises(CacheError) as caught:
        _entry("libanswer-shared")
    assert not marker.exists()
    message = caught.value.summary()
    assert "\n" not in message and message.startswith(f"EHSPCS_CACHE='{cache}'")
    return message


def test_a_folder_others_can_write_or_of_another_user_is_refused(cache, tmp_path, monkeypatch):
    """Even a planted library with a matching record is never loaded from an untrusted folder."""
    marker = tmp_path / "marker"
    cache.mkdir(mode=0o700)
    planted = _plant(cache / "libanswer-shared.so", marker)
    (cache / "libanswer-shared.sha256").write_text(_expected_record(planted) + "\n")
    for mode in (0o777, 0o770, 0o702):
        os.chmod(cache, mode)
        assert f"bad permissions {mode:04o}" in _refused_fragment(cache, marker)
    os.chmod(cache, 0o700)
    if os.getuid() == 0:
        os.chown(cache, 65534, 65534)  # a folder of "nobody"
    else:
        monkeypatch.setattr(os, "getuid", lambda: os.stat(cache).st_uid + 1)
    assert "bad owner" in _refused_fragment(cache, marker)


def test_a_planted_library_never_runs_and_is_rebuilt(cache, tmp_path):
    marker = tmp_path / "marker"
    cache.mkdir(mode=0o700)
    stem = "libanswer-planted"
    _plant(cache / f"{stem}.so", marker)  # no record
    library = _entry(stem)
    assert not marker.exists()
    _plant(cache / f"{stem}.so", marker)
    (cache / f"{stem}.sha256").write_text("0" * 64 + "\n")  # a record that does not match
    library = _entry(stem)
    assert not marker.exists()
    assert _record(cache, stem) == _expected_record(library.read_bytes())
    assert ctypes.CDLL(str(library)).answer() == 42
    assert not marker.exists()


def _replace(path: Path, data: bytes) -> None:
    """New content under ``path`` as a new file (never in place: a loaded library keeps its pages)."""
    staged = path.with_name(path.name + ".new")
    staged.write_bytes(data)
    os.chmod(staged, 0o600)
    os.replace(staged, path)


def test_a_truncated_or_empty_library_is_rebuilt(cache):
    stem = "libanswer-damaged"
    good = _entry(stem).read_bytes()
    for damaged in (good[: len(good) // 2], b"", good + b"\0"):
        _replace(cache / f"{stem}.so", damaged)
        rebuilt = _entry(stem)
        assert rebuilt.read_bytes() == good  # gcc is deterministic here; the record matches the new file
        assert _record(cache, stem) == _expected_record(good)


def test_links_in_the_cache_are_never_followed(cache, tmp_path):
    marker = tmp_path / "marker"
    cache.mkdir(mode=0o700)
    stem = "libanswer-linked"
    victim = tmp_path / "victim"  # stands for a file of another user that a build must not overwrite
    victim.write_text("precious")
    planted = _plant(tmp_path / "elsewhere.so", marker)
    (tmp_path / "elsewhere.sha256").write_text(_expected_record(planted) + "\n")
    (cache / f"{stem}.so").symlink_to(tmp_path / "elsewhere.so")  # a valid library with a valid record ...
    (cache / f"{stem}.sha256").symlink_to(tmp_path / "elsewhere.sha256")  # ... both behind links
    library = _entry(stem)
    assert not marker.exists() and not library.is_symlink()
    assert ctypes.CDLL(str(library)).answer() == 42 and not marker.exists()
    other = "libanswer-victim"
    (cache / f"{other}.so").symlink_to(victim)
    (cache / f"{other}.sha256").symlink_to(victim)
    _entry(other)
    assert victim.read_text() == "precious"
    assert not (cache / f"{other}.so").is_symlink() and not (cache / f"{other}.sha256").is_symlink()
    (cache / ".lock").unlink()
    (cache / ".lock").symlink_to(victim)
    with pytest.raises(CacheError, match="lock file"):
        _entry("libanswer-after-lock")
    assert victim.read_text() == "precious"


def test_a_compiler_that_writes_nothing_leaves_no_entry(cache, monkeypatch):
    monkeypatch.setenv("CC", "true")
    with pytest.raises(CodegenError, match="exited 0 but wrote no library"):
        _entry("libanswer-nothing")
    assert sorted(p.name for p in cache.iterdir()) == [".lock"]


@pytest.mark.parametrize("cc, said", [
    ("false", "C compiler failed: CC=false exited with code 1 and printed nothing"),
    ("sh -c 'exit 3'", "C compiler failed: CC='sh -c '\"'\"'exit 3'\"'\"'' exited with code 3 and printed nothing"),
    ("sh -c 'echo; echo one >&2; echo two >&2; exit 1'", "C compiler failed: one"),  # its first line, one line
])
def test_a_compiler_that_fails_says_how(cc, said, cache, monkeypatch, capsys):
    monkeypatch.setenv("CC", cc)
    assert main(["simulate", "--t-end", "0.01"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"ehspcs-gen: error: {said}\n"


def test_no_compiler_is_one_line_and_cc_may_carry_arguments(cache, monkeypatch, capsys, tmp_path):
    system = compile_text(RLC)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))  # CC is set: the message names its value
    with pytest.raises(CompilerNotFound) as raised:
        build_library(system)
    assert str(raised.value) == f"CC={tmp_path / 'no-such-cc'}: not found; install gcc or set CC to a C compiler"
    monkeypatch.setenv("CC", "no-such-cc -O2")
    with pytest.raises(CompilerNotFound, match="^CC='no-such-cc -O2': no-such-cc not found; install gcc or set CC to a C compiler$"):
        build_library(system)
    monkeypatch.setenv("CC", str(tmp_path))
    with pytest.raises(CompilerNotFound, match=": not an executable file; install gcc"):
        build_library(system)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))  # no cc anywhere
    assert main(["simulate", "--t-end", "0.01"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == "ehspcs-gen: error: needs a C compiler: install gcc or set CC\n"
    monkeypatch.undo()
    monkeypatch.setenv("EHSPCS_CACHE", str(cache))
    plain = library_key(system, "rlc")
    monkeypatch.setenv("CC", "cc -O1 -DEHSPCS_FROM_CC='1 2'")  # arguments, split as a shell would
    assert library_key(system, "rlc") != plain  # the compiler's arguments are part of the key
    compiled = build_library(system, "rlc_cc_args")
    x, u = np.linspace(0.3, -2e-4, len(system.states)), np.full(len(system.inputs), 5.0)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    np.testing.assert_allclose(compiled.rhs(x, u), numeric.A @ x + numeric.B @ u, rtol=1e-12)
    assert compiled.path.name == f"{library_stem('rlc_cc_args', library_key(system, 'rlc_cc_args'))}.so"


def test_the_default_folder_follows_xdg_cache_home(tmp_path, monkeypatch):
    """Unset or empty EHSPCS_CACHE: ``$XDG_CACHE_HOME/ehspcs_sym`` (a tester's private XDG_CACHE_HOME was not
    used), and ``~/.cache/ehspcs_sym`` where it is unset, empty or relative (ignored, as the XDG rule says)."""
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("EHSPCS_CACHE", "")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_folder() == tmp_path / "xdg" / "ehspcs_sym"
    assert stat.S_IMODE((tmp_path / "xdg" / "ehspcs_sym").stat().st_mode) == 0o700
    for ignored in ("", "relative/cache"):
        monkeypatch.setenv("XDG_CACHE_HOME", ignored)
        assert cache_folder() == home / ".cache" / "ehspcs_sym"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    monkeypatch.setenv("EHSPCS_CACHE", str(tmp_path / "own"))
    assert cache_folder() == tmp_path / "own"  # the tool's own variable wins


def test_the_cache_variable(tmp_path, monkeypatch, capsys):
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("EHSPCS_CACHE", "")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    assert cache_folder() == home / ".cache" / "ehspcs_sym"  # empty means the default
    assert stat.S_IMODE((home / ".cache" / "ehspcs_sym").stat().st_mode) == 0o700
    monkeypatch.setenv("EHSPCS_CACHE", "~/mine")
    assert cache_folder() == home / "mine"
    (tmp_path / "a_file").write_text("")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    read_only = tmp_path / "read_only"
    read_only.mkdir(mode=0o500)
    for value, fragment in (("relative/cache", "a relative path is refused"), (str(tmp_path / "a_file"), "not a folder"),
                            (str(tmp_path / "dangling"), "a dangling symbolic link"), (str(read_only), "read-only")):
        monkeypatch.setenv("EHSPCS_CACHE", value)
        with pytest.raises(CacheError, match=fragment) as caught:
            cache_folder()
        assert caught.value.summary().startswith(f"EHSPCS_CACHE={value!r}: ")
    assert not (Path.cwd() / "relative").exists()
    assert main(["simulate", "--t-end", "0.01"]) == 2  # the CLI: one line, exit 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and f"EHSPCS_CACHE='{read_only}': the folder is read-only" in err


def test_a_fifo_planted_in_the_cache_is_rebuilt_not_waited_on(cache, tmp_path):
    """A FIFO at an entry's library or record: the open waited for a writer forever (the tester's simulate
    hung past 120 s); it is now opened without blocking, found not a regular file, and the entry rebuilt."""
    import sys

    script = tmp_path / "entry.py"
    script.write_text(
        "import hashlib, sys\n"
        "from pathlib import Path\n"
        "from ehspcs_sym.codegen.build import compile_shared\n"
        "from ehspcs_sym.codegen.cache import cached_library, library_identity\n"
        f"KEY = {KEY!r}\n"
        "source = {'answer.c': 'int answer(void) { return 42; }\\nconst char answer_library_key[] = \"' + library_identity(KEY) + '\";\\n'}\n"
        "print(cached_library(sys.argv[1], KEY, lambda scratch: compile_shared(source, scratch / 'libanswer.so')))\n")
    for planted in (".so", ".sha256"):
        stem = f"libanswer-fifo{planted.replace('.', '-')}"
        cache.mkdir(mode=0o700, exist_ok=True)
        if planted == ".sha256":
            _entry(stem)
            (cache / f"{stem}.sha256").unlink()
        else:
            (cache / f"{stem}.so").unlink(missing_ok=True)
        os.mkfifo(cache / f"{stem}{planted}", 0o600)
        done = subprocess.run([sys.executable, str(script), stem], capture_output=True, text=True, timeout=120,
                              env={**os.environ, "EHSPCS_CACHE": str(cache)})
        assert done.returncode == 0, done.stderr
        library = Path(done.stdout.strip())
        assert stat.S_ISREG(os.lstat(cache / f"{stem}{planted}").st_mode)
        assert ctypes.CDLL(str(library)).answer() == 42


def test_a_folder_in_an_entrys_place_is_named_and_left_alone(cache):
    """A folder where an entry's library goes: the message named only the cache ('cannot write: Is a
    directory'); it now names the entry and what to do, and the folder (not the cache's) is not removed."""
    stem = "libanswer-folder"
    cache.mkdir(mode=0o700)
    (cache / f"{stem}.so").mkdir()
    (cache / f"{stem}.so" / "keep").write_text("the user's")
    with pytest.raises(CacheError, match=rf"cannot write its entry {stem}\.so: Is a directory; something the cache did "
                                         "not make is in its place: remove it"):
        _entry(stem)
    assert (cache / f"{stem}.so" / "keep").read_text() == "the user's"
