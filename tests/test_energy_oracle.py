"""An independent oracle for the energy analysis.

- Stage powers, losses and stored energy (``power_samples``: stage
  expressions and the generated C) against a causality-free numeric
  assembly of the bond graph (``tests/test_numeric_assembly.py``): every
  junction constraint and constitutive law as rows of one linear system in
  all bond efforts and flows, solved with numpy at sampled states; the stage
  definitions ``e(X)*f(Y)`` of the model file are then evaluated on its
  efforts and flows, the losses as ``e*f`` of each R, and the stored energy
  as ``q^2/(2C) + p^2/(2I)``.
- The FMU against scipy's ``solve_ivp`` Radau: in ``tests/test_fmu.py``.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import sympy

from ehspcs_sym.analysis.energy import power_samples
from ehspcs_sym.graph import ElementKind, make_symbol
from ehspcs_sym.pipeline import compile_model
from tests.test_numeric_assembly import assemble_bonds

LOSSY = {"B_m": 0.01, "B_p": 2e-3, "B": 300.0, "k_ep": 1e-13, "R_w": 2.0}


def _port_values(graph, efforts, flows) -> dict[sympy.Symbol, float]:
    """``e(X)``/``f(X)`` of the model's expressions: a one-port's bond, or a junction's common variable."""
    table = {}
    for element in graph.elements:
        bond = graph.bonds_of[element.name][0]  # at a junction the common variable is the same on every bond
        table[sympy.Symbol(f"e({element.name})", real=True)] = efforts[bond.index]
        table[sympy.Symbol(f"f({element.name})", real=True)] = flows[bond.index]
    return table


def _assembled_powers(system, state: dict, inputs: dict) -> dict[str, float]:
    graph = system.graph
    efforts, flows = assemble_bonds(graph, state, inputs)
    table = _port_values(graph, efforts, flows)
    table.update({make_symbol(k): v for k, v in {**graph.parameter_values, **state, **inputs}.items()})
    found = {f"P_{stage.name}": float(stage.expression.xreplace(table)) for stage in graph.stages}
    components = {e.name: e.component or "other" for e in graph.elements}
    for element in graph.elements:
        if element.kind is ElementKind.R:
            (bond,) = graph.bonds_of[element.name]
            key = f"P_loss_{components[element.name]}"
            found[key] = found.get(key, 0.0) + efforts[bond.index] * flows[bond.index]
    energy = 0.0
    for element in graph.storages:
        constant = float(element.law.linear_value.xreplace({make_symbol(k): v for k, v in graph.parameter_values.items()}))
        energy += state[element.state] ** 2 / (2 * constant)
    found["H"] = energy
    return found


def test_stage_powers_losses_and_stored_energy_equal_the_numeric_assembly():
    system = compile_model(parameters=LOSSY)
    rng = np.random.default_rng(11)
    scale = {"P1": 1e-2, "P2": 1e-3, "V1": 1e-4, "P3": 1e-3, "V2": 1e-8, "V3": 1e-8, "P4": 1.0, "V4": 1e-8, "V5": 1e-8, "x": 1e-3}
    samples = 12
    states = np.array([[rng.normal() * scale.get(s.name, 1e-3) for s in system.states] for _ in range(samples)])
    inputs = np.column_stack([rng.uniform(-380, 380, samples), rng.uniform(-5e4, 5e4, samples)])
    trajectory = SimpleNamespace(states=states, inputs=inputs, t=np.arange(samples) * 1e-4)
    ours = power_samples(system, trajectory)
    names = [s.name for s in system.states]
    expected = [_assembled_powers(system, dict(zip(names, x)), dict(zip(system.inputs, u))) for x, u in zip(states, inputs)]
    assert set(ours) == set(expected[0]) and {"P_electric_input", "P_pmsm_output", "P_pump_output", "P_cylinder_output"} <= set(ours)
    for key in ours:
        reference = np.array([row[key] for row in expected])
        np.testing.assert_allclose(ours[key], reference, rtol=1e-9, atol=1e-12 * np.abs(reference).max(), err_msg=key)
        assert np.abs(reference).max() > 0, key  # every quantity is exercised
