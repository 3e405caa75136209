"""What happens at s = 0 is decided on the exact matrices: the pole at 0 a pair sees, a zero at 0,
and a DC gain whose two terms cancel.  Also: ``--set`` values pass the law checks in every command,
and two outputs of one run may not share a file.

Oracles: the transfer functions by hand.  RC with an integrator of the source, y = u_C + a z:
G(s) = 1/(1 + sRC) + a/s, an infinite DC gain for any a != 0.  RC read as y = i + a u_C with
R = 1e-12: G(s) = (sC + a)/(1 + sRC) (C = 1), a zero at -a/C = -0.1 and G(0) = a = 0.1.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

RC = """format = "ehspcs-bondgraph/1"
name = "rc"
bonds = ["E -> j", "j -> R1", "j -> C1"]
[parameters]
R = {R}
C = {C}
a = {a}
[inputs]
E = {{ unit = "V" }}
[elements]
E  = {{ kind = "Se", input = "E" }}
j  = {{ kind = "1" }}
R1 = {{ kind = "R", {law} }}
C1 = {{ kind = "C", value = "C", state = "q" }}
[outputs]
y = "{output}"
{extra}
"""


def _model(tmp_path, name="rc.toml", R=1000.0, C=1e-9, a=0.5, law='value = "R"', output="e(C1)", extra=""):
    path = tmp_path / name
    path.write_text(RC.format(R=R, C=C, a=a, law=law, output=output, extra=extra))
    return str(path)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *args], capture_output=True, text=True, timeout=240)


def _analysis(*args: str) -> dict:
    run = _cli("analyse", *args, "--json")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    return json.loads(run.stdout)


@pytest.mark.parametrize("a", ["0.5", "1e-3"])
def test_a_pole_at_0_seen_through_a_small_gain_makes_the_dc_gain_infinite(tmp_path, a):
    model = _model(tmp_path, a=a, C=1e-6, output="e(C1) + a*z", extra='[integrators]\nz = "e(E)"')
    assert _analysis(model, "--freq", "1e-3,1")["dc_gain"] is None
    run = _cli("sensitivity", model, "--wrt", "a")
    assert run.returncode == 0, run.stderr
    assert "| E -> y | infinite |" in run.stdout


def test_a_small_zero_is_not_rounded_to_0_and_a_cancelling_gain_is_exact(tmp_path):
    model = _model(tmp_path, R=1e-12, C=1.0, a=0.1, output="f(R1) + a*e(C1)")
    result = _analysis(model, "--freq", "1e-4,1e-2")
    assert result["dc_gain"] == 0.1  # D - C A^-1 B = 1e12 - (1e12 - 0.1), solved exactly
    (zero,) = result["zeros"]
    assert zero[0] == pytest.approx(-0.1, rel=1e-2) and zero[1] == 0.0


def test_the_paper_models_zeros_at_0_are_still_exactly_0():
    result = _analysis()
    assert sum(1 for z in result["zeros"] if z == [0.0, 0.0]) == 2  # exact: s = 0 is a zero of U -> v


ACTIVE = 'effort = "-R*f(R1)"'  # passive only for R < 0


@pytest.mark.parametrize("command", [["analyse"], ["sensitivity", "--wrt", "C"],
                                     ["simulate", "--input", "E=1", "--t-end", "0.001"]])
def test_set_values_pass_the_law_checks_in_every_command(tmp_path, command):
    passive = _model(tmp_path, "passive.toml", R=-1000.0, C=1e-6, law=ACTIVE)
    refused = _cli(command[0], passive, *command[1:], "--set", "R=1000")
    assert refused.returncode == 2 and "a resistor must not generate power" in refused.stderr, refused.stderr
    assert refused.stdout == ""
    active = _model(tmp_path, "active.toml", R=1000.0, C=1e-6, law=ACTIVE)
    accepted = _cli(command[0], active, *command[1:], "--set", "R=-1000")
    assert accepted.returncode == 0, accepted.stderr


def test_two_outputs_of_one_run_may_not_share_a_file(tmp_path):
    model = _model(tmp_path)
    target = tmp_path / "out.x"
    run = _cli("simulate", model, "--input", "E=1", "--t-end", "0.001", "--csv", str(target),
               "--plot", str(tmp_path / "." / "out.x"))
    assert run.returncode == 2 and "--csv and --plot name the same file" in run.stderr
    assert not target.exists()


@pytest.mark.parametrize("command", [["inspect"], ["generate", "--out", "{tmp}/generated"], ["analyse"]])
def test_an_output_that_divides_by_a_zero_parameter_is_refused(tmp_path, command):
    """vc = e(C1)/K with K = 0: every command refuses with the output's name, none writes anything."""
    model = _model(tmp_path, output="e(C1)/K", extra="")
    text = (tmp_path / "rc.toml").read_text().replace("a = 0.5", "a = 0.5\nK = 0.0")
    (tmp_path / "rc.toml").write_text(text)
    run = _cli(command[0], model, *(c.format(tmp=tmp_path) for c in command[1:]))
    assert run.returncode == 2 and run.stderr.endswith("output 'y' divides by zero: K is 0\n"), run.stderr
    assert not (tmp_path / "generated").exists()
    assert _cli("inspect", model, "--set", "K=2").returncode == 0
