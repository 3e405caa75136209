"""Exact decisions of the linear analyses where a tester found rounding printed as values.

Oracles, each independent of the code under test:

* the crank (an MTF ``r0*cos(th)``, linearised at ``th = 0.7``): its Jacobian by hand, every entry from
  the state equations ``inspect`` prints, evaluated by mpmath at 60 digits with the point and the
  parameter values taken as the exact rationals of their doubles; its DC gains ``D - C A^-1 B`` there
  and their derivatives by central differences at 60 digits;
* the chain of integrators beside a damped mass: ``G = 1/(M2 s + b2)`` by hand (DC gain ``1/b2``,
  derivative ``-1/b2**2``), and ``F -> v2`` identically 0 (the two masses are not coupled);
* ``inspect --sparse``: the structural non-zeros by hand (``d/dth`` of ``-qb r0 cos(th)/Cb``).
"""

from __future__ import annotations

import json
from pathlib import Path

import mpmath
import pytest

from ehspcs_sym.analysis.analyse import analyse
from ehspcs_sym.analysis.linear import AnalysisOptions
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.sensitivity import sensitivities, sensitivity_text
from ehspcs_sym.cli import main

CRANK = """format = "ehspcs-bondgraph/1"
name = "crank"
doc = "DC motor driving a crank (MTF r0*cos(th)) through a compliant belt into a mass with damper and load"
state_order = ["lam", "h", "th", "qb", "pM"]
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> Bm", "jm -> T", "T -> j0",
         "j0 -> Cb", "j0 -> jx", "jx -> M", "jx -> c", "jx -> SF"]
[parameters]
R_a = { value = 0.5, unit = "ohm" }
L_a = { value = 2.0, unit = "mH" }
K_t = { value = 0.3, unit = "N*m/A" }
J = { value = 50.0, unit = "kg*cm^2" }
B_m = { value = 1e-3, unit = "N*m*s/rad" }
r0 = { value = 40.0, unit = "mm" }
Cb = { value = 2.0, unit = "mm/kN" }
M = { value = 20.0, unit = "kg" }
c = { value = 300.0, unit = "N*s/m" }
[inputs]
U = { unit = "V" }
F = { unit = "N" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R_a" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_t" }
jm = { kind = "1" }
Jm = { kind = "I", value = "J", state = "h" }
Bm = { kind = "R", value = "B_m" }
T = { kind = "MTF", value = "r0*cos(th)" }
j0 = { kind = "0" }
Cb = { kind = "C", value = "Cb", state = "qb" }
jx = { kind = "1" }
M = { kind = "I", value = "M", state = "pM" }
c = { kind = "R", value = "c" }
SF = { kind = "Se", input = "F" }
[integrators]
th = "f(jm)"
[outputs]
v = "f(jx)"
th = "th"
Fb = "e(j0)"
i = "f(je)"
P_crank = "e(j0)*f(jm)*r0*cos(th)"
"""

POINT = {"th": 0.7, "h": 0.5, "qb": 1e-4, "lam": 0.01, "pM": 2.0, "U": 50.0, "F": 10.0}


@pytest.fixture(scope="module")
def crank(tmp_path_factory):
    path = tmp_path_factory.mktemp("crank") / "crank.toml"
    path.write_text(CRANK)
    return path


def _hand_gains(values: dict, point: dict, digits: int = 60) -> dict[tuple[str, str], mpmath.mpf]:
    """The crank's DC gains from its Jacobian by hand (states lam, h, th, qb, pM; inputs U, F), at ``digits``."""
    with mpmath.workdps(digits):
        v = {k: mpmath.mpf(x) for k, x in {**values, **point}.items()}  # (a double: exactly)
        R_a, L_a, K_t, J, B_m, r0, Cb, M, c = (v[n] for n in ("R_a", "L_a", "K_t", "J", "B_m", "r0", "Cb", "M", "c"))
        th, h, qb = v["th"], v["h"], v["qb"]
        s, co = mpmath.sin(th), mpmath.cos(th)
        A = mpmath.matrix([[-R_a / L_a, -K_t / J, 0, 0, 0],
                           [K_t / L_a, -B_m / J, qb * r0 * s / Cb, -r0 * co / Cb, 0],
                           [0, 1 / J, 0, 0, 0],
                           [0, r0 * co / J, -h * r0 * s / J, 0, -1 / M],
                           [0, 0, 0, 1 / Cb, -c / M]])
        B = mpmath.matrix([[1, 0], [0, 0], [0, 0], [0, 0], [0, -1]])
        C = mpmath.matrix([[0, 0, 0, 0, 1 / M], [0, 0, 1, 0, 0], [0, 0, 0, 1 / Cb, 0], [1 / L_a, 0, 0, 0, 0],
                           [0, qb * r0 * co / (Cb * J), -h * qb * r0 * s / (Cb * J), h * r0 * co / (Cb * J), 0]])
        solved = {j: C * mpmath.lu_solve(A, B[:, j]) for j in range(2)}
        return {(u, y): -solved[j][k] for j, u in enumerate("UF") for k, y in enumerate(("v", "th", "Fb", "i", "P_crank"))}


def _hand_derivative(values: dict, point: dict, name: str, pair) -> mpmath.mpf:
    with mpmath.workdps(60):
        step = mpmath.mpf(10) ** -20 * values[name]
        up = _hand_gains({**values, name: mpmath.mpf(values[name]) + step}, point)[pair]
        down = _hand_gains({**values, name: mpmath.mpf(values[name]) - step}, point)[pair]
        return (up - down) / (2 * step)


def test_the_oracle_says_the_crank_power_gain_is_zero(crank):
    values = linearise_at(crank, at=POINT).parameters
    gains = _hand_gains(values, POINT)
    assert abs(gains[("F", "P_crank")]) < mpmath.mpf(10) ** -40  # 1e-62 at 60 digits, 1e-103 at 100
    assert float(gains[("U", "P_crank")]) == 60.0  # 60 - 3.5e-15 with the doubles' values: rounded, 60


def test_a_dc_gain_that_is_zero_at_an_irrational_point_is_exactly_zero(crank):
    """W1: the operating point as 15-digit floats (cos(0.7) evaluated) gave -1.62344e-17 for F -> P_crank."""
    _, result, _ = analyse(crank, at=POINT, options=AnalysisOptions(input="F", output="P_crank"))
    assert result.dc_gain == 0.0


def test_the_sensitivities_at_an_irrational_point_are_decided(crank):
    """W1: normalised -1.091 / -0.677 of a gain that is 0; U -> P_crank (60) had dG/dr0 = 1.8e-13 for 0."""
    point = linearise_at(crank, at=POINT)
    values = point.parameters
    result = {(g.input, g.output): g for g in sensitivities(crank, ["r0", "Cb"], ("dc_gain",), at=POINT).dc_gain}
    zero = result[("F", "P_crank")]
    assert zero.dc_gain == 0.0 and zero.normalised == {"r0": None, "Cb": None}
    sixty = result[("U", "P_crank")]
    assert sixty.dc_gain == float(_hand_gains(values, POINT)[("U", "P_crank")])
    for name in ("r0", "Cb"):
        assert abs(_hand_derivative(values, POINT, name, ("U", "P_crank"))) < 1e-25 * 60 / values[name]
        assert sixty.derivatives[name] == 0.0
    oracle = _hand_gains(values, POINT)
    for pair in (("U", "v"), ("F", "Fb"), ("F", "th")):
        assert result[pair].dc_gain == pytest.approx(float(oracle[pair]), rel=1e-13)
        expected = float(_hand_derivative(values, POINT, "Cb", pair))
        assert result[pair].derivatives["Cb"] == pytest.approx(expected, rel=1e-10)
    text = sensitivity_text(sensitivities(crank, ["r0", "Cb"], ("dc_gain",), at=POINT))
    assert "| F -> P_crank | 0 (exactly) | - | - |" in text


def test_at_th_0_the_cosine_is_exact_and_the_gain_is_the_limit(crank):
    """At th = 0 the th mode decouples (A singular): the gain is lim G(s), 0.974281 (mpmath at s = 1e-30)."""
    at = {**POINT, "th": 0.0}
    _, result, _ = analyse(crank, at=at, options=AnalysisOptions(input="F", output="P_crank"))
    values = linearise_at(crank, at=at).parameters
    with mpmath.workdps(60):
        v = {k: mpmath.mpf(float(x)) for k, x in {**values, **at}.items()}
        J, r0, Cb, M, c, h, qb = (v[n] for n in ("J", "r0", "Cb", "M", "c", "h", "qb"))
        # th = 0: sin = 0, the crank is r0; the mass-belt-motor loop with the th column 0 (hand Jacobian as above)
        A = mpmath.matrix([[-v["R_a"] / v["L_a"], -v["K_t"] / J, 0, 0, 0], [v["K_t"] / v["L_a"], -v["B_m"] / J, 0, -r0 / Cb, 0],
                           [0, 1 / J, 0, 0, 0], [0, r0 / J, 0, 0, -1 / M], [0, 0, 0, 1 / Cb, -c / M]])
        b = mpmath.matrix([0, 0, 0, 0, -1])
        row = mpmath.matrix([[0, qb * r0 / (Cb * J), 0, h * r0 / (Cb * J), 0]])
        s = mpmath.mpf(10) ** -30
        limit = (row * mpmath.lu_solve(s * mpmath.eye(5) - A, b))[0, 0]
    assert result.dc_gain == pytest.approx(float(limit), rel=1e-12)
    assert result.dc_gain == pytest.approx(0.974281, rel=1e-6)


def test_the_printed_jacobian_keeps_the_points_floats(crank, capsys):
    """The decisions take the point as rationals; inspect still prints cos(0.7) as its 15-digit value."""
    assert main(["inspect", str(crank), *[f"--at={k}={v}" for k, v in POINT.items()]]) == 0
    assert "0.764842187284488*r0/J" in capsys.readouterr().out


def test_sparse_inspect_keeps_a_structural_non_zero_that_is_0_at_the_point(crank, capsys):
    """M13: at th = 0, d/dth of -qb r0 cos(th)/Cb (= qb r0 sin(th)/Cb) is 0, but it is a structural non-zero."""
    assert main(["inspect", str(crank), "--at", "th=0", "--at", "qb=1e-4", "--at", "h=0.5", "--json", "--sparse"]) == 0
    A = json.loads(capsys.readouterr().out)["A"]
    entries = {(r, c): v for r, c, v in zip(A["row"], A["col"], A["val"])}
    assert entries[(1, 2)] == 0.0 and entries[(3, 2)] == 0.0  # rows h, qb; column th
    assert main(["inspect", str(crank), "--at", "th=0.7", "--at", "qb=1e-4", "--at", "h=0.5", "--json", "--sparse"]) == 0
    moved = json.loads(capsys.readouterr().out)["A"]
    assert list(zip(moved["row"], moved["col"])) == list(zip(A["row"], A["col"]))  # the pattern does not change with --at


INTEGRATORS = """format = "ehspcs-bondgraph/1"
name = "integ"
doc = "free mass with position and integral of position: a chain of three integrators, plus a damped second mass"
state_order = ["p", "x", "y", "p2"]
bonds = ["SF -> j1", "j1 -> M", "SF2 -> j2", "j2 -> M2", "j2 -> b2"]
[parameters]
M = { value = 2.0, unit = "kg" }
M2 = { value = 4.0, unit = "kg" }
b2 = { value = 8.0, unit = "N*s/m" }
[inputs]
F = { unit = "N" }
F2 = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
SF2 = { kind = "Se", input = "F2" }
j1 = { kind = "1" }
M = { kind = "I", value = "M", state = "p" }
j2 = { kind = "1" }
M2 = { kind = "I", value = "M2", state = "p2" }
b2 = { kind = "R", value = "b2" }
[integrators]
x = "f(j1)"
y = "x"
[outputs]
v = "f(j1)"
x = "x"
y = "y"
v2 = "f(j2)"
s = "x + f(j2)"
"""


@pytest.fixture(scope="module")
def integrators(tmp_path_factory):
    path = tmp_path_factory.mktemp("integ") / "integ.toml"
    path.write_text(INTEGRATORS)
    return path


def test_pairs_beside_a_chain_of_integrators_get_their_gain_derivatives(integrators):
    """M9: F2 -> v2 = 1/(M2 s + b2): gain 1/8, dG/db2 = -1/64, dG/dM2 = 0 (was 'undecided', no derivatives)."""
    result = {(g.input, g.output): g for g in sensitivities(integrators, ["M", "M2", "b2"], ("dc_gain",)).dc_gain}
    pair = result[("F2", "v2")]
    assert pair.dc_gain == 0.125 and pair.note is None
    assert pair.derivatives == {"M": 0.0, "M2": 0.0, "b2": -1 / 64}
    assert pair.normalised == {"M": 0.0, "M2": 0.0, "b2": -1.0}
    assert result[("F2", "s")].derivatives["b2"] == -1 / 64  # s = x + v2: F2 does not reach x
    zero = result[("F", "v2")]  # the masses are not coupled: identically 0, derivatives 0
    assert zero.dc_gain == 0.0 and zero.derivatives == {"M": 0.0, "M2": 0.0, "b2": 0.0}
    assert result[("F", "x")].dc_gain is None and "order 2" in result[("F", "x")].note
    text = sensitivity_text(sensitivities(integrators, ["M", "M2", "b2"], ("dc_gain",)))
    assert "| F2 -> v2 | 0.125 | 0 | 0 | -1 |" in text and "undecided" not in text


def test_an_identically_zero_response_lists_no_zeros(integrators, capsys):
    """M7: F2 -> x is 0 at every s; it listed the zeros [[0, 0], [-2, 0]] and '2 finite zeros'."""
    assert main(["analyse", str(integrators), "--input", "F2", "--output", "x", "--json"]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)
    assert result["zeros"] is None and result["dc_gain"] == 0.0
    assert "zeros is null: the response is identically 0" in captured.err
    assert main(["analyse", str(integrators), "--input", "F2", "--output", "x"]) == 0
    text = capsys.readouterr().out
    assert "finite zeros" not in text and "the response is identically 0" in text
    assert main(["analyse", str(integrators), "--input", "F2", "--output", "v2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["zeros"] == [[0.0, 0.0]] * 3  # 1/(M2 s + b2): only the unseen chain


STIFF = """format = "ehspcs-bondgraph/1"
name = "stiff"
doc = "voice coil: source R, tiny C, coil L, GY, heavy slow mass, weak spring; eigenvalues 1e-3 .. 1e9"
state_order = ["qC", "lam", "pM", "xs"]
bonds = ["SU -> j1", "j1 -> Rs", "j1 -> j0", "j0 -> Ce", "j0 -> j2", "j2 -> Lc", "j2 -> Rc", "j2 -> G", "G -> jx",
         "jx -> M", "jx -> b", "jx -> k", "jx -> SF"]
[parameters]
R_s = { value = 1.0, unit = "ohm" }
C_e = { value = 1.0, unit = "nF" }
L_c = { value = 10.0, unit = "mH" }
R_c = { value = 2.0, unit = "ohm" }
K = { value = 0.5, unit = "N/A" }
M = { value = 1.0, unit = "t" }
b = { value = 1.0, unit = "N*s/m" }
k = { value = 1.0, unit = "mN/m" }
[inputs]
U = { unit = "V" }
F = { unit = "N" }
[elements]
SU = { kind = "Se", input = "U" }
j1 = { kind = "1" }
Rs = { kind = "R", value = "R_s" }
j0 = { kind = "0" }
Ce = { kind = "C", value = "C_e", state = "qC" }
j2 = { kind = "1" }
Lc = { kind = "I", value = "L_c", state = "lam" }
Rc = { kind = "R", value = "R_c" }
G = { kind = "GY", value = "K" }
jx = { kind = "1" }
M = { kind = "I", value = "M", state = "pM" }
b = { kind = "R", value = "b" }
k = { kind = "C", value = "1/k", state = "xs" }
SF = { kind = "Se", input = "F" }
[outputs]
v = "f(jx)"
x = "xs"
"""


@pytest.mark.parametrize("spring", [1e-3, 2e-3])
def test_a_stiff_model_whose_eigenvalues_stand_off_0_is_analysed(tmp_path, spring):
    """M3: 1e-3 .. 1e9 1/s was refused with '1 eigenvalues fall within 0.000888 1/s of 0' (a singular value of
    5.9e-4; no eigenvalue is that near 0).  Oracle: the hand A (states qC, lam, pM, xs) by mpmath at 40 digits."""
    path = tmp_path / "stiff.toml"
    path.write_text(STIFF)
    _, result, _ = analyse(path, parameters={"k": spring})
    values = linearise_at(path, parameters={"k": spring}).parameters
    with mpmath.workdps(40):
        v = {n: mpmath.mpf(x) for n, x in values.items()}
        A = mpmath.matrix([[-1 / (v["R_s"] * v["C_e"]), -1 / v["L_c"], 0, 0],
                           [1 / v["C_e"], -v["R_c"] / v["L_c"], -v["K"] / v["M"], 0],
                           [0, v["K"] / v["L_c"], -v["b"] / v["M"], -v["k"]],
                           [0, 0, 1 / v["M"], 0]])
        oracle = sorted((complex(z) for z in mpmath.eig(A, left=False, right=False)), key=lambda z: (abs(z), z.imag))
    found = [m.eigenvalue for m in result.modes]
    assert abs(oracle[0]) < 2.1e-3 and min(abs(z) for z in found) > 8.9e-4  # no eigenvalue within the tolerance of 0
    for z, expected in zip(found, oracle):
        assert abs(z - expected) <= 1e-8 * abs(expected)


def test_the_refusal_counts_eigenvalues_near_0(tmp_path, capsys):
    """The refusal (a capacitance of 1e-300: every other mode falls within the tolerance) says how many
    eigenvalues, not singular values, are near 0: 3 (-300 and the slow pair, beside -1e300)."""
    path = tmp_path / "stiff.toml"
    path.write_text(STIFF)
    assert main(["analyse", str(path), "--set", "C_e=1e-300"]) == 2
    err = capsys.readouterr().err
    assert "3 eigenvalues of the balanced A fall within" in err and "where A has 0 zero eigenvalues exactly" in err


LOSSLESS = """format = "ehspcs-bondgraph/1"
name = "lossless"
doc = "free-free two-mass spring, no damping: eigenvalues 0 and +-2j"
state_order = ["p1", "xk", "p2"]
bonds = ["SF -> j1", "j1 -> m1", "j1 -> c0", "c0 -> k", "c0 -> j2", "j2 -> m2"]
[parameters]
m1 = 1.0
m2 = 1.0
k = 2.0
[inputs]
F = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
j1 = { kind = "1" }
m1 = { kind = "I", value = "m1", state = "p1" }
c0 = { kind = "0" }
k = { kind = "C", value = "1/k", state = "xk" }
j2 = { kind = "1" }
m2 = { kind = "I", value = "m2", state = "p2" }
[outputs]
v1 = "f(j1)"
"""


def test_one_ulp_off_an_undamped_pole_the_response_is_finite(tmp_path):
    """M12: at 2 pi f = 1.9999999999999998, 2.000000000000001, 2.0000000000000013 (the poles are +-2j exactly) the
    response was 'infinite (a pole at this frequency)'.  Oracle: G = (m2 s^2 + k) / (s (m1 m2 s^2 + k (m1 + m2)))
    by hand, in exact rationals at the double w."""
    import math
    from fractions import Fraction

    path = tmp_path / "lossless.toml"
    path.write_text(LOSSLESS)
    frequencies = (0.31830988618379064, 0.3183098861837908, 0.3183098861837909, 0.318309886183791)
    _, result, _ = analyse(path, options=AnalysisOptions(frequencies_Hz=frequencies))
    response = result.frequency_response
    assert not response.at_pole.any()
    for f, value in zip(frequencies, response.response):
        w = Fraction(2 * math.pi * f)
        expected = (2 - w * w) / (w * (4 - w * w))  # G(j w) = -j (2 - w^2) / (w (4 - w^2))
        assert value.real == 0 and value.imag == pytest.approx(-float(expected), rel=1e-15)
    assert [float(f"{m:.4g}") for m in response.magnitude] == [1.126e15, 2.815e14, 1.876e14, 1.126e14]


TWINS = """format = "ehspcs-bondgraph/1"
name = "indep"
doc = "two identical independent mass-spring-dampers, coupled by a dashpot cc (0 = exactly repeated)"
state_order = ["p1", "x1", "p2", "x2"]
bonds = ["SF1 -> j1", "j1 -> m1", "j1 -> b1", "j1 -> k1", "j1 -> c0", "c0 -> cc", "c0 -> j2", "SF2 -> j2", "j2 -> m2",
         "j2 -> b2", "j2 -> k2"]
[parameters]
m1 = 1.0
m2 = 1.0
b1 = 0.2
b2 = 0.2
k1 = 100.0
k2 = 100.0
cc = 0.0
[inputs]
F1 = { unit = "N" }
F2 = { unit = "N" }
[elements]
SF1 = { kind = "Se", input = "F1" }
SF2 = { kind = "Se", input = "F2" }
j1 = { kind = "1" }
m1 = { kind = "I", value = "m1", state = "p1" }
b1 = { kind = "R", value = "b1" }
k1 = { kind = "C", value = "1/k1", state = "x1" }
j2 = { kind = "1" }
m2 = { kind = "I", value = "m2", state = "p2" }
b2 = { kind = "R", value = "b2" }
k2 = { kind = "C", value = "1/k2", state = "x2" }
c0 = { kind = "0" }
cc = { kind = "R", value = "cc" }
[outputs]
v1 = "f(j1)"
"""


def test_repeated_eigenvalue_rows_decide_their_exact_zeros(tmp_path):
    """M8: two equal independent oscillators (-0.1 +- 9.9995j twice).  By hand, lambda = -b/(2m) +- j sqrt(k/m -
    b^2/(4m^2)): |lambda|^2 = k/m, so d|lambda|/db = 0 (printed -8.3e-20, -1.7e-19), Re lambda does not depend
    on k (d_re by k1 printed 1.04e-19), and (theta/|lambda|) d|lambda|/d theta is 1/2 for k, -1/2 for m."""
    path = tmp_path / "twins.toml"
    path.write_text(TWINS)
    modes = sensitivities(path, ["k1", "b2", "m1"], ("modes",)).modes
    assert len(modes) == 4 and all(m.repeated is not None and m.repeated["paired"] for m in modes)
    for mode in modes:
        assert mode.normalised["b2"] == 0.0
        assert mode.derivatives["k1"].real == 0.0
        first = mode.normalised["k1"] != 0  # a row of oscillator 1 (k1, m1 move it) or of oscillator 2 (b2 moves it)
        assert mode.normalised["k1"] == (pytest.approx(0.5, rel=1e-14) if first else 0.0)
        assert mode.normalised["m1"] == (pytest.approx(-0.5, rel=1e-14) if first else 0.0)
        assert mode.derivatives["b2"].real == (0.0 if first else -0.5)  # d Re lambda / d b = -1/(2m)
        for name in ("k1", "b2", "m1"):
            assert all(v == 0.0 or abs(v) > 1e-3 for v in mode.repeated["normalised"][name])


DUFFING = Path(__file__).parent / "data" / "models" / "duffing.toml"


@pytest.mark.parametrize("at", [{}, {"x": 0.05, "p": 0.2}], ids=["rest", "moving"])
def test_simple_eigenvalue_rows_decide_their_exact_zeros(at):
    """A mass on a spring with two dampers (tests/data/models/duffing.toml): one complex pair, simple.  Of the 2x2 A,
    |lambda|^2 = det A = (k1 + 3 k3 x^2)/M, which neither damper changes: (theta/|lambda|) d|lambda|/d theta is 0 for
    c and c2 (printed -4.163e-20 at rest, -1.11e-20 and -8.327e-20 at x = 0.05, p = 0.2), 1/2 for k1, -1/2 for M
    (d|lambda|^2 = -|lambda|^2 dM/M: k1 + 3 k3 x^2 does not hold M), while d Re lambda by c is -1/(2M) = -1."""
    modes = sensitivities(DUFFING, ["c2", "c", "k1", "M"], ("modes",), at=at).modes
    assert len(modes) == 2 and all(m.repeated is None and m.eigenvalue.imag != 0 for m in modes)
    stiffness = 200.0 + 3 * 4e4 * at.get("x", 0.0) ** 2  # k1 + 3 k3 x^2 [N/m]
    for mode in modes:
        assert mode.normalised["c"] == 0.0 and mode.normalised["c2"] == 0.0
        assert mode.derivatives["c"].real == pytest.approx(-1.0, rel=1e-14)
        assert mode.normalised["k1"] == pytest.approx(0.5 * 200.0 / stiffness, rel=1e-13)
        assert mode.normalised["M"] == pytest.approx(-0.5, rel=1e-13)
