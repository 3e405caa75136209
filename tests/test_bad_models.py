"""Bad models (tests/data/bad/): each exits 2 with one line on stderr naming the file, the culprit and the fault."""

from __future__ import annotations

from pathlib import Path

import pytest

from ehspcs_sym.cli import main

REPO = Path(__file__).resolve().parents[1]
BAD_FILES = sorted((REPO / "tests" / "data" / "bad").glob("*.toml"))


def snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}

GOOD = """\
format = "ehspcs-bondgraph/1"
name = "rlc"
bonds = ["E -> j", "j -> R1", "j -> L1", "j -> C1"]
[parameters]
R = 10.0
L = 0.5
C = 1e-3
[inputs]
E = { unit = "V" }
[elements]
E  = { kind = "Se", input = "E" }
j  = { kind = "1" }
R1 = { kind = "R", value = "R" }
L1 = { kind = "I", value = "L", state = "p_L" }
C1 = { kind = "C", value = "C", state = "q_C" }
[outputs]
i = "f(L1)"
"""

@pytest.mark.parametrize("path", BAD_FILES, ids=[p.stem for p in BAD_FILES])
def test_bad_model_exits_2_with_one_line_and_generates_nothing(path, capsys, monkeypatch):
    """Each file under tests/data/bad/ has one mistake, named in its first line."""
    expected = path.read_text(encoding="utf-8").splitlines()[0].removeprefix("# expect: ")
    monkeypatch.chdir(REPO)  # the default output would be generated/<model name>
    before = snapshot(REPO / "generated")
    for command in (["inspect", str(path)], ["generate", str(path)]):
        code = main(command)
        out, err = capsys.readouterr()
        assert code == 2 and out == ""
        lines = err.strip().splitlines()  # one line per problem (the mistake may have consequences)
        assert all(line.startswith("ehspcs-gen: error: ") and str(path) in line for line in lines), err
        assert expected in lines[0], lines[0]
        assert "Traceback" not in err
    assert snapshot(REPO / "generated") == before


def test_the_corpus_has_thirty_distinct_mistakes():
    messages = {p.read_text(encoding="utf-8").splitlines()[0] for p in BAD_FILES}
    assert len(BAD_FILES) >= 30 and len(messages) == len(BAD_FILES)


def test_the_good_base_model_is_good(tmp_path, capsys):
    path = tmp_path / "good.toml"
    path.write_text(GOOD)
    assert main(["inspect", str(path)]) == 0


def test_several_problems_are_each_printed(tmp_path, capsys):
    path = tmp_path / "many.toml"
    path.write_text(GOOD.replace("R = 10.0", "R = -1.0").replace("C = 1e-3", "C = 0.0"))
    assert main(["inspect", str(path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 2 and "more problem" not in lines[0]
    assert "element 'R1'" in lines[0] and "element 'C1'" in lines[1]
