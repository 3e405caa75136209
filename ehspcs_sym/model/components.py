"""Expanding the ``[components]`` table of a model file into plain elements and bonds.

An instance ``pump = { type = "fixed_displacement_pump", D_p = "D_p", ... }``
becomes the elements of its type's fragment, named ``pump_<local>``, and the
fragment's bonds.  A parameter given as a number becomes a model parameter
``pump_<name>`` with the type's unit; one given as a string is an expression
of the model's parameters, whose unit must match; an omitted one takes the
type's default, or leaves its optional element out.  Model bonds attach to
ports written ``instance.port``; every port is connected exactly once.  The
result is an ordinary document, validated like any other.
"""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from typing import Any, NamedTuple

from ehspcs_sym.components.base import ComponentLibrary, ComponentParameter, ComponentType
from ehspcs_sym.errors import ModelError, Problems
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.expressions import ExpressionError, Scope, parse_expression
from ehspcs_sym.model.source import toml_float
from ehspcs_sym.numbers import DECIMAL
from ehspcs_sym.units import DIMENSIONLESS, Dimension, UnknownUnit, angle_problem, dimension_of, parse_unit, parse_unit_text, range_problem

_TOKEN = re.compile(r"([ef]\(\s*)?\b([A-Za-z_][A-Za-z0-9_]*)\b")
_INSTANCE_KEYS = {"type", "states", "doc"}
_LAW_KEYS = ("value", "effort", "flow", "energy")
INSTANCES = "component instances"
"""The key of the expanded document that lists each instance's type and parameter texts (a name no TOML table of
the format can have: the schema refuses it before expansion)."""


class SignClaim(NamedTuple):
    """A signed parameter of one instance: its instance and type names, the parameter, and its value's text
    (a model parameter's name, ``pump_D_p`` for a number given in the instance, or an expression)."""

    component: str
    component_type: str
    parameter: ComponentParameter
    text: str


def expand_components(document: Mapping[str, Any], library: ComponentLibrary, problems: Problems,
                      signed: list[SignClaim] | None = None) -> dict[str, Any]:
    """``document`` with its ``[components]`` expanded (problems are collected, not raised).

    ``signed``, when given, receives a :class:`SignClaim` for each instance's parameter whose type
    declares a sign (:attr:`~ehspcs_sym.components.base.ComponentParameter.sign`), with its value as
    model-level expression text; the reader turns them into the graph's
    :attr:`~ehspcs_sym.graph.BondGraph.signed`.
    """
    components = document.get("components")
    if components is None:
        return dict(document)
    result = copy.deepcopy(dict(document))
    del result["components"]
    if not isinstance(components, dict):
        problems.add("[components]", "must be a table")
        return result
    parameters = result.setdefault("parameters", {})
    elements = result.setdefault("elements", {})
    internal_bonds: list[str] = []
    ports: dict[str, str] = {}
    dims = _parameter_dimensions(parameters)
    instances: dict[str, dict[str, Any]] = {}
    for instance, spec in components.items():
        where = f"component {instance!r}"
        ctype = _component_type(instance, spec, library, problems)
        if ctype is None:
            continue
        mapping, omitted = _parameters(instance, spec, ctype, parameters, dims, problems)
        if signed is not None:
            signed.extend(SignClaim(instance, ctype.name, p, mapping[p.name])
                          for p in ctype.parameters if p.sign is not None and p.name in mapping)
        instances[instance] = {"type": ctype.name, "parameters": dict(mapping)}
        renames = spec.get("states", {})
        if not isinstance(renames, dict) or any(k not in ctype.states for k in renames):
            problems.add(where, f"states must map some of {', '.join(ctype.states) or 'no states'} to names")
            renames = {}
        state_names = {local: renames.get(local, f"{instance}_{local}") for local in ctype.states}
        for local, element in ctype.elements.items():
            if local in omitted:
                continue
            name = f"{instance}_{local}"
            if name in elements:
                problems.add(where, f"its element {name!r} clashes with an element of the model")
                continue
            expanded = {key: _substitute(value, instance, {**state_names, **mapping}) if key in _LAW_KEYS else value
                        for key, value in element.items()}
            if "state" in expanded:
                expanded["state"] = renames.get(expanded["state"], f"{instance}_{expanded['state']}")
            elements[name] = {**expanded, "component": instance}
        for bond in ctype.bonds:
            tail, head = (part.strip() for part in bond.split("->"))
            if tail not in omitted and head not in omitted:
                internal_bonds.append(f"{instance}_{tail} -> {instance}_{head}")
        ports.update({f"{instance}.{p.name}": f"{instance}_{p.junction}" for p in ctype.ports})
    result["bonds"] = internal_bonds + _connect(result.get("bonds"), ports, problems)
    result[INSTANCES] = instances
    return result


def _component_type(instance: str, spec: Any, library: ComponentLibrary, problems: Problems) -> ComponentType | None:
    where = f"component {instance!r}"
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", str(instance)):
        problems.add(where, "a component name must be an identifier")
        return None
    if not isinstance(spec, dict):
        problems.add(where, "must be a table { type = ..., parameters }")
        return None
    if spec.get("type") not in library:
        problems.add(where, f"unknown component type {str(spec.get('type'))[:40]!r} (valid: {', '.join(library.names)})")
        return None
    return library[spec["type"]]


def _parameter_dimensions(parameters: Mapping[str, Any]) -> dict:
    """The parsed units (dimension and angle) of the model's own parameters that have a parseable unit."""
    dims = {}
    for name, spec in parameters.items():
        unit = spec.get("unit") if isinstance(spec, dict) else None
        try:
            if isinstance(unit, str):
                dims[make_symbol(name)] = parse_unit_text(unit)
        except ModelError:
            pass  # reported by ehspcs-gen check
    return dims


def _parameters(instance, spec, ctype: ComponentType, parameters: dict, dims: Mapping, problems: Problems):
    """Model-level expression text for each component parameter, and the elements left out."""
    where = f"component {instance!r}"
    mapping, omitted = {}, set()
    for key in spec:
        if key not in _INSTANCE_KEYS and ctype.parameter(key) is None:
            valid = ", ".join(p.name for p in ctype.parameters)
            problems.add(where, f"{key!r} is not a parameter of {ctype.name} (valid: {valid})")
    for parameter in ctype.parameters:
        value = spec.get(parameter.name)
        if value is None and parameter.default is None:
            if parameter.optional_element:
                omitted.add(parameter.optional_element)
            else:
                problems.add(where, f"missing parameter {parameter.name!r} ({parameter.doc}, {parameter.unit})")
            continue
        if isinstance(value, str) and DECIMAL.fullmatch(value.strip()):
            value = toml_float(value.strip())  # "0", "5e8": a number in the parameter's SI unit, as 0 and 5e8 are
        if value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            name = f"{instance}_{parameter.name}"
            if name in parameters:
                problems.add(where, f"its parameter {name!r} clashes with a parameter of the model")
                continue
            number = parameter.default if value is None else value
            if (why := range_problem(getattr(number, "text", number))) is not None:  # in the user's names
                problems.add(where, f"parameter {parameter.name} = {getattr(number, 'text', number)} {why}")
                continue
            parameters[name] = {"value": number, "unit": parameter.unit, "doc": f"{parameter.doc} ({instance})"}
            mapping[parameter.name] = name
        elif isinstance(value, str):
            _check_unit(where, parameter, value, parameters, dims, problems)
            mapping[parameter.name] = value
        else:
            problems.add(where, f"parameter {parameter.name!r} must be a number or an expression of model parameters")
    return mapping, omitted


def _check_unit(where: str, parameter, text: str, parameters: Mapping[str, Any], dims: Mapping, problems: Problems) -> None:
    """The unit of an expression of model parameters must be the component parameter's, angle included
    (:func:`_angle_check`)."""
    try:
        expression = parse_expression(text, Scope({n: make_symbol(n) for n in parameters}))
        got, wanted = dimension_of(expression, {s: u.dimension for s, u in dims.items()}), parse_unit(parameter.unit)
    except ExpressionError as exc:  # said here once, in the user's names, not for each element it reaches
        problems.add(where, f"parameter {parameter.name} = {text!r}: {exc}")
        return
    except (ModelError, UnknownUnit):
        return  # reported where the unit is validated
    except ValueError as exc:
        problems.add(where, f"parameter {parameter.name} = {text!r}: {exc}")
        return
    if got != wanted:
        problems.add(where, f"parameter {parameter.name} = {text!r} has unit [{got}], but {parameter.name} needs {parameter.unit} [{wanted}]")
        return
    if (why := _angle_check(parameter, expression, dims)) is not None:
        problems.add(where, f"parameter {parameter.name} = {text!r}: {why}")


def _angle_check(parameter, expression, dims: Mapping) -> str | None:
    """Why the angle that ``expression``'s units hold is not the one ``parameter`` is declared with, or None.

    The angle is dimensionless in SI (``cm^3`` and ``cm^3/rev`` have one dimension), so the dimension check
    passes a displacement given without its "per revolution"; the angle powers of the units
    (:attr:`ehspcs_sym.units.Unit.angle`) tell them apart.  A parameter of the expression without a unit
    has no known angle: nothing is checked then.
    """
    what = f"the {parameter.doc}"
    if expression.is_Symbol:
        unit = dims.get(expression)
        return None if unit is None else angle_problem(unit.text, parameter.unit, what, parameter.angles)
    angles = {s: Dimension((("angle", u.angle),)) if u.angle else DIMENSIONLESS for s, u in dims.items()}
    try:
        held = dict(dimension_of(expression, angles).exponents).get("angle", 0)
    except UnknownUnit:
        return None
    except ValueError as exc:  # a sum of terms with different angles
        return f"{exc} in their angles (rad, rev, deg, rpm)"
    wanted = parameter.angles if parameter.angles is not None else (int(parse_unit_text(parameter.unit).angle),)
    if held in wanted:
        return None
    shown = lambda power: "no angle" if power == 0 else f"rad^{power}"  # noqa: E731
    return (f"its parameters' units hold {shown(held)}, but {what} ({parameter.unit}) holds "
            f"{' or '.join(shown(w) for w in wanted)} (per revolution: write '/rev' in a unit)")


def _substitute(text: Any, instance: str, mapping: Mapping[str, str]) -> Any:
    """A fragment expression with the instance's parameter values and element names."""
    if not isinstance(text, str):
        return text

    def replace(match: re.Match) -> str:
        port, name = match.groups()
        if port:
            return f"{port}{instance}_{name}"
        return f"({mapping[name]})" if name in mapping else name

    return _TOKEN.sub(replace, text)


def _connect(bonds: Any, ports: Mapping[str, str], problems: Problems) -> list[Any]:
    """Model bonds with ``instance.port`` replaced by the port's junction; each port used once."""
    if not isinstance(bonds, list):
        return bonds
    used = {port: 0 for port in ports}
    result = []
    for bond in bonds:
        if not isinstance(bond, str) or "->" not in bond:
            result.append(bond)
            continue
        ends = [end.strip() for end in bond.split("->", 1)]
        for k, end in enumerate(ends):
            if "." in end:
                instance = end.split(".", 1)[0]
                if end not in ports:
                    known = ", ".join(p.split(".", 1)[1] for p in ports if p.startswith(instance + ".")) or "none"
                    problems.add(f"component {instance!r}", f"has no port {end!r} (ports: {known})")
                    continue
                used[end] += 1
                ends[k] = ports[end]
        result.append(f"{ends[0]} -> {ends[1]}")
    for port, count in used.items():
        instance, name = port.split(".", 1)
        if count == 0:
            problems.add(f"component {instance!r}", f"port {name!r} is not connected")
        elif count > 1:
            problems.add(f"component {instance!r}", f"port {name!r} is connected {count} times (once only)")
    return result
