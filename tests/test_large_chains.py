"""Moderately large chains finish in a CPU budget and give the numbers of independent checks.

The models: a flow source into a chain of 0-junctions with a chamber ``Cn`` each, joined by a hydraulic
line of resistance ``Rl`` (or an orifice), ending in ``Rend``.  Before: ``analyse --points 5`` of 400 lumps
made a dense complex solve (two LU factorisations) at each of about 1100 points of the phase walk (the
500-lump line: 31.6 s CPU, 1000 lumps over 145 s); ``inspect`` of 40 orifices made the full symbolic
Hessian of the stored energy once per orifice (25 orifices 6.7 s, 50 orifices 70 s); ``sensitivity`` made
every entry's derivative afresh.  The oracles: ``numpy.linalg.eigvals`` of the numeric ``A``; the phase of
an all-pole transfer function with real poles, ``-sum(atan(w / |p|))``; an orifice's local eigenvalue
``-g (1/C + 1/C)`` between two chambers; eigenvalues of the form ``-k/Cn``, whose derivative by ``Cn`` is
``-lambda/Cn``.
"""

from __future__ import annotations

import math
import re
import time

import numpy as np
import pytest

from ehspcs_sym.analysis.linear import AnalysisOptions, analyse_linear
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.cli import main

CN, RL = 1e-12, 1e9


def chain(n: int, name: str, component: str = "hydraulic_line") -> str:
    """The chain of ``n`` lumps as model text (``n + 1`` chambers)."""
    bonds = ['"Q -> n0"', '"n0 -> C0"']
    elements = ['Q = { kind = "Sf", input = "Q_in" }', 'n0 = { kind = "0" }', 'C0 = { kind = "C", value = "Cn", state = "V0" }']
    components = []
    for i in range(n):
        bonds += [f'"n{i} -> L{i}.a"', f'"L{i}.b -> n{i + 1}"', f'"n{i + 1} -> C{i + 1}"']
        components.append(f'L{i} = {{ type = "hydraulic_line", R = "Rl" }}' if component == "hydraulic_line"
                          else f'L{i} = {{ type = "orifice", A_o = 1e-5, p_cr = 1e5 }}')
        elements += [f'n{i + 1} = {{ kind = "0" }}', f'C{i + 1} = {{ kind = "C", value = "Cn", state = "V{i + 1}" }}']
    bonds.append(f'"n{n} -> Rend"')
    elements.append('Rend = { kind = "R", value = "Rl" }')
    newline = "\n"
    return f'''format = "ehspcs-bondgraph/1"
name = "{name}"
bonds = [{", ".join(bonds)}]
[parameters]
Cn = {{ value = {CN}, unit = "m^3/Pa" }}
Rl = {{ value = {RL}, unit = "Pa*s/m^3" }}
[inputs]
Q_in = {{ unit = "m^3/s" }}
[elements]
{newline.join(elements)}
[components]
{newline.join(components)}
[outputs]
p_end = "e(C{n})"
'''


@pytest.fixture(scope="module")
def line400(tmp_path_factory):
    path = tmp_path_factory.mktemp("large") / "line400.toml"
    path.write_text(chain(400, "line400"))
    return linearise_at(str(path), None, None)


def _counting(monkeypatch, owner, name: str) -> list:
    """Count the calls of ``owner.name`` (appended to the returned list)."""
    calls, original = [], getattr(owner, name)

    def counted(*args, **kwargs):
        calls.append(None)
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, counted)
    return calls


def test_the_analysis_of_401_states_is_in_budget_with_eigvals_and_the_all_pole_phase(line400, monkeypatch):
    from ehspcs_sym.analysis import linear

    numeric = line400.numeric
    assert numeric.A.shape == (401, 401)
    dense = _counting(monkeypatch, linear._Evaluator, "__call__")
    start = time.process_time()
    analysis = analyse_linear(numeric, AnalysisOptions(points=5), line400.exact)
    spent = time.process_time() - start
    assert len(dense) <= 20, f"{len(dense)} dense n x n solves (before: 5 and about 1100 for the phase walk)"
    assert spent < 20.0, f"{spent:.1f} s CPU (before: 8-18 s by the load, most in the 1100 dense solves)"
    poles = np.sort_complex(analysis.poles)
    oracle = np.sort_complex(np.linalg.eigvals(numeric.A))
    assert np.allclose(poles, oracle, rtol=1e-8, atol=1e-9 * np.abs(oracle).max())
    assert np.all(oracle.real < 0) and np.abs(oracle.imag).max() <= 1e-6 * np.abs(oracle).max()
    response = analysis.frequency_response
    assert len(analysis.zeros) == 0
    omegas = 2 * math.pi * np.asarray(response.frequency_Hz)
    expected = -np.degrees(np.arctan(omegas[:, None] / np.abs(oracle.real)[None, :]).sum(axis=1))
    shown = np.asarray(response.phase_deg)
    known = np.isfinite(shown)
    assert known.sum() >= 3 and expected.min() < -10_000  # many turns between the printed points
    assert np.allclose(shown[known], expected[known], atol=1.0)


def test_the_sensitivity_of_401_states_is_in_budget_and_scales_as_one_over_cn(line400, monkeypatch):
    from ehspcs_sym.analysis import sensitivity

    derivatives = _counting(monkeypatch, sensitivity, "parameter_derivative")
    start = time.process_time()
    result = sensitivity.sensitivities(line400.system, ("Cn",), ("modes",))
    spent = time.process_time() - start
    assert len(derivatives) <= 40, f"{len(derivatives)} symbolic derivatives (before: one per entry, 6 n)"
    assert spent < 20.0, f"{spent:.1f} s CPU"
    rows = [(m.eigenvalue, m.derivatives["Cn"]) for m in result.modes]
    largest = max(abs(value) for value, _ in rows)
    assert len(rows) == 401
    for value, derivative in rows:  # every eigenvalue is -k/Cn: d lambda/d Cn = -lambda/Cn
        assert derivative == pytest.approx(-value / CN, rel=1e-6, abs=1e-9 * largest / CN)


def test_inspect_of_40_orifices_is_in_budget_with_each_local_estimate(tmp_path, capsys, monkeypatch):
    import sympy

    from ehspcs_sym.analysis import stiffness

    path = tmp_path / "orif40.toml"
    path.write_text(chain(40, "orif40", "orifice"))
    inside, derivatives = [], []
    notes, diff = stiffness.regularisation_notes, sympy.diff

    def counted_diff(*args, **kwargs):
        if inside:
            derivatives.append(None)
        return diff(*args, **kwargs)

    def counted_notes(*args, **kwargs):
        inside.append(None)
        try:
            return notes(*args, **kwargs)
        finally:
            inside.pop()

    monkeypatch.setattr(sympy, "diff", counted_diff)
    monkeypatch.setattr(stiffness, "regularisation_notes", counted_notes)
    start = time.process_time()
    assert main(["inspect", str(path)]) == 0
    spent = time.process_time() - start
    out = capsys.readouterr().out
    assert len(derivatives) <= 10 * 41, f"{len(derivatives)} derivatives in the notes (before: 40 x 41^2 for the Hessians)"
    assert spent < 20.0, f"{spent:.1f} s CPU (before: 25 orifices 6.7 s, 50 orifices 70 s)"
    slopes = dict(re.findall(r"nonlinear (L\d+_restriction): conductance d flow/d effort = (\S+) at", out))
    estimates = dict(re.findall(r"  (L\d+_restriction): its eigenvalue \S+ 1/s .*?storages it acts on, (\S+) 1/s\)", out))
    assert len(slopes) == 40 and set(estimates) == set(slopes)
    for name, slope in slopes.items():  # an orifice between two chambers: -g (1/C + 1/C)
        assert float(estimates[name]) == pytest.approx(-float(slope) * 2 / CN, rel=1e-3)


@pytest.mark.parametrize("command", [["analyse", "--points", "5"], ["sensitivity", "--wrt", "Cn"], ["report"]])
def test_a_model_above_the_dense_limit_is_refused_in_one_line(command, tmp_path, capsys, monkeypatch):
    from ehspcs_sym.analysis import linear

    monkeypatch.setattr(linear, "MAX_DENSE_STATES", 20)  # (a model of 2501 states takes long to read alone)
    path = tmp_path / "line20.toml"
    path.write_text(chain(20, "line20"))
    extra = ["--out", str(tmp_path / "report")] if command == ["report"] else []
    assert main([command[0], str(path), *command[1:], *extra]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "of 21 states is refused: above 20 states" in err, err
    assert "inspect --json --sparse" in err
    monkeypatch.setattr(linear, "MAX_DENSE_STATES", 21)
    assert main([command[0], str(path), *command[1:], *extra]) == 0
    capsys.readouterr()
