"""Sequential causality assignment (SCAP): BondGraph -> CausalGraph.

Each bond gets a causal stroke: one end sets the bond's effort, the other its
flow.  The order is the classical one (Karnopp, Margolis and Rosenberg):

1. sources, whose causality is fixed (an Se sets effort, an Sf flow);
2. storages one by one in model order, each given integral causality (a C
   sets effort from its charge, an I flow from its momentum) unless an
   earlier choice has already forced it: then it is in *derivative*
   causality and the equations stage merges it into the storages it depends
   on;
3. resistors whose law fixes their causality (a nonlinear effort or flow
   law), then the others in the causality their law is written in (an R
   with a resistance sets effort from its flow), or in the other one when
   the preferred one conflicts; this may close algebraic loops;
4. any bond still free (junction structure without storage), arbitrarily.

After every choice the constraints propagate: a 0-junction has exactly one
bond whose far end sets its effort; a 1-junction exactly one bond whose effort
it sets; a TF sets the effort on exactly one of its ports; a GY sets both
efforts or neither.  Two choices that contradict raise a
:class:`~ehspcs_sym.errors.CausalityError` naming the element and bonds.
"""

from __future__ import annotations

import enum
import logging
from collections import deque
from dataclasses import dataclass

from ehspcs_sym.collection import paused_collection
from ehspcs_sym.errors import CausalityError, ModelError
from ehspcs_sym.graph import Bond, BondGraph, ElementKind, LawOutput

log = logging.getLogger(__name__)


class CausalStroke(str, enum.Enum):
    """Where a bond's causal stroke sits: at the end whose effort is imposed on it.

    ``HEAD``: the tail sets the effort and the head the flow; ``TAIL``: the
    head sets the effort and the tail the flow.
    """

    HEAD = "head"
    TAIL = "tail"


class StorageCausality(str, enum.Enum):
    INTEGRAL = "integral"
    DERIVATIVE = "derivative"


@dataclass(frozen=True)
class CausalGraph:
    """A bond graph with a causal stroke on every bond.

    Attributes
    ----------
    graph
        The bond graph.
    strokes
        One stroke per bond, in bond order.
    derivative_storages
        Storages forced into derivative causality, in model order.
    assumed_resistors
        Resistors whose causality was chosen freely (step 3); loops among
        them are solved by the equations stage.
    """

    graph: BondGraph
    strokes: tuple[CausalStroke, ...]
    derivative_storages: tuple[str, ...]
    assumed_resistors: tuple[str, ...]

    def effort_setter(self, bond: Bond) -> str:
        """The element that computes the effort of ``bond``."""
        return bond.tail if self.strokes[bond.index] is CausalStroke.HEAD else bond.head

    def flow_setter(self, bond: Bond) -> str:
        """The element that computes the flow of ``bond``."""
        return bond.head if self.strokes[bond.index] is CausalStroke.HEAD else bond.tail

    def storage_causality(self, element: str) -> StorageCausality:
        if element in self.derivative_storages:
            return StorageCausality.DERIVATIVE
        return StorageCausality.INTEGRAL


@paused_collection()
def assign_causality(graph: BondGraph) -> CausalGraph:
    """Assign causality to every bond of ``graph`` (see the module docstring).

    Raises
    ------
    CausalityError
        On a causal conflict (two effort sources on one 0-junction, two flow
        sources on one 1-junction, a TF with effort imposed on both ports, a
        nonlinear resistor forced against its law, ...).
    """
    state = _Assignment(graph)
    for element in graph.elements:
        if element.kind.is_source:
            state.fix(element.name, sets_effort=element.kind is ElementKind.SE)
    state.propagate()
    derivative = []
    for element in graph.storages:
        wanted = element.kind is ElementKind.C
        bond = graph.bonds_of[element.name][0]
        if state.setter[bond.index] is None:
            state.fix(element.name, sets_effort=wanted)
            state.propagate()
        elif state.sets_effort(element.name, bond) != wanted:
            derivative.append(element.name)
            log.info("storage %s is in derivative causality", element.name)
    resistors = [e for e in graph.elements if e.kind is ElementKind.R]
    for element in resistors:
        if element.law.inverse is None:
            state.require(element.name, sets_effort=element.law.output is LawOutput.EFFORT)
            state.propagate()
    assumed = []
    for element in resistors:
        if state.setter[graph.bonds_of[element.name][0].index] is None:
            assumed.append(element.name)
            state.fix_either(element.name, prefer_effort=element.law.output is LawOutput.EFFORT)
    for bond in graph.bonds:
        if state.setter[bond.index] is None:
            state.assign(bond, bond.tail, cause=None)
            state.propagate()
    state.check_all()
    _check_state_order(graph, derivative)
    strokes = tuple(
        CausalStroke.HEAD if state.setter[b.index] == b.tail else CausalStroke.TAIL for b in graph.bonds
    )
    return CausalGraph(graph, strokes, tuple(derivative), tuple(assumed))


def _check_state_order(graph: BondGraph, derivative: list[str]) -> None:
    """A ``state_order`` lists every state the system has: the storages in integral causality and the
    integrators.  A storage merged away (derivative causality) has no state: it may be listed or not."""
    if not graph.state_order:
        return
    states = [s.state for s in graph.storages if s.name not in derivative] + [i.name for i in graph.integrators]
    missing = [name for name in states if name not in graph.state_order]
    merged = [f"{s.state!r} of {s.name}" for s in graph.storages if s.name in derivative and s.state in graph.state_order]
    verb = "is not a state" if len(merged) == 1 else "are not states"
    hint = f"; {', '.join(merged)} {verb}: merged away (derivative causality)" if merged else ""
    if missing:
        raise ModelError(f"{graph.source}: state_order: must list every state once (missing: {', '.join(missing)}){hint}")


_EXACTLY_ONE = frozenset({ElementKind.ZERO, ElementKind.ONE, ElementKind.TF, ElementKind.MTF})
"""Kinds where exactly one bond is special (junctions and transformers)."""
_GYRATORS = frozenset({ElementKind.GY, ElementKind.MGY})


class _Assignment:
    """The partial assignment: for each bond, which end sets its effort."""

    def __init__(self, graph: BondGraph):
        self.graph = graph
        self.setter: list[str | None] = [None] * len(graph.bonds)
        self.queue: deque[str] = deque()
        self.trail: list[int] | None = None  # bonds assigned by the current attempt of fix_either
        self.kind = {e.name: e.kind for e in graph.elements}  # looked up once per element, not per visit
        self.bonds_of = graph.bonds_of

    def sets_effort(self, element: str, bond: Bond) -> bool | None:
        setter = self.setter[bond.index]
        return None if setter is None else setter == element

    def fix(self, element: str, sets_effort: bool) -> None:
        """Give a one-port its causality (its bond must still be free)."""
        bond = self.graph.bonds_of[element][0]
        self.assign(bond, element if sets_effort else bond.other_end(element), cause=element)

    def fix_either(self, element: str, prefer_effort: bool) -> None:
        """Give a free resistor its preferred causality, or the other if that one conflicts.

        The bonds the first attempt assigns are recorded, and freed again if it
        conflicts (the queue is empty before each attempt), so a try costs what
        it assigns, not a copy of every bond's stroke.
        """
        self.trail = []
        try:
            self.fix(element, sets_effort=prefer_effort)
            self.propagate()
        except CausalityError:
            for index in self.trail:
                self.setter[index] = None
            self.trail, self.queue = None, deque()
            self.fix(element, sets_effort=not prefer_effort)
            self.propagate()
        finally:
            self.trail = None

    def require(self, element: str, sets_effort: bool) -> None:
        """Like :meth:`fix`, but the bond may already be assigned, consistently."""
        bond = self.graph.bonds_of[element][0]
        current = self.sets_effort(element, bond)
        if current is None:
            self.fix(element, sets_effort)
        elif current != sets_effort:
            law = "effort" if sets_effort else "flow"
            raise CausalityError(
                f"{self.graph.source}: element {element!r}: its {law} law needs "
                f"{'resistance' if sets_effort else 'conductance'} causality, but the rest of the graph "
                f"imposes the {law} on {bond.label()}"
            )

    def assign(self, bond: Bond, effort_setter: str, cause: str | None) -> None:
        current = self.setter[bond.index]
        if current == effort_setter:
            return
        if current is not None:
            raise CausalityError(
                f"{self.graph.source}: causal conflict on {bond.label()}: {cause or 'the structure'} "
                f"needs its effort set by {effort_setter!r}, but it is already set by {current!r}"
            )
        self.setter[bond.index] = effort_setter
        if self.trail is not None:
            self.trail.append(bond.index)
        self.queue.extend((bond.tail, bond.head))

    def propagate(self) -> None:
        queue, kinds = self.queue, self.kind
        while queue:
            name = queue.popleft()
            kind = kinds[name]
            if kind in _EXACTLY_ONE:
                self._exactly_one(name, kind)
            elif kind in _GYRATORS:
                self._same_on_both(name)

    def _exactly_one(self, name: str, kind: ElementKind) -> None:
        """0-junction: one bond imposes effort on it; 1-junction and TF: it imposes effort on one bond."""
        bonds = self.bonds_of[name]
        # "special" bond: on a 0-junction the one whose far end sets the effort,
        # on a 1-junction or TF the one whose effort this element sets.
        special_is_setting = kind is not ElementKind.ZERO
        special, free = [], []
        setter = self.setter
        for bond in bonds:
            current = setter[bond.index]  # as sets_effort: None free, else whether this element sets it
            if current is None:
                free.append(bond)
            elif (current == name) == special_is_setting:
                special.append(bond)
        if len(special) > 1:
            raise self._conflict(name, kind, special, too_many=True)
        if len(special) == 1:
            for bond in free:
                self.assign(bond, bond.other_end(name) if special_is_setting else name, cause=name)
        elif len(free) == 1:
            bond = free[0]
            self.assign(bond, name if special_is_setting else bond.other_end(name), cause=name)
        elif not free:
            raise self._conflict(name, kind, list(bonds), too_many=False)

    def _same_on_both(self, name: str) -> None:
        port1, port2 = self.graph.ports(name)
        first, second = self.sets_effort(name, port1), self.sets_effort(name, port2)
        if first is not None and second is None:
            self.assign(port2, name if first else port2.other_end(name), cause=name)
        elif second is not None and first is None:
            self.assign(port1, name if second else port1.other_end(name), cause=name)
        elif first is not None and first != second:
            raise CausalityError(
                f"{self.graph.source}: causal conflict at GY {name!r}: {port1.label()} and {port2.label()} "
                "must both impose effort on it or both impose flow"
            )

    def _conflict(self, name: str, kind: ElementKind, bonds: list[Bond], too_many: bool) -> CausalityError:
        labels = " and ".join(b.label() for b in bonds)
        what = {ElementKind.ZERO: "0-junction", ElementKind.ONE: "1-junction"}.get(kind, kind.value)
        imposed = "effort" if kind is ElementKind.ZERO else "flow"
        if kind.is_transformer:
            verb = "both impose effort on it" if not too_many else "both take effort from it"
        elif too_many:
            verb = f"each impose {imposed} on it"
        else:
            other = "flow" if imposed == "effort" else "effort"
            verb = f"all impose {other} on it, so nothing determines its {imposed}"
        return CausalityError(f"{self.graph.source}: causal conflict at {what} {name!r}: {labels} {verb}")

    def check_all(self) -> None:
        """Every junction, TF and GY constraint holds (a final consistency check)."""
        self.queue.extend(e.name for e in self.graph.elements)
        self.propagate()
