"""Hostile model files: code injection in names, units, expressions and docs runs nothing and writes nothing.

Each file under tests/data/hostile/ names, in its first line, the reason it
must be refused.  Every payload that would do something tries to create the
marker file ``ehspcs_pwned_marker`` in the working directory.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ehspcs_sym.cli import main

HOSTILE = Path(__file__).parent / "data" / "hostile"
FILES = sorted(HOSTILE.glob("*.toml"))
MARKER = "ehspcs_pwned_marker"


def expected(path: Path) -> str:
    first = path.read_text(encoding="utf-8").splitlines()[0]
    assert first.startswith("# expect: ")
    return first[len("# expect: "):]


def test_the_corpus_is_large_enough():
    assert len(FILES) >= 25


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
@pytest.mark.parametrize("command", ["inspect", "generate", "check", "fmu"])
def test_hostile_file_is_refused_with_one_line(path, command, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    extra = {"generate": ["--out", "out"], "fmu": ["--out", "out.fmu"]}.get(command, [])
    assert main([command, str(path), *extra]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()  # one line per problem
    assert all(line.startswith("ehspcs-gen: error: ") for line in lines) and "Traceback" not in captured.err
    assert str(path) in lines[0] and expected(path) in lines[0], lines[0]
    assert captured.out == ""
    assert list(tmp_path.iterdir()) == []  # no output, no marker


def test_a_payload_in_a_fresh_process_runs_nothing(tmp_path):
    result = subprocess.run(
        [sys.executable, "-m", "ehspcs_sym.cli", "generate", str(HOSTILE / "expr_import.toml"), "--out", "out"],
        cwd=tmp_path, capture_output=True, text=True,
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert not (tmp_path / MARKER).exists() and not (tmp_path / "out").exists()


def test_xml_and_c_special_characters_in_docs_are_escaped(tmp_path):
    """Docs are free text: <, &, quotes and non-ASCII pass, escaped in the FMU's XML and neutral in C."""
    from fmpy.validation import validate_fmu

    from tests.test_bad_models import GOOD

    text = GOOD.replace("R = 10.0", 'R = { value = 10.0, unit = "ohm", doc = "a <b> & \\"c\\" \u03b2 # not a directive" }')
    model = tmp_path / "docs.toml"
    model.write_text(text, encoding="utf-8")
    assert main(["fmu", str(model), "--out", str(tmp_path / "docs.fmu")]) == 0
    assert validate_fmu(str(tmp_path / "docs.fmu")) == []
    assert main(["generate", str(model), "--out", str(tmp_path / "gen")]) == 0
    source = (tmp_path / "gen" / "rlc.h").read_text()
    assert '/* a <b> & "c"' in source and "\u03b2" not in source
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", "-pedantic", "-c", "rlc.c"], cwd=tmp_path / "gen", check=True)
