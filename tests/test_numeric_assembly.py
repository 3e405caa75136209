"""The derived f(x, u) equals an independent numeric assembly of the bond graph.

The assembly below ignores causality altogether: it writes every junction
constraint and every constitutive law as rows of one linear system in all
bond efforts and flows, solves it with numpy at a given state, and reads the
storage rates off the solution.  It shares nothing with the library but the
parsed graph.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import sympy

from ehspcs_sym.graph import BondGraph, ElementKind, effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.pipeline import compile_graph, compile_model
from tests.test_textbook import DC_MOTOR, QUARTER_CAR, RC_LOOP, RLC
from ehspcs_sym.model.format import parse_model


def _value(expression, parameters):
    return float(expression.xreplace({make_symbol(k): v for k, v in parameters.items()}))


def assemble_bonds(graph: BondGraph, state: dict[str, float], inputs: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """Solve all 2*nbonds bond variables from junction and element equations; return (efforts, flows)."""
    nb = len(graph.bonds)
    rows, rhs = [], []

    def row(entries, value=0.0):
        line = np.zeros(2 * nb)
        for (kind, bond), coefficient in entries.items():
            line[bond if kind == "e" else nb + bond] += coefficient
        rows.append(line)
        rhs.append(value)

    params = graph.parameter_values
    for element in graph.elements:
        bonds = graph.bonds_of[element.name]
        kind = element.kind
        if kind.is_junction:
            common, summed = ("e", "f") if kind is ElementKind.ZERO else ("f", "e")
            for bond in bonds[1:]:
                row({(common, bond.index): 1.0, (common, bonds[0].index): -1.0})
            row({(summed, b.index): float(b.sign_at(element.name)) for b in bonds})
            continue
        if kind.is_two_port:
            port1, port2 = graph.ports(element.name)
            r = _value(element.value, params)
            if kind is ElementKind.TF:
                row({("e", port1.index): 1.0, ("e", port2.index): -r})
                row({("f", port2.index): 1.0, ("f", port1.index): -r})
            else:
                row({("e", port1.index): 1.0, ("f", port2.index): -r})
                row({("e", port2.index): 1.0, ("f", port1.index): -r})
            continue
        (bond,) = bonds
        i = bond.index
        if kind.is_source:
            value = inputs[element.input] if element.input else _value(element.value, params)
            row({("e" if kind is ElementKind.SE else "f", i): 1.0}, value)
        elif kind is ElementKind.C:
            row({("e", i): 1.0}, state[element.state] / _value(element.law.linear_value, params))
        elif kind is ElementKind.I:
            row({("f", i): 1.0}, state[element.state] / _value(element.law.linear_value, params))
        elif element.law.linear_value is not None:
            row({("e", i): 1.0, ("f", i): -_value(element.law.linear_value, params)})
        else:  # a law out = c * own, linear in its own variable
            law = element.law
            own = flow_symbol(element.name) if law.output.value == "effort" else effort_symbol(element.name)
            coefficient = _value(sympy.cancel(law.expression / own), params)
            out, other = ("e", "f") if law.output.value == "effort" else ("f", "e")
            row({(out, i): 1.0, (other, i): -coefficient})
    solution = np.linalg.solve(np.array(rows), np.array(rhs))
    return solution[:nb], solution[nb:]


def assemble_rates(graph: BondGraph, state: dict[str, float], inputs: dict[str, float]) -> dict[str, float]:
    """dq/dt (a C's flow) and dp/dt (an I's effort) from :func:`assemble_bonds`."""
    efforts, flows = assemble_bonds(graph, state, inputs)
    rates = {}
    for element in graph.storages:
        (bond,) = graph.bonds_of[element.name]
        rates[element.state] = flows[bond.index] if element.kind is ElementKind.C else efforts[bond.index]
    return rates


def derived_rates(system, state, inputs):
    values = {make_symbol(k): v for k, v in {**system.graph.parameter_values, **state, **inputs}.items()}
    return {s.name: float(r.xreplace(values)) for s, r in zip(system.states, system.rhs) if s.element}


PLAIN = Path(__file__).parent / "data" / "models" / "ehspcs_eq15_plain.toml"


@pytest.mark.parametrize("text", [RLC, QUARTER_CAR, DC_MOTOR, RC_LOOP, None, PLAIN], ids=["rlc", "quarter_car", "dc_motor", "rc_loop", "ehspcs", "ehspcs_plain"])
def test_derived_rates_equal_the_numeric_assembly(text):
    if isinstance(text, Path):
        system = compile_model(text)
    else:
        system = compile_model(parameters={"B_m": 0.01, "B": 300.0, "k_ep": 1e-13}) if text is None else compile_graph(parse_model(text, "t.toml"))
    rng = np.random.default_rng(7)
    for _ in range(5):
        state = {s.name: float(rng.normal()) * 1e-3 for s in system.states}
        inputs = {name: float(rng.normal()) * 100 for name in system.inputs}
        expected = assemble_rates(system.graph, state, inputs)
        derived = derived_rates(system, state, inputs)
        scale = max(abs(v) for v in expected.values())
        for name, value in expected.items():
            assert derived[name] == pytest.approx(value, rel=1e-9, abs=1e-9 * scale), name


def test_bond_powers_balance_at_every_junction():
    """Power is conserved at junctions, TFs and GYs: sum of sign*e*f over their bonds is zero."""
    system = compile_model()
    graph = system.graph
    for element in graph.elements:
        if element.kind.is_junction or element.kind.is_two_port:
            net = sympy.Add(*(
                b.sign_at(element.name) * system.efforts[b.index] * system.flows[b.index]
                for b in graph.bonds_of[element.name]
            ))
            assert sympy.simplify(sympy.expand(net)) == 0, element.name
