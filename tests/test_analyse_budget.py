"""``analyse`` of a model whose exact characteristic polynomial is over its budget: decided in double precision,
said so, and still right (the modes against the closed form of a uniform line)."""

from __future__ import annotations

import numpy as np

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.analysis.zero_modes import EXACT_POLYNOMIAL_BUDGET, ExactMatrices
from ehspcs_sym.statespace import linearise

LUMPS = 70  # 140 states, above EXACT_POLYNOMIAL_STATES: 13.6 s CPU before the bound, 1.8 s after


def test_a_line_over_the_polynomial_budget_is_analysed_in_double_precision_and_says_so(tmp_path):
    """``ehspcs-gen analyse --json`` (a process of its own: the CLI's one BLAS thread) of a 140-state line."""
    import json
    import subprocess
    import sys

    path = tmp_path / "line.toml"
    path.write_text(lumped_line_model(LUMPS))
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "analyse", str(path), "--set", "R_t=0", "--json",
                          "--freq", "10"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert result["zero_eigenvalues_path"] == "double precision"
    assert "ehspcs-gen: note: the zero eigenvalues" in run.stderr and "140-state" in run.stderr
    # the closed form (R_t = 0): (I s + R) C s = -4 cos^2(j pi / (2N + 1)), j = 1..N
    R, I, C = 1e8, 5e6, 1e-13
    mu = 4 * np.cos(np.arange(1, LUMPS + 1) * np.pi / (2 * LUMPS + 1)) ** 2 / (I * C)
    root = np.sqrt((R / (2 * I)) ** 2 - mu + 0j)
    expected = np.concatenate([-R / (2 * I) + root, -R / (2 * I) - root])
    found = np.array([complex(m["eigenvalue_re"], m["eigenvalue_im"]) for m in result["modes"]])
    expected, found = expected[np.argsort(expected.imag)], found[np.argsort(found.imag)]  # all damped alike: by frequency
    np.testing.assert_allclose(found, expected, rtol=1e-9)
    assert abs(result["dc_gain"] - R) <= 1e-9 * R  # p_end / Q_in at rest: the last lump's R


def test_the_budget_keeps_small_models_exact():
    from tests.conftest import compile_text

    system = compile_text(lumped_line_model(10))
    exact = ExactMatrices.of(linearise(system), system.graph.parameter_values)
    assert exact.polynomial_cost <= EXACT_POLYNOMIAL_BUDGET and exact.numeric_note() is None
    assert exact.characteristic_polynomial() is not None

