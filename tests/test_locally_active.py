"""A negative incremental slope at a chosen ``--at`` (a softening spring past its peak, a friction on its falling
branch) is linearised, with a warning naming the element, not refused; the saddle's eigenvalues against an
independent oracle (the roots of the hand characteristic polynomial from the exact parameter doubles, mpmath)."""

from __future__ import annotations

import logging
from fractions import Fraction
from pathlib import Path

import mpmath
import pytest

from ehspcs_sym.analysis.analyse import analyse
from ehspcs_sym.errors import ModelError

SOFT = '''format = "ehspcs-bondgraph/1"
name = "softening"
bonds = ["SF -> j", "j -> m", "j -> d", "j -> k", "j -> d2"]
[parameters]
M = { value = 500, unit = "g" }
c = { value = 0.3, unit = "N*s/m" }
c2 = { value = 0.05, unit = "N*s^2/m^2" }
k1 = { value = 2, unit = "N/cm" }
k3 = { value = 4e4, unit = "N/m^3" }
[inputs]
F = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
j = { kind = "1" }
m = { kind = "I", value = "M", state = "p" }
d = { kind = "R", value = "c" }
d2 = { kind = "R", effort = "c2*f(d2)*sqrt(f(d2)**2 + 0.01)" }
k = { kind = "C", effort = "k1*x - k3*x**3", energy = "k1*x**2/2 - k3*x**4/4", state = "x" }
[outputs]
v = "f(m)"
pos = "x"
'''


def _soft_oracle(x: float) -> list[float]:
    """``M s^2 + (c + c2 sqrt(0.01)) s + (k1 - 3 k3 x^2)``: the roots at 60 digits, from the exact doubles."""
    with mpmath.workdps(60):
        exact = lambda v: mpmath.mpf(Fraction(v).numerator) / Fraction(v).denominator  # noqa: E731
        M, c, c2, k1, k3, x_ = exact(0.5), exact(0.3), exact(0.05), exact(200.0), exact(4e4), exact(x)
        damping, stiffness = c + c2 * mpmath.sqrt(exact(0.01)), k1 - 3 * k3 * x_**2
        root = mpmath.sqrt(damping**2 - 4 * M * stiffness)
        return sorted(float((-damping + s * root) / (2 * M)) for s in (1, -1))


@pytest.mark.parametrize("x", [0.09, 0.1])
def test_softening_spring_past_its_peak_is_a_saddle(tmp_path, caplog, x):
    path = tmp_path / "soft.toml"
    path.write_text(SOFT)
    with caplog.at_level(logging.WARNING):
        _, result, _ = analyse(path, at={"x": x})
    found = sorted(mode.eigenvalue.real for mode in result.modes)
    assert all(mode.eigenvalue.imag == 0 for mode in result.modes)
    for z, e in zip(found, _soft_oracle(x)):
        assert abs(z - e) <= 1e-13 * abs(e)
    assert found[0] < 0 < found[1]
    text = caplog.text
    assert "element 'k'" in text and "negative incremental stiffness" in text and "locally active" in text
    assert "negative energy" not in text


def test_negative_stiffness_at_rest_is_still_refused(tmp_path):
    path = tmp_path / "soft.toml"
    path.write_text(SOFT.replace('k1 = { value = 2, unit = "N/cm" }', 'k1 = { value = -2, unit = "N/cm" }'))
    with pytest.raises(ModelError, match="negative stiffness stores negative energy"):
        analyse(path)


def test_falling_friction_branch_is_linearised_with_a_warning(caplog):
    path = Path(__file__).parent / "data" / "stribeck_fric.toml"
    with caplog.at_level(logging.WARNING):
        _, result, _ = analyse(path, at={"p": 1.2, "x": 0.0})
    assert "element 'fr_friction'" in caplog.text and "negative incremental resistance" in caplog.text
    assert max(mode.eigenvalue.real for mode in result.modes) > 0  # (the falling branch: a growing velocity)


LOSSLESS = '''format = "ehspcs-bondgraph/1"
name = "lossless"
bonds = ["SF -> j", "j -> m", "j -> k"]
[parameters]
M = { value = 3, unit = "kg" }
k1 = { value = 7e5, unit = "N/m" }
[inputs]
F = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
j = { kind = "1" }
m = { kind = "I", value = "M", state = "p" }
k = { kind = "C", value = "1/k1", state = "x" }
[outputs]
pos = "x"
'''


@pytest.mark.parametrize("x, grows", [(0.1, True), (0.01, False)])
def test_an_unstable_linearisation_says_its_dc_gain_and_response_are_formal(tmp_path, x, grows):
    """Past the spring's peak the saddle's mode 1 grows (44.4174 1/s by the oracle above): the printed DC gain and
    Bode table are values of G(s) the response never settles to, and the CLI says so in one warning; before the
    peak (both eigenvalues in the left half plane) and for a lossless oscillator (on the axis) it does not."""
    import subprocess
    import sys

    path = tmp_path / "soft.toml"
    path.write_text(SOFT)
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "analyse", str(path), "--at", f"x={x}"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert ("the linearisation is unstable (mode 1: eigenvalue 44.4174 1/s grows)" in run.stderr) == grows
    assert ("DC gain and frequency response are formal" in run.stderr) == grows
    if grows:
        return
    (tmp_path / "lossless.toml").write_text(LOSSLESS)
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "analyse", str(tmp_path / "lossless.toml"), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "unstable" not in run.stderr, run.stderr
