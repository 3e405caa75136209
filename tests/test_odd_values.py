"""Values at the edge of the double range: one line on stderr and exit 2, never numpy's warnings.

A series RLC with C = 1e-300 has |A| = 1e300: its exact zero-order-hold
transition cannot be formed in doubles (scipy's balancing and the squarings
overflow). The run must say so in one line, not print numpy's RuntimeWarnings
and then claim the state diverged; a tiny but representable C (1e-14, a
225 kHz resonance sampled at 1e4 Hz) must still give the analytic response.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

RLC = Path(__file__).parent / "data" / "textbook" / "rlc.toml"


def _simulate(*extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(RLC), "--input", "E=1", "--t-end", "0.01", *extra],
                          capture_output=True, text=True, timeout=120)


def test_a_transition_that_overflows_is_one_line_and_exit_2():
    run = _simulate("--set", "C=1e-300", "--integrator", "zoh")
    assert run.returncode == 2, run.stderr
    lines = run.stderr.splitlines()
    assert len(lines) == 1 and "Warning" not in run.stderr, run.stderr
    assert lines[0].startswith("ehspcs-gen: error: the exact zero-order-hold transition"), lines
    assert lines[0].endswith("; check the parameter values, or use --integrator radau"), lines
    assert run.stdout == ""


TANK = """\
format = "ehspcs-bondgraph/1"
name = "tank"
bonds = ["Q -> tank", "tank -> C1", "tank -> orifice"]
[parameters]
C = { value = 2e-3, unit = "m^3/Pa" }
k = 40.0
[inputs]
Q_in = {}
[elements]
Q = { kind = "Sf", input = "Q_in" }
tank = { kind = "0" }
C1 = { kind = "C", value = "C", state = "V" }
orifice = { kind = "R", value = "k" }
[outputs]
p = "e(C1)"
"""


def test_auto_takes_radau_where_doubles_cannot_form_the_exact_hold(tmp_path):
    """k = C = 1e-10: |A| = 1/(k C) = 1e20, the hold over 1 ms would need 58 squarings (at most 36). auto used to
    take zoh and fail, advising --integrator radau; it takes Radau itself (p = Q k = 1e-13), saying so once; an
    explicit zoh is still refused."""
    model = tmp_path / "m_ok.toml"
    model.write_text(TANK)
    argv = [sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(model), "--set", "k=1e-10", "--set", "C=1e-10",
            "--input", "Q_in=step(0,1e-3)", "--t-end", "0.2", "--h", "1e-3"]
    auto = subprocess.run(argv, capture_output=True, text=True, timeout=300)
    assert auto.returncode == 0, auto.stderr
    assert "radau plant" in auto.stdout and float(auto.stdout.rsplit("p = ", 1)[1].split()[0]) == pytest.approx(1e-13, rel=1e-9)
    assert auto.stderr.splitlines() == [
        "ehspcs-gen: warning: the exact zero-order-hold transition overflows or goes non-finite (the transition over "
        "0.001 s would need 58 squarings (|M| h = 1e+17 after balancing; at most 36)) for these values (the largest |A| "
        "entry is 1e+20); --integrator auto takes the Radau step instead"]
    zoh = subprocess.run([*argv, "--integrator", "zoh"], capture_output=True, text=True, timeout=300)
    assert zoh.returncode == 2 and zoh.stdout == ""
    assert zoh.stderr.splitlines() == [
        "ehspcs-gen: error: the exact zero-order-hold transition overflows or goes non-finite (the transition over "
        "0.001 s would need 58 squarings (|M| h = 1e+17 after balancing; at most 36)) for these values (the largest |A| "
        "entry is 1e+20); check the parameter values, or use --integrator radau"]


def test_set_on_a_model_without_parameters_says_it_has_none(tmp_path):
    model = tmp_path / "m_nop.toml"
    model.write_text(TANK.replace('C = { value = 2e-3, unit = "m^3/Pa" }\nk = 40.0\n', "")
                     .replace('value = "C"', "value = 2e-3").replace('value = "k"', "value = 40.0"))
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(model), "--set", "C1=1",
                          "--input", "Q_in=1", "--t-end", "0.01", "--h", "1e-3"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert run.stderr.splitlines() == [f"ehspcs-gen: error: {model}: --set C1: not a parameter (the model has no parameters)"]


def test_a_tiny_representable_capacitance_still_gives_the_analytic_response():
    run = _simulate("--set", "C=1e-14")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    R, L, C, t = 10.0, 0.5, 1e-14, 0.01
    a = R / (2 * L)
    w = math.sqrt(1 / (L * C) - a * a)
    u_c = 1 - math.exp(-a * t) * (math.cos(w * t) + a / w * math.sin(w * t))
    shown = float(run.stdout.rsplit("u_C = ", 1)[1].split()[0].rstrip(","))
    assert abs(shown - u_c) < 1e-5, (shown, u_c)  # the summary prints 6 digits


def test_a_table_signal_from_a_fifo_or_device_is_refused_at_once(tmp_path):
    """table(FILE) reads like a model file: a FIFO (no writer) or /dev/zero must not block or fill memory."""
    fifo = tmp_path / "signal.csv"
    os.mkfifo(fifo)
    for path, what in ((fifo, "a FIFO"), (Path("/dev/zero"), "a device")):
        run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(RLC), "--input", f"E=table({path})",
                              "--t-end", "0.01"], capture_output=True, text=True, timeout=60)
        assert run.returncode == 2, run.stderr
        assert run.stderr.splitlines() == [f"ehspcs-gen: error: --input E: signal 'table({path})': {path}: the table path is {what}, not a regular file"]


def test_ctrl_c_is_one_line_and_exit_130(monkeypatch, capsys):
    from ehspcs_sym import cli

    def interrupted(argv):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_run", interrupted)
    try:
        code = cli.main(["inspect"])
    except KeyboardInterrupt:  # escaping would stop the whole test session, not fail this test
        code = None
    assert code == 130
    assert capsys.readouterr().err == "ehspcs-gen: interrupted\n"  # not a sweep: nothing to resume


def test_capability_at_an_absurd_voltage_limit_is_one_line_and_exit_2():
    """--u-max 1e308 on the rig: the steady-state Newton meets values that overflow; it must refuse in
    one line (was LAPACK's DLASCL messages, numpy warnings and a LinAlgError traceback, exit 1)."""
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "capability", "ehspcs_rig", "--u-max", "1e308"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2, run.stderr[-2000:]
    assert run.stderr.splitlines() == ["ehspcs-gen: error: ehspcs_rig.toml: no steady state found at this drive limit (the numbers overflow)"]
    assert run.stdout == ""


def test_a_sweep_of_too_many_points_is_refused_before_any_point_is_made():
    """``R_w=1:2:100000000`` (a typo) used to build 1e8 floats and hang; now one line, before allocating."""
    import time

    import pytest

    from ehspcs_sym.sweep.points import MAX_POINTS, MonteCarlo, Distribution, SweepError, grid_points, parse_axis, sample_points

    start = time.process_time()
    with pytest.raises(SweepError, match="100000000 points, more than a sweep takes"):
        parse_axis("R_w=1:2:100000000")
    with pytest.raises(SweepError, match=f"{4000 * 4000} points"):
        grid_points({"R_w": range(4000), "I_c": range(4000)})  # each axis small, the product not
    with pytest.raises(SweepError, match="points, more than a sweep takes"):
        sample_points(MonteCarlo(MAX_POINTS + 1, {"R_w": Distribution("uniform", 1.0, 2.0)}))
    assert time.process_time() - start < 1.0  # refused without making the points
    assert len(parse_axis("R_w=1:2:1000")[1]) == 1000  # ordinary ranges still work


def test_a_parameter_set_twice_is_refused(capsys):
    """``--set R_w=1.5 --set R_w=2`` used to generate with 2 silently; like ``--input``, it is refused."""
    from ehspcs_sym import cli

    assert cli.main(["inspect", "--set", "R_w=1.5", "--set", "R_w=2"]) == 2
    assert capsys.readouterr().err == "ehspcs-gen: error: --set R_w: given twice\n"


def test_a_tiny_a_beside_a_larger_b_is_simulated_exactly(tmp_path):
    """An RC with C = 1e20: |A| = 1e-23 against |B| = 1e-3. The balancing of [[A, B], [0, 0]] must not
    be taken for an overflow; the charge after 0.5 ms of 2 V is 2 t / R, so u_C = 2 t / (R C) = 1e-26."""
    model = tmp_path / "rc.toml"
    model.write_text('format = "ehspcs-bondgraph/1"\nname = "rc"\nbonds = ["E -> j", "j -> R1", "j -> C1"]\n'
                     '[parameters]\nR = 1000.0\nC = 1e20\n[inputs]\nE = { unit = "V" }\n[elements]\n'
                     'E = { kind = "Se", input = "E" }\nj = { kind = "1" }\nR1 = { kind = "R", value = "R" }\n'
                     'C1 = { kind = "C", value = "C", state = "q" }\n[outputs]\nvc = "e(C1)"\n')
    table = tmp_path / "run.csv"
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(model), "--input", "E=step(0,2)",
                          "--t-end", "0.0005", "--csv", str(table)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    header, *rows = [line.split(",") for line in table.read_text().splitlines()]
    last = dict(zip(header, map(float, rows[-1])))
    assert last["t"] == 0.0005 and last["vc"] == pytest.approx(2 * 0.0005 / (1000.0 * 1e20), rel=1e-12)


def test_a_value_that_does_not_fit_a_double_is_one_line(tmp_path):
    """R*1e-320 underflows the double range: refused once, without a second line claiming no value was given."""
    model = tmp_path / "rc.toml"
    model.write_text('format = "ehspcs-bondgraph/1"\nname = "rc"\nbonds = ["E -> j", "j -> R1", "j -> C1"]\n'
                     '[parameters]\nR = 1000.0\nC = 1e-6\n[inputs]\nE = { unit = "V" }\n[elements]\n'
                     'E = { kind = "Se", input = "E" }\nj = { kind = "1" }\nR1 = { kind = "R", value = "R*1e-320" }\n'
                     'C1 = { kind = "C", value = "C", state = "q" }\n[outputs]\nvc = "e(C1)"\n')
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(model)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and run.stdout == ""
    assert run.stderr.splitlines() == [f"ehspcs-gen: error: {model}: element 'R1': value: 'R*1e-320': the constant "
                                       "1.00000e-320 does not fit a double"], run.stderr
