"""Duration and sample time: the open loop (``simulate --input``) refuses what the closed loop refuses, with the
same check, and a negative number after ``--h``/``--t-end`` reaches that check instead of argparse."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import pytest

from ehspcs_sym.cli import main

RLC = Path(__file__).parent / "data" / "textbook" / "rlc.toml"


def _cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code
    return code, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("options, message", [
    (["--t-end", "0"], "--t-end 0.0: must be a positive number of seconds"),
    (["--h", "0"], "--h 0.0: must be a positive number of seconds"),
    (["--h", "-1e-4"], "--h -0.0001: must be a positive number of seconds"),
    (["--t-end", "-2"], "--t-end -2.0: must be a positive number of seconds"),
    (["--t-end", "0.00015"], "--t-end 0.00015: must be a whole number (at least 1) of samples of h = 0.0001 s (--h)"),
    (["--h", "1", "--t-end", "0.5"], "--t-end 0.5: must be a whole number (at least 1) of samples of h = 1 s (--h)"),
])
@pytest.mark.parametrize("loop", [["--input", "E=1"], ["--scenario", "step"]])
def test_bad_times_are_refused_alike_by_the_open_and_the_closed_loop(tmp_path, options, message, loop):
    model = [str(RLC)] if loop[0] == "--input" else []
    csv = tmp_path / "run.csv"
    code, out, err = _cli("simulate", *model, *loop, *options, "--csv", str(csv))
    assert (code, out, err) == (2, "", f"ehspcs-gen: error: {message}\n")
    assert not csv.exists()


def test_a_whole_number_of_samples_runs_to_the_time_asked(tmp_path):
    csv = tmp_path / "run.csv"
    code, _, err = _cli("simulate", str(RLC), "--input", "E=1", "--t-end", "0.001", "--h", "2e-4", "--csv", str(csv))
    assert code == 0, err
    rows = csv.read_text().splitlines()[1:]
    assert [float(row.split(",")[0]) for row in rows] == pytest.approx([0, 2e-4, 4e-4, 6e-4, 8e-4, 1e-3], abs=1e-15)
