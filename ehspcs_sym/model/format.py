"""The ``ehspcs-bondgraph/1`` model format: TOML text -> validated BondGraph.

See the README for the format.  Every problem found is collected (naming the
file and the element, bond or table entry) and raised once as a
:class:`~ehspcs_sym.errors.ModelError`.
"""

from __future__ import annotations

import hashlib
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import mpmath
import sympy

from ehspcs_sym.analysis.sympy_rules import sympy_diff
from ehspcs_sym.budget import bounded_cancel
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.components import ComponentLibrary, default_library
from ehspcs_sym.errors import ModelError, Problems, did_you_mean
from ehspcs_sym.graph import (
    Bond,
    BondGraph,
    ComponentInstance,
    Element,
    ElementKind,
    Input,
    Law,
    LawOutput,
    Output,
    Parameter,
    SignedValue,
    effort_symbol,
    flow_symbol,
    make_symbol,
)
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.model.columns import loss_components, stage_column_problem, trajectory_column_problem
from ehspcs_sym.model.components import INSTANCES, SignClaim, expand_components
from ehspcs_sym.model.checks import (
    RESERVED, check_name, refuse_oversized, text_problem, value_problems, with_article,
)
from ehspcs_sym.model.expressions import ExpressionError, Scope, parse_expression
from ehspcs_sym.model.products import symbol_product
from ehspcs_sym.model.schema import schema_problems
from ehspcs_sym.model.builtin import DEFAULT_MODEL, builtin_models, default_model_path
from ehspcs_sym.model.source import display_path, read_model_text, toml_float, toml_text
from ehspcs_sym.drive_limits import limit_unit_problem
from ehspcs_sym.units import parse_unit, parse_unit_text, range_problem

FORMAT = "ehspcs-bondgraph/1"

_BOND = re.compile(r"\s*([^\s\-<>]+)\s*->\s*([^\s\-<>]+)\s*\Z")


def resolve_model(model: str | Path | None) -> Path:
    """The file of a model given by path or by built-in name (a path that exists wins)."""
    if model is None:
        return default_model_path()
    path = Path(model)
    if path.exists() or path.suffix:
        return path
    builtin = builtin_models()
    if str(model) in builtin:
        return builtin[str(model)]
    raise ModelError(f"{model}: no such model file and no built-in model of that name{did_you_mean(str(model), builtin)} "
                     f"(built-in: {', '.join(builtin)})")


def load_model(path: str | Path | None = None) -> BondGraph:
    """Read and validate a model file, or a built-in model by name; the paper's model when ``path`` is None.

    The path must name a regular file of at most 64 MiB (see :mod:`ehspcs_sym.model.source`):
    a directory, FIFO, device or larger file is refused at once, without
    reading (a FIFO or ``/dev/zero`` never blocks it).

    Raises
    ------
    ModelError
        When the file cannot be read or is not a valid model.
    """
    text, source = model_source(path)
    return parse_model(text, source=source)


def model_source(model: str | Path | None = None) -> tuple[str, str]:
    """The text of a model given by path or built-in name (the paper's when None) and its name in messages.

    The one resolver every model-taking path reads through (:func:`resolve_model`, then
    :func:`~ehspcs_sym.model.source.read_model_text`): a built-in model is named ``<name>.toml``.
    """
    path = resolve_model(model)
    builtin = {file: f"{name}.toml" for name, file in builtin_models().items()}
    source = builtin.get(path) or display_path(path)
    return read_model_text(path, source), source


@paused_collection()
def parse_model(text: str, source: str = "<string>", library: ComponentLibrary | None = None, *,
                share: bool = True) -> BondGraph:
    """Parse and validate model text in the ``ehspcs-bondgraph/1`` format.

    Parameters
    ----------
    text, source
        The model text and the name used in messages.
    library
        The component types ``[components]`` may use (default: the paper's).
    share
        Parse each distinct value text once per scope and build the linear
        laws directly (:mod:`ehspcs_sym.model.products`), so the cost per
        element is a few dictionary look-ups.  ``False`` builds every element
        on its own with sympy's arithmetic: the same graph, more slowly (the
        reference the tests hold the shared path to).
    """
    try:
        document = tomllib.loads(toml_text(text), parse_float=toml_float)  # a leading BOM is accepted
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: TOML syntax: {exc}") from None
    except RecursionError:  # tomllib reads nested arrays and inline tables recursively: ~330-500 levels
        raise ModelError(f"{source}: TOML nested too deeply (arrays or inline tables inside each other, hundreds of "
                         "levels; a model needs two or three)") from None
    problems = Problems(source)
    for line in schema_problems(document):
        problems.add("", line)
    problems.raise_if_any()
    signed: list[SignClaim] = []
    document = expand_components(document, library or default_library(), problems, signed)
    problems.raise_if_any()
    refuse_oversized(document.get("elements"), source)
    graph = _Reader(document, source, share, signed).read()
    return replace(graph, content_hash=hashlib.sha256(text.encode("utf-8")).hexdigest())  # the file's bytes, BOM and all


def _bond_where(index: int, text: object) -> str:
    """Where a problem with bond ``index`` is, in its messages."""
    return f"bond {index} ({str(text)[:40]!r})"


class _Reader:
    """One pass over a parsed TOML document, collecting problems."""

    def __init__(self, document: Mapping[str, Any], source: str, share: bool = True, signed: Sequence[SignClaim] = ()):
        self.doc = document
        self._signed = tuple(signed)  # the components' signed parameters (model/components.py)
        self.problems = Problems(source)
        self._share = share  # parse each distinct text once per scope (False: every element on its own, for tests)
        self._parsed: dict[tuple, tuple[Scope, sympy.Expr | None, str | None]] = {}
        self._reciprocals: dict[tuple, sympy.Expr] = {}

    def read(self) -> BondGraph:
        self._header()
        self.problems.raise_if_any()
        parameters = self._parameters()
        inputs = self._inputs()
        raw_elements = self._table("elements")
        kinds = self._kinds(raw_elements)
        bonds = self._bonds(kinds)
        states = self._state_names(raw_elements, kinds)
        integrator_names = list(self._table("integrators"))
        self._check_namespace(parameters, inputs, states, integrator_names)
        self.problems.raise_if_any()
        symbols = {n: make_symbol(n) for n in [*(p.name for p in parameters), *(i.name for i in inputs)]}
        symbols.update({n: make_symbol(n) for n in [*states.values(), *integrator_names]})
        self._values = {make_symbol(p.name): p.value for p in parameters}
        elements = self._elements(raw_elements, kinds, states, symbols, {p.name for p in parameters})
        self._check_structure(kinds, bonds)
        integrators = self._expressions("integrators", symbols, kinds)
        outputs = self._outputs(symbols, kinds, set(states.values()) | set(integrator_names), integrators)
        self._check_inputs_used(inputs, elements, outputs, integrators)
        stages = self._expressions("stages", symbols, kinds)
        losses = loss_components(elements)
        for stage in stages:
            if (why := check_name(stage.name, "stage name") or stage_column_problem(stage.name, losses)) is not None:
                self.problems.add(f"stage {stage.name!r}", why)
        self._check_port_references(kinds, [*(("output", o) for o in outputs), *(("integrator", i) for i in integrators),
                                            *(("stage", s) for s in stages)])
        order = self._state_order([*states.values(), *integrator_names])
        self.problems.raise_if_any()
        graph = BondGraph(
            name=self.doc["name"],
            source=self.problems.source,
            parameters=parameters,
            inputs=inputs,
            elements=elements,
            bonds=bonds,
            outputs=outputs,
            integrators=integrators,
            doc=self._text("", self.doc, "doc"),
            state_order=order,
            stages=stages,
            signed=self._signed_values(parameters),
            components=self._components({p.name for p in parameters}),
        )
        for problem in value_problems(graph):
            self.problems.add("", problem)
        self.problems.raise_if_any()
        return graph

    def _signed_values(self, parameters: tuple[Parameter, ...]) -> tuple[SignedValue, ...]:
        """The components' signed parameters as expressions of the model's parameters (a text that does not
        parse was reported by the expansion, in the user's names)."""
        scope = Scope({p.name: make_symbol(p.name) for p in parameters})
        found = []
        for claim in self._signed:
            try:
                expression = parse_expression(claim.text, scope)
            except ExpressionError:
                continue
            parameter = claim.parameter
            found.append(SignedValue(claim.component, claim.component_type, parameter.name, parameter.doc,
                                     parameter.unit, expression, parameter.sign.value))
        return tuple(found)

    def _components(self, parameter_names) -> tuple[ComponentInstance, ...]:
        """The expanded ``[components]`` instances, each parameter an expression of the model's parameters (their
        texts were checked in the expansion; one that does not parse here is left out)."""
        scope = Scope({n: make_symbol(n) for n in parameter_names})
        result = []
        for name, spec in self.doc.get(INSTANCES, {}).items():
            parameters = []
            for parameter, text in spec["parameters"].items():
                try:
                    parameters.append((parameter, parse_expression(text, scope)))
                except ExpressionError:
                    continue
            result.append(ComponentInstance(name, spec["type"], tuple(parameters)))
        return tuple(result)

    # -- top level -----------------------------------------------------
    def _header(self) -> None:
        """What the schema (model/schema.py) cannot say about the top level."""
        if (why := check_name(self.doc["name"], "model name")) is not None:
            self.problems.add("", why)
        if not self.doc.get("elements"):
            self.problems.add("", "missing or empty [elements] table")

    def _table(self, name: str) -> dict[str, Any]:
        return self.doc.get(name, {})

    def _parameters(self) -> tuple[Parameter, ...]:
        result = []
        for name, spec in self._table("parameters").items():
            where = f"parameter {name!r}"
            if (why := check_name(name, "parameter name")) is not None:
                self.problems.add(where, why)
                continue
            fields = spec if isinstance(spec, dict) else {"value": spec}
            value = fields["value"]
            if (why := range_problem(getattr(value, "text", value))) is not None:
                self.problems.add(where, f"value {getattr(value, 'text', repr(value))} {why}")
                continue
            unit, doc = self._text(where, fields, "unit"), self._text(where, fields, "doc")
            try:
                si_value = parse_unit_text(unit).to_si(value) if unit is not None else float(value)
            except ModelError as exc:
                self.problems.add(where, str(exc))
                continue
            if unit is not None and (why := limit_unit_problem(name, unit)) is not None:
                self.problems.add(where, why)
                continue
            result.append(Parameter(name, si_value, unit, doc))
        return tuple(result)

    def _inputs(self) -> tuple[Input, ...]:
        result = []
        for name, spec in self._table("inputs").items():
            where = f"input {name!r}"
            if (why := check_name(name, "input name")) is not None:
                self.problems.add(where, why)
                continue
            unit = self._text(where, spec, "unit")
            if unit is not None and parse_unit_text(unit).factor != 1:
                self.problems.add(where, f"unit {unit!r} is scaled: inputs are in SI units, write {parse_unit_text(unit).si!r}")
                continue
            result.append(Input(name, unit, self._text(where, spec, "doc")))
        return tuple(result)

    def _text(self, where: str, fields: Mapping[str, Any], key: str) -> str | None:
        """A doc or unit string: free text, but it reaches C comments, C strings and XML."""
        value = fields.get(key)
        if value is None:
            return None
        if (why := text_problem(value)) is not None:
            self.problems.add(where, f"{key}: {why}")
            return None
        if key == "unit":
            try:
                parse_unit(value)
            except ModelError as exc:
                self.problems.add(where, str(exc))
                return None
        return value

    # -- elements and bonds --------------------------------------------
    def _kinds(self, raw: Mapping[str, Any]) -> dict[str, ElementKind]:
        kinds = {}
        for name, spec in raw.items():
            where = f"element {name!r}"
            if (why := check_name(name, "element name")) is not None:
                self.problems.add(where, why)
                continue
            kinds[name] = ElementKind.parse(spec["kind"])  # its keys and their types: the schema
        return kinds

    def _bonds(self, kinds: Mapping[str, ElementKind]) -> tuple[Bond, ...]:
        bonds = []
        for index, text in enumerate(self.doc["bonds"]):
            match = _BOND.match(text)
            if match is None:
                self.problems.add(_bond_where(index, text), 'expected "A -> B"')
                continue
            tail, head = match.groups()
            if tail in kinds and head in kinds and tail != head:
                bonds.append(Bond(len(bonds), tail, head))
                continue
            missing = [n for n in (tail, head) if n not in kinds]
            if missing and all(n in self.doc.get("elements", {}) for n in missing):
                continue  # an element refused by its name: its own line says why, the bond adds nothing
            if missing:
                self.problems.add(_bond_where(index, text), f"names no element {missing[0][:40]!r}")
            else:
                self.problems.add(_bond_where(index, text), "connects an element to itself")
        return tuple(bonds)

    def _state_names(self, raw: Mapping[str, Any], kinds: Mapping[str, ElementKind]) -> dict[str, str]:
        states = {}
        for name, kind in kinds.items():
            if kind.is_storage:
                default = f"{'q' if kind is ElementKind.C else 'p'}_{name}"
                states[name] = raw[name].get("state", default)
                if (why := check_name(states[name], "state name")) is not None:
                    self.problems.add(f"element {name!r}", why)
        return states

    def _check_namespace(self, parameters, inputs, states: Mapping[str, str], integrators: list[str]) -> None:
        seen: dict[str, str] = {}
        entries = [("parameter", p.name) for p in parameters] + [("input", i.name) for i in inputs]
        entries += [(f"state of element {el!r}", s) for el, s in states.items()]
        for name in integrators:
            if (why := check_name(name, "integrator name")) is not None:
                self.problems.add(f"integrator {name!r}", why)
            entries.append(("integrator", name))
        for what, name in entries:
            if not isinstance(name, str):
                continue
            if name in RESERVED:
                self.problems.add(f"{what} {name!r}", f"name {name!r} is reserved")
            elif what != "parameter" and (why := trajectory_column_problem(name)) is not None:
                self.problems.add(f"{what} {name!r}", why)  # a parameter is no column of simulate --csv
            elif name in seen:
                self.problems.add(f"{what} {name!r}", f"duplicate name: also a {seen[name]}")
            else:
                seen[name] = what

    def _elements(self, raw, kinds, states, symbols, parameter_names) -> tuple[Element, ...]:
        elements = []
        parameter_scope = Scope({n: s for n, s in symbols.items() if n in parameter_names})
        modulus_scope = Scope(symbols)
        self._constant_scope = Scope(parameter_scope.symbols)  # a source's constant: parameters, no port references
        self._state_symbols = {n: symbols[n] for n in states.values()}  # made once, with the parameters
        for name, kind in kinds.items():
            spec = raw[name]
            where = f"element {name!r}"
            element = self._element(name, kind, spec, where, states.get(name), parameter_scope, modulus_scope)
            component = spec.get("component")
            if component is not None and (why := check_name(component, "component")) is not None:
                self.problems.add(where, why)
            elif element is not None:
                elements.append(element if component is None else replace(element, component=component))
        return tuple(elements)

    def _element(self, name, kind, spec, where, state, parameter_scope, modulus_scope) -> Element | None:
        doc = self._text(where, spec, "doc")
        if kind.is_junction:
            return Element(name, kind, doc=doc)
        if kind.is_source:
            return self._source(name, kind, spec, where, doc, parameter_scope)
        scope = modulus_scope if kind in (ElementKind.MTF, ElementKind.MGY) else parameter_scope
        value = self._expression(where, "value", spec.get("value"), scope, shared=True) if "value" in spec else None
        if kind.is_two_port:
            if value is None:
                if "value" not in spec:  # a value that did not parse is already reported
                    self.problems.add(where, f"{with_article(kind)} needs a 'value' (its modulus)")
                return None
            return Element(name, kind, value=value, doc=doc)
        law = self._law(name, kind, spec, where, state, value, parameter_scope)
        if law is None:
            return None
        return Element(name, kind, value=value, law=law, state=state, doc=doc)

    def _source(self, name, kind, spec, where, doc, parameter_scope) -> Element | None:
        has_input, has_value = "input" in spec, "value" in spec
        if has_input == has_value:
            self.problems.add(where, "a source takes exactly one of 'input' or 'value'")
            return None
        if has_input:
            inputs = set(self._table("inputs"))
            if spec["input"] not in inputs:
                self.problems.add(where, f"input {str(spec['input'])[:40]!r} is not declared in [inputs]")
                return None
            return Element(name, kind, input=spec["input"], doc=doc)
        value = self._expression(where, "value", spec["value"], self._constant_scope, shared=True)  # a constant of parameters
        return None if value is None else Element(name, kind, value=value, doc=doc)

    def _law(self, name, kind, spec, where, state, value, parameter_scope) -> Law | None:
        """The constitutive law: an explicit 'effort'/'flow' key or the linear one."""
        keys = [k for k in ("effort", "flow") if k in spec]
        if len(keys) > 1:
            self.problems.add(where, "give at most one of 'effort' or 'flow'")
            return None
        if keys and "value" in spec:  # the law would win and the value be silently ignored
            self.problems.add(where, f"'value' and '{keys[0]}' both give its law ('{keys[0]}' would silently win): keep "
                                     f"'{keys[0]}' and remove 'value', or keep 'value' alone for the linear law")
            return None
        if not keys:
            if "energy" in spec:
                self.problems.add(where, "'energy' goes with an explicit 'effort' (C) or 'flow' (I) law")
                return None
            if value is None:
                if "value" not in spec:  # a value that did not parse is already reported
                    self.problems.add(where, f"{with_article(kind)} needs a 'value' or a constitutive law")
                return None
            return self._linear_law(name, kind, state, value)
        output = LawOutput(keys[0])
        if kind.is_storage:
            scope = Scope({**parameter_scope.symbols, state: make_symbol(state)})
        else:  # a resistor may be modulated by states (an end stop's damping acts only in contact)
            scope = Scope({**parameter_scope.symbols, **self._state_symbols}, {name})
        expression = self._expression(where, output.value, spec[output.value], scope)
        if expression is None:
            return None
        wrong_port = (effort_symbol if output is LawOutput.EFFORT else flow_symbol)(name)
        if expression.has(wrong_port):
            self.problems.add(where, f"the {output.value} law may not refer to its own {output.value}")
            return None
        energy = None
        if "energy" in spec:
            energy = self._expression(where, "energy", spec["energy"], scope)
            if energy is None:
                return None
            if (why := energy_problem(energy, expression, make_symbol(state), self._values)) is not None:
                self.problems.add(where, why)
                return None
        return Law(output, expression, inverse=_linear_inverse(kind, name, output, expression), energy=energy)

    def _linear_law(self, name: str, kind: ElementKind, state: str | None, value: sympy.Expr) -> Law:
        """``q/C``, ``p/I`` or ``R*f(R)`` (with its inverse ``e(R)/R``), built as sympy's ``/`` and ``*`` build them."""
        if self._share:
            product, key = symbol_product, (type(value), value)  # the type too: 2 and 2.0 stay apart in any sympy
            reciprocal = self._reciprocals.get(key)
            if reciprocal is None:
                reciprocal = self._reciprocals[key] = 1 / value
        else:
            def product(symbol, factor):
                return symbol * factor
            reciprocal = 1 / value
        if kind is ElementKind.R:
            return Law(LawOutput.EFFORT, product(value, flow_symbol(name)), linear_value=value,
                       inverse=product(effort_symbol(name), reciprocal))
        output = LawOutput.FLOW if kind is ElementKind.I else LawOutput.EFFORT
        return Law(output, product(self._state_symbols[state], reciprocal), linear_value=value)

    def _expression(self, where: str, key: str, text: object, scope: Scope, shared: bool = False) -> sympy.Expr | None:
        """``text`` parsed in ``scope``; with ``shared``, a text met before in the same scope object is parsed once
        (the expression, or the reason it is refused, is the same for every element that writes it)."""
        memo = (id(scope), type(text), text) if shared and self._share and isinstance(text, (str, int, float)) else None
        if memo is not None and memo in self._parsed:
            _, expression, reason = self._parsed[memo]
        else:
            try:
                expression, reason = parse_expression(text, scope), None
            except ExpressionError as exc:
                expression, reason = None, str(exc)
            if memo is not None:
                self._parsed[memo] = (scope, expression, reason)  # the scope held, so its id is not reused
        if reason is not None:
            self.problems.add(where, f"{key}: {reason}")
        return expression

    def _check_structure(self, kinds: Mapping[str, ElementKind], bonds: tuple[Bond, ...]) -> None:
        ins = {n: 0 for n in kinds}
        outs = {n: 0 for n in kinds}
        for bond in bonds:
            outs[bond.tail] += 1
            ins[bond.head] += 1
        for name, kind in kinds.items():
            where = f"element {name!r}"
            total = ins[name] + outs[name]
            if kind.is_one_port and total != 1:
                self.problems.add(where, f"a one-port ({kind.value}) needs exactly one bond, has {total}")
            elif kind.is_one_port and not kind.is_source and outs[name]:
                self.problems.add(where, f"the bond of {with_article(kind)} must point into it (power absorbed)")
            elif kind.is_two_port and (ins[name], outs[name]) != (1, 1):
                self.problems.add(
                    where, f"{with_article(kind)} needs one bond in (port 1) and one out (port 2), has {ins[name]} in and {outs[name]} out"
                )
            elif kind.is_junction and total < 2:
                self.problems.add(where, f"{with_article(kind)}-junction needs at least two bonds, has {total}")

    def _state_order(self, names: list[str]) -> tuple[str, ...]:
        order = self.doc.get("state_order")
        if order is None:
            return ()
        unknown = [n for n in order if n not in names]
        repeated = sorted({n for n in order if order.count(n) > 1})
        if unknown:
            self.problems.add("state_order", f"{unknown[0][:40]!r} is not a state (states: {', '.join(names)})")
        elif repeated:
            self.problems.add("state_order", f"must list every state once (repeated: {', '.join(repeated)})")
        return tuple(order)  # (a state left out is refused after causality: a storage merged away has none)

    # -- outputs ---------------------------------------------------------
    def _expressions(self, table: str, symbols, kinds) -> tuple[Output, ...]:
        result = []
        scope = Scope(symbols, set(kinds))
        for name, text in self._table(table).items():
            expression = self._expression(f"{table[:-1]} {name!r}", "expression", text, scope)
            if expression is not None:
                result.append(Output(name, expression, str(text)))
        return tuple(result)

    def _outputs(self, symbols, kinds, state_names: set[str], integrators) -> tuple[Output, ...]:
        names = set(symbols)
        outputs = self._expressions("outputs", symbols, kinds)
        for output in outputs:
            where = f"output {output.name!r}"
            if (why := check_name(output.name, "output name")) is not None:
                self.problems.add(where, why)
            elif output.name in RESERVED:
                self.problems.add(where, f"name {output.name!r} is reserved")
            elif (why := trajectory_column_problem(output.name)) is not None and output.name not in state_names:
                self.problems.add(where, why)  # (an output equal to its state is refused with the state)
            elif output.name in names and not (
                output.name in state_names and output.expression == make_symbol(output.name)
            ):
                self.problems.add(where, "duplicate name: an output may share a name only with the state it equals")
        return outputs

    def _check_port_references(self, kinds: Mapping[str, ElementKind], expressions: list[tuple[str, Output]]) -> None:
        """``e(X)``/``f(X)`` need a one-port, ``e`` of a 0- or ``f`` of a 1-junction (``expressions``: (what, expression),
        what being ``output``, ``integrator`` or ``stage``)."""
        for what, output in expressions:
            for symbol in sorted(output.expression.free_symbols, key=lambda s: s.name):  # one order in every process
                port, _, element = symbol.name.partition("(")
                element = element.rstrip(")")
                if element not in kinds:
                    continue
                kind = kinds[element]
                common = {ElementKind.ZERO: "e", ElementKind.ONE: "f"}.get(kind)
                if kind.is_two_port or (kind.is_junction and port != common):
                    self.problems.add(
                        f"{what} {output.name!r}",
                        f"{symbol.name} is ambiguous: use e()/f() of a one-port, e() of a 0- or f() of a 1-junction",
                    )

    def _check_inputs_used(self, inputs, elements, outputs, integrators) -> None:
        used = {e.input for e in elements if e.input}
        for expression in [e.value for e in elements if e.value is not None] + [o.expression for o in (*outputs, *integrators)]:
            used |= {s.name for s in expression.free_symbols}
        for item in inputs:
            if item.name not in used:
                self.problems.add(f"input {item.name!r}", "is declared but no source or expression uses it")


def _linear_inverse(kind: ElementKind, name: str, output: LawOutput, expression: sympy.Expr) -> sympy.Expr | None:
    """An R law ``out = c*own`` (``c`` free of ``own``) solved for ``own``; None otherwise.

    Such a resistor may take either causality, like a linear one.
    """
    if kind is not ElementKind.R:
        return None
    own = flow_symbol(name) if output is LawOutput.EFFORT else effort_symbol(name)
    other = effort_symbol(name) if output is LawOutput.EFFORT else flow_symbol(name)
    quotient = expression / own
    if quotient.has(own) and _varies_with(quotient, own):
        return None  # not c*own: no cancellation can take own out of it (cancel took 4-10 ms a valve law)
    coefficient = bounded_cancel(quotient)
    if coefficient.has(own) or coefficient == 0:
        return None
    return other / coefficient


_PROBE_POINTS = (sympy.Rational(3, 7), sympy.Rational(-5, 11))
"""Two values of a law's own variable at which :func:`_varies_with` compares ``law / own``."""


def _varies_with(quotient: sympy.Expr, own: sympy.Symbol) -> bool:
    """Whether ``quotient`` surely changes with ``own``: its values at the two :data:`_PROBE_POINTS` (every other
    symbol at one fixed rational each) differ by more than 1e-20 of their size at 40 digits.  A quotient that is
    the same at both, or not a finite real number at either, is not decided here (False): the cancellation decides."""
    others = sorted(quotient.free_symbols - {own}, key=str)
    values = {symbol: sympy.Rational(2 * k + 13, k + 17) for k, symbol in enumerate(others)}
    sides = []
    for point in _PROBE_POINTS:
        try:
            number = quotient.xreplace({**values, own: point}).evalf(40)
            value = mpmath.mpf(number._mpf_) if number.is_Float else mpmath.mpf(int(number.p)) / int(number.q) if number.is_Rational else None
        except (TypeError, ValueError, ZeroDivisionError, AttributeError):
            return False
        if value is None or not mpmath.isfinite(value):
            return False
        sides.append(value)
    return abs(sides[0] - sides[1]) > mpmath.mpf(10) ** -20 * (abs(sides[0]) + abs(sides[1]))




def energy_problem(energy: sympy.Expr, law: sympy.Expr, state: sympy.Symbol, values: Mapping) -> str | None:
    """Why a stated stored energy is not the integral of the storage's law, or None.

    ``d energy / d state`` must equal the law to a relative 1e-9.  Checked
    numerically at the file's parameter values and at a perturbed set, for
    states from 1e-9 to 1e3 of both signs, then between them by a dense scan
    in doubles (:func:`_scan_suspects`, 100 states a decade, 1e-18 to 1e6, and
    the law's parameter scales) whose
    worst disagreements are checked the same way; points where either side
    is not real are skipped.  Each side is evaluated at 30 digits and again at 60;
    where the two disagree (cancellation: ``tanh(z) - tanh(z)*sech(z)**2`` is
    ``tanh(z)**3``, 1e-16 of its terms at ``z = 1e-8``) the digits are doubled
    until two evaluations agree (:func:`_settled`), so what is compared are
    the sides' values, not their rounding errors.
    """
    if energy.free_symbols - set(values) - {state}:
        return "energy: may use only parameters and the element's own state"
    derivative = sympy_diff(energy, state)  # sympy's diff without a Derivative at every node (same expression)
    used = sorted((derivative.free_symbols | law.free_symbols) - {state}, key=str)
    functions = [lambdified([state, *used], side, "mpmath") for side in (derivative, law)]
    checked = 0
    for scale in (1.0, 1.37):
        for magnitude in (1e-9, 1e-6, 1e-4, 1e-3, 3e-2, 0.1, 1.0, 1e3):
            for point in (magnitude, -magnitude):
                sides = [_settled(function, point, [values[symbol] * scale for symbol in used]) for function in functions]
                if any(side is None for side in sides):
                    continue  # outside the law's domain (an accumulator beyond its gas volume)
                left, right = sides
                checked += 1
                if abs(left - right) > mpmath.mpf(1e-9) * (abs(left) + abs(right)) + mpmath.mpf(1e-200):
                    return _differs(left, right, state, f"{point:g}")
    if checked < 4:
        return "energy: could not be checked against the law (not real at the test points)"
    doubles = [lambdified([state, *used], side, "numpy") for side in (derivative, law)]  # (both scales' scan)
    for scale in (1.0, 1.37):  # between those points: a dense scan in doubles, its suspects settled as above
        arguments = [values[symbol] * scale for symbol in used]
        for point in _scan_suspects(doubles, arguments):
            sides = [_settled(function, point, arguments) for function in functions]
            if any(side is None for side in sides):
                continue
            left, right = sides
            if abs(left - right) > mpmath.mpf(1e-9) * (abs(left) + abs(right)) + mpmath.mpf(1e-200):
                return _differs(left, right, state, f"{point:.6g}")
    return None


SCAN_DECADES = (-18, 6, 100)
"""The dense scan's states: 100 a decade from 1e-18 to 1e6, both signs (neighbours 2.3 % apart), so a
difference confined to a narrow band (a bump of the energy 40 widths from 0) is not stepped over; and
each parameter value of the law times 1e-3 to 1e3 (a law whose scale is below 1e-18 or above 1e6)."""
SCAN_SUSPECTS = 64
"""Points of the scan settled in many digits: the state where the sides differ most in doubles in each decade
of each sign (at most this many), and the first states where one side overflows in doubles."""


def _scan_suspects(functions: list, arguments: list[float]) -> list[float]:
    """The states of the scan (:data:`SCAN_DECADES`) where, in doubles, the energy's derivative and the law (``functions``:
    both as numpy functions of the state and the ``arguments``, lambdified once for both scales) differ by more than a
    relative 1e-6 (far above their rounding for any but a cancelling law), the worst of each decade of each sign
    first; then states where one side is a number in doubles and the other is not (its doubles overflow, or it
    is out of its domain there, which the settling in many digits tells apart)."""
    import warnings

    import numpy as np

    low, high, per_decade = SCAN_DECADES
    scales = [abs(a) for a in arguments if a and math.isfinite(a)]  # the law's own scales (x0 = 1e-14, a stroke)
    magnitudes = np.concatenate([np.logspace(low, high, (high - low) * per_decade + 1),
                                 np.outer(scales, np.geomspace(1e-3, 1e3, 61)).ravel()])
    magnitudes = np.unique(magnitudes[magnitudes > 0])
    states = np.concatenate([-magnitudes[::-1], magnitudes])
    sides = []
    for function in functions:
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                value = np.asarray(function(states, *arguments), dtype=complex)
            except (ZeroDivisionError, ValueError, OverflowError, TypeError, FloatingPointError):
                return []
        sides.append(np.broadcast_to(value, states.shape))
    left, right = sides
    with np.errstate(all="ignore"):
        real = (left.imag == 0) & (right.imag == 0) & ~np.isnan(left.real) & ~np.isnan(right.real)
        finite = np.isfinite(left.real) & np.isfinite(right.real)
        gap = np.abs(left.real - right.real) / (np.abs(left.real) + np.abs(right.real) + 1e-300)
        gap = np.where(real & finite, gap, 0.0)
    suspects = np.flatnonzero(gap > 1e-6)
    # the worst state of each decade of each sign: rounding near 0 (a difference of exponentials in doubles)
    # cannot crowd out a real disagreement elsewhere
    ranked = suspects[np.argsort(-gap[suspects], kind="stable")]
    _, first = np.unique(_decades(states[ranked]), return_index=True)  # each decade's first, i.e. worst, state
    worst = ranked[np.sort(first)][:SCAN_SUSPECTS]
    # where one side is a number in doubles and the other is not (out of a side's domain, or its doubles
    # overflow; mpmath does not): the state nearest 0 and the farthest of each decade of each sign
    usable = [(side.imag == 0) & np.isfinite(side.real) for side in (left, right)]
    lopsided = np.flatnonzero(usable[0] != usable[1])
    bands = _decades(states[lopsided])
    farthest = [lopsided[bands == band][np.argmax(np.abs(states[lopsided[bands == band]]))] for band in np.unique(bands)]
    nearest = [*lopsided[states[lopsided] < 0][-1:], *lopsided[states[lopsided] > 0][:1]]
    return [float(states[k]) for k in [*worst, *nearest, *farthest[:SCAN_SUSPECTS]]]


def _decades(states):
    """A label for the decade and sign of each state (non-zero): ``sign * (floor(log10 |x|) + 400)``."""
    import numpy as np

    return np.sign(states) * (np.floor(np.log10(np.abs(states))) + 400)


def _settled(function, point: float, arguments: list[float]) -> mpmath.mpf | None:
    """``function(point, *arguments)`` to the digits at which it stops changing, or None where it is not real.

    Evaluated at 30, 60, 120 and 240 digits: the first value that two
    successive precisions agree on to 1e-20 relative is returned (the last
    one if none settle); None where it is not a finite real (mpmath's numbers do
    not overflow, so a side that grows far beyond the other is compared, not skipped).
    """
    previous = None
    for digits in (30, 60, 120, 240):
        with mpmath.workdps(digits):
            try:
                value = function(mpmath.mpf(point), *(mpmath.mpf(a) for a in arguments))
            except (ZeroDivisionError, ValueError, OverflowError):
                return None
            if isinstance(value, (int, float)):  # a constant side: lambdify returns a plain number (energy = 5)
                value = mpmath.mpf(value)
            if not (isinstance(value, mpmath.mpf) and mpmath.isfinite(value)):
                return None  # not real there (mpmath has no overflow: a huge side is compared, not skipped)
            value = +value
            if previous is not None and abs(value - previous) <= mpmath.mpf(1e-20) * abs(value):
                return value
            previous = value
    return previous


def _differs(left: mpmath.mpf, right: mpmath.mpf, state: sympy.Symbol, point: str) -> str:
    """The energy's problem where its derivative ``left`` is not the law ``right``: both values and how far apart."""
    shown = _distinct(left, right)
    relative = abs(left - right) / max(abs(left), abs(right))
    return (f"energy: its derivative {shown[0]} differs from the law {shown[1]} at {state} = {point} (relative "
            f"difference {float(relative):.3g}, more than the 1e-9 allowed)")


def _distinct(left: mpmath.mpf, right: mpmath.mpf) -> tuple[str, str]:
    """The two numbers with the fewest significant digits (6 at least) that tell them apart."""
    for digits in range(6, 18):
        shown = f"{float(left):.{digits}g}", f"{float(right):.{digits}g}"
        if shown[0] != shown[1]:
            return shown
    for digits in range(18, 31):  # closer than doubles tell apart
        shown = mpmath.nstr(left, digits), mpmath.nstr(right, digits)
        if shown[0] != shown[1]:
            break
    return shown
