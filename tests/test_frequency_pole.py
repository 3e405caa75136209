"""The frequency response on a pole of the imaginary axis: infinite (text, JSON null with its reason, a plot that
skips the point), not numpy's LinAlgError nor a noise number; near the pole the large finite value; a pole the
pair does not see leaves the response finite there."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ehspcs_sym.analysis.analyse import analyse
from ehspcs_sym.analysis.linear import AT_POLE, AnalysisOptions
from ehspcs_sym.cli import main

LC = """
format = "ehspcs-bondgraph/1"
name = "lc"
bonds = ["E -> j", "j -> L1", "j -> C1"]
[parameters]
L = 1.0
C = 1.0
[inputs]
E = { unit = "V" }
[elements]
E = { kind = "Se", input = "E" }
j = { kind = "1" }
L1 = { kind = "I", value = "L", state = "flux" }
C1 = { kind = "C", value = "C", state = "q" }
[outputs]
vc = "e(C1)"
i = "f(j)"
"""

UNSEEN = """
format = "ehspcs-bondgraph/1"
name = "unseen"
bonds = ["E -> j", "j -> R1", "j -> C1", "k -> L2", "k -> C2"]
[parameters]
R = 2.0
C = 0.5
[inputs]
E = { unit = "V" }
[elements]
E = { kind = "Se", input = "E" }
j = { kind = "1" }
R1 = { kind = "R", value = "R" }
C1 = { kind = "C", value = "C", state = "q" }
k = { kind = "1" }
L2 = { kind = "I", value = "1", state = "flux" }
C2 = { kind = "C", value = "1", state = "q2" }
[outputs]
vc = "e(C1)"
"""

POLE_HZ = "0.15915494309189535"  # 1 / (2 pi): what analyse prints as natural_frequency_Hz


@pytest.fixture
def lc(tmp_path):
    path = tmp_path / "lc.toml"
    path.write_text(LC)
    return path


@pytest.mark.parametrize("output", ["vc", "i"])
def test_the_text_says_infinite_on_the_pole(lc, capsys, output):
    assert main(["analyse", str(lc), "--freq", POLE_HZ, "--output", output]) == 0
    out, err = capsys.readouterr()
    assert f"| 0.1592 | {AT_POLE} | - |" in out and err == "", err


def test_the_json_is_null_with_its_reason(lc, capsys):
    assert main(["analyse", str(lc), "--freq", f"0.1,{POLE_HZ}", "--json"]) == 0
    out, err = capsys.readouterr()
    response = json.loads(out)["frequency_response"]
    assert response["magnitude"][1] is None and response["phase_deg"][1] is None
    assert response["magnitude"][0] == pytest.approx(1 / (1 - (2 * math.pi * 0.1) ** 2), rel=1e-12)
    assert err.splitlines() == [f"ehspcs-gen: warning: frequency_response: magnitude and phase_deg are null at 1 of the "
                                f"frequencies (0.159155 Hz): {AT_POLE}"]


@pytest.mark.parametrize("grid, row", [(["--fmin", "0.01", "--fmax", POLE_HZ, "--points", "50"], f"{AT_POLE} | -"),
                                       (["--points", "51"], None)])
def test_a_grid_through_the_pole_plots_and_lists_it(lc, tmp_path, capsys, grid, row):
    """A grid ending on the pole: the table shows the pole's row (though it lists only every few points) and the
    plot is written, the point left out.  The default grid with an odd count has its middle point one ulp above
    the pole (0.15915494309189537 Hz, w = 1 + 2**-52): there the exact 1 / (1 - w^2) = -2.252e15 is its value
    (no pole row; test_near_the_pole_the_value_is_the_closed_form checks the value)."""
    plot = tmp_path / "lc.png"
    assert main(["analyse", str(lc), *grid, "--plot", str(plot)]) == 0
    out, err = capsys.readouterr()
    assert (f"| 0.1592 | {row} |" in out if row else AT_POLE not in out) and err == "", err
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_near_the_pole_the_value_is_the_closed_form(lc):
    """vc/E = 1 / (1 - w^2 L C) at relative distances from 4 ulp to 1e-3 of the pole (accurate to about
    eps / distance); infinite where the double w is the pole (w = 1 exactly), and one ulp above it the exact
    1 / (1 - w^2) of the double w = 1 + 2**-52, -2.25e15 (it was called 'a pole at this frequency')."""
    from fractions import Fraction

    f0 = 1 / (2 * math.pi)
    offsets = [4 * 2.2e-16, 1e-14, 1e-12, 1e-9, 1e-6, 1e-3]
    frequencies = [f0 * (1 + s * d) for d in offsets for s in (1, -1)]
    above = float(np.nextafter(f0, 1.0))
    _, result, _ = analyse(lc, options=AnalysisOptions(frequencies_Hz=(*frequencies, f0, above)))
    response = result.frequency_response
    assert 2 * math.pi * f0 == 1.0 and 2 * math.pi * above == 1.0 + 2.0**-52
    assert response.at_pole.tolist() == [False] * len(frequencies) + [True, False]
    for f, value in zip(frequencies, response.response):
        w = 2 * math.pi * f
        exact = 1 / (1 - w * w)
        assert value.imag == 0 and value.real == pytest.approx(exact, rel=20 * 2.2e-16 / abs(1 - w * w)), f
    w = Fraction(2 * math.pi * above)
    assert response.response[-1] == float(1 / (1 - w * w))  # (exact, rounded once)


def test_a_pole_the_pair_does_not_see_leaves_the_response_finite(tmp_path):
    """An LC loop no input drives, resonant at 1 rad/s, beside the RC the pair is (R C = 1): at 1 rad/s the
    response is the RC's 1 / (1 + j), though j w I - A is singular there."""
    path = tmp_path / "unseen.toml"
    path.write_text(UNSEEN)
    _, result, _ = analyse(path, options=AnalysisOptions(frequencies_Hz=(float(POLE_HZ), 0.05)))
    response = result.frequency_response
    assert not response.at_pole.any()
    w = 2 * math.pi * np.array([float(POLE_HZ), 0.05])
    assert np.abs(response.response - 1 / (1 + 1j * w)).max() < 1e-12


UNDAMPED_DRIVE = """
format = "ehspcs-bondgraph/1"
name = "ms"
bonds = ["F -> v1", "v1 -> mass", "v1 -> spring"]
[parameters]
m = 1.0
k = 4.0
[inputs]
U = { unit = "N" }
[elements]
F = { kind = "Se", input = "U" }
v1 = { kind = "1" }
mass = { kind = "I", value = "m", state = "p" }
spring = { kind = "C", value = "1/k", state = "x" }
[outputs]
x = "x"
v = "f(mass)"
"""


def test_the_closed_loop_design_on_an_undamped_mode_is_one_line(tmp_path, capsys):
    """The controller's fit samples the velocity response from 2 rad/s: an undamped mass on a spring at exactly
    2 rad/s (k/m = 4) made its stacked solve raise numpy's LinAlgError; now the design's one-line refusal."""
    path = tmp_path / "ms.toml"
    path.write_text(UNDAMPED_DRIVE)
    assert main(["simulate", str(path), "--t-end", "0.1"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == (f"ehspcs-gen: error: {path}: the closed-loop position controller cannot be designed for "
                                 "this model with these values: the velocity v's response to the input U [N] has a pole "
                                 "on the imaginary axis at 2 rad/s (an undamped mode), where the controller's design "
                                 "samples it: add damping; nothing was simulated. The open loop needs no controller: "
                                 "simulate MODEL --input 'U=step(0, 1)' (U stepped to 1 N at t = 0)\n")


def test_a_defective_pole_on_the_axis_is_infinite():
    """A Jordan block at +-j (two equal undamped modes in a chain): no eigenvector basis there, a pole of order
    2, infinite; beside it, at 0.1 Hz, the finite value of the same transfer function (1 / (1 + s^2)^2 at s = j w)."""
    from ehspcs_sym.analysis.linear import BalancedSystem, double_range, frequency_response

    rotation = np.array([[0.0, -1.0], [1.0, 0.0]])
    A = np.block([[rotation, np.eye(2)], [np.zeros((2, 2)), rotation]])
    B, C = np.array([[0.0], [0.0], [0.0], [1.0]]), np.array([[1.0, 0.0, 0.0, 0.0]])
    with double_range("the test"):
        response = frequency_response(BalancedSystem(A, B, C, np.zeros((1, 1)), np.ones(4)), 0, 0,
                                      np.array([1 / (2 * math.pi), 0.1]))
    assert np.isinf(response[0])
    s = 2j * math.pi * 0.1
    expected = (C @ np.linalg.solve(s * np.eye(4) - A, B))[0, 0]
    assert response[1] == pytest.approx(expected, rel=1e-12)
