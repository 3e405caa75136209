"""A repeated eigenvalue's derivatives are attributed to its modes only where they pair across parameters.

Per parameter the derivatives of a repeated semisimple eigenvalue are the eigenvalues of the projected
derivative ``W_g dA V_g``; sorted per parameter they were put in one mode row: two independent RC circuits
(R = 2, C = 0.5: -1 twice) showed mode 1 with {R1: 0, C2: 0} and mode 2 with {R1: 0.5, C2: 2.0}, where
-1/(R1 C1) moves only with R1 and -1/(R2 C2) only with C2.  Oracle: finite differences of the eigenvalues
of A at the changed values, one parameter and two at once.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym import cli
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.sensitivity import sensitivities, sensitivity_text
from ehspcs_sym.report.plots import tornado_bars

DATA = Path(__file__).parent / "data" / "tester_a"
STEP = 1e-6


def _eigenvalues(model: Path, values: dict[str, float]) -> np.ndarray:
    return np.sort(np.linalg.eigvals(linearise_at(model, values).numeric.A).real)


def _moves(model: Path, base: dict[str, float], direction: dict[str, float], cluster: float) -> np.ndarray:
    """Forward differences of the copies of the eigenvalue ``cluster`` along ``direction`` (sorted: the copies are
    equal at ``base``, so the sorted changes are the changes of the sorted values), error O(STEP)."""
    moved = _eigenvalues(model, {**base, **{p: base[p] + STEP * u for p, u in direction.items()}})
    near = np.abs(_eigenvalues(model, base) - cluster) < 1e-3
    return np.sort((moved[near] - cluster) / STEP)


def test_independent_circuits_pair_each_copy_with_its_parameter(capsys):
    model = DATA / "tworc.toml"
    assert cli.main(["sensitivity", str(model), "--wrt", "R1,C2", "--json"]) == 0
    out, err = capsys.readouterr()
    modes = json.loads(out)["modes"]
    assert err == ""
    rows = sorted((m["d_re"]["R1"], m["d_re"]["C2"]) for m in modes)
    assert rows == [pytest.approx((0.0, 2.0), abs=1e-12), pytest.approx((0.5, 0.0), abs=1e-12)]  # was (0, 0), (0.5, 2)
    assert all(m["repeated"]["paired"] and m["repeated"]["modes"] == [1, 2] for m in modes)
    base = {"R1": 2.0, "R2": 2.0, "C1": 0.5, "C2": 0.5}
    # each row is a mode: along any direction the copies move by the rows' combinations
    for direction in ({"R1": 1.0}, {"C2": 1.0}, {"R1": 1.0, "C2": 1.0}, {"R1": 1.0, "C2": -0.3}):
        predicted = np.sort([sum(u * row[i] for i, u in ((0, direction.get("R1", 0)), (1, direction.get("C2", 0))))
                             for row in rows])
        np.testing.assert_allclose(_moves(model, base, direction, -1.0), predicted, atol=1e-5)


def test_the_text_table_of_independent_circuits(capsys):
    assert cli.main(["sensitivity", str(DATA / "tworc.toml"), "--wrt", "R1,C2", "--of", "modes"]) == 0
    out, _ = capsys.readouterr()
    assert "| -1 | 0 | -1 |" in out and "| -1 | -1 | 0 |" in out and "| -1 | 0 | 0 |" not in out
    assert "rows 1, 2: the eigenvalue -1 is repeated; each row is one of its eigenvectors" in out


def test_a_split_eigenvalue_is_two_simple_ones():
    """R2 = 2.000001 splits the eigenvalue: each simple, no 'repeated' key (as before)."""
    result = sensitivities(DATA / "tworc.toml", ["R1", "C2"], ("modes",), {"R2": 2.000001})
    assert all(m.repeated is None and m.note is None for m in result.modes)
    assert sorted((m.derivatives["R1"].real, m.derivatives["C2"].real) for m in result.modes) == [
        pytest.approx((0.0, 1 / (2.000001 * 0.5**2)), rel=1e-9, abs=1e-15), pytest.approx((0.5, 0.0), rel=1e-9, abs=1e-15)]


def test_a_ring_has_no_pairing_and_says_so(capsys):
    """Three equal capacitors in a ring of equal resistors: -3 twice (and 0). R12 moves one copy by 2 along
    e1 - e2, R23 one copy by 2 along e2 - e3; those eigenvectors are not orthogonal, so no basis pairs them:
    R12 and R23 together move the copies by {1, 3}, not {0, 4} or {2, 2} as any pairing of {0, 2} with {0, 2}
    would say.  The rows have no derivative; the sets are given per parameter, with a warning."""
    model = DATA / "ring3.toml"
    base = {"R12": 1.0, "R23": 1.0, "R31": 1.0, "C": 1.0}
    np.testing.assert_allclose(_moves(model, base, {"R12": 1.0}, -3.0), [0.0, 2.0], atol=1e-5)
    np.testing.assert_allclose(_moves(model, base, {"R23": 1.0}, -3.0), [0.0, 2.0], atol=1e-5)
    together = _moves(model, base, {"R12": 1.0, "R23": 1.0}, -3.0)
    np.testing.assert_allclose(together, [1.0, 3.0], atol=1e-5)  # no pairing of the sets gives this
    assert cli.main(["sensitivity", str(model), "--wrt", "R12,R23", "--of", "modes", "--json"]) == 0
    out, err = capsys.readouterr()
    modes = json.loads(out)["modes"]
    copies = [m for m in modes if m["eigenvalue_re"] == pytest.approx(-3.0)]
    assert len(copies) == 2
    for mode in copies:
        assert mode["d_re"] == {"R12": None, "R23": None} and mode["normalised"] == {"R12": None, "R23": None}
        assert mode["repeated"]["paired"] is False and mode["repeated"]["modes"] == [2, 3]
        for p in ("R12", "R23"):
            np.testing.assert_allclose(mode["repeated"]["d_re"][p], [0.0, 2.0], atol=1e-12)
            np.testing.assert_allclose(mode["repeated"]["normalised"][p], [0.0, -2.0 / 3.0], atol=1e-12)
        assert set(mode) >= {"eigenvalue_re", "eigenvalue_im", "d_re", "d_im", "normalised", "note"}
    assert err.count("warning: modes 2, 3: the eigenvalue -3 is repeated (2 times)") == 1, err


def test_the_ring_text_and_tornado_attribute_nothing_to_a_row():
    result = sensitivities(DATA / "ring3.toml", ["R12", "R23"], ("modes",))
    text = sensitivity_text(result)
    assert "| -3 | - | - |" in text
    assert "rows 2, 3: the eigenvalue -3 is repeated; its normalised sensitivities belong to no row" in text
    bars = tornado_bars(result)
    assert not any(name.startswith(("|lambda_2|", "|lambda_3|")) for name, _ in bars)
    assert sorted(name for name, _ in bars) == ["|lambda_2,3| (3 1/s, repeated: largest) / R12",
                                                "|lambda_2,3| (3 1/s, repeated: largest) / R23"]
    assert all(value == pytest.approx(-2.0 / 3.0) for _, value in bars)


def test_the_tornado_of_independent_circuits_names_the_right_row():
    result = sensitivities(DATA / "tworc.toml", ["R1", "C2"], ("modes",))
    bars = dict(tornado_bars(result))
    by_row = {}
    for name, value in bars.items():
        row, parameter = name.split(" / ")
        by_row.setdefault(row.split(" ")[0], {})[parameter] = value
    assert sorted(by_row.values(), key=lambda r: r["R1"]) == [{"R1": pytest.approx(-1.0), "C2": 0.0},
                                                                {"R1": 0.0, "C2": pytest.approx(-1.0)}]


def test_a_repeated_complex_pair_of_independent_oscillators_pairs_by_finite_differences():
    """Two equal oscillators x'' + 0.2 x' + x = 0 (a complex pair twice): theta_1 stiffens the first, theta_2 damps
    the second; each copy of each eigenvalue moves with one parameter only, as finite differences of
    the eigenvalues of A + h dA_1 + h' dA_2 say."""
    from ehspcs_sym.analysis.linear import BalancedSystem
    from ehspcs_sym.analysis.sensitivity import mode_derivatives

    block = np.array([[0.0, 1.0], [-1.0, -0.2]])
    A = np.kron(np.eye(2), block)
    stiffer, damper = np.zeros((4, 4)), np.zeros((4, 4))
    stiffer[1, 0] = -1.0
    damper[3, 3] = -1.0
    empty = np.zeros((4, 1)), np.zeros((1, 4)), np.zeros((1, 1))

    def system(matrix):
        return BalancedSystem(matrix, *empty, np.ones(4))

    values, changes, repeated = mode_derivatives(system(A), {"k1": system(stiffer), "c2": system(damper)})
    assert len(repeated) == 2 and all(cluster.paired for cluster in repeated)
    for direction in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (1.0, -2.0)):
        h = 1e-7
        moved = np.linalg.eigvals(A + h * (direction[0] * stiffer + direction[1] * damper))
        predicted = values + h * (direction[0] * changes["k1"] + direction[1] * changes["c2"])
        for value in predicted:  # each predicted copy is one of the moved eigenvalues, to O(h^2)
            assert np.min(np.abs(moved - value)) < 1e-12, (direction, value)
