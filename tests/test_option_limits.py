"""Counts with an upper bound (analyse's frequencies, sweep's local workers) and no empty values anywhere.

The empty-value test walks the parser itself, so every option of every subcommand that takes a value is
covered, and a new one is covered when it is added.
"""

from __future__ import annotations

import argparse
import os

import pytest

from ehspcs_sym.analysis.linear import MAX_FREQUENCY_POINTS
from ehspcs_sym.cli import build_parser, main


def run(capsys, argv) -> tuple[int, str]:
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's usage errors
        code = exit_.code
    return code, capsys.readouterr().err


@pytest.mark.parametrize("argv", [
    ["analyse", "--points", str(MAX_FREQUENCY_POINTS + 1)],
    ["analyse", "--freq", ",".join(["1"] * (MAX_FREQUENCY_POINTS + 1))],
], ids=["points", "freq"])
def test_more_frequencies_than_the_bound_are_refused_in_one_line(argv, capsys, tmp_path):
    code, err = run(capsys, [*argv, "--plot", str(tmp_path / "b.png")])
    assert code == 2 and err.count("\n") == 1 and str(MAX_FREQUENCY_POINTS) in err and argv[1] in err
    assert not (tmp_path / "b.png").exists()


def test_more_local_workers_than_four_per_core_are_refused(capsys, tmp_path):
    many = 4 * (os.cpu_count() or 1) + 1
    code, err = run(capsys, ["sweep", "--grid", "R_w=1,2", "--workers", str(many), "--out", str(tmp_path / "s.csv")])
    assert code == 2 and err.count("\n") == 1 and f"--workers {many}" in err
    assert not (tmp_path / "s.csv").exists()


def _value_options():
    parser = build_parser()
    (commands,) = (a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in commands.choices.items():
        required = [a for a in sub._actions if a.required and a.option_strings]
        for action in sub._actions:
            takes_value = action.nargs != 0 and not isinstance(action, argparse._HelpAction)
            if takes_value and action.dest not in ("help",):
                yield name, action, required


OPTIONS = list(_value_options())


@pytest.mark.parametrize(("command", "action", "required"), OPTIONS,
                         ids=[f"{c} {a.option_strings[0] if a.option_strings else a.dest}" for c, a, _ in OPTIONS])
def test_an_empty_value_is_refused_in_one_line_for_every_option(command, action, required, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    others = [x for a in required if a is not action for x in (a.option_strings[0], str(tmp_path / "out.x"))]
    given = [action.option_strings[0], ""] if action.option_strings else [""]
    code, err = run(capsys, [command, *given, *others])
    shown = action.option_strings[0] if action.option_strings else action.dest
    assert code == 2 and err.count("\n") == 1 and shown.lower() in err.lower(), err
    assert list(tmp_path.iterdir()) == []
