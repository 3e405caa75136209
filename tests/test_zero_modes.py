"""Zero eigenvalues are confirmed against the exact matrix; extreme values are refused, not shown as 0.

The oracle is independent of the double-precision rule: the nullity of the
symbolic A over the rationals (its entries evaluated exactly at the values)
and its eigenvalues at 100 digits by mpmath.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mpmath
import pytest
import sympy

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.zero_modes import exact_nullity, numerical_nullity, structural_nullity
from ehspcs_sym.analysis.linear import BalancedSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.pipeline import compile_model

RLC = Path(__file__).parent / "data" / "textbook" / "rlc.toml"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *args], capture_output=True, text=True, timeout=240)


def _exact_eigenvalues(setting: dict[str, float]) -> list[complex]:
    point = linearise_at(None, setting)
    n = len(point.space.states)
    values = {make_symbol(k): sympy.Rational(v) for k, v in point.parameters.items()}
    with mpmath.workdps(100):
        matrix = mpmath.zeros(n, n)
        for (r, c), entry in point.space.entries["A"].items():
            exact = sympy.Rational(entry.xreplace(values))
            matrix[r, c] = mpmath.mpf(exact.p) / exact.q
        return sorted((complex(e) for e in mpmath.eig(matrix, left=False, right=False)), key=abs)


def test_the_paper_model_has_two_exact_zero_modes_and_the_rule_finds_them():
    system = compile_model()
    point = linearise_at(system)
    balanced = BalancedSystem.of(point.numeric)
    # x is a pure integrator (structural); the conserved oil volume is a cancellation (exact only)
    assert structural_nullity(point.numeric.A) == 1
    assert exact_nullity(point.space, point.parameters) == 2
    assert numerical_nullity(balanced.A, balanced.rank_tolerance) == 2


@pytest.mark.parametrize("setting", [{"C_a": 1e-12}, {"C_a": 1e300}, {"R_p": 1e300}])
def test_extreme_but_resolvable_values_give_the_eigenvalues_of_100_digit_arithmetic(setting):
    name, value = next(iter(setting.items()))
    run = _cli("analyse", "--set", f"{name}={value}", "--json")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    found = sorted((complex(m["eigenvalue_re"], m["eigenvalue_im"]) for m in json.loads(run.stdout)["modes"]), key=abs)
    exact = _exact_eigenvalues(setting)
    assert [z == 0 for z in found] == [abs(e) < 1e-60 for e in exact]
    for got, want in zip(found, exact):
        if want != 0 and abs(want) > 1e-60:
            assert abs(got - want) <= 1e-7 * abs(want), (got, want)


@pytest.mark.parametrize("command", [["analyse"], ["sensitivity", "--wrt", "R_w"]])
@pytest.mark.parametrize("setting", ["C_a=1e-300", "C_k=1e-200"])
def test_modes_beyond_double_precision_are_refused_in_one_line(command, setting):
    run = _cli(*command, "--set", setting)
    assert run.returncode == 2, run.stdout[-400:]
    lines = run.stderr.splitlines()
    assert len(lines) == 1 and "Warning" not in run.stderr, run.stderr
    assert "more than double precision resolves" in lines[0] and "A has 2 zero eigenvalues exactly" in lines[0], lines[0]
    assert run.stdout == ""


def test_a_resonance_near_the_top_of_the_double_range_is_analysed_and_its_plot_refused():
    run = _cli("analyse", str(RLC), "--set", "C=1e-300", "--json")
    assert run.returncode == 0 and run.stderr == "", run.stderr
    modes = json.loads(run.stdout)["modes"]
    # R = 10, L = 0.5: lambda = -R/2L +- j/sqrt(LC), exactly
    assert sorted(abs(m["eigenvalue_im"]) for m in modes) == pytest.approx([2**0.5 * 1e150] * 2, rel=1e-12)
    assert all(m["eigenvalue_re"] == pytest.approx(-10.0, rel=1e-6) for m in modes)


def test_its_step_plot_is_refused_in_one_line(tmp_path):
    target = tmp_path / "plot.png"
    run = _cli("analyse", str(RLC), "--set", "C=1e-300", "--plot", str(target))
    assert run.returncode == 2 and len(run.stderr.splitlines()) == 1, run.stderr
    assert "leaves the double range" in run.stderr and not target.exists()


@pytest.mark.parametrize("size, density", [(1, 0.5), (5, 0.2), (11, 0.15), (40, 0.05), (40, 0.3), (200, 0.01)])
def test_the_matching_is_scipys_structural_rank(size, density):
    """``matching_size`` against scipy's ``structural_rank`` on random patterns (empty rows and columns,
    deficient and full structural rank), and ``structural_nullity`` from it."""
    import numpy as np
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import structural_rank

    from ehspcs_sym.analysis.zero_modes import matching_size

    rng = np.random.default_rng(size)
    for _ in range(20):
        pattern = rng.random((size, size)) < density
        expected = int(structural_rank(csr_array(pattern.astype(np.int8))))
        assert matching_size(pattern) == expected
        assert structural_nullity(np.where(pattern, rng.standard_normal((size, size)), 0.0)) == size - expected


def test_a_small_models_structural_count_imports_no_sparse_graph_routines():
    """The report's models are counted without ``scipy.sparse`` (imported for one call, 0.04 s of CPU)."""
    script = ("import sys\nfrom ehspcs_sym.analysis.operating_point import linearise_at\nlinearise_at(None)\n"
              "print([m for m in ('scipy.sparse', 'scipy.sparse.csgraph') if m in sys.modules])")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"
