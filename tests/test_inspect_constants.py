"""``inspect`` gives the constant terms c and d with A, B, C, D: the JSON and the text are the whole model.

``dx/dt = A x + B u + c``, ``y = C x + D u + d`` with ``c = f(x0, u0) - A x0 - B u0``
and ``d = g(x0, u0) - C x0 - D u0`` at the operating point (``docs/outputs.md``).
Oracles: the closed-form rest of a mass on a spring under gravity (``x = -m g / k``),
the compiled state and output equations evaluated at random points (equal to
the JSON's affine model exactly for a linear model, at the point for a nonlinear
one), and the exact linear path (no constants, as its class has none).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from tests.test_affine import WEIGHTED_CUBIC_DAMPER

SPRING_MM = Path(__file__).parent / "data" / "affine" / "spring_g_mm.toml"


def _inspect_json(capsys, *argv: str) -> dict:
    assert main(["inspect", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def _equations(system):
    """f and g of ``system`` as numpy functions of (x, u) at its parameter values."""
    values = {sympy.Symbol(k, real=True): v for k, v in system.graph.parameter_values.items()}
    variables = [*system.state_symbols, *system.input_symbols]
    n = len(system.states)
    f = sympy.lambdify(variables, [e.xreplace(values) for e in system.rhs], "numpy")
    g = sympy.lambdify(variables, [e.xreplace(values) for e in system.outputs], "numpy")
    return (lambda x, u: np.array(f(*x, *u), dtype=float)), (lambda x, u: np.array(g(*x, *u), dtype=float)), n


def test_the_weight_and_the_offset_are_in_the_json(capsys):
    """The weight -m g = -19.62 N in c (the momentum's rate), the offset 3 in d: with them the JSON's model rests
    at x = -m g / k = -0.0981 m, pos_mm = 3 - 98.1; without them (the old JSON) at 0 and 0."""
    data = _inspect_json(capsys, str(SPRING_MM))
    assert data["linear"] is True and data["affine"] is True
    assert data["c"] == [pytest.approx(-2.0 * 9.81, rel=1e-15), 0.0] and data["d"] == [0.0, 0.0, 3.0]
    assert data["symbolic_constants"] == {"c": ["-g*m", "0"], "d": ["0", "0", "3"]}
    A, B, C, D = (np.array(data[k], dtype=float) for k in "ABCD")
    rest = np.linalg.solve(A, -np.array(data["c"]))  # F = 0
    assert rest[1] == pytest.approx(-2.0 * 9.81 / 200.0, rel=1e-12) and rest[0] == pytest.approx(0.0, abs=1e-15)
    y = C @ rest + np.array(data["d"])
    assert y[2] == pytest.approx(3.0 - 1000 * 2.0 * 9.81 / 200.0, rel=1e-12)
    f, g, _ = _equations(compile_model(SPRING_MM))
    rng = np.random.default_rng(7)
    for _ in range(5):  # linear: the affine model is the model, at every point
        x, u = rng.normal(size=2), rng.normal(size=1)
        assert np.allclose(A @ x + B @ u + data["c"], f(x, u), rtol=1e-14, atol=1e-12)
        assert np.allclose(C @ x + D @ u + data["d"], g(x, u), rtol=1e-14, atol=1e-12)
    for key in ("model", "states", "inputs", "outputs", "parameters", "parameter_units", "operating_point", "A", "B",
                "C", "D", "symbolic", "merged", "algebraic_loops"):  # the keys other tools read, as they were
        assert key in data
    assert set(data["symbolic"]) == {"A", "B", "C", "D"}
    sparse = _inspect_json(capsys, str(SPRING_MM), "--sparse")
    assert (sparse["affine"], sparse["c"], sparse["d"]) == (True, data["c"], data["d"])


def test_the_text_lists_the_constant_terms(capsys):
    assert main(["inspect", str(SPRING_MM)]) == 0
    text = capsys.readouterr().out
    assert "constant terms (dx/dt = A x + B u + c, y = C x + D u + d), non-zero entries:\n" in text
    assert "  c[p] = -g*m = -19.62\n" in text and "  d[pos_mm] = 3 = 3\n" in text and "c[x]" not in text


def test_the_latex_has_c_and_d_after_the_matrices(capsys):
    """``--latex`` of the affine model ends with the columns c (the weight -g m on p, none on x) and d (the 3 mm
    offset of pos_mm), as the text lists them; a model without constants has none."""
    assert main(["inspect", str(SPRING_MM), "--latex"]) == 0
    blocks = capsys.readouterr().out.strip().split("\n\n")
    assert [block.split(" = ")[0] for block in blocks] == ["A", "B", "C", "D", "c", "d"]
    assert blocks[4] == r"c = \begin{bmatrix}- g m\\0\end{bmatrix}"
    assert blocks[5] == r"d = \begin{bmatrix}0\\0\\3\end{bmatrix}"
    assert main(["inspect", "ehspcs", "--latex"]) == 0
    out = capsys.readouterr().out
    assert [block.split(" = ")[0] for block in out.strip().split("\n\n")] == ["A", "B", "C", "D"]


def test_a_nonlinear_model_at_an_operating_point_is_its_first_order_model(tmp_path, capsys):
    """The cubic damper carrying a weight, linearised at p = 1.5, F = 0.25: A x0 + B u0 + c = f(x0, u0), and the
    first-order model's error at a nearby point is second order."""
    path = tmp_path / "cubic.toml"
    path.write_text(WEIGHTED_CUBIC_DAMPER)
    data = _inspect_json(capsys, str(path), "--at", "p=1.5", "--at", "F=0.25")
    assert data["linear"] is False and data["affine"] is True
    f, g, _ = _equations(compile_model(path))
    A, B, C, D = (np.array(data[k], dtype=float) for k in "ABCD")
    x0, u0 = np.array([1.5]), np.array([0.25])
    assert A @ x0 + B @ u0 + data["c"] == pytest.approx(f(x0, u0), rel=1e-14)
    assert C @ x0 + D @ u0 + data["d"] == pytest.approx(g(x0, u0), rel=1e-14)
    for step in (1e-2, 1e-3):
        x = x0 + step
        assert abs((A @ x + B @ u0 + data["c"] - f(x, u0))[0]) < 10 * step**2
    at_zero = _inspect_json(capsys, str(path))  # at the zero point: c = f(0, 0), the weight alone
    assert at_zero["c"] == [5.0] and at_zero["d"] == [0.0]


def test_a_model_without_constants_says_so_on_both_paths(capsys):
    """The paper's model (the exact linear path) and the same by the general path: affine false, zeros."""
    from ehspcs_sym.cli import _inspect_output, _inspect_options, build_parser

    data = _inspect_json(capsys, "ehspcs")
    system = compile_model("ehspcs")
    assert data["affine"] is False and data["c"] == [0.0] * len(system.states) and data["d"] == [0.0] * len(system.output_names)
    args = build_parser().parse_args(["inspect", "ehspcs", "--json"])
    options = _inspect_options(args)
    assert _inspect_output(args, options, fast=False).stdout == _inspect_output(args, options, fast=True).stdout
