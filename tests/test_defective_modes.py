"""A chain of integrators (a defective zero eigenvalue): modes without an eigenvector basis, the order of the
pole at 0 as the DC gain's reason, and the frequency response for w > 0 against the hand transfer function."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from ehspcs_sym.analysis.analyse import analyse
from ehspcs_sym.analysis.linear import AnalysisOptions

MASS = 2.0


def _model(tmp_path, integrators: str, output: str, damper: bool = False):
    """A force on a mass (momentum p) on a 1-junction, with optional damper b = 3 and integrators after it."""
    bonds = '["Fs -> j", "j -> m1"' + (', "j -> b1"' if damper else "") + "]"
    text = f'''format = "ehspcs-bondgraph/1"
name = "chain"
bonds = {bonds}
[parameters]
m = {MASS}
b = 3.0
[inputs]
F = {{ unit = "N" }}
[elements]
Fs = {{ kind = "Se", input = "F" }}
j = {{ kind = "1" }}
m1 = {{ kind = "I", value = "m", state = "p" }}
{'b1 = { kind = "R", value = "b" }' if damper else ""}
[integrators]
{integrators}
[outputs]
out = "{output}"
'''
    path = tmp_path / "chain.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("integrators, output, order", [
    ('x = "f(m1)"', "x", 2),                  # position of a pushed mass: 1/(m s^2)
    ('x = "f(m1)"\ny = "x"', "y", 3),         # one more integrator: 1/(m s^3)
])
def test_chain_of_integrators_modes_gain_and_response(tmp_path, integrators, output, order):
    frequencies = (0.05, 0.7, 11.0)
    _, result, _ = analyse(_model(tmp_path, integrators, output), options=AnalysisOptions(frequencies_Hz=frequencies))
    assert [m.eigenvalue for m in result.modes] == [0] * order
    assert all(m.defective and m.participation is None and m.multiplicity == order for m in result.modes)
    assert result.dc_gain is None and result.dc_gain_note == f"infinite (a pole at s = 0 of order {order})"
    for f, g in zip(frequencies, result.frequency_response.response):
        hand = 1.0 / (MASS * (2j * math.pi * f) ** order)
        assert abs(g - hand) <= 1e-12 * abs(hand)


def test_defective_zero_beside_a_damped_mode(tmp_path):
    """p' = -(b/m) p + F, x' = p/m, y' = x: 0 twice with one eigenvector, and -b/m whose left eigenvector is
    (1, 0, 0), so only p participates in it; G = 1/(s (m s + b)) has a simple pole at 0."""
    _, result, _ = analyse(_model(tmp_path, 'x = "f(m1)"\ny = "x"', "x", damper=True),
                           options=AnalysisOptions(frequencies_Hz=(0.3,)))
    slow, fast = result.modes[:2], result.modes[2]
    assert all(m.defective and m.multiplicity == 2 for m in slow)
    assert fast.eigenvalue == pytest.approx(-3.0 / MASS, rel=1e-12) and not fast.defective
    assert fast.participation == pytest.approx({"p": 1.0, "x": 0.0, "y": 0.0}, abs=1e-12)
    assert result.dc_gain_note == "infinite (a pole at s = 0 of order 1)"
    s = 2j * math.pi * 0.3
    assert result.frequency_response.response[0] == pytest.approx(1 / (s * (MASS * s + 3.0)), rel=1e-12)


def test_pair_that_does_not_see_the_chain_has_its_finite_gain(tmp_path):
    """The source's own effort F as the output: G = 1 while A is a chain of integrators."""
    _, result, _ = analyse(_model(tmp_path, 'x = "f(m1)"\ny = "x"', "e(Fs)"), options=AnalysisOptions(frequencies_Hz=(1.0,)))
    assert result.dc_gain == 1.0 and result.dc_gain_note is None


def test_cli_analyse_json_sensitivity_and_refusal(tmp_path):
    path = _model(tmp_path, 'x = "f(m1)"\ny = "x"', "y")
    run = [sys.executable, "-m", "ehspcs_sym.cli"]
    done = subprocess.run(run + ["analyse", str(path), "--json", "--freq", "1"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    data = json.loads(done.stdout)
    assert data["dc_gain"] is None and [m["participation"] for m in data["modes"]] == [None] * 3
    assert done.stderr.splitlines() == [
        "ehspcs-gen: warning: modes 1, 2, 3: participation is null: the eigenvalue 0 of multiplicity 3 is defective "
        "(a chain of integrators): it has no eigenvector basis",
        "ehspcs-gen: warning: dc_gain is null: infinite (a pole at s = 0 of order 3)"]
    modes = subprocess.run(run + ["sensitivity", str(path), "--wrt", "m", "--json"], capture_output=True, text=True)
    assert modes.returncode == 0, modes.stderr
    assert [(m["eigenvalue_re"], m["d_re"], m["normalised"], "defective" in m["note"]) for m in json.loads(modes.stdout)["modes"]] \
        == [(0.0, {"m": None}, {"m": None}, True)] * 3
    gains = subprocess.run(run + ["sensitivity", str(path), "--wrt", "m", "--of", "dc_gain", "--json"], capture_output=True, text=True)
    assert gains.returncode == 0, gains.stderr
    assert json.loads(gains.stdout)["dc_gain"][0]["note"] == "infinite (a pole at s = 0 of order 3)"


def test_sensitivity_of_the_simple_eigenvalue_beside_a_defective_zero(tmp_path, capsys):
    """lambda = -b/m beside the defective 0 (twice): d lambda/d b = -1/m, d lambda/d m = b/m^2 (normalised 1 and
    -1); the two zeros have no derivative and say so, in the JSON and under the text table."""
    from ehspcs_sym.cli import main

    path = _model(tmp_path, 'x = "f(m1)"\ny = "x"', "x", damper=True)
    assert main(["sensitivity", str(path), "--wrt", "b,m", "--of", "modes", "--json"]) == 0
    modes = json.loads(capsys.readouterr().out)["modes"]
    zeros, fast = modes[:2], modes[2]
    assert all(z["eigenvalue_re"] == 0 and z["d_re"] == {"b": None, "m": None} and "no derivative" in z["note"] for z in zeros)
    assert fast["eigenvalue_re"] == pytest.approx(-3.0 / MASS, rel=1e-12) and "note" not in fast
    assert fast["d_re"]["b"] == pytest.approx(-1.0 / MASS, rel=1e-12) and fast["d_re"]["m"] == pytest.approx(3.0 / MASS**2, rel=1e-12)
    assert fast["normalised"] == pytest.approx({"b": 1.0, "m": -1.0}, rel=1e-12)
    assert main(["sensitivity", str(path), "--wrt", "b,m", "--of", "modes"]) == 0
    text = capsys.readouterr().out
    assert "| -1.5 | 1 | -1 |" in text and "-: 2 eigenvalues defective" in text


STIFF_CHAIN = """format = "ehspcs-bondgraph/1"
name = "stiff_chain"
bonds = ["Fs -> j", "j -> m1", "j -> k1", "k1 -> c1", "k1 -> j2", "j2 -> m2", "j2 -> b2"]
[parameters]
m = 2.0
m_s = 1e-30
k = 100.0
b = 3.0
[inputs]
F = { unit = "N" }
[elements]
Fs = { kind = "Se", input = "F" }
j = { kind = "1" }
m1 = { kind = "I", value = "m", state = "p" }
k1 = { kind = "0" }
c1 = { kind = "C", value = "1/k", state = "q" }
j2 = { kind = "1" }
m2 = { kind = "I", value = "m_s", state = "p2" }
b2 = { kind = "R", value = "b" }
[integrators]
x = "f(m1)"
y = "x"
[outputs]
out = "y"
"""


def _stiff_chain(tmp_path):
    """A pushed mass m whose position x and its integral y are a chain (0 twice, one eigenvector), held by a
    spring k to a mass m_s on a damper b: the stiff mode -b/m_s beside the slow s^2 + (k/b) s + k/m."""
    path = tmp_path / "stiff_chain.toml"
    path.write_text(STIFF_CHAIN)
    return path


def test_a_chain_beside_a_stiff_mode_counts_both_zeros(tmp_path):
    """m_s = 1e-30: the slow modes fall within the rank tolerance (3.3e18 1/s) and the values are refused, the
    count being the eigenvalues' (A has 0 twice: a chain), not the one eigenvector's (it said "1 zero eigenvalues")."""
    path = _stiff_chain(tmp_path)
    for command in (["analyse"], ["sensitivity", "--wrt", "m"]):
        done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *command, str(path)], capture_output=True, text=True)
        lines = done.stderr.splitlines()
        assert done.returncode == 2 and len(lines) == 1 and done.stdout == "", done.stderr
        assert "4 eigenvalues of the balanced A fall within" in lines[0], lines[0]
        assert "where A has 2 zero eigenvalues exactly (defective: a chain of integrators, 1 eigenvector)" in lines[0], lines[0]
    from ehspcs_sym.analysis.operating_point import as_system, linearise, parameter_values
    from ehspcs_sym.analysis.zero_modes import exact_nullity, exact_zero_multiplicity

    system = as_system(str(path), None)
    space, values = linearise(system, None, movable=True), parameter_values(system, None)
    assert (exact_nullity(space, values), exact_zero_multiplicity(space, values)) == (1, 2)


def test_a_chain_beside_a_resolved_stiff_mode_is_analysed(tmp_path):
    """m_s = 1e-9, k = b = 1e6, m = 1e-3: one singular value of the balanced A below its tolerance (1.1e3 1/s)
    beside the chain's, and only the chain's two eigenvalues within it: the modes are resolved (it was refused,
    the two zeros counted as one), -1e15 and -0.5 +- 31622.8j of s^2 + s + 1e9 as by hand."""
    settings = {"m_s": 1e-9, "k": 1e6, "b": 1e6, "m": 1e-3}
    _, result, _ = analyse(_stiff_chain(tmp_path), settings, options=AnalysisOptions(frequencies_Hz=(1.0,)))
    values = [m.eigenvalue for m in result.modes]
    assert values[:2] == [0, 0] and all(m.defective and m.multiplicity == 2 for m in result.modes[:2])
    slow = complex(-0.5, math.sqrt(1e9 - 0.25))
    assert sorted(values[2:4], key=lambda z: z.imag) == [pytest.approx(slow.conjugate(), rel=1e-9), pytest.approx(slow, rel=1e-9)]
    assert values[4] == pytest.approx(-1e15, rel=1e-9)
