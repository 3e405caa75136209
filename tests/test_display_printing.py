"""inspect's symbolic matrices print each distinct entry once, and every entry as ``str`` prints it.

Oracle: ``str`` of the state space's own entry at each coordinate, and the dense form against the sparse one.
"""

from __future__ import annotations

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.display import inspect_json
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import MATRIX_NAMES, linearise


def test_every_symbolic_entry_is_its_own_text():
    system = compile_graph(parse_model(lumped_line_model(12), "line.toml"))
    space = linearise(system)
    values = system.graph.parameter_values
    sparse = inspect_json(system, space, space.numeric_sparse(values), sparse=True)["symbolic"]
    dense = inspect_json(system, space, space.numeric(values))["symbolic"]
    shared, printed = 0, 0
    for name in MATRIX_NAMES:
        entries = space.entries[name]
        coordinates = list(zip(sparse[name]["row"], sparse[name]["col"]))
        assert sorted(coordinates) == sorted(entries)
        for (r, c), text in zip(coordinates, sparse[name]["val"]):
            assert text == str(entries[(r, c)]) == dense[name][r][c]
        shared += len(entries) - len(set(sparse[name]["val"]))
        printed += len(entries)
    assert printed == 5 * 12 and shared > 0  # the line repeats its entries: the shared printing is exercised
