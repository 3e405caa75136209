"""Options a command would silently ignore, and outputs written all or none (a tester's findings)."""

from __future__ import annotations

import pytest

from ehspcs_sym.cli import main


@pytest.mark.parametrize("flags, fragment", [
    (["--grid", "R_w=1.5,3", "--set", "R_w=100"], "'R_w' is also swept"),
    (["--sample", "2", "--dist", "R_w=uniform(1,2)", "--set", "R_w=100"], "'R_w' is also swept"),
    (["--grid", "R_w=1.5,3", "--seed", "7"], "--seed: --dist, --lhs and --seed go with --sample"),
    (["--grid", "R_w=1.5,3", "--metric", "energy_in_J"], "needs --plot"),
    (["--sample", "2", "--dist", "R_w=uniform(1,2)", "--seed", "-1"], "--seed -1: must be an integer from 0"),
    (["--sample", "2", "--dist", "R_w=uniform(1,2)", "--seed", str(2**64)], "must be an integer from 0"),
])
def test_sweep_refuses_a_flag_it_would_ignore_in_one_line(flags, fragment, tmp_path, capsys):
    assert main(["sweep", *flags, "--out", str(tmp_path / "rows.csv")]) == 2
    err = capsys.readouterr().err
    assert fragment in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "rows.csv").exists()
