"""A drawing of a causal bond graph as SVG, with no system binary (a small SVG writer).

Layout: layered left to right along the power flow.  Each element's layer is
its longest path from an element no bond points into, over the bonds taken
tail -> head (bonds that would close a cycle are reversed for layering
only); within a layer elements are ordered by the mean position of their
neighbours in the previous layer (two barycentre sweeps).

Each bond is one SVG group ``<g id="bond-<index>">`` holding its line, the
half-arrow at the head (power flows tail -> head) and the causal stroke, a
short bar across the bond at the end whose element *receives* the effort
(and returns the flow): the head for :attr:`CausalStroke.HEAD`, the tail
for :attr:`CausalStroke.TAIL`.  Bonds are coloured by domain (from the
dimension of their effort), storages in derivative causality are drawn in
red and the bonds of algebraic loops dashed; given mean powers, the bond
width follows the mean ``|e f|``.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping
from dataclasses import dataclass

from ehspcs_sym.causality import CausalStroke
from ehspcs_sym.equations import SymbolicSystem

DOMAIN_COLOURS = {
    "electric": "#1f77b4",
    "rotational": "#2ca02c",
    "translational": "#9467bd",
    "hydraulic": "#ff7f0e",
    "other": "#555555",
}
_LAYER_DX, _ROW_DY, _MARGIN, _RADIUS = 150.0, 70.0, 50.0, 20.0


@dataclass(frozen=True)
class PlacedElement:
    name: str
    kind: str
    x: float
    y: float
    derivative: bool = False


@dataclass(frozen=True)
class DrawnBond:
    index: int
    tail: str
    head: str
    stroke_at: str  # the element at the stroke end (it receives the effort)
    domain: str
    in_loop: bool = False
    mean_power_W: float | None = None


@dataclass(frozen=True)
class Drawing:
    """Positions and bond decorations of one bond graph (the ``draw --json`` object)."""

    model: str
    elements: tuple[PlacedElement, ...]
    bonds: tuple[DrawnBond, ...]
    widths: str | None = None  # what the bond widths show (the scenario and its load), named in the SVG's title

    def as_json(self) -> dict:
        return {
            "bonds": [{"index": b.index, "from": b.tail, "to": b.head, "stroke_at": b.stroke_at} for b in self.bonds],
            "elements": [{"name": e.name, "kind": e.kind, "x": e.x, "y": e.y} for e in self.elements],
        }


# -- layout ---------------------------------------------------------------------------
def _layers(names: list[str], edges: list[tuple[str, str]]) -> dict[str, int]:
    """Longest-path layer of each node over ``edges`` with cycle-closing edges reversed."""
    successors = {n: [] for n in names}
    for tail, head in edges:
        successors[tail].append(head)
    state, acyclic = {}, []
    for root in names:  # iterative DFS: an edge to a node on the stack closes a cycle
        if root in state:
            continue
        stack = [(root, iter(successors[root]))]
        state[root] = "open"
        while stack:
            node, children = stack[-1]
            child = next(children, None)
            if child is None:
                state[node] = "done"
                stack.pop()
            elif state.get(child) == "open":
                acyclic.append((child, node))
            else:
                acyclic.append((node, child))
                if child not in state:
                    state[child] = "open"
                    stack.append((child, iter(successors[child])))
    predecessors = {n: [] for n in names}
    for tail, head in acyclic:
        predecessors[head].append(tail)
    layer: dict[str, int] = {}

    def depth(node: str) -> int:
        pending = [node]
        while pending:
            current = pending[-1]
            missing = [p for p in predecessors[current] if p not in layer]
            if missing:
                pending.extend(missing)
                continue
            pending.pop()
            layer[current] = 1 + max((layer[p] for p in predecessors[current]), default=-1)
        return layer[node]

    for name in names:
        depth(name)
    return layer


def layout(system: SymbolicSystem) -> dict[str, tuple[float, float]]:
    """``(x, y)`` of every element: layered left to right along the bonds' power direction."""
    graph = system.graph
    names = [e.name for e in graph.elements]
    layer = _layers(names, [(b.tail, b.head) for b in graph.bonds])
    columns: dict[int, list[str]] = {}
    for name in names:
        columns.setdefault(layer[name], []).append(name)
    neighbours = {n: [b.other_end(n) for b in graph.bonds_of[n]] for n in names}
    position = {n: float(k) for column in columns.values() for k, n in enumerate(column)}
    for _ in range(2):
        for index in sorted(columns):
            column = columns[index]

            def barycentre(name: str) -> float:
                near = [position[m] for m in neighbours[name] if layer[m] < layer[name]] or [position[name]]
                return sum(near) / len(near)

            column.sort(key=barycentre)
            position.update({n: float(k) for k, n in enumerate(column)})
    tallest = max(len(c) for c in columns.values())
    places = {}
    for index, column in columns.items():
        offset = (tallest - len(column)) * _ROW_DY / 2
        for k, name in enumerate(column):
            places[name] = (_MARGIN + index * _LAYER_DX, _MARGIN + offset + k * _ROW_DY)
    return places


# -- domains ----------------------------------------------------------------------------
def bond_domains(system: SymbolicSystem) -> dict[int, str]:
    """The domain of each bond from the dimension of its effort (``other`` when unknown)."""
    from ehspcs_sym.check import _Propagation, symbol_dimensions
    from ehspcs_sym.units import parse_unit

    known = {str(parse_unit(unit)): domain for unit, domain in
             (("V", "electric"), ("N*m", "rotational"), ("N", "translational"), ("Pa", "hydraulic"))}
    problems: list[str] = []
    units = _Propagation(system.graph, symbol_dimensions(system.graph, problems), problems).run()
    return {index: known.get(str(u.effort), "other") if u.effort is not None else "other" for index, u in units.items()}


def drawing(system: SymbolicSystem, mean_powers: Mapping[int, float] | None = None, widths: str | None = None) -> Drawing:
    """Place the elements and decorate the bonds of a derived system; ``widths``: what ``mean_powers`` are of."""
    graph, causal = system.graph, system.causal
    places = layout(system)
    derivative = set(causal.derivative_storages)
    loop_bonds = {b for loop in system.algebraic_loops for b in loop.bonds}
    domains = bond_domains(system)
    elements = tuple(PlacedElement(e.name, e.kind.value, *places[e.name], e.name in derivative) for e in graph.elements)
    bonds = tuple(
        DrawnBond(
            b.index, b.tail, b.head,
            b.head if causal.strokes[b.index] is CausalStroke.HEAD else b.tail,
            domains[b.index], b.index in loop_bonds,
            None if mean_powers is None else float(mean_powers[b.index]),
        )
        for b in graph.bonds
    )
    return Drawing(graph.name, elements, bonds, widths)


# -- SVG --------------------------------------------------------------------------------
def _f(value: float) -> str:
    return f"{value:.2f}"


def _bond_svg(bond: DrawnBond, places: Mapping[str, PlacedElement], width: float) -> str:
    tail, head = places[bond.tail], places[bond.head]
    dx, dy = head.x - tail.x, head.y - tail.y
    length = math.hypot(dx, dy) or 1.0
    ux, uy = dx / length, dy / length
    nx, ny = -uy, ux  # the left-hand normal
    x1, y1 = tail.x + ux * _RADIUS, tail.y + uy * _RADIUS
    x2, y2 = head.x - ux * _RADIUS, head.y - uy * _RADIUS
    harpoon = (x2 - ux * 10 + nx * 7, y2 - uy * 10 + ny * 7)
    sx, sy = (x2, y2) if bond.stroke_at == bond.head else (x1, y1)
    colour = DOMAIN_COLOURS[bond.domain]
    dash = ' stroke-dasharray="6,3"' if bond.in_loop else ""
    attributes = (f'id="bond-{bond.index}" class="bond domain-{bond.domain}{" algebraic-loop" if bond.in_loop else ""}" '
                  f'data-from="{html.escape(bond.tail)}" data-to="{html.escape(bond.head)}" '
                  f'data-stroke-at="{html.escape(bond.stroke_at)}"')
    title = f"bond {bond.index}: {bond.tail} -> {bond.head}" + (
        f", mean |power| {bond.mean_power_W:.4g} W" if bond.mean_power_W is not None else "")
    return (
        f'<g {attributes} stroke="{colour}" stroke-width="{_f(width)}" fill="none">'
        f"<title>{html.escape(title)}</title>"
        f'<line class="bond-line" x1="{_f(x1)}" y1="{_f(y1)}" x2="{_f(x2)}" y2="{_f(y2)}"{dash}/>'
        f'<line class="half-arrow" x1="{_f(x2)}" y1="{_f(y2)}" x2="{_f(harpoon[0])}" y2="{_f(harpoon[1])}"/>'
        f'<line class="causal-stroke" x1="{_f(sx + nx * 8)}" y1="{_f(sy + ny * 8)}" '
        f'x2="{_f(sx - nx * 8)}" y2="{_f(sy - ny * 8)}"/>'
        f"<text x=\"{_f((x1 + x2) / 2 + nx * 10)}\" y=\"{_f((y1 + y2) / 2 + ny * 10)}\" font-size=\"9\" "
        f'stroke="none" fill="#888">{bond.index}</text></g>'
    )


def _element_svg(element: PlacedElement) -> str:
    junction = element.kind in ("0", "1")
    label = element.kind if junction else f"{element.kind}:{element.name}"
    colour = "#d62728" if element.derivative else "#000000"
    note = " (derivative causality)" if element.derivative else ""
    extra = (f'<text x="{_f(element.x)}" y="{_f(element.y + 16)}" font-size="8" text-anchor="middle" fill="#777">'
             f"{html.escape(element.name)}</text>") if junction else ""
    return (
        f'<g id="element-{html.escape(element.name)}" class="element kind-{html.escape(element.kind)}'
        f'{" derivative" if element.derivative else ""}"><title>{html.escape(element.name + note)}</title>'
        f'<text x="{_f(element.x)}" y="{_f(element.y + 4)}" font-size="12" text-anchor="middle" fill="{colour}">'
        f"{html.escape(label)}</text>{extra}</g>"
    )


def render_svg(picture: Drawing) -> str:
    """The SVG document of a drawing."""
    places = {e.name: e for e in picture.elements}
    peak = max((b.mean_power_W or 0.0 for b in picture.bonds), default=0.0)
    width = max(e.x for e in picture.elements) + _MARGIN * 2
    height = max(e.y for e in picture.elements) + _MARGIN * 2
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" height="{_f(height)}" '
        f'viewBox="0 0 {_f(width)} {_f(height)}" font-family="sans-serif">',
        f"<title>{html.escape(picture.model)}: bond graph{f' ({html.escape(picture.widths)})' if picture.widths else ''}</title>",
    ]
    for bond in picture.bonds:
        scale = 1.5 if bond.mean_power_W is None or peak <= 0 else 1.0 + 7.0 * bond.mean_power_W / peak
        parts.append(_bond_svg(bond, places, scale))
    parts.extend(_element_svg(e) for e in picture.elements)
    parts.append("</svg>")
    return "\n".join(parts) + "\n"
