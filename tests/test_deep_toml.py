"""A model file nested hundreds of levels deep (arrays or inline tables inside each other) is one line and exit 2:
tomllib reads them recursively and raised RecursionError, a traceback and exit 1, from every command (the tester's
500 arrays, 330 inline tables); the fast 'nothing changed' check of generate reads the name the same way."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAD = 'format = "ehspcs-bondgraph/1"\nname = "deep"\n'


@pytest.mark.parametrize("value", ["[" * 600 + "]" * 600, "{a=" * 400 + "1" + "}" * 400])
@pytest.mark.parametrize("command", [["inspect"], ["generate", "--check"]])
def test_a_deeply_nested_model_is_refused_in_one_line(tmp_path, value, command):
    path = tmp_path / "deep.toml"
    path.write_text(HEAD + f"x = {value}\n")
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *command, str(path)], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert run.returncode == 2, run.stderr
    assert run.stderr == (f"ehspcs-gen: error: {path}: TOML nested too deeply (arrays or inline tables inside each "
                          "other, hundreds of levels; a model needs two or three)\n")
    assert run.stdout == "" and not (tmp_path / "generated").exists()
