"""Wording a tester found wrong: a pulling load's hold limit, a list option with an empty name."""

from __future__ import annotations

from ehspcs_sym.cli import main


def test_a_pulling_load_is_held_down_to_its_limit(capsys):
    """``--load -70e3`` printed "it holds a load F of at most -1.33 kN" (every load below -1.33 kN is "at most")."""
    assert main(["simulate", "--scenario", "hold", "--load", "-70000", "--t-end", "0.05"]) == 0
    err = capsys.readouterr().err
    assert "the drive cannot hold -70 kN; at -380 V it holds a load F down to -1.33 kN" in err
    assert "of at most -" not in err


def test_an_empty_name_in_a_list_is_refused(capsys):
    """``--wrt R_p,`` was taken as ``--wrt R_p``, while an empty ``--wrt`` is refused."""
    for listed in ("R_p,", ",R_p", "R_p,,B"):
        assert main(["sensitivity", "--wrt", listed]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"--wrt {listed}: a name left empty (a comma too many)" in err
    assert main(["sensitivity", "--wrt", "R_p", "--of", "modes,"]) == 2
    assert "--of modes,: a name left empty" in capsys.readouterr().err


def test_a_negative_zero_load_is_no_load(capsys):
    """``--load -0`` headed the energy table "load F -0 N"."""
    assert main(["energy", "--load", "-0", "--t-end", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "load F 0 N" in out and "-0 N" not in out
