"""A free resistor whose preferred causality conflicts is given the other one, undoing exactly the first try.

:meth:`_Assignment.fix_either` undoes a failed try by freeing the bonds it
assigned (linear in what it assigned).  The oracle is the plain way of
doing it, a copy of every stroke taken before the try and put back after a
conflict, run on the same random junction structures (sources, resistors,
storages on 0- and 1-junctions, loops included); both must give the same
strokes, the same derivative storages and assumed resistors, or the same
error.  The test counts the conflicts it met, so it cannot pass without
exercising the undo.
"""

from __future__ import annotations

import random
from collections import deque

import ehspcs_sym.causality as causality
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.model.format import parse_model


def _random_model(rng: random.Random) -> str:
    junctions = [f"J{k}" for k in range(rng.randint(2, 5))]
    kinds = {j: rng.choice("01") for j in junctions}
    bonds = []
    for k in range(1, len(junctions)):
        a, b = junctions[rng.randrange(k)], junctions[k]
        bonds.append((a, b) if rng.random() < 0.5 else (b, a))
    bonds += [tuple(rng.sample(junctions, 2)) for _ in range(rng.randint(0, 2))]
    elements = [f'{j} = {{ kind = "{kinds[j]}" }}' for j in junctions]
    elements.append(f'S = {{ kind = "{rng.choice(["Se", "Sf"])}", input = "u" }}')
    bonds.append(("S", rng.choice(junctions)))
    for k in range(rng.randint(2, 5)):
        elements.append(f'R{k} = {{ kind = "R", value = "r" }}')
        bonds.append((rng.choice(junctions), f"R{k}"))
    for k in range(rng.randint(0, 2)):
        kind = rng.choice("CI")
        elements.append(f'{kind}{k} = {{ kind = "{kind}", value = "r", state = "x{kind}{k}" }}')
        bonds.append((rng.choice(junctions), f"{kind}{k}"))
    return "\n".join([
        'format = "ehspcs-bondgraph/1"', 'name = "m"',
        "bonds = [" + ", ".join(f'"{a} -> {b}"' for a, b in bonds) + "]",
        "[parameters]", "r = 2.0", "[inputs]", "u = {}", "[elements]", *elements,
    ])


def _outcome(graph):
    try:
        result = causality.assign_causality(graph)
    except EhspcsError as error:
        return str(error)
    return result.strokes, result.derivative_storages, result.assumed_resistors


def test_undo_of_a_conflicting_try_equals_restoring_a_copy(monkeypatch):
    rng = random.Random(20261213)
    graphs = []
    for _ in range(120):
        try:
            graphs.append(parse_model(_random_model(rng), "m.toml"))
        except EhspcsError:
            continue
    fast = [_outcome(g) for g in graphs]

    conflicts = []

    def copy_and_restore(self, element, prefer_effort):
        saved = list(self.setter)
        try:
            self.fix(element, sets_effort=prefer_effort)
            self.propagate()
        except causality.CausalityError:
            conflicts.append(element)
            self.setter, self.queue = saved, deque()
            self.fix(element, sets_effort=not prefer_effort)
            self.propagate()

    monkeypatch.setattr(causality._Assignment, "fix_either", copy_and_restore)
    assert [_outcome(g) for g in graphs] == fast
    assert len(graphs) > 80 and len(conflicts) > 5  # the undo was exercised
