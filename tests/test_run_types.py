"""Options a run does not use are refused, one line, exit 2 (README: "Options that do not apply are refused,
not ignored"), over every subcommand and option.

The oracle is a hand table: for each subcommand, the options that some way of running it has no use
for, with a command line that asks for that way.  Every option of every subcommand must be in the
table or in the list of options each run of that subcommand uses, so a new option cannot slip by
unclassified.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from ehspcs_sym.cli import build_parser, main

RLC = str(Path(__file__).parent / "data" / "textbook" / "rlc.toml")

# (command line asking for one way to run, options that way does not use, given one at a time)
REFUSED = [
    (["simulate", RLC, "--input", "E=step(0,1)"], {
        "scenario": ["--scenario", "hold"], "load": ["--load", "5"], "controller": ["--controller", "pi"],
        "u_max": ["--u-max", "3"], "json": ["--json"], "min_substeps": ["--min-substeps", "64"],
    }),
    (["simulate", RLC, "--input", "E=step(0,1)"], {"scenario": ["--scenario=step"], "u_max": ["--u-max", "380"]}),  # defaults too
    (["simulate"], {"outputs": ["--outputs", "x"]}),
    (["simulate"], {"min_substeps": ["--min-substeps", "64"]}),  # the linear built-in model: the exact hold
    (["energy"], {"min_substeps": ["--min-substeps", "64"]}),
    (["analyse", "--freq", "1,2"], {"fmin": ["--fmin", "1"], "fmax": ["--fmax", "9"], "points": ["--points", "400"]}),
    (["sweep", "--grid", "R_w=1,2", "--out", "never.csv"], {"seed": ["--seed", "0"]}),
    (["sweep", "--grid", "R_w=1,2", "--out", "never.csv"], {"metric": ["--metric", "energy_in_J"]}),
    (["report", RLC, "--out", "never"], {"no_cache": ["--no-cache"]}),
    (["inspect", "--two-ports"], {"json": ["--json"], "latex": ["--latex"], "at": ["--at", "U=1"], "energy": ["--energy"]}),
    (["inspect", "--energy"], {"json": ["--json"], "latex": ["--latex"], "at": ["--at", "U=1"]}),
    (["generate", "--check"], {"force": ["--force"]}),
    (["inspect"], {"sparse": ["--sparse"]}),
    (["draw"], {"load": ["--load", "5000"]}),  # the scenario's load: without --scenario there is none
]

# options every run of the subcommand uses (or that decide which run it is)
USED = {
    "inspect": {"set", "at", "json", "latex", "two_ports", "energy", "sparse"},
    "generate": {"set", "out", "prefix", "check"},
    "check": {"set"},
    "schema": set(),
    "simulate": {"set", "t_end", "h", "integrator", "csv", "plot", "input"},
    "energy": {"set", "scenario", "load", "controller", "t_end", "h", "u_max", "integrator", "json", "csv", "plot", "markdown"},
    "sweep": {"set", "scenario", "load", "controller", "t_end", "grid", "sample", "dist", "lhs", "workers", "scheduler",
              "batch", "out", "resume", "plot"},
    "report": {"out", "set", "at"},  # --set/--at without a MODEL: refused by the command (test_model_report)
    "capability": {"set", "u_max", "json", "plot"},
    "models": set(),
    "analyse": {"set", "at", "input", "output", "freq", "reduce", "json", "plot"},
    "draw": {"set", "out", "json", "scenario"},
    "components": {"json", "markdown"},
    "sensitivity": {"set", "wrt", "of", "scenario", "t_end", "load", "at", "json", "plot"},  # t_end, load: the command's check
    "fmu": {"set", "out", "prefix", "nominal"},
}


def _subcommands() -> dict[str, list[str]]:
    parser = build_parser()
    (commands,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return {name: [a.dest for a in sub._actions if a.option_strings and a.dest not in ("help", "verbose")] for name, sub in commands.choices.items()}


def test_every_option_of_every_subcommand_is_classified():
    refused = {}
    for argv, options in REFUSED:
        refused.setdefault(argv[0], set()).update(options)
    for name, options in _subcommands().items():
        unknown = set(options) - USED.get(name, set()) - refused.get(name, set())
        assert not unknown, f"{name}: options neither used by every run nor refused for some: {sorted(unknown)}"


@pytest.mark.parametrize("argv, option, extra", [(argv, o, e) for argv, options in REFUSED for o, e in options.items()],
                         ids=lambda v: v if isinstance(v, str) else None)
def test_an_option_the_run_does_not_use_is_refused(argv, option, extra, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the refusal comes before any work: nothing is written
    try:
        code = main([*argv, *extra])
    except SystemExit as exited:  # argparse's usage errors (--sparse, the --check/--two-ports/--energy table)
        code = exited.code
    err = capsys.readouterr().err
    flag = "--" + option.replace("_", "-")
    assert code == 2 and err.count("\n") == 1 and err.startswith("ehspcs-gen: error: "), err
    assert re.match(f"ehspcs-gen: error: {flag}[ :]", err) and re.search("apply|needs|go(es)? with", err), err
    assert not any(tmp_path.iterdir())


def test_several_unused_options_are_named_in_one_line(capsys):
    assert main(["simulate", RLC, "--input", "E=step(0,1)", "--scenario", "hold", "--controller", "pi", "--u-max", "3"]) == 2
    err = capsys.readouterr().err
    assert err == ("ehspcs-gen: error: --scenario, --controller and --u-max do not apply to an --input run (the open loop: "
                   "no controller, no scenario; drive the load with --input F=SIGNAL)\n")


def test_the_options_an_open_loop_uses_are_accepted(tmp_path, capsys):
    table = tmp_path / "rlc.csv"
    assert main(["simulate", RLC, "--input", "E=step(0,1)", "--t-end", "0.001", "--h", "1e-4", "--integrator", "zoh",
                 "--csv", str(table), "--set", "R=2"]) == 0
    assert table.read_text().count("\n") == 12  # header and 11 samples
