"""Which parts of a model have events to state (end stops, relief and check valves), read from its structure.

A part is a ``[components]`` instance of its type (:attr:`~ehspcs_sym.graph.BondGraph.components`), never a
parameter or an output of some name: a model with a parameter ``stroke`` and no ``end_stop`` has no stops,
and one with an ``end_stop`` instance has them whatever its parameters are called.  Each part is measured on
its own elements and bonds, with its own parameters by their expanded names (``stops_stroke``, or the model
parameter an instance names, as the rig's ``stroke``):

* an **end stop** (:mod:`~ehspcs_sym.components.end_stop`) by the state of its spring, the rod position it
  integrates (0 at mid-stroke), against ``+-stroke/2`` and its contact width ``w``;
* a **relief valve** (:mod:`~ehspcs_sym.components.relief_valve`) by the effort of its valve's bond, the
  pressure difference ``dp`` from its port ``a`` to ``b`` that its law opens on, against ``p_set``;
* a **check valve** (:mod:`~ehspcs_sym.components.check_valve`) by the effort of the bond of its port ``b``
  (the protected node: the bond out of its junction to the rest of the model), its pressure.

A valve whose ports both lead to elements of a ``hydraulic_cylinder`` instance guards the cylinder's chambers
(the rig's cross-port reliefs and anti-cavitation checks), and is said so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import BondGraph, ComponentInstance
from ehspcs_sym.lambdified import lambdified


@dataclass(frozen=True)
class StopPart:
    """An ``end_stop`` instance and the state that is its rod position (None: its spring has no state of its own)."""

    instance: ComponentInstance
    state: str | None


@dataclass(frozen=True)
class ValvePart:
    """A relief or check valve instance, the bond whose effort it is read by, and whether it sits on the
    cylinder's chambers."""

    instance: ComponentInstance
    bond: int
    chambers: bool


@dataclass(frozen=True, eq=False)
class MachineParts:
    """The stops and valves of one model structure, with the efforts their valves are read by, lambdified once
    (arguments: the states and inputs of a sample, then the parameters in :attr:`SymbolicSystem.parameters`
    order)."""

    stops: tuple[StopPart, ...]
    reliefs: tuple[ValvePart, ...]
    checks: tuple[ValvePart, ...]
    functions: dict  # bond index -> its effort, lambdified (absent: not a function of the states, inputs, parameters)

    def efforts(self, system: SymbolicSystem, trajectory, bond: int) -> np.ndarray | None:
        """The effort of ``bond`` at every sample of ``trajectory`` (None where it cannot be evaluated)."""
        function = self.functions.get(bond)
        if function is None:
            return None
        rows = np.column_stack([trajectory.states, trajectory.inputs]).T
        parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
        return np.broadcast_to(np.asarray(function(rows, parameters), dtype=float), (len(trajectory.t),)).copy()


def machine_parts(system: SymbolicSystem) -> MachineParts:
    """The end stops, relief valves and check valves of ``system``'s structure (see the module's rules)."""
    graph = system.graph
    states = {s.name for s in system.states}
    stops = []
    for instance in graph.instances_of("end_stop"):
        spring = graph.element.get(instance.element("spring"))
        stops.append(StopPart(instance, spring.state if spring is not None and spring.state in states else None))
    reliefs = tuple(part for part in (_relief(graph, i) for i in graph.instances_of("relief_valve")) if part)
    checks = tuple(part for part in (_check(graph, i) for i in graph.instances_of("check_valve")) if part)
    variables = [*system.state_symbols, *system.input_symbols]
    known = set(variables) | set(system.parameter_symbols)
    functions = {}
    for part in (*reliefs, *checks):
        effort = system.efforts[part.bond]
        if isinstance(effort, sympy.Basic) and effort.free_symbols <= known:
            functions[part.bond] = lambdified([variables, system.parameter_symbols], effort, "numpy")
    return MachineParts(tuple(stops), reliefs, checks, functions)


def _relief(graph: BondGraph, instance: ComponentInstance) -> ValvePart | None:
    """The relief valve's part: the bond of its valve (whose effort is ``dp``, a to b); on the chambers when both
    its ports lead to the cylinder's."""
    junction, valve = instance.element("flow"), instance.element("valve")
    bonds = graph.bonds_of.get(valve, ())
    ports = [b for b in graph.bonds_of.get(junction, ()) if b.other_end(junction) != valve]
    if len(bonds) != 1:
        return None
    return ValvePart(instance, bonds[0].index, _on_cylinder(graph, [b.other_end(junction) for b in ports]))


def _check(graph: BondGraph, instance: ComponentInstance) -> ValvePart | None:
    """The check valve's part: the bond of its port ``b``, out of its junction to the protected node; on a
    chamber when that node is the cylinder's."""
    junction, valve = instance.element("flow"), instance.element("valve")
    out = [b for b in graph.bonds_of.get(junction, ()) if b.tail == junction and b.head != valve]
    if len(out) != 1:
        return None
    return ValvePart(instance, out[0].index, _on_cylinder(graph, [out[0].head]))


def _on_cylinder(graph: BondGraph, names: list[str]) -> bool:
    """Whether every one of the elements ``names`` came from a ``hydraulic_cylinder`` instance."""
    cylinders = {c.name for c in graph.instances_of("hydraulic_cylinder")}
    return bool(names) and all(graph.element[name].component in cylinders for name in names)
