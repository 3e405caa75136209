"""Merged storages against an independent oracle: the same graph with every dependent storage joined
through a small series resistor, so that every storage has integral causality and nothing is merged.

As that resistance eps goes to 0 the regularised model's slow eigenvalues tend to the merged model's, the
error falling in proportion to eps (measured on these graphs: about 1e-5, 1e-6, 1e-7 relative at eps =
1e-5, 1e-6, 1e-7, until the fast modes' 1/eps conditioning takes over near 1e-9).  The graphs are random
chains of TF and GY two-ports, each onto a 0- or 1-junction carrying one to three C or I (the merged
groups) and a resistor, values 1e-3 and 1 apart.  A merge that lost or doubled a term is off by far more.
"""

from __future__ import annotations

import random

import numpy as np
import pytest

from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise

EPS = 1e-7


def _chain(seed: int, eps: float | None = None) -> str:
    """The graph of ``seed``; with ``eps`` each storage after the first on a junction sits behind a resistor
    (resistance eps before a C, conductance eps before an I)."""
    rng = random.Random(seed)
    n = rng.randint(1, 4)
    bonds = ["Us -> j0", "j0 -> R0", "j0 -> I0"]
    params = {"R0": 1.0, "L0": rng.choice((1e-3, 1.0))}
    elements = {"Us": 'kind = "Se", input = "U"', "j0": 'kind = "1"', "R0": 'kind = "R", value = "R0"',
                "I0": 'kind = "I", value = "L0", state = "p0"'}
    previous, previous_is_one = "j0", True
    for k in range(n):
        kind = rng.choice(["TF", "GY"])
        params[f"r{k}"] = rng.uniform(0.3, 3.0)
        elements[f"t{k}"] = f'kind = "{kind}", value = "r{k}"'
        node_is_one = previous_is_one if kind == "GY" else not previous_is_one
        node = f"n{k}"
        elements[node] = f'kind = "{"1" if node_is_one else "0"}"'
        bonds += [f"{previous} -> t{k}", f"t{k} -> {node}"]
        storage = "I" if node_is_one else "C"
        for m in range(rng.randint(1, 3)):
            name = f"S{k}_{m}"
            params[f"v{k}_{m}"] = rng.choice((1e-3, 1.0)) * rng.uniform(0.5, 2.0)
            if eps is not None and m > 0:
                params[f"e{k}_{m}"] = eps if storage == "C" else 1 / eps
                elements[f"x{k}_{m}"] = f'kind = "{"0" if node_is_one else "1"}"'
                elements[f"RR{k}_{m}"] = f'kind = "R", value = "e{k}_{m}"'
                bonds += [f"{node} -> x{k}_{m}", f"x{k}_{m} -> RR{k}_{m}", f"x{k}_{m} -> {name}"]
            else:
                bonds.append(f"{node} -> {name}")
            elements[name] = f'kind = "{storage}", value = "v{k}_{m}", state = "{"p" if node_is_one else "q"}{k}_{m}"'
        params[f"g{k}"] = rng.uniform(0.5, 5.0)
        elements[f"G{k}"] = f'kind = "R", value = "g{k}"'
        bonds.append(f"{node} -> G{k}")
        previous, previous_is_one = node, node_is_one
    return ('format = "ehspcs-bondgraph/1"\nname = "chain"\nbonds = [' + ", ".join(f'"{b}"' for b in bonds) + "]\n"
            "[parameters]\n" + "".join(f"{k} = {v!r}\n" for k, v in params.items())
            + '[inputs]\nU = { unit = "V" }\n[elements]\n' + "".join(f"{k} = {{ {v} }}\n" for k, v in elements.items())
            + '[outputs]\ny = "f(I0)"\n')


def _eigenvalues(text: str) -> np.ndarray:
    system = compile_graph(parse_model(text, "chain.toml"))
    return np.linalg.eigvals(linearise(system).numeric(system.graph.parameter_values).A)


def _worst(merged: np.ndarray, regularised: np.ndarray) -> float:
    slow = np.array(sorted(regularised, key=abs)[:len(merged)])
    return max(float(np.min(np.abs(slow - m))) / max(abs(m), 1e-3) for m in merged)


@pytest.mark.parametrize("seed", range(12))
def test_merged_groups_are_the_limit_of_the_regularised_graph(seed):
    merged = _eigenvalues(_chain(seed))
    regularised = _eigenvalues(_chain(seed, EPS))
    assert len(regularised) > len(merged) or _chain(seed) == _chain(seed, EPS)
    assert _worst(merged, regularised) < 1e-4


def test_the_oracle_sees_a_wrong_merge():
    """A merged model whose second storage on a junction is 1 % off is far from the regularised limit."""
    seed = next(s for s in range(12) if _chain(s) != _chain(s, EPS))
    text = _chain(seed)
    line = next(line for line in text.splitlines() if line.startswith("v") and "_1 = " in line)
    name, value = line.split(" = ")
    wrong = text.replace(line, f"{name} = {float(value) * 1.01!r}")
    assert _worst(_eigenvalues(wrong), _eigenvalues(_chain(seed, EPS))) > 1e-3
