"""Laws linearised at a kink or a step, and orifice laws whose slope is 0/0 beside one (a tester's report).

1. A law at its step or kink had a silent one-sided slope: ``F_c*sign(v) + 3 v`` at rest gave the eigenvalue -3
   and the DC gain 1/3, a frictionless mass (sign' = 0 on both sides); the deadband orifice ``K sqrt(p_cr)
   max(e - p_cr, 0)/p_cr`` at ``--at V=2.5e-7`` (``e = p_cr``, 4e-12 of it off in doubles) gave A = -101.195,
   the closed side.  Now refused in one line naming the element, the point and both sides.
2. ``sqrt(max(e - p_cr, 0))`` (deadband), ``sqrt(max(e, 0))`` (one-way) and ``sign(e) sqrt(max(|e| - p_cr, 0))``
   were refused by every command: their slope at rest was ``0 * inf`` (the chain rule through the constant
   branch).  Now each branch is differentiated on its own: 0 where the orifice is closed.

Oracles: the one-sided slopes by mpmath (``mpmath.diff`` with a direction, 50 digits), the 1x1 A matrix by hand,
``A = -(g1 + g2) / C`` with ``C = V0/beta`` and ``g`` the orifices' conductances at ``e = V/C``.
"""

from __future__ import annotations

import json
from pathlib import Path

import mpmath
import pytest

from ehspcs_sym.cli import main

MODELS = Path(__file__).parent / "data" / "models"
CRACK = MODELS / "orifice_deadband_crack.toml"
LINEAR_DEADBAND = 'flow = "Cd*A2*sqrt(2/rho)*sqrt(pcr)*max(e(o2) - pcr, 0)/pcr"'
LAWS = {
    "deadband": "Cd*A2*sqrt(2/rho)*sqrt(max(e(o2) - pcr, 0))",
    "one_way": "Cd*A2*sqrt(2/rho)*sqrt(max(e(o2), 0))",
    "symmetric_deadband": "Cd*A2*sqrt(2/rho)*sign(e(o2))*sqrt(max(abs(e(o2)) - pcr, 0))",
}
V0, BETA, CD, A1, A2, RHO, PCR = 2e-3, 1.6e9, 0.62, 3e-6, 1.5e-6, 860.0, 2e5
C = V0 / BETA

mpmath.mp.dps = 50
K1, K2 = CD * A1 * mpmath.sqrt(2 / mpmath.mpf(RHO)), CD * A2 * mpmath.sqrt(2 / mpmath.mpf(RHO))


def o1(e):
    return K1 * e / (e**2 + PCR**2) ** mpmath.mpf(0.25)


O2 = {
    "linear_deadband": lambda e: K2 * mpmath.sqrt(PCR) * max(e - PCR, 0) / PCR,
    "deadband": lambda e: K2 * mpmath.sqrt(max(e - PCR, 0)),
    "one_way": lambda e: K2 * mpmath.sqrt(max(e, 0)),
    "symmetric_deadband": lambda e: K2 * mpmath.sign(e) * mpmath.sqrt(max(abs(e) - PCR, 0)),
}


def a_entry(law: str, volume: float, direction: int = 0) -> float:
    """A[V, V] = -(g1 + g2)/C at V (one-sided with ``direction``), by mpmath."""
    e = mpmath.mpf(volume) / mpmath.mpf(C)
    slope = mpmath.diff(o1, e) + mpmath.diff(O2[law], e, direction=direction)
    return float(-slope / C)


def model(tmp_path: Path, law: str | None = None) -> Path:
    text = CRACK.read_text()
    if law is not None:
        assert LINEAR_DEADBAND in text
        text = text.replace(LINEAR_DEADBAND, f'flow = "{LAWS[law]}"')
    path = tmp_path / f"{law or 'linear_deadband'}.toml"
    path.write_text(text)
    return path


def inspected(capsys, path: Path, *at: str) -> float:
    assert main(["inspect", str(path), "--json", *(["--at", *at] if at else [])]) == 0
    return json.loads(capsys.readouterr().out)["A"][0][0]


# -- 1. a step or a kink at the operating point is refused -------------------------------------------------------
@pytest.fixture
def coulomb(tmp_path):
    text = (MODELS / "friction_mass.toml").read_text()
    law = 'effort = "F_c*tanh(f(fr)/v_s)"'
    assert law in text
    path = tmp_path / "sgn.toml"
    path.write_text(text.replace(law, 'effort = "F_c*sign(f(fr)) + 3*f(fr)"'))
    return path


@pytest.mark.parametrize("command", [["analyse", "--at", "p=0", "--freq", "1"], ["analyse"], ["inspect"],
                                     ["sensitivity", "--wrt", "F_c"]])
def test_a_coulomb_step_at_rest_is_refused_not_a_frictionless_mass(capsys, coulomb, command):
    """The old code printed eigenvalue -3, DC gain F -> v 0.333333 and d/dF_c = 0 with exit 0."""
    assert main([command[0], str(coulomb), *command[1:]]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert ("the law of 'fr' has no derivative at the operating point (f(fr) = 0): it steps there, from e = -100 "
            "below to 100 above") in err


def test_beside_the_coulomb_step_the_slope_is_the_viscous_term(capsys, coulomb):
    """At v = p/m = 0.5 the law's slope is 3 (by hand), A[p, p] = -3/m = -3."""
    assert inspected(capsys, coulomb, "p=0.5") == pytest.approx(-3.0, rel=1e-12)


def test_the_deadband_crack_typed_in_decimal_is_refused_with_both_slopes(capsys, tmp_path):
    """At V = 2.5e-7 (e = p_cr to 4e-12) the old code gave A = -101.195 (the closed side) with no warning."""
    path = model(tmp_path)
    assert main(["inspect", str(path), "--at", "V=2.5e-7"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    head = "the law of 'o2' has no derivative at the operating point (e(o2) = 200000, where e(o2) - pcr = 0): "
    assert head + "its slope df/de(o2) is 0 below and " in err
    above = float(err.split(" below and ")[1].split(" above")[0])
    open_slope = mpmath.diff(O2["linear_deadband"], mpmath.mpf(PCR), direction=1)
    assert mpmath.diff(O2["linear_deadband"], mpmath.mpf(PCR), direction=-1) == 0
    assert above == pytest.approx(float(open_slope), rel=1e-5)  # 1.00284e-10 (printed to 6 digits)
    assert main(["analyse", str(path), "--at", "V=2.5e-7"]) == 2
    assert head in capsys.readouterr().err


@pytest.mark.parametrize("factor, direction", [(1 + 1e-6, 1), (1 - 1e-6, -1)])
def test_beside_the_crack_the_side_the_point_is_on(capsys, tmp_path, factor, direction):
    """1e-6 beside the crack: -181.42 open (above), -101.195 closed (below)."""
    volume = 2.5e-7 * factor
    expected = a_entry("linear_deadband", volume)
    assert inspected(capsys, model(tmp_path), f"V={volume!r}") == pytest.approx(expected, rel=1e-9)
    crack = mpmath.mpf(PCR)  # the one-sided A at e = p_cr exactly: -181.422 above, -101.195 below
    side = float(-(mpmath.diff(o1, crack) + mpmath.diff(O2["linear_deadband"], crack, direction=direction)) / C)
    assert expected == pytest.approx(side, rel=1e-5)
    assert side == pytest.approx(-181.422 if direction > 0 else -101.195, rel=1e-5)


def test_a_smooth_law_with_a_kinked_function_is_not_refused(capsys):
    """``c f |f|`` at rest: slope 2 c |f| = 0 on both sides (the abs is no kink of the law)."""
    assert inspected(capsys, MODELS / "abs_damper.toml") == 0.0


# -- 2. deadband and one-way sqrt orifices load ------------------------------------------------------------------
@pytest.mark.parametrize("law", sorted(LAWS))
def test_sqrt_orifices_with_a_closed_branch_load_and_linearise_open(capsys, tmp_path, law):
    """The old code refused check, inspect and analyse: 'the slope of its law is not a number at the operating
    point (e(o2) = 0)'.  At V = 1e-4 (e = 8e7 Pa, open) A is the hand value."""
    path = model(tmp_path, law)
    assert main(["check", str(path)]) == 0
    capsys.readouterr()
    assert inspected(capsys, path, "V=1e-4") == pytest.approx(a_entry(law, 1e-4), rel=1e-9)
    assert main(["analyse", str(path), "--at", "V=1e-4"]) == 0


@pytest.mark.parametrize("law", ["deadband", "symmetric_deadband"])
def test_a_closed_deadband_at_rest_has_slope_zero(capsys, tmp_path, law):
    """At rest the deadband orifice is closed (slope 0 on both sides): A = -g1(0)/C = -160.455, o1's alone."""
    path = model(tmp_path, law)
    assert inspected(capsys, path) == pytest.approx(a_entry(law, 0.0), rel=1e-9)
    assert a_entry(law, 0.0) == pytest.approx(-160.455, rel=1e-5)
    assert main(["inspect", str(path)]) == 0
    assert "nonlinear o2: conductance d flow/d effort = 0 at e(o2) = 0" in capsys.readouterr().out


def test_the_one_way_orifice_is_refused_only_at_its_crack(capsys, tmp_path):
    """sqrt(max(e, 0)) at rest: 0 below, infinite above: no derivative, so a linearisation there is refused."""
    path = model(tmp_path, "one_way")
    assert main(["inspect", str(path)]) == 2
    assert "the law of 'o2' has no derivative there" in capsys.readouterr().err
    assert inspected(capsys, path, "V=1e-9") == pytest.approx(a_entry("one_way", 1e-9), rel=1e-9)


# -- 3. check reports a dimension error before judging the law's values -----------------------------------------
def test_check_reports_the_dimension_error_of_a_law_it_would_refuse(capsys, tmp_path):
    """``K (sqrt(|e|) + p_cr)`` adds Pa^1/2 and Pa: check died with exit 2 on its slope at rest (the law falls for
    e < 0, -2.24243e+12 at e = -1e-40) and never reported the dimensions."""
    text = CRACK.read_text().replace(LINEAR_DEADBAND, 'flow = "Cd*A2*sqrt(2/rho)*(sqrt(abs(e(o2))) + pcr)"')
    path = tmp_path / "sum.toml"
    path.write_text(text)
    assert main(["check", str(path)]) == 3
    out = capsys.readouterr().out
    assert "element 'o2': terms pcr [kg*m^-1*s^-2] and sqrt(Abs(e(o2))) [kg^1/2*m^-1/2*s^-1] differ" in out
    assert main(["inspect", str(path)]) == 2  # the law itself is still refused where it is compiled
    assert "a resistor must not generate power (passivity)" in capsys.readouterr().err


def test_check_still_refuses_a_law_of_a_dimensionally_clean_model(capsys, tmp_path):
    text = CRACK.read_text().replace(LINEAR_DEADBAND, 'flow = "-Cd*A2*sqrt(2/rho)*e(o2)/sqrt(pcr)"')
    path = tmp_path / "active.toml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    assert "element 'o2'" in capsys.readouterr().err


NAMED = '''format = "ehspcs-bondgraph/1"
name = "named_kink"
bonds = ["Sq -> n1", "n1 -> C1", "n1 -> rv", "n1 -> jo", "jo -> orif", "jo -> n2", "n2 -> stop"]
[parameters]
C1 = 1e-12
C2 = 2e-12
Gl = 1e-12
Kr = 1e-9
ps = 1e7
K = 1e-7
ks = 1e12
d = 1e-6
[inputs]
Q = { unit = "m^3/s" }
[elements]
Sq = { kind = "Sf", input = "Q" }
n1 = { kind = "0" }
C1 = { kind = "C", value = "C1", state = "V1" }
rv = { kind = "R", flow = "Gl*e(rv) + Kr*max(e(rv) - ps, 0)" }
jo = { kind = "1" }
orif = { kind = "R", flow = "K*sign(e(orif))*sqrt(abs(e(orif)))" }
n2 = { kind = "0" }
stop = { kind = "C", effort = "V3/C2 + ks*max(V3 - d, 0)", energy = "V3**2/(2*C2) + ks*max(V3 - d, 0)**2/2", state = "V3" }
[outputs]
p1 = "e(C1)"
'''


def test_only_the_law_at_its_kink_is_named(tmp_path):
    """A tester's open-loop run named "the law of 'rv', 'orif', 'stop'" for the orifice's root law at rest: the
    relief valve (kink at 10 MPa) and the stop (kink at 1e-6 m^3) are smooth there and are no longer named."""
    import subprocess
    import sys

    path = tmp_path / "named.toml"
    path.write_text(NAMED)
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(path), "--input", "Q=step(0.01,1e-6)",
                          "--t-end", "0.05"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    assert "the law of 'orif' has no derivative there" in run.stderr, run.stderr
    assert "'rv'" not in run.stderr and "'stop'" not in run.stderr
