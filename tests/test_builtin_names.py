"""Every model-taking subcommand resolves a built-in model name through the one resolver (model.format.model_source).

A small RLC model is registered as the built-in ``tiny`` (the working folder holds no file of that name);
every subcommand whose parser takes a MODEL runs on ``tiny``.  The oracle: the command either succeeds or
refuses with a message about the model's content (naming ``tiny.toml``, the model or its states), never one about
reading the file.
"""

from __future__ import annotations

import argparse

import pytest

import ehspcs_sym.model.format as model_format
from ehspcs_sym.cli import build_parser, main
from tests.test_bad_models import GOOD as RLC


# cheap arguments per subcommand: a run, or a refusal that comes only after the model was read
ARGUMENTS = {
    "inspect": [["--json"], ["--two-ports"]],
    "generate": [["--out", "{tmp}/g"]],
    "check": [[]],
    "simulate": [["--input", "E=1", "--t-end", "0.001"]],
    "energy": [["--scenario", "hold", "--t-end", "0.01"]],
    "sweep": [["--grid", "nope=1,2", "--out", "{tmp}/s.csv"]],
    "report": [["--out", "{tmp}/r", "--at", "nope=1"]],
    "capability": [[]],
    "analyse": [["--points", "5", "--json"]],
    "draw": [["--json"]],
    "sensitivity": [["--wrt", "R", "--json"]],
    "fmu": [["--out", "{tmp}/x.fmu", "--prefix", "a_"]],
}


def model_commands() -> set[str]:
    parser = build_parser()
    (commands,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name for name, sub in commands.choices.items() if any(a.dest == "model" for a in sub._actions)}


def test_the_table_covers_every_model_taking_subcommand():
    assert model_commands() == set(ARGUMENTS)


@pytest.mark.parametrize(("command", "extra"), [(c, a) for c, runs in ARGUMENTS.items() for a in runs],
                         ids=[f"{c}{' ' + a[0] if a else ''}" for c, runs in ARGUMENTS.items() for a in runs])
def test_a_built_in_name_works_for_every_subcommand(command, extra, tmp_path, monkeypatch, capsys):
    (tmp_path / "tiny.toml").write_text(RLC, encoding="utf-8")
    builtin = model_format.builtin_models
    monkeypatch.setattr(model_format, "builtin_models", lambda: {**builtin(), "tiny": tmp_path / "tiny.toml"})
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    code = main([command, "tiny", *(a.replace("{tmp}", str(tmp_path)) for a in extra)])
    err = capsys.readouterr().err
    assert "cannot read" not in err and "no such model" not in err and "Traceback" not in err
    assert code in (0, 3) or any(fragment in err for fragment in ("tiny.toml", "parameter of rlc ", "p_L, q_C")), err
