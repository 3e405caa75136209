"""Renderings of a derived system for people and for other tools.

``inspect_json`` follows the ``inspect --json`` contract; ``inspect_text`` is
the readable default; ``inspect_latex`` prints the four matrices.  Both
``inspect_json`` and ``inspect_text`` give the constant terms ``c`` and ``d``
(:mod:`ehspcs_sym.model_constants`) without which an affine model's matrices
are not the model.
"""

from __future__ import annotations

from typing import Any

import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.model_constants import ModelConstants, model_constants
from ehspcs_sym.statespace import MATRIX_NAMES, NumericStateSpace, SparseNumericStateSpace, StateSpace


def _sparse(shape: tuple[int, int], entries: list[tuple[int, int, Any]]) -> dict[str, Any]:
    entries.sort(key=lambda item: (item[0], item[1]))
    return {
        "shape": list(shape),
        "row": [r for r, _, _ in entries],
        "col": [c for _, c, _ in entries],
        "val": [v for _, _, v in entries],
    }


def _printed(expression: Any, texts: dict) -> str:
    """``str(expression)``, printed once per distinct expression (a line of N lumps has a handful of distinct
    entries among its 5N: sympy's equality is structural, ``2`` and ``2.0`` unequal, so equal ones print alike)."""
    text = texts.get(expression)
    if text is None:
        text = texts[expression] = str(expression)
    return text


def _symbolic_matrix(space: StateSpace, name: str, sparse: bool, texts: dict) -> Any:
    entries, (rows, cols) = space.entries[name], space.shape(name)
    if sparse:
        return _sparse((rows, cols), [(r, c, _printed(v, texts)) for (r, c), v in entries.items()])
    dense = [["0"] * cols for _ in range(rows)]
    for (r, c), value in entries.items():
        dense[r][c] = _printed(value, texts)
    return dense


def _numeric_matrix(space: StateSpace, numeric: NumericStateSpace | SparseNumericStateSpace, name: str, sparse: bool) -> Any:
    array = getattr(numeric, name)
    if sparse:
        if not hasattr(array, "tocoo"):  # a dense NumericStateSpace
            return _sparse(array.shape, [(r, c, float(array[r, c])) for (r, c) in space.entries[name]])
        coordinates = array.tocoo()  # a SparseNumericStateSpace: every structural non-zero is stored
        return _sparse(array.shape, list(zip(coordinates.row.tolist(), coordinates.col.tolist(), coordinates.data.tolist())))
    return array.tolist()


def parameter_units(system: SymbolicSystem) -> dict[str, dict[str, Any]]:
    """Per parameter: its value in SI, the unit as written, the SI unit and the factor between them.

    ``value = factor * (the value in the unit as written)``; ``unit``,
    ``si_unit`` and ``factor`` are null for a parameter without a unit.
    """
    from ehspcs_sym.units import parse_unit_text  # the unit grammar: only the JSON form prints units

    result = {}
    for parameter in system.graph.parameters:
        unit = parse_unit_text(parameter.unit) if parameter.unit is not None else None
        result[parameter.name] = {
            "value": parameter.value,
            "unit": parameter.unit,
            "si_unit": unit.si if unit else None,
            "factor": unit.scale if unit else None,
        }
    return result


def inspect_json(system: SymbolicSystem, space: StateSpace, numeric: NumericStateSpace | SparseNumericStateSpace,
                 sparse: bool = False, constants: ModelConstants | None = None) -> dict[str, Any]:
    """The ``inspect --json`` object (see the README's contract and ``docs/outputs.md``).

    ``constants`` are ``c`` and ``d`` (:func:`~ehspcs_sym.model_constants.model_constants` of ``system``
    when not given; the exact linear path, whose class has none, gives :meth:`ModelConstants.none`).
    """
    constants = constants if constants is not None else model_constants(system, space)
    rates, offsets = constants.numeric(system.graph.parameter_values, system.graph.source)
    result: dict[str, Any] = {
        "model": system.graph.name,
        "states": [{"name": s.name, "element": s.element, "kind": s.kind} for s in system.states],
        "inputs": list(system.inputs),
        "outputs": list(system.output_names),
        "parameters": system.graph.parameter_values,
        "parameter_units": parameter_units(system),
        "operating_point": dict(space.operating_point),
        "linear": space.linear,
    }
    for name in MATRIX_NAMES:
        result[name] = _numeric_matrix(space, numeric, name, sparse)
    texts: dict = {}
    result["symbolic"] = {name: _symbolic_matrix(space, name, sparse, texts) for name in MATRIX_NAMES}
    # dx/dt = A x + B u + c, y = C x + D u + d: without c and d an affine model loses its constant sources and offsets
    result["affine"] = constants.affine
    result["c"], result["d"] = rates, offsets
    result["symbolic_constants"] = {"c": [_printed(t, texts) for t in constants.rates],
                                    "d": [_printed(t, texts) for t in constants.outputs]}
    result["merged"] = [
        {
            "element": m.element,
            "into": list(m.into),
            "coupling": str(m.coupling),
            "effective": None if m.effective is None else str(m.effective),
        }
        for m in system.merged
    ]
    result["algebraic_loops"] = [
        {"elements": list(loop.elements), "bonds": list(loop.bonds), "torn": list(loop.torn)}
        for loop in system.algebraic_loops
    ]
    return result


def inspect_text(system: SymbolicSystem, space: StateSpace, numeric: NumericStateSpace) -> str:
    """A readable summary: states, inputs, outputs, equations and structurally non-zero matrix entries."""
    graph = system.graph
    units = {i.name: i.unit for i in graph.inputs}
    lines = [
        f"model {graph.name} ({graph.source}): {len(system.states)} states, {len(system.inputs)} inputs, "
        f"{len(system.output_names)} outputs, {len(graph.bonds)} bonds",
        "",
        "states:",
    ]
    lines += [f"  {s.name:<10} {s.kind:<10} {s.element or '-'}" for s in system.states]
    lines.append("inputs: " + (", ".join(f"{n} [{units[n]}]" if units[n] else n for n in system.inputs) or "none"))
    lines.append("outputs: " + (", ".join(system.output_names) or "none"))
    for merge in system.merged:
        effective = f", combined constant {merge.effective}" if merge.effective is not None else ""
        lines.append(f"merged: {merge.element} (derivative causality) into {', '.join(merge.into)}{effective}")
    for loop in system.algebraic_loops:
        lines.append(f"algebraic loop: {', '.join(loop.elements)} solved for {', '.join(loop.torn)}")
    lines += ["", "state equations:"]
    lines += [f"  d{s.name}/dt = {rhs}" for s, rhs in zip(system.states, system.rhs)]
    lines += ["", "output equations:"]
    lines += [f"  {name} = {expr}" for name, expr in zip(system.output_names, system.outputs)]
    point = ", ".join(f"{k}={v:g}" for k, v in space.operating_point.items()) or "all states and inputs zero"
    title = "matrices" if space.linear else f"Jacobians at the operating point ({point})"
    lines += ["", f"{title}, structurally non-zero entries (symbolic = value, which may be 0 at these values):"]
    rows = {"A": space.states, "B": space.states, "C": space.outputs, "D": space.outputs}
    cols = {"A": space.states, "B": space.inputs, "C": space.states, "D": space.inputs}
    texts: dict = {}
    for name in MATRIX_NAMES:
        array = getattr(numeric, name)
        for (r, c), entry in sorted(space.entries[name].items()):
            lines.append(f"  {name}[{rows[name][r]}, {cols[name][c]}] = {_printed(entry, texts)} = {array[r, c] + 0.0:.6g}")  # + 0.0: -0.0 is printed 0
    constants = model_constants(system, space)
    if constants.affine:
        lines += ["", "constant terms (dx/dt = A x + B u + c, y = C x + D u + d), non-zero entries:"]
        values = constants.numeric(graph.parameter_values, graph.source)
        for label, names, terms, numbers in (("c", space.states, constants.rates, values[0]),
                                             ("d", space.outputs, constants.outputs, values[1])):
            lines += [f"  {label}[{names[k]}] = {_printed(term, texts)} = {numbers[k]:.6g}"
                      for k, term in enumerate(terms) if term != 0]
    return "\n".join(lines) + "\n"


def inspect_latex(space: StateSpace, constants: ModelConstants | None = None) -> str:
    """The four matrices as LaTeX ``bmatrix`` environments, and for an affine model (``constants`` of it,
    :func:`~ehspcs_sym.model_constants.model_constants`) the constant columns ``c`` and ``d`` of
    ``dx/dt = A x + B u + c``, ``y = C x + D u + d`` after them."""
    blocks = [f"{name} = {_latex_matrix(getattr(space, name))}" for name in MATRIX_NAMES]
    if constants is not None and constants.affine:
        blocks += [f"{label} = {_latex_matrix(sympy.Matrix(len(terms), 1, list(terms)))}"
                   for label, terms in (("c", constants.rates), ("d", constants.outputs))]
    return "\n\n".join(blocks) + "\n"


def _latex_matrix(matrix) -> str:
    """``matrix`` as a LaTeX ``bmatrix`` (an empty one where it has no entries)."""
    if not matrix.shape[0] * matrix.shape[1]:
        return r"\begin{bmatrix}\end{bmatrix}"
    from sympy.printing.latex import LatexPrinter

    printer, texts = LatexPrinter({"mat_delim": "", "mat_str": "bmatrix"}), {}
    # sympy.latex(Matrix) prints every entry, the 500-lump line's 250,000 zeros of A included (26 s of its
    # report's 139 s): each distinct entry is printed once here, the rows joined as sympy joins them
    rows = [" & ".join(texts[e] if e in texts else texts.setdefault(e, printer.doprint(e)) for e in row)
            for row in sympy.Matrix(matrix).tolist()]
    return r"\begin{bmatrix}" + r"\\".join(rows) + r"\end{bmatrix}"
