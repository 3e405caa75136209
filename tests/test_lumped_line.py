"""The N-lump hydraulic line (N = 100, 200 states) equals its derivation by hand.

Lump k: a capacitance C_l (volume V_k, pressure p_k = V_k / C_l) on a
0-junction, then a 1-junction carrying the flow q_k = G_k / I_l through an
inertance I_l (momentum G_k) and a resistance R_l on to lump k + 1; the
source Q_in feeds lump 1 and the last lump drains through R_t.  The
0-junctions give ``dV_k/dt = q_(k-1) - q_k`` (``q_0 = Q_in``), the
1-junctions ``dG_k/dt = p_k - R_l q_k - p_(k+1)`` and, for the last lump,
``dG_N/dt = p_N - (R_l + R_t) q_N``; the output is ``p_end = p_N``.
"""

from __future__ import annotations

import numpy as np
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise

LUMPS = 100


def _by_hand(lumps: int) -> dict[str, dict[tuple[str, str], sympy.Expr]]:
    C, I, R, Rt = (make_symbol(n) for n in ("C_l", "I_l", "R_l", "R_t"))
    A, B = {}, {("V1", "Q_in"): sympy.Integer(1)}
    for k in range(1, lumps + 1):
        if k > 1:
            A[(f"V{k}", f"G{k - 1}")] = 1 / I
        A[(f"V{k}", f"G{k}")] = -1 / I
        A[(f"G{k}", f"V{k}")] = 1 / C
        if k < lumps:
            A[(f"G{k}", f"V{k + 1}")] = -1 / C
            A[(f"G{k}", f"G{k}")] = -R / I
        else:
            A[(f"G{k}", f"G{k}")] = -(R + Rt) / I
    return {"A": A, "B": B, "C": {("p_end", f"V{lumps}"): 1 / C}, "D": {}}


def test_line_of_100_lumps_equals_the_hand_derivation():
    system = compile_graph(parse_model(lumped_line_model(LUMPS), "line.toml"))
    space = linearise(system)
    assert space.states == tuple(name for k in range(1, LUMPS + 1) for name in (f"V{k}", f"G{k}"))
    assert space.linear and space.inputs == ("Q_in",) and space.outputs == ("p_end",)
    rows = {"A": space.states, "B": space.states, "C": space.outputs, "D": space.outputs}
    cols = {"A": space.states, "B": space.inputs, "C": space.states, "D": space.inputs}
    expected = _by_hand(LUMPS)
    for name in "ABCD":
        derived = {(rows[name][r], cols[name][c]): v for (r, c), v in space.entries[name].items()}
        assert derived.keys() == expected[name].keys(), name
        for key, value in derived.items():
            assert sympy.cancel(value - expected[name][key]) == 0, (name, key, value)
    # and the numbers: the sparse matrices at the model's values against the hand formulas
    values = system.graph.parameter_values
    numeric = space.numeric_sparse(values)
    numbers = {make_symbol(n): v for n, v in values.items()}
    for name in "ABCD":
        dense = np.zeros(space.shape(name))
        for (row, col), value in expected[name].items():
            dense[rows[name].index(row), cols[name].index(col)] = float(value.xreplace(numbers))
        np.testing.assert_allclose(getattr(numeric, name).toarray(), dense, rtol=1e-14, atol=0, err_msg=name)
