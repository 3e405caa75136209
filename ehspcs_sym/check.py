"""``ehspcs-gen check``: dimensional analysis of a model and of its derived matrices.

Units of the bonds come from the structure, not from the elements being
checked: an input-driven source fixes the effort (or flow) unit of its bond,
``effort * flow`` is a power in watts on every bond, all bonds of a junction
share one effort unit and one flow unit, and a TF or GY converts them by its
modulus.  Each C, I and R is then checked against the units of its bond
(``C = q/e`` with ``q = integral of f``, ``I = p/f`` with ``p = integral of
e``, ``R = e/f``, or its nonlinear law), so a capacitance given in henries is
reported at that element.  A TF or GY modulus on a rotary bond (effort N*m,
flow 1/s: rad/s) must hold the angle its ports give it (:func:`angle_problems`:
a screw lead in ``mm`` where ``mm/rev`` is meant is 2*pi off, and SI cannot
tell them apart, the radian being 1), and every other element's constant the
angle of its bonds (:mod:`ehspcs_sym.angle_check`: none off a shaft, so a
mass in ``g*rad^2`` or a damping in ``kN*s/(m*deg)`` is reported).  Finally
every entry of A, B, C, D must have the unit of ``(row quantity)/(column
quantity)``, per second for A and B.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import sympy

from ehspcs_sym.angle_check import constant_problems, literal_angle, modulus_problems, parameter_angles, twice_line
from ehspcs_sym.angle_check import rotary as _rotary
from ehspcs_sym.angle_check import shown as _angle_shown
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import ModelError
from ehspcs_sym.graph import BondGraph, ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.statespace import sparse_jacobian
from ehspcs_sym.units import (
    DIMENSIONLESS, POWER, TIME, Dimension, UnknownUnit, angle_problem, dimension_of, named_unit, parse_unit,
    parse_unit_text,
)


@dataclass
class _BondUnits:
    effort: Dimension | None = None
    flow: Dimension | None = None


def symbol_dimensions(graph: BondGraph, problems: list[str]) -> dict[sympy.Symbol, Dimension]:
    """Dimensions of the parameters and inputs; a missing or bad unit is a problem."""
    dims = {}
    for item, what in [(p, "parameter") for p in graph.parameters] + [(i, "input") for i in graph.inputs]:
        if item.unit is None:
            problems.append(f"{what} {item.name!r}: has no unit")
            continue
        try:
            dims[make_symbol(item.name)] = parse_unit(item.unit)
        except ModelError as exc:
            problems.append(f"{what} {item.name!r}: {exc}")
    return dims


class _Propagation:
    """Spreads effort and flow units over the bonds from the sources (and, failing those, storages)."""

    def __init__(self, graph: BondGraph, dims: Mapping[sympy.Symbol, Dimension], problems: list[str],
                 inputs: bool = True, cut: str | None = None):
        self.graph, self.dims, self.problems, self.inputs, self.cut = graph, dims, problems, inputs, cut
        self.units = {b.index: _BondUnits() for b in graph.bonds}
        self.queue: deque[str] = deque()

    def set(self, bond, effort: Dimension | None, flow: Dimension | None, by: str) -> None:
        if effort is None and flow is not None:
            effort = POWER / flow
        if flow is None and effort is not None:
            flow = POWER / effort
        current = self.units[bond.index]
        for name, old, new in (("effort", current.effort, effort), ("flow", current.flow, flow)):
            if old is not None and new is not None and old != new:
                problem = f"{by}: {name} unit [{new}] on {bond.label()} conflicts with [{old}] from elsewhere"
                if problem not in self.problems:  # the element is reached again from its other bond
                    self.problems.append(problem)
                return
        if current.effort is None and effort is not None:
            current.effort, current.flow = effort, flow
            self.queue.extend((bond.tail, bond.head))

    def modulus(self, element) -> Dimension | None:
        try:
            return dimension_of(element.value, self.dims)
        except ValueError:
            return None

    def run(self) -> dict[int, _BondUnits]:
        for element in self.graph.elements if self.inputs else ():
            if element.kind.is_source and element.input and make_symbol(element.input) in self.dims:
                (bond,) = self.graph.bonds_of[element.name]
                unit = self.dims[make_symbol(element.input)]
                kind = element.kind
                self.set(bond, unit if kind is ElementKind.SE else None, unit if kind is ElementKind.SF else None, f"element {element.name!r}")
        self._drain()
        for element in self.graph.storages:  # parts of the graph no source reaches
            (bond,) = self.graph.bonds_of[element.name]
            constant = element.law.linear_value
            if self.units[bond.index].effort is None and constant is not None:
                try:
                    dim = dimension_of(constant, self.dims)
                except ValueError:
                    continue
                energy = POWER * TIME
                if element.kind is ElementKind.C:
                    self.set(bond, (energy / dim) ** sympy.Rational(1, 2), None, f"element {element.name!r}")
                else:
                    self.set(bond, None, (energy / dim) ** sympy.Rational(1, 2), f"element {element.name!r}")
                self._drain()
        return self.units

    def _drain(self) -> None:
        while self.queue:
            name = self.queue.popleft()
            element = self.graph.element[name]
            bonds = self.graph.bonds_of[name]
            where = f"element {name!r}"
            if element.kind.is_junction:
                known = next((self.units[b.index] for b in bonds if self.units[b.index].effort is not None), None)
                for bond in bonds:
                    if known is not None:
                        self.set(bond, known.effort, known.flow, f"{element.kind.value}-junction {name!r}")
            elif element.kind.is_two_port and name != self.cut:
                self._two_port(element, where)

    def _two_port(self, element, where: str) -> None:
        port1, port2 = self.graph.ports(element.name)
        r = self.modulus(element)
        one, two = self.units[port1.index], self.units[port2.index]
        if r is None:
            return
        if element.kind.is_transformer:  # e1 = r e2, f2 = r f1
            if one.effort is not None:
                self.set(port2, one.effort / r, one.flow * r, where)
            elif two.effort is not None:
                self.set(port1, two.effort * r, two.flow / r, where)
        else:  # e1 = r f2, e2 = r f1
            if one.effort is not None:
                self.set(port2, one.flow * r, one.effort / r, where)
            elif two.effort is not None:
                self.set(port1, two.flow * r, two.effort / r, where)


def input_unit_problems(graph: BondGraph, dims: Mapping[sympy.Symbol, Dimension]) -> list[str]:
    """Each input whose unit is the one thing wrong: the model's other elements agree on its bond's unit, and not with it.

    An input-driven source fixes the unit of its bond, so an input given in m/s where volts are meant makes every
    element its units reach look wrong.  The units are spread once more from the elements alone (no input, so
    from the storages' constants): if that finds no problem and gives the source's bond an effort (an Se) or a
    flow (an Sf) other than its input's, while the input's own units give two problems or more, the input is
    named, with the unit wanted and the unit given.  A model whose other elements do not agree, or do not fix
    that bond's unit, keeps its problems where they are found (one wrong storage is not blamed on an input).
    """
    found: list[str] = []
    units = _Propagation(graph, dims, found).run()
    if len(found + _element_problems(graph, units, dims)) < 2:
        return []
    others: list[str] = []
    rest = _Propagation(graph, dims, others, inputs=False).run()
    if others or _element_problems(graph, rest, dims):
        return []
    problems = []
    for element in graph.elements:
        if not (element.kind.is_source and element.input and make_symbol(element.input) in dims):
            continue
        (bond,) = graph.bonds_of[element.name]
        is_effort = element.kind is ElementKind.SE
        wanted = rest[bond.index].effort if is_effort else rest[bond.index].flow
        given = dims[make_symbol(element.input)]
        if wanted is None or wanted == given or not all(e.is_Integer for e in wanted.base_exponents().values()):
            continue
        unit = next(i.unit for i in graph.inputs if i.name == element.input)
        problems.append(f"input {element.input!r}: unit {unit!r} [{given}] given, {named_unit(wanted)} [{wanted}] expected "
                        f"(the {'effort' if is_effort else 'flow'} of its source {element.name!r} in the units of the "
                        f"model's other elements)" + _or_modulus(graph, dims, element.name, element.input, unit))
    return problems


def _or_modulus(graph: BondGraph, dims: Mapping[sympy.Symbol, Dimension], source: str, name: str, unit: str) -> str:
    """``; or ...`` naming the TF or GY modulus that is as likely wrong as the source's unit, or ``""``.

    A source that reaches every element that fixes or checks units through one TF or GY (a speed source
    driving a pump's displacement ``D``: nothing else on its side) cannot tell a wrong source unit from a wrong
    modulus: a ``D`` in ``kPa`` made check say the speed input in ``rad/s`` should be ``kg^-1*m^4*s``.  The
    modulus that the source's own unit and the rest's units want is then given beside it, as an alternative.
    Where several TF and GY stand between the source and the rest (a gear before the pump), each could be the
    wrong one: they are named, without a unit for any.
    """
    between = []
    for element in graph.elements:
        if not element.kind.is_two_port or element.value is None:
            continue
        port1, port2 = graph.ports(element.name)
        one_side = _side(graph, port1.other_end(element.name), element.name)
        two_side = _side(graph, port2.other_end(element.name), element.name)
        if one_side & two_side or source not in one_side | two_side:
            continue
        near = one_side if source in one_side else two_side
        if _constrained(graph, near - {source}, dims) or _constrained(graph, one_side ^ two_side ^ near, dims) < 2:
            continue  # the source is not alone on its side, or the far side cannot fix the units alone
        between.append(element)
    if len(between) > 1:
        return ("; or a modulus between them is wrong ("
                + ", ".join(f"{e.kind.value} {e.name!r} {str(e.value)!r}" for e in between) + ")")
    for element in between:
        port1, port2 = graph.ports(element.name)
        one_side = _side(graph, port1.other_end(element.name), element.name)
        try:
            given = dimension_of(sympy.sympify(element.value), dims)
        except ValueError:
            return ""
        units = _Propagation(graph, dims, [], cut=element.name).run()
        own = parse_unit(unit)  # the source's side holds nothing else: its units are the source's own
        near_units = _BondUnits(own, POWER / own) if graph.element[source].kind is ElementKind.SE else _BondUnits(POWER / own, own)
        one, two = (near_units, units[port2.index]) if source in one_side else (units[port1.index], near_units)
        if one.effort is None or two.effort is None:
            return ""
        wanted = one.effort / two.effort if element.kind.is_transformer else one.effort / two.flow
        if wanted == given:
            return ""
        value = sympy.sympify(element.value)
        modulus = next((f"parameter {p.name!r} (given {p.unit!r} [{given}])" for p in graph.parameters
                        if make_symbol(p.name) == value and p.unit is not None), f"{value} [{given}]")
        angle = int(_rotary(two)) - int(_rotary(one)) if element.kind.is_transformer else 0  # f2 = r f1: per radian from a shaft
        return (f"; or the modulus of {element.kind.value} {element.name!r} between them is wrong: with {name!r} in "
                f"{unit!r}, its {modulus} would be {named_unit(wanted, angle)} [{wanted}]")
    return ""


def _side(graph: BondGraph, start: str, cut: str) -> set[str]:
    """The elements joined to ``start`` by bonds, not through the element ``cut``."""
    seen, todo = {start}, [start]
    while todo:
        for bond in graph.bonds_of[todo.pop()]:
            for name in (bond.tail, bond.head):
                if name not in seen and name != cut:
                    seen.add(name)
                    todo.append(name)
    return seen


def _constrained(graph: BondGraph, names: set[str], dims) -> int:
    """How many one-ports of ``names`` fix or check their bond's unit: a source with an input, a C, I or R."""
    count = 0
    for name in names:
        element = graph.element[name]
        if element.kind.is_source:
            count += bool(element.input and make_symbol(element.input) in dims)
        elif element.kind.is_one_port:
            count += 1
    return count


def modulus_unit_problems(graph: BondGraph, dims: Mapping[sympy.Symbol, Dimension]) -> list[str]:
    """Each TF or GY modulus whose dimension is the one thing wrong: the elements on each side agree, and not with it.

    A wrong modulus (a back-EMF constant in V/m, a piston's TF given ``A_p`` for ``1/A_p``) carries wrong units
    to every element beyond it, so each of those looked wrong.  The units are spread once more with the
    two-port cut (each side from its own sources and storages): if that finds no problem, each side holding
    two elements or more that fix or check its units (an input's source, a C, I or R: one wrong storage alone
    is not blamed on a modulus), while the model as it is gives two problems or more, the modulus is named, with
    the unit its bonds want and the unit given.
    """
    found: list[str] = []
    units = _Propagation(graph, dims, found).run()
    if len(found + _element_problems(graph, units, dims)) < 2:
        return []
    problems = []
    for element in graph.elements:
        if not element.kind.is_two_port or element.value is None:
            continue
        port1, port2 = graph.ports(element.name)
        one_end, two_end = port1.other_end(element.name), port2.other_end(element.name)
        one_side, two_side = _side(graph, one_end, element.name), _side(graph, two_end, element.name)
        if one_side & two_side or min(_constrained(graph, one_side, dims), _constrained(graph, two_side, dims)) < 2:
            continue  # in a loop, or a side too small to tell a wrong modulus from a wrong element
        try:
            given = dimension_of(sympy.sympify(element.value), dims)
        except ValueError:
            continue
        others: list[str] = []
        rest = _Propagation(graph, dims, others, cut=element.name).run()
        if others or _element_problems(graph, rest, dims):
            continue
        one, two = rest[port1.index], rest[port2.index]
        if one.effort is None or two.effort is None:
            continue
        wanted = one.effort / two.effort if element.kind.is_transformer else one.effort / two.flow
        if wanted == given:
            continue
        value = sympy.sympify(element.value)
        where = f"the modulus of {element.kind.value} {element.name!r} in the units of its bonds"
        shown = named_unit(wanted)
        if not element.kind.is_transformer and (_rotary(one) or _rotary(two)) and shown == "Wb":
            shown = "N*m/A or V*s/rad"  # a motor constant, as its datasheet writes it
        problems.append(_parameter_line(graph, value, given, shown, wanted, where)
                        or f"element {element.name!r}: modulus {value} is [{given}], but {shown} [{wanted}] is "
                           f"expected ({where})")
    return problems


def _parameter_line(graph: BondGraph, value, given, shown: str, wanted, where: str) -> str | None:
    """The problem of a constant that is one parameter, ``value``, in the unit it was given: that unit's dimension
    ``given`` against the ``wanted`` one (shown as ``shown``), ``where`` saying what it stands for; None where the
    constant is no parameter (an expression, a number)."""
    unit = next((p.unit for p in graph.parameters if make_symbol(p.name) == value), None)
    if unit is None:
        return None
    return f"parameter {str(value)!r}: unit {unit!r} [{given}] given, {shown} [{wanted}] expected ({where})"


def _element_problems(graph: BondGraph, units, dims) -> list[str]:
    problems = []
    names = {ElementKind.C: "capacitance", ElementKind.I: "inertance", ElementKind.R: "resistance"}
    for element in graph.elements:
        if element.kind not in names:
            continue
        (bond,) = graph.bonds_of[element.name]
        e, f = units[bond.index].effort, units[bond.index].flow
        if e is None:
            continue
        expected = {ElementKind.C: f * TIME / e, ElementKind.I: e * TIME / f, ElementKind.R: e / f}[element.kind]
        law = element.law
        where = f"element {element.name!r}"
        try:
            if law.linear_value is not None:
                got = dimension_of(law.linear_value, dims)
                if got != expected:
                    problems.append(f"{where}: {names[element.kind]} is [{got}] but its bond needs [{expected}]")
                continue
            own = {effort_symbol(element.name): e, flow_symbol(element.name): f}
            if element.state:
                own[make_symbol(element.state)] = (f if element.kind is ElementKind.C else e) * TIME
            wanted = e if law.output is LawOutput.EFFORT else f
            got = dimension_of(law.expression, {**dims, **own})
            if got != wanted:
                problems.append(f"{where}: its {law.output.value} law gives [{got}] but its bond needs [{wanted}]")
        except UnknownUnit:
            continue
        except ValueError as exc:
            problems.append(f"{where}: {exc}")
    return problems


def source_problems(graph: BondGraph, units, dims) -> tuple[list[str], set[str]]:
    """Each source's constant whose dimension is not its bond's effort (an Se) or flow (an Sf), and those sources.

    A constant source (``Se`` of ``F0``, ``Sf`` of ``w0``) does not fix its bond's unit, as an input does: the
    rest of the model does, and the constant must have it (``F0`` in ``kg`` on a force's bond is refused).
    A number (``Se 0``) and a constant with a parameter without a unit are not checked.
    """
    problems, wrong = [], set()
    for element in graph.elements:
        if not element.kind.is_source or element.input or element.value is None:
            continue
        value = sympy.sympify(element.value)
        (bond,) = graph.bonds_of[element.name]
        is_effort = element.kind is ElementKind.SE
        wanted = units[bond.index].effort if is_effort else units[bond.index].flow
        if wanted is None or not value.free_symbols:
            continue
        what = "effort" if is_effort else "flow"
        try:
            got = dimension_of(value, dims)
        except UnknownUnit:
            continue
        except ValueError as exc:
            problems.append(f"element {element.name!r}: its {what} {value}: {exc}")
            wrong.add(element.name)
            continue
        if got == wanted:
            continue
        wrong.add(element.name)
        shown = named_unit(wanted, 1 if not is_effort and _rotary(units[bond.index]) else 0)
        where = f"the {what} of its source {element.name!r} in the units of the model's other elements"
        unit = next((p.unit for p in graph.parameters if make_symbol(p.name) == value), None)
        alternative = _or_modulus(graph, dims, element.name, str(value), unit) if unit is not None else ""
        problems.append((_parameter_line(graph, value, got, shown, wanted, where)
                         or f"element {element.name!r}: {what} {value} is [{got}] but its bond needs {shown} [{wanted}]")
                        + alternative)
    return problems, wrong


def angle_problems(graph: BondGraph, units: Mapping[int, _BondUnits], skip: frozenset[str] = frozenset()) -> list[str]:
    """Each TF or GY on a rotary bond whose modulus, from its parameters' units, holds another angle than its ports.

    The angle is no SI dimension, so the dimensional check cannot see it; the units as written can
    (:attr:`ehspcs_sym.units.Unit.angle`): with a torque in N*m (no angle) and a speed in rad/s (angle 1),
    a TF ``f2 = r*f1`` from a shaft (port 1) to a rod or a pump's flow needs ``r`` per radian (``mm/rev``,
    ``cm^3/rad``), one to a shaft ``r`` in radians per metre, one between two shafts none (a gear ratio).
    A GY on one shaft may be a torque constant (N*m/A, no angle) or a back-EMF constant (V*s/rad), so only
    other angles are reported.  A modulus with a parameter without a unit, or none, is not checked.

    Then every other element's constant (:mod:`ehspcs_sym.angle_check`): a TF or GY between two bonds
    that are no shaft's, a C, I or R constant or law, and a source's constant must hold the angle of its
    bond (none off a shaft: a piston area in ``mm^2/rev`` or a mass in ``g*rad^2`` is reported).
    """
    angles = {}
    for parameter in graph.parameters:
        try:
            if parameter.unit is not None:
                power = parse_unit_text(parameter.unit).angle
                angles[make_symbol(parameter.name)] = Dimension((("angle", power),)) if power else DIMENSIONLESS
        except ModelError:
            continue
    problems = []
    for element in graph.elements:
        if not element.kind.is_two_port or element.value is None:
            continue
        port1, port2 = graph.ports(element.name)
        one, two = _rotary(units[port1.index]), _rotary(units[port2.index])
        if not (one or two) or not sympy.sympify(element.value).free_symbols:
            continue
        try:
            held = dict(dimension_of(element.value, angles).exponents).get("angle", 0)
        except ValueError:  # UnknownUnit too: a parameter without a unit
            continue
        if element.kind.is_transformer:
            wanted = (int(two) - int(one),)
            meaning = {-1: "per radian, from the shaft (write e.g. 'mm/rev', 'cm^3/rev')",
                       1: "in radians per unit of the other port (write e.g. 'rev/mm')", 0: "no angle (a ratio of two shafts)"}
            what = meaning[wanted[0]]
        elif one and two:
            continue
        else:
            wanted, what = (0, -1), "no angle (a torque constant, N*m/A) or per radian (a back-EMF constant, V*s/rad)"
        if element.kind.is_transformer:  # 2*pi/V_m: V_m per revolution in cm^3, not cm^3/rev
            literal = literal_angle(sympy.sympify(element.value), held, wanted[0])
            if literal == "supplies":
                continue
            if literal == "twice":
                problems.append(twice_line(graph, element, "modulus", element.value, held, parameter_angles(graph)))
                continue
        unit = next((p.unit for p in graph.parameters if make_symbol(p.name) == element.value), None)
        if held in wanted and (unit is None or len(wanted) == 1 or angle_problem(unit, "", "", wanted) is None):
            continue  # a back-EMF constant in V*min has no angle but is per minute: refused below
        if unit is not None and held == 0:  # one parameter, given without an angle: say what to write
            si = parse_unit_text(unit).si
            expected = {(-1,): f"{si}/rad", (1,): f"rad*{si}", (0,): si}.get(wanted, f"{si} or {si}/rad")
            side = {(-1,): "from a shaft", (1,): "to a shaft", (0,): "between two shafts"}.get(wanted, "on a shaft")
            why = angle_problem(unit, expected, f"the modulus of {element.kind.value} {element.name!r} {side}", wanted)
            problems.append(f"parameter {str(element.value)!r}: {why}")
        else:
            problems.append(f"element {element.name!r}: modulus {element.value} holds {_angle_shown(held)} in its "
                            f"parameters' units, but a {element.kind.value} on a shaft's bond needs {what}")
    everything = parameter_angles(graph)
    return problems + modulus_problems(graph, units, everything) + constant_problems(graph, units, everything, skip)


def state_dimensions(system: SymbolicSystem, units, dims) -> dict[sympy.Symbol, Dimension]:
    """Dimensions of the states (``q = integral of f``, ``p = integral of e``, integrators)."""
    graph = system.graph
    result = {}
    for state in system.states:
        if state.element is None:
            continue
        (bond,) = graph.bonds_of[state.element]
        unit = units[bond.index]
        if unit.effort is not None:
            result[state.symbol] = (unit.flow if state.kind == "C" else unit.effort) * TIME
    ports = {}
    for element in graph.elements:
        bond = graph.bonds_of[element.name][0]
        if units[bond.index].effort is not None:
            ports[effort_symbol(element.name)] = units[bond.index].effort
            ports[flow_symbol(element.name)] = units[bond.index].flow
    for integrator in graph.integrators:
        try:
            result[make_symbol(integrator.name)] = dimension_of(integrator.expression, {**dims, **result, **ports}) * TIME
        except ValueError:
            pass
    return result


def variable_dimensions(system: SymbolicSystem) -> dict[str, Dimension]:
    """The dimension of each state and input of ``system`` (by name) that its units give."""
    dims = symbol_dimensions(system.graph, [])
    states = state_dimensions(system, _Propagation(system.graph, dims, []).run(), dims)
    result = {s.name: states[s.symbol] for s in system.states if s.symbol in states}
    result.update({name: dims[make_symbol(name)] for name in system.inputs if make_symbol(name) in dims})
    return result


def check_matrix(
    name: str,
    entries: Mapping[tuple[int, int], sympy.Expr],
    rows: Sequence[tuple[str, Dimension | None]],
    cols: Sequence[tuple[str, Dimension | None]],
    dims: Mapping[sympy.Symbol, Dimension],
    per_time: bool,
) -> list[str]:
    """Entries of a matrix whose unit is not ``row/col`` (``/s`` if ``per_time``)."""
    problems = []
    for (r, c), entry in sorted(entries.items()):
        (row_name, row_dim), (col_name, col_dim) = rows[r], cols[c]
        if row_dim is None or col_dim is None or entry == 0:
            continue
        expected = row_dim / col_dim / (TIME if per_time else Dimension())
        try:
            got = dimension_of(entry, dims)
        except UnknownUnit:
            continue
        except ValueError as exc:
            problems.append(f"{name}[{row_name}, {col_name}] = {entry}: {exc}")
            continue
        if got != expected:
            problems.append(f"{name}[{row_name}, {col_name}] = {entry}: unit [{got}], expected [{expected}]")
    return problems


def check_units(system: SymbolicSystem) -> list[str]:
    """Every dimensional problem of a derived model, one line each (empty when clean)."""
    graph = system.graph
    problems: list[str] = []
    dims = symbol_dimensions(graph, problems)
    if wrong := input_unit_problems(graph, dims):  # the one root cause, as a wrong modulus below (exit 3)
        return [f"{graph.source}: {p}" for p in problems + wrong]
    if wrong := modulus_unit_problems(graph, dims):  # the one root cause, not every element beyond it
        return [f"{graph.source}: {p}" for p in problems + wrong]
    units = _Propagation(graph, dims, problems).run()
    for bond in graph.bonds:
        if units[bond.index].effort is None:
            problems.append(f"{bond.label()}: no unit reaches it (give its sources' inputs units)")
    problems += _element_problems(graph, units, dims)
    sources, wrong = source_problems(graph, units, dims)
    problems += sources
    problems += angle_problems(graph, units, frozenset(wrong))
    states = state_dimensions(system, units, dims)
    everything = {**dims, **states}
    x = [(s.name, states.get(s.symbol)) for s in system.states]
    u = [(n, dims.get(make_symbol(n))) for n in system.inputs]
    y = []
    for name, expression in zip(system.output_names, system.outputs):
        try:
            y.append((name, dimension_of(expression, everything)))
        except UnknownUnit:
            y.append((name, None))
        except ValueError as exc:
            problems.append(f"output {name!r}: {exc}")
            y.append((name, None))
    xs, us = system.state_symbols, system.input_symbols
    problems += check_matrix("A", sparse_jacobian(system.rhs, xs), x, x, everything, True)
    problems += check_matrix("B", sparse_jacobian(system.rhs, us), x, u, everything, True)
    problems += check_matrix("C", sparse_jacobian(system.outputs, xs), y, x, everything, False)
    problems += check_matrix("D", sparse_jacobian(system.outputs, us), y, u, everything, False)
    return [f"{graph.source}: {p}" for p in problems]


@dataclass(frozen=True)
class UnitDefinition:
    """One ``<Unit>`` of an FMU's UnitDefinitions: an SI unit, its base-unit exponents, its display units."""

    name: str
    base: tuple[tuple[str, int], ...] | None
    displays: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class VariableUnits:
    """Units of a model's variables, for an FMU.

    Attributes
    ----------
    definitions
        The ``<Unit>`` entries, sorted by name.
    units
        Variable name (``"P1"``, ``"der(P1)"``, ``"A"``, ...) -> (SI unit,
        display unit as written or None).
    """

    definitions: tuple[UnitDefinition, ...]
    units: Mapping[str, tuple[str, str | None]]

    def xml_definitions(self) -> list[dict]:
        """The definitions as ``{"name", "lines"}`` for modelDescription.xml (escaped, with BaseUnit and DisplayUnits)."""
        result = []
        for unit in self.definitions:
            lines = []
            if unit.base is not None:
                lines.append("<BaseUnit" + "".join(f' {symbol}="{exponent}"' for symbol, exponent in unit.base) + "/>")
            lines += [f'<DisplayUnit name="{_xml(name)}" factor="{factor!r}"/>' for name, factor in unit.displays]
            result.append({"name": _xml(unit.name), "lines": lines})
        return result

    def attributes(self, name: str) -> str:
        """`` unit="..." displayUnit="..."`` for a ``<Real>`` element (empty when unknown)."""
        if name not in self.units:
            return ""
        unit, display = self.units[name]
        return f' unit="{_xml(unit)}"' + (f' displayUnit="{_xml(display)}"' if display else "")


def _xml(text: str) -> str:
    from xml.sax.saxutils import escape  # here, not at import: it loads urllib.request, http and email

    return escape(text, {'"': "&quot;"})


def _base(dimension: Dimension, angle: int = 0) -> tuple[tuple[str, int], ...] | None:
    exponents = dimension.base_exponents()
    if any(not exponent.is_Integer for exponent in exponents.values()):
        return None  # FMI base-unit exponents are integers
    base = tuple((symbol, int(exponents[symbol])) for symbol in ("kg", "m", "s", "A", "K", "mol", "cd") if symbol in exponents)
    return base + ((("rad", int(angle)),) if angle else ())


PRESSURE_DISPLAY = ("bar", 1e-5)
"""The display unit of a pressure (Pa) state or output, and its factor (FMI: display = factor * value)."""


def _angle_powers(system: SymbolicSystem, bond_units) -> dict[str, int]:
    """The power of the plane angle in each state and output (by name) where it is not 0: a shaft's bond
    (:func:`_rotary`) carries a torque (no angle) and a speed in rad/s (angle 1), so the displacement of a C on it
    and an integrator of its flow are in rad; parameters and inputs hold the angle of the unit they are written in.
    An expression whose angles do not add up (a law of an angle and a length) is given none."""
    graph = system.graph
    angle = lambda power: Dimension((("angle", sympy.Integer(power)),)) if power else DIMENSIONLESS  # noqa: E731
    symbols: dict[sympy.Symbol, Dimension] = {}
    for item in (*graph.parameters, *graph.inputs):
        try:
            symbols[make_symbol(item.name)] = angle(parse_unit_text(item.unit).angle if item.unit is not None else 0)
        except ModelError:
            symbols[make_symbol(item.name)] = DIMENSIONLESS
    for element in graph.elements:
        (bond, *_) = graph.bonds_of[element.name]
        rotary = bond_units.get(bond.index) is not None and _rotary(bond_units[bond.index])
        symbols[effort_symbol(element.name)] = DIMENSIONLESS
        symbols[flow_symbol(element.name)] = angle(1 if rotary else 0)
    for state in system.states:
        if state.element is not None:
            (bond,) = graph.bonds_of[state.element]
            rotary = _rotary(bond_units[bond.index]) if bond.index in bond_units else False
            symbols[state.symbol] = angle(1 if rotary and state.kind == "C" else 0)
    integrators = {make_symbol(i.name): i.expression for i in graph.integrators}
    for symbol, expression in integrators.items():
        try:
            symbols[symbol] = dimension_of(expression, symbols)
        except ValueError:
            symbols[symbol] = DIMENSIONLESS
    powers = {}
    for state in system.states:
        powers[state.name] = dict(symbols.get(state.symbol, DIMENSIONLESS).exponents).get("angle", 0)
    for output in graph.outputs:  # as written, in efforts and flows: f(shaft) is a speed
        try:
            powers.setdefault(output.name, dict(dimension_of(output.expression, symbols).exponents).get("angle", 0))
        except ValueError:
            powers.setdefault(output.name, 0)
    return {name: int(power) for name, power in powers.items() if power and sympy.Integer(power) == power}


def variable_units(system: SymbolicSystem) -> VariableUnits:
    """SI units of the parameters, inputs, states, derivatives and outputs that the model's units determine.

    Parameters keep the unit they were written in as a display unit
    (``mm^2``, shown with factor 1e6 from ``m^2``).  States, derivatives
    and outputs get the units of :func:`check_units`' propagation, and none
    when the model's units are incomplete or inconsistent: an FMU is never
    labelled with a unit the check would not confirm.  Those are named as an
    FMU user expects them (:func:`ehspcs_sym.units.named_unit`: ``Pa``, shown
    in ``bar``; ``rad`` and ``rad/s`` on a shaft, where SI writes ``1`` and
    ``1/s``), the angle in the ``BaseUnit``'s ``rad``.
    """
    graph = system.graph
    problems: list[str] = []
    dims = symbol_dimensions(graph, problems)
    definitions: dict[str, tuple[Dimension, dict[str, float], int]] = {}
    units: dict[str, tuple[str, str | None]] = {}

    def record(variable: str, si: str, dimension: Dimension, written: str | None = None, scale: float = 1.0,
               angle: int = 0) -> None:
        _, displays, _ = definitions.setdefault(si, (dimension, {}, angle))
        display = written if written is not None and written.strip() != si else None
        if display is not None:
            displays[display] = 1.0 / scale
        units[variable] = (si, display)

    def derived(variable: str, dimension: Dimension, angle: int) -> None:
        name = named_unit(dimension, angle)
        if name == "Pa":
            record(variable, name, dimension, PRESSURE_DISPLAY[0], 1 / PRESSURE_DISPLAY[1])
        else:
            record(variable, name, dimension, angle=angle)

    for item in (*graph.parameters, *graph.inputs):
        if item.unit is not None and make_symbol(item.name) in dims:
            unit = parse_unit_text(item.unit)
            record(item.name, unit.si, unit.dimension, item.unit, unit.scale, int(unit.angle) if unit.angle.is_Integer else 0)
    if not problems:
        bond_units = _Propagation(graph, dims, problems).run()
        states = state_dimensions(system, bond_units, dims)
        if not problems:
            angles = _angle_powers(system, bond_units)
            for state in system.states:
                if state.symbol in states:
                    derived(state.name, states[state.symbol], angles.get(state.name, 0))
                    derived(f"der({state.name})", states[state.symbol] / TIME, angles.get(state.name, 0))
            for name, expression in zip(system.output_names, system.outputs):
                try:
                    dimension = dimension_of(expression, {**dims, **states})
                except ValueError:
                    continue
                if name not in units:
                    derived(name, dimension, angles.get(name, 0))
    result = tuple(
        UnitDefinition(name, _base(dimension, angle), tuple(sorted(displays.items())))
        for name, (dimension, displays, angle) in sorted(definitions.items())
    )
    return VariableUnits(result, units)
