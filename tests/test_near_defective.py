"""Nearly repeated (nearly defective) eigenvalues: recomputed at 60 and 90 digits, each mode its own, against an
independent oracle: the roots of ``m s^2 + c s + k`` from the exact parameter doubles (fractions), by mpmath at
80 digits.  A damper one rounding from critical makes the pair real or complex at the sixteenth digit of ``c``,
and double precision gives it to only ``sqrt(eps)`` of itself (8 digits)."""

from __future__ import annotations

import json
import subprocess
import sys
from fractions import Fraction

import mpmath
import pytest

from ehspcs_sym.analysis.analyse import analyse

MSD = '''format = "ehspcs-bondgraph/1"
name = "msd"
bonds = ["SF -> j", "j -> M", "j -> c", "j -> K"]
[parameters]
m = 1.0
c = 2.0
k = 1.0
[inputs]
F = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
j = { kind = "1" }
M = { kind = "I", value = "m", state = "p" }
c = { kind = "R", value = "c" }
K = { kind = "C", value = "1/k", state = "x" }
[outputs]
x = "x"
v = "f(j)"
'''

TWIN = MSD.replace('"j -> K"]', '"j -> K", "SG -> j2", "j2 -> M2", "j2 -> c2", "j2 -> K2"]').replace(
    'F = { unit = "N" }', 'F = { unit = "N" }\nG = { unit = "N" }').replace(
    'K = { kind = "C", value = "1/k", state = "x" }',
    'K = { kind = "C", value = "1/k", state = "x" }\nSG = { kind = "Se", input = "G" }\nj2 = { kind = "1" }\n'
    'M2 = { kind = "I", value = "m", state = "p2" }\nc2 = { kind = "R", value = "c" }\n'
    'K2 = { kind = "C", value = "1/k", state = "x2" }').replace('v = "f(j)"', 'x2 = "x2"')


def _oracle(m: float, c: float, k: float) -> list[complex]:
    """The two roots of ``m s^2 + c s + k`` for the exact doubles, at 80 digits, sorted by (Re, Im)."""
    with mpmath.workdps(80):
        m_, c_, k_ = (mpmath.mpf(Fraction(v).numerator) / Fraction(v).denominator for v in (m, c, k))
        root = mpmath.sqrt(mpmath.mpc(c_ * c_ - 4 * m_ * k_))
        return sorted((complex((-c_ + s * root) / (2 * m_)) for s in (1, -1)), key=lambda z: (z.real, z.imag))


def _model(tmp_path, text=MSD):
    path = tmp_path / "model.toml"
    path.write_text(text)
    return path


def _close(found: list[complex], exact: list[complex], relative: float = 4e-16):
    assert len(found) == len(exact)
    for z, e in zip(sorted(found, key=lambda z: (z.real, z.imag)), exact):
        assert abs(z.real - e.real) <= relative * abs(e.real)
        assert abs(z.imag - e.imag) <= relative * abs(e.imag), (z, e)


@pytest.mark.parametrize("m, k, c", [
    (3e-7, 3e6, 1.8973665961010275),  # under-damped by 1e-16: -3162277.66017 +- 0.0146j (doubles: two real ones)
    (1e-6, 1e6, 2.0),                 # over-damped by 1e-16: doubles' A exactly defective, the parameters' not
])
def test_near_defective_pair_is_recomputed_each_mode_its_own(tmp_path, m, k, c):
    exact = _oracle(m, c, k)
    assert exact[0] != exact[1]
    _, result, _ = analyse(_model(tmp_path), {"m": m, "k": k, "c": c})
    found = [mode.eigenvalue for mode in result.modes]
    _close(found, exact)
    assert not any(mode.digits_at_risk for mode in result.modes)
    assert all(mode.multiplicity == 1 and not mode.defective for mode in result.modes)
    if exact[0].imag:
        assert found[0].imag < 0 < found[1].imag  # (the analyses' order: the negative imaginary part first)


def test_near_defective_twins_are_recomputed(tmp_path):
    m, c, k = 1.0, 6.324555320336759 / 2, 5.0 / 2  # c^2 = 4 m k to the last digit, two copies of the pair
    _, result, _ = analyse(_model(tmp_path, TWIN), {"m": m, "k": k, "c": c})
    exact = _oracle(m, c, k)
    _close([mode.eigenvalue for mode in result.modes], sorted(exact * 2, key=lambda z: (z.real, z.imag)))


def test_exactly_defective_eigenvalue_is_exact_with_no_warning(tmp_path):
    _, result, _ = analyse(_model(tmp_path))
    assert [mode.eigenvalue for mode in result.modes] == [-1, -1]
    assert all(mode.defective and mode.multiplicity == 2 and not mode.digits_at_risk for mode in result.modes)
    assert result.precision_note is None
    reasons = " ".join(result.null_reasons())
    assert "chain of integrators" not in reasons and "Jordan block" in reasons
    done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "analyse", str(_model(tmp_path)), "--json"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "resolved in double precision only" not in done.stderr and "inf" not in done.stderr
    assert all(b is not None for b in json.loads(done.stdout).get("eigenvalue_error_bounds") or [])


def test_near_defective_derivatives_pair_across_precisions(tmp_path):
    m, k, c = 3e-7, 3e6, 1.8973665961010275
    done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "sensitivity", str(_model(tmp_path)), "--set", f"m={m!r}",
                           "--set", f"k={k!r}", "--set", f"c={c!r}", "--wrt", "c,k", "--json"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    modes = json.loads(done.stdout)["modes"]
    with mpmath.workdps(80):  # d lambda / d c = (-1 -+ c / sqrt(c^2 - 4 m k)) / (2 m), each root its own sign
        m_, c_, k_ = (mpmath.mpf(Fraction(v).numerator) / Fraction(v).denominator for v in (m, c, k))
        root = mpmath.sqrt(mpmath.mpc(c_ * c_ - 4 * m_ * k_))
        pairs = [(complex((-c_ + s * root) / (2 * m_)), complex((-1 + s * c_ / root) / (2 * m_))) for s in (1, -1)]
    for mode in modes:
        z = complex(mode["eigenvalue_re"], mode["eigenvalue_im"])
        _, d_exact = min(pairs, key=lambda pair: abs(pair[0] - z))
        d = complex(mode["d_re"]["c"], mode["d_im"]["c"])
        assert abs(d - d_exact) <= 1e-12 * abs(d_exact)
        assert "nearly defective" in mode["note"]
