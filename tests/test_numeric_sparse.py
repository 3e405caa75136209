"""Sparse numeric matrices: the same numbers as the dense ones, memory in proportion to the non-zeros.

The oracle for the values is an independent evaluation of every symbolic
entry by ``xreplace`` and ``evalf`` (not the lambdified path both
:meth:`StateSpace.numeric` and :meth:`StateSpace.numeric_sparse` share).
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.statespace import MATRIX_NAMES, MAX_DENSE_STATES, StateSpace, linearise
from tests import test_textbook as textbook


def _by_evalf(space: StateSpace, values: dict[str, float]) -> dict[str, np.ndarray]:
    numbers = {make_symbol(n): sympy.Float(v, 30) for n, v in values.items()}
    arrays = {}
    for name in MATRIX_NAMES:
        array = np.zeros(space.shape(name))
        for (r, c), entry in space.entries[name].items():
            array[r, c] = float(entry.xreplace(numbers).evalf(30))
        arrays[name] = array
    return arrays


@pytest.mark.parametrize(
    "system",
    [
        pytest.param(lambda: compile_model(), id="ehspcs"),
        pytest.param(lambda: compile_graph(parse_model(lumped_line_model(4), "line.toml")), id="line_4"),
        pytest.param(lambda: compile_graph(parse_model(textbook.QUARTER_CAR, "car.toml")), id="quarter_car"),
    ],
)
def test_sparse_equals_dense_equals_evalf(system):
    system = system()
    space = linearise(system)
    values = system.graph.parameter_values
    dense, sparse, oracle = space.numeric(values), space.numeric_sparse(values), _by_evalf(space, values)
    for name in MATRIX_NAMES:
        assert getattr(sparse, name).shape == getattr(dense, name).shape == oracle[name].shape
        assert np.array_equal(getattr(sparse, name).toarray(), getattr(dense, name)), name
        np.testing.assert_allclose(getattr(dense, name), oracle[name], rtol=1e-13, atol=0, err_msg=name)


def test_sparse_matrices_keep_every_structural_non_zero():
    """An entry that is 0 at these values (a zero resistance) is still listed, as the symbolic one is."""
    system = compile_graph(parse_model(lumped_line_model(3), "line.toml"))
    space = linearise(system)
    sparse = space.numeric_sparse(dict(system.graph.parameter_values, R_l=0.0))
    A = sparse.A.tocoo()
    assert A.nnz == len(space.entries["A"])
    assert sorted(zip(A.row.tolist(), A.col.tolist())) == sorted(space.entries["A"])
    assert (A.data == 0).sum() == 2  # -R_l/I_l of the first two lumps (the last one drains through R_l + R_t)


def test_sparse_numeric_refuses_non_finite_entries_naming_them():
    system = compile_model()
    space = linearise(system)
    with pytest.raises(Exception, match=r"ehspcs.toml: matrix entry [AB]\[\w+, \w+\] (= .* is not a finite real number|does not evaluate|divides by zero|is undefined|is infinite)"):
        space.numeric_sparse(dict(system.graph.parameter_values, I_w=0.0))


def test_sparse_numeric_of_a_large_model_allocates_no_dense_matrix():
    """Above the dense limit, numeric() refuses and numeric_sparse() stays in proportion to the non-zeros."""
    states = 4 * MAX_DENSE_STATES  # dense A alone would be 3.2 GB
    a, b = sympy.symbols("a b", positive=True)
    names = tuple(f"x{k}" for k in range(states))
    entries = {
        "A": {**{(k, k): -a / b for k in range(states)}, **{(k, k + 1): b for k in range(states - 1)}},
        "B": {(0, 0): 1 / b},
        "C": {(0, states - 1): a},
        "D": {},
    }
    space = StateSpace(entries=entries, states=names, inputs=("u",), outputs=("y",))
    tracemalloc.start()
    try:
        sparse = space.numeric_sparse({"a": 2.0, "b": 4.0})
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 20 * 2**20, peak  # about 2 * 20000 entries of a few tens of bytes each
    assert sparse.A.nnz == 2 * states - 1
    assert sparse.A[states - 1, states - 1] == -0.5 and sparse.A[0, 1] == 4.0 and sparse.B[0, 0] == 0.25
    assert sparse.C.shape == (1, states) and sparse.D.shape == (1, 1) and sparse.D.nnz == 0
    with pytest.raises(Exception, match="dense numeric A, B, C, D would take about"):
        space.numeric({"a": 2.0, "b": 4.0})
