"""The generic report of the built-in rig: its open-loop unit step ran into a Radau step that did not converge at t = 0
(the Newton corrections stalled at the rounding of the right-hand side), and the message advised a --h report has not."""

from __future__ import annotations

from ehspcs_sym.cli import main


def test_the_report_of_the_rig_is_written(tmp_path, capsys):
    out = tmp_path / "rig"
    assert main(["report", "ehspcs_rig", "--out", str(out)]) == 0, capsys.readouterr().err
    text = (out / "report.md").read_text(encoding="utf-8")
    assert "ehspcs_rig" in text and "open-loop run of the model from rest (x = 0), `U` stepped from 0 to 1" in text
    assert "--h" not in capsys.readouterr().err
