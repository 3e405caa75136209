"""DC gains of a model whose entries are not rational (the rig's regularised laws): decided at 60 and 90 digits.

Oracles, each independent of the mpmath path under test:

* exact zeros: the same gains over the rationals with every irrational number of the entries (``sqrt(2213)``,
  ``exp(1/2)``, ...) replaced by random rationals.  A gain that is 0 for random values of those numbers is 0 as
  a rational function of them (Schwartz-Zippel), so 0 at the real ones; one that is not 0 there is no
  identity;
* non-zero gains: the Drazin inverse in doubles (numpy), to 1e-6;
* derivatives: central differences of the doubles' gains over ``--set`` runs.
"""

from __future__ import annotations

import random

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.precise_gains import UndecidedGain, decide
from ehspcs_sym.analysis.sensitivity import sensitivities, sensitivity_text
from ehspcs_sym.analysis.zero_modes import ExactMatrices, _domain_matrix, _exact_point
from ehspcs_sym.cli import main


@pytest.fixture(scope="module")
def rig():
    return linearise_at("ehspcs_rig")


@pytest.fixture(scope="module")
def rig_sensitivities(rig):
    """``sensitivity ehspcs_rig --wrt R_w`` (modes and DC gains), derived once for the tests below."""
    return sensitivities(rig.system, ["R_w"], ("modes", "dc_gain"))


def _structural_gains(point, values=None, seed=1) -> dict[tuple[str, str], float | None]:
    """The DC gains over the rationals with the irrational numbers of the entries replaced by random rationals."""
    space = point.space
    exact_point = _exact_point(space, values or point.parameters)
    entries = {n: {k: sympy.expand(e.xreplace(exact_point)) for k, e in space.entries[n].items()} for n in "ABCD"}
    atoms = sorted({a for n in entries for e in entries[n].values() for a in e.atoms(sympy.Pow, sympy.exp)
                    if not a.is_Rational}, key=str)
    assert len(atoms) >= 4  # sqrt of the valves' and stops' regularisations, exp(1/2) of the seal friction
    rng = random.Random(seed)
    substitute = {a: sympy.Rational(rng.randint(1, 10**6), rng.randint(1, 10**6)) for a in atoms}
    matrices = ExactMatrices(**{n: _domain_matrix({k: e.xreplace(substitute) for k, e in entries[n].items()},
                                                  space.shape(n)) for n in "ABCD"})
    return {(i, o): matrices.dc_gain(j, k) for j, i in enumerate(space.inputs) for k, o in enumerate(space.outputs)}


def _double_gains(numeric) -> dict[tuple[str, str], float]:
    """``D - C A^D B`` in doubles (numpy), balanced by scipy: the Drazin inverse ``(A + P)^-1 - P`` from the
    SVD's null spaces."""
    import scipy.linalg

    _, (scaling, _) = scipy.linalg.matrix_balance(numeric.A, permute=False, separate=True)
    A = numeric.A * scaling[None, :] / scaling[:, None]
    B, C = numeric.B / scaling[:, None], numeric.C * scaling[None, :]
    u, sigma, vt = np.linalg.svd(A)
    null = sigma <= 1e-9 * sigma[0]
    right, left = vt[null].T, u[:, null].T
    projector = right @ np.linalg.solve(left @ right, left)
    drazin = np.linalg.inv(A + projector) - projector
    gains = numeric.D - C @ drazin @ B
    return {(i, o): gains[k, j] for j, i in enumerate(numeric.inputs) for k, o in enumerate(numeric.outputs)}


def test_the_rigs_exact_zero_gains_are_0_and_the_others_its_double_values(rig, rig_sensitivities):
    result = rig_sensitivities
    found = {(g.input, g.output): g for g in result.dc_gain}
    oracle = [_structural_gains(rig, seed=seed) for seed in (1, 2)]
    doubles = _double_gains(rig.numeric)
    zeros = {pair for pair in found if oracle[0][pair] == 0 and oracle[1][pair] == 0}
    assert {("U", "v"), ("F", "v"), ("F", "p1"), ("F", "omega")} <= zeros  # at rest nothing moves; the load is on the stops
    for pair, gain in found.items():
        assert gain.note is None
        if pair in zeros:
            assert gain.dc_gain == 0.0 and gain.normalised["R_w"] is None, pair
            assert abs(doubles[pair]) < 1e-12 * max(abs(v) for v in doubles.values())  # the doubles' noise
        else:
            assert oracle[0][pair] != 0 and gain.dc_gain == pytest.approx(doubles[pair], rel=1e-6), pair


def test_the_rigs_gain_derivatives_match_central_differences(rig, rig_sensitivities):
    R_w = rig.parameters["R_w"]
    result = {(g.input, g.output): g for g in rig_sensitivities.dc_gain}
    step = 1e-4 * R_w
    plus, minus = (_double_gains(linearise_at(rig.system, {"R_w": R_w + s}).numeric) for s in (step, -step))
    for pair, gain in result.items():
        central = (plus[pair] - minus[pair]) / (2 * step)
        if gain.dc_gain == 0.0 or pair == ("F", "x"):
            assert gain.derivatives["R_w"] == 0.0, pair  # the derivative of an identity (or of a gain R_w does not reach)
        else:
            assert gain.derivatives["R_w"] == pytest.approx(central, rel=1e-5), pair
    same = [_structural_gains(rig, {**rig.parameters, "R_w": R_w * f}) for f in (1.0, 1.5)]
    assert same[0][("F", "x")] == same[1][("F", "x")] != 0  # F -> x does not depend on R_w at all


def test_the_printed_tables_show_exact_zeros_and_no_noise(capsys, rig_sensitivities):
    text = sensitivity_text(rig_sensitivities)
    assert "| U -> v | 0 (exactly) | - |" in text and "| F -> omega | 0 (exactly) | - |" in text
    assert "e-2" not in text.split("normalised DC-gain")[1]  # no 1e-20 .. 1e-22 of rounding noise
    assert "e-3" not in text  # nor the modes' 1e-31 .. 1e-36
    assert "-: a DC gain that is exactly 0 has no normalised sensitivity" in text
    assert main(["analyse", "ehspcs_rig", "--json", "--points", "3"]) == 0
    import json

    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"modes", "frequency_response", "poles", "zeros", "dc_gain", "operating_point"} and data["dc_gain"] == 0.0
    assert main(["inspect", "ehspcs_rig"]) == 0  # its integrator was listed as 6.502e-30+0j, a positive rounding
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("eigenvalues at the operating point"))
    assert line.startswith("eigenvalues at the operating point: 0, -0.4455, ") and "+0j" not in line


@pytest.mark.parametrize("low, high, scale, expected", [
    ("1e-45", "3e-75", "1", 0),                  # noise falling with the precision: an exact 0
    ("0.1234567890123456789012345", "0.1234567890123456789012345", "1e5", "value"),
    ("1e-45", "1e-45", "1", "value"),            # small but the same at both: a number
    ("1e-20", "3e-75", "1", None),               # neither
    ("1e-45", "2e-45", "1", None),
])
def test_the_two_precision_rule(low, high, scale, expected):
    import mpmath

    with mpmath.workdps(90):
        result = decide(mpmath.mpf(low), mpmath.mpf(high), mpmath.mpf(scale))
    assert (result if expected != "value" else float(result) == float(high)) == (expected if expected != "value" else True)


def test_an_undecided_gain_is_marked_never_printed(rig, monkeypatch):
    """Should the two precisions disagree, the table says 'undecided' and why, and the JSON has a null and a note."""
    import ehspcs_sym.analysis.precise_gains as precise

    point = linearise_at(rig.system)
    monkeypatch.setattr(precise, "decide", lambda low, high, scale: None)
    result = sensitivities(point.system, ["R_w"], ("dc_gain",))
    text = sensitivity_text(result)
    assert all(g.dc_gain is None and g.note for g in result.dc_gain if (g.input, g.output) != ("F", "F_rod"))
    assert "| U -> v | undecided | - |" in text and "cannot be decided: it is" in text
    with pytest.raises(UndecidedGain, match="the DC gain U -> v cannot be decided"):
        point.precise.dc_gain(0, 0)


def test_an_identically_zero_response_is_0_not_its_rounding_noise(capsys):
    """Two equal RC branches seen through the difference of their voltages: G(s) = 0 for every s (the oracle:
    sympy's exact transfer function of the symbolic matrices simplifies to 0), printed 2.8e-17 before."""
    from pathlib import Path

    import json

    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.statespace import linearise

    path = Path(__file__).parent / "data" / "textbook" / "equal_branches.toml"
    space = linearise(compile_model(path))
    s = sympy.Symbol("s")
    transfer = (space.C * (s * sympy.eye(2) - space.A).inv() * space.B + space.D)
    assert sympy.simplify(transfer[0, 0]) == 0 and sympy.simplify(transfer[1, 0]) != 0
    assert main(["analyse", str(path), "--json", "--points", "5"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["frequency_response"]["magnitude"] == [0.0] * 5 and data["dc_gain"] == 0.0
    assert main(["analyse", str(path), "--json", "--points", "5", "--output", "total"]) == 0
    assert min(json.loads(capsys.readouterr().out)["frequency_response"]["magnitude"]) > 1e-6


LC_LADDER = """\
format = "ehspcs-bondgraph/1"
name = "lc"
bonds = ["E -> j", "j -> L1", "j -> n", "n -> C1", "n -> k", "k -> L2", "k -> C2"]
[parameters]
L = { value = 0.5, unit = "H" }
C = { value = 1e-3, unit = "F" }
[inputs]
E = { unit = "V" }
[elements]
E = { kind = "Se", input = "E" }
j = { kind = "1" }
n = { kind = "0" }
k = { kind = "1" }
L1 = { kind = "I", value = "L", state = "p1" }
L2 = { kind = "I", value = "L", state = "p2" }
C1 = { kind = "C", value = "C", state = "q1" }
C2 = { kind = "C", value = "C", state = "q2" }
[outputs]
u = "e(C2)"
"""


def _modes(capsys, args):
    import json

    assert main(["analyse", *args, "--json", "--points", "3"]) == 0
    return json.loads(capsys.readouterr().out)["modes"]


def test_a_damping_below_double_precision_is_decided_exactly(capsys):
    """m s^2 + b s + k with m = 1e30, k = b = 1e-30: the roots are exactly -b/2m +- j sqrt(k/m - (b/2m)^2)
    (sympy, exact); LAPACK gave Re = -6.2e-61 (damping 6.2e-31), a real part 1e-31 of |lambda|."""
    from pathlib import Path

    path = Path(__file__).parent / "data" / "textbook" / "msd.toml"
    m, k, b = (sympy.Rational(float(v)) for v in (1e30, 1e-30, 1e-30))
    s = sympy.Symbol("s")
    roots = sorted((complex(sympy.N(r, 40)) for r in sympy.solve(m * s**2 + b * s + k, s)), key=lambda z: z.imag)
    found = _modes(capsys, [str(path), "--set", "m=1e30", "--set", "k=1e-30", "--set", "b=1e-30"])
    for mode, root in zip(sorted(found, key=lambda mode: mode["eigenvalue_im"]), roots):
        assert mode["eigenvalue_re"] == pytest.approx(root.real, rel=1e-12)
        assert mode["eigenvalue_im"] == pytest.approx(root.imag, rel=1e-12)
        assert mode["damping_ratio"] == pytest.approx(float(b / (2 * sympy.sqrt(m * k))), rel=1e-12)


def test_an_undamped_ladder_has_damping_0_not_rounding_noise(tmp_path, capsys):
    """A lossless LC ladder: A is skew-symmetric in energy coordinates, its eigenvalues exactly imaginary
    (sympy: the roots of the characteristic polynomial are on the imaginary axis); printed with Re = -8.9e-16
    and time constants of 1e15 s before."""
    path = tmp_path / "lc.toml"
    path.write_text(LC_LADDER)
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.statespace import linearise

    space = linearise(compile_model(path))
    from ehspcs_sym.graph import make_symbol

    A = space.A.xreplace({make_symbol("L"): sympy.Rational(1, 2), make_symbol("C"): sympy.Rational(1, 1000)})
    roots = sympy.Poly(A.charpoly(), sympy.Symbol("lambda")).nroots(n=30)
    assert all(abs(sympy.re(r)) < 1e-25 for r in roots)
    for mode in _modes(capsys, [str(path)]):
        assert mode["eigenvalue_re"] == 0.0 and mode["damping_ratio"] == 0.0 and mode["time_constant_s"] is None
        assert any(abs(mode["eigenvalue_im"] - float(sympy.im(r))) < 1e-9 * abs(mode["eigenvalue_im"]) for r in roots)


def test_the_rigs_eigenvalue_derivatives_match_central_differences_at_60_digits(rig, rig_sensitivities):
    """d lambda / d R_w against central differences of the eigenvalues themselves (mpmath, 60 digits, no
    eigenvectors): the load side's modes (-6268, -2.79e6 1/s) do not move with R_w, which the doubles printed
    as 3e-31 and -2e-36 of noise; the others agree with the differences."""
    import mpmath

    from ehspcs_sym.analysis.linear import BalancedSystem

    result = rig_sensitivities
    R_w = rig.parameters["R_w"]
    scaling = BalancedSystem.of(rig.numeric).scaling
    step = R_w * 1e-12
    spectra = []
    from ehspcs_sym.graph import make_symbol

    for sign in (1, -1):  # R_w +- step exactly (in doubles the rounding of R_w + step is 1e-5 of the step)
        point = {**_exact_point(rig.space, rig.parameters),
                 make_symbol("R_w"): sympy.Rational(R_w) + sign * sympy.Rational(step)}
        with mpmath.workdps(60):
            t = [mpmath.mpf(float(v)) for v in scaling]
            A = mpmath.zeros(*rig.space.shape("A"))
            for (r, c), entry in rig.space.entries["A"].items():
                A[r, c] = mpmath.mpmathify(sympy.N(entry.xreplace(point), 70)) * t[c] / t[r]
            spectra.append(mpmath.eig(A, left=False, right=False))
    still = 0
    for mode in result.modes:
        z = mode.eigenvalue
        if z == 0:
            continue
        with mpmath.workdps(60):
            plus, minus = (min(spectrum, key=lambda e: abs(e - mpmath.mpc(z))) for spectrum in spectra)
            central = complex((plus - minus) / (2 * mpmath.mpf(sympy.Rational(step).p) / sympy.Rational(step).q))
        derivative = mode.derivatives["R_w"]
        if derivative == 0:
            still += 1
            assert abs(central) < 1e-25 * abs(z) / R_w, (z, central)
        else:
            assert abs(derivative - central) <= 1e-6 * abs(central), (z, derivative, central)
    assert still >= 2


CHAIN_AND_RC = """\
format = "ehspcs-bondgraph/1"
name = "chain_and_rc"
bonds = ["E -> r", "r -> R1", "r -> C1", "F -> j", "j -> M1"]
[parameters]
R = { value = 10.0, unit = "ohm" }
C = { value = 1e-3, unit = "F" }
m = { value = 2.0, unit = "kg" }
[inputs]
E = { unit = "V" }
F = { unit = "N" }
[elements]
E = { kind = "Se", input = "E" }
F = { kind = "Se", input = "F" }
r = { kind = "1" }
j = { kind = "1" }
R1 = { kind = "R", value = "R" }
C1 = { kind = "C", value = "C", state = "q" }
M1 = { kind = "I", value = "m", state = "p" }
[integrators]
x = "f(M1)"
[outputs]
u = "e(C1)"
pos = "x"
"""


def test_a_chain_of_integrators_gives_infinite_gains_where_seen_and_exact_ones_elsewhere(tmp_path, capsys):
    """A free mass (position a double integrator: a defective zero eigenvalue) beside an RC: was refused as a
    whole ('no DC gain').  Oracle: sympy's exact transfer functions, G = 1/(m s^2) for F -> pos (infinite at 0)
    and 1/(1 + R C s) for E -> u (1 at 0), through a chain the pair does not see."""
    import json

    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.statespace import linearise

    path = tmp_path / "chain.toml"
    path.write_text(CHAIN_AND_RC)
    space = linearise(compile_model(path))
    s = sympy.Symbol("s")
    from ehspcs_sym.graph import make_symbol

    values = {make_symbol("R"): 10, make_symbol("C"): sympy.Rational(1, 1000), make_symbol("m"): 2}
    G = (space.C * (s * sympy.eye(3) - space.A).inv() * space.B + space.D).xreplace(values)
    pairs = {("E", "u"): None, ("F", "pos"): None}
    for (i, o) in pairs:
        pairs[(i, o)] = sympy.limit(G[space.outputs.index(o), space.inputs.index(i)], s, 0)
    assert pairs[("E", "u")] == 1 and pairs[("F", "pos")] == sympy.oo
    for (i, o), want in pairs.items():
        assert main(["analyse", str(path), "--json", "--points", "3", "--input", i, "--output", o]) == 0
        got = json.loads(capsys.readouterr().out)["dc_gain"]
        assert got == (None if want == sympy.oo else float(want))
