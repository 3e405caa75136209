"""The validated bond graph: elements, bonds, parameters, inputs and outputs.

A :class:`BondGraph` is what the model-file parser produces and what the
causality stage consumes.  It is immutable; expressions inside it are sympy
expressions over real symbols named after the model's parameters, inputs and
states, plus the placeholders ``e(X)`` / ``f(X)`` for the effort / flow of
element ``X`` (see :func:`effort_symbol`, :func:`flow_symbol`).

Sign conventions (the model-file contract):

* a bond ``A -> B`` carries positive power from ``A`` to ``B``;
* C, I and R bonds point into the element (power absorbed is positive);
* a TF or GY has exactly one bond pointing in (port 1) and one out (port 2);
* ``TF(r)``: ``e1 = r*e2``, ``f2 = r*f1``; ``GY(r)``: ``e1 = r*f2``, ``e2 = r*f1``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field, replace
from functools import cached_property

import sympy


class ElementKind(str, enum.Enum):
    """The kinds of bond-graph element the model format knows."""

    SE = "Se"
    SF = "Sf"
    C = "C"
    I = "I"  # noqa: E741 - the bond-graph name of an inertance
    R = "R"
    TF = "TF"
    GY = "GY"
    MTF = "MTF"
    MGY = "MGY"
    ZERO = "0"
    ONE = "1"

    @property
    def is_source(self) -> bool:
        return self in _SOURCES

    @property
    def is_storage(self) -> bool:
        return self in _STORAGES

    @property
    def is_junction(self) -> bool:
        return self in _JUNCTIONS

    @property
    def is_transformer(self) -> bool:
        return self in _TRANSFORMERS

    @property
    def is_gyrator(self) -> bool:
        return self in _GYRATORS

    @property
    def is_two_port(self) -> bool:
        return self in _TWO_PORTS

    @property
    def is_one_port(self) -> bool:
        return self not in _TWO_PORTS and self not in _JUNCTIONS

    @classmethod
    def parse(cls, text: object) -> "ElementKind":
        """The kind named ``text``; ``ValueError`` listing the valid ones."""
        if isinstance(text, str) and text in cls._value2member_map_:  # the enum's own table: one lookup an element
            return cls._value2member_map_[text]
        for kind in cls:
            if kind.value == text:
                return kind
        valid = ", ".join(k.value for k in cls)
        raise ValueError(f"unknown kind {text!r} (valid: {valid})")


_SOURCES = frozenset({ElementKind.SE, ElementKind.SF})
_STORAGES = frozenset({ElementKind.C, ElementKind.I})
_JUNCTIONS = frozenset({ElementKind.ZERO, ElementKind.ONE})
_TRANSFORMERS = frozenset({ElementKind.TF, ElementKind.MTF})
_GYRATORS = frozenset({ElementKind.GY, ElementKind.MGY})
_TWO_PORTS = _TRANSFORMERS | _GYRATORS


class LawOutput(str, enum.Enum):
    """Which variable a constitutive law computes."""

    EFFORT = "effort"
    FLOW = "flow"


def make_symbol(name: str) -> sympy.Symbol:
    """The real sympy symbol for a model name (parameter, input or state)."""
    return sympy.Symbol(name, real=True)


def effort_symbol(element: str) -> sympy.Symbol:
    """Placeholder for ``e(element)`` inside parsed expressions."""
    return sympy.Symbol(f"e({element})", real=True)


def flow_symbol(element: str) -> sympy.Symbol:
    """Placeholder for ``f(element)`` inside parsed expressions."""
    return sympy.Symbol(f"f({element})", real=True)


@dataclass(frozen=True)
class Parameter:
    """A named constant of the model (``theta``)."""

    name: str
    value: float
    unit: str | None = None
    doc: str | None = None

    @property
    def symbol(self) -> sympy.Symbol:
        return make_symbol(self.name)


@dataclass(frozen=True)
class SignedValue:
    """A component parameter whose value has a sign by what it means: a piston area, a damping, ...

    Attributes
    ----------
    component, component_type
        The instance (``cylinder``) and its type (``hydraulic_cylinder``).
    name, doc, unit
        The component's parameter (``A``), its meaning and its unit.
    expression
        Its value as an expression of the model's parameters (``A``, ``1/R_c``).
    sign
        ``positive`` or ``nonnegative`` (:class:`ehspcs_sym.components.base.Sign`), checked by
        :func:`ehspcs_sym.model.checks.sign_problem`.
    """

    component: str
    component_type: str
    name: str
    doc: str
    unit: str
    expression: sympy.Expr
    sign: str


@dataclass(frozen=True)
class Input:
    """A named input ``u`` of the model, driving a source or a modulus."""

    name: str
    unit: str | None = None
    doc: str | None = None

    @property
    def symbol(self) -> sympy.Symbol:
        return make_symbol(self.name)


@dataclass(frozen=True)
class Law:
    """A constitutive law ``output = expression``.

    For a C the expression is in its state ``q`` (effort law); for an I in its
    state ``p`` (flow law); for an R in ``f(R)`` (effort law) or ``e(R)``
    (flow law).  Linear elements get ``q/C``, ``p/I`` and ``R*f(R)``.
    """

    output: LawOutput
    expression: sympy.Expr
    linear_value: sympy.Expr | None = None  # C, I or R constant when the law is the linear one
    inverse: sympy.Expr | None = None  # an R's law solved for the other variable, when it is linear
    energy: sympy.Expr | None = None  # a C's or I's stored energy stated with its law (d energy/d state = law)


@dataclass(frozen=True)
class Element:
    """One node of the bond graph.

    Attributes
    ----------
    name, kind
        The element's model name and kind.
    value
        C capacitance, I inertance, R resistance, TF/GY modulus, or a source's
        constant; ``None`` for junctions, input-driven sources and
        law-defined elements.
    law
        The constitutive law of a C, I or R.
    input
        The input driving a source, or ``None``.
    state
        The state name of a C or I.
    component
        The component instance that contributed it, if any.
    """

    name: str
    kind: ElementKind
    value: sympy.Expr | None = None
    law: Law | None = None
    input: str | None = None
    state: str | None = None
    doc: str | None = None
    component: str | None = None  # the component instance it came from (groups losses)


@dataclass(frozen=True)
class ComponentInstance:
    """One instance of a ``[components]`` type, as the graph keeps it after expansion.

    Attributes
    ----------
    name, type
        The instance's name (its elements are ``<name>_<local>``, each with ``component = name``) and its
        type's (``"end_stop"``, ``"relief_valve"``).
    parameters
        Each of the type's parameters given or defaulted, with its value as an expression of the model's
        parameters: a number given in the instance is the model parameter ``<name>_<parameter>``.
    """

    name: str
    type: str
    parameters: tuple[tuple[str, sympy.Expr], ...] = ()

    def value(self, parameter: str, values: dict[str, float]) -> float:
        """The parameter's value at the model's parameter ``values`` (by name).

        Only the expression's own symbols are substituted: ``subs`` with every value of the model (47 for the rig)
        sympified and sorted all of them, 2.5 ms a call, for the same result (a symbol absent from the
        expression changes nothing, and the order of the others does not depend on it)."""
        expression = dict(self.parameters)[parameter]
        return float(expression.subs({s: values[s.name] for s in expression.free_symbols if s.name in values}))

    def element(self, local: str) -> str:
        """The model name of the fragment's element ``local``."""
        return f"{self.name}_{local}"


@dataclass(frozen=True)
class Bond:
    """A power bond ``tail -> head``, numbered from 0 in model-file order."""

    index: int
    tail: str
    head: str

    def other_end(self, element: str) -> str:
        return self.head if element == self.tail else self.tail

    def sign_at(self, element: str) -> int:
        """+1 if the bond points into ``element``, -1 if it points out."""
        return 1 if self.head == element else -1

    def label(self) -> str:
        return f"bond {self.index} ({self.tail} -> {self.head})"


@dataclass(frozen=True)
class Output:
    """A named output ``y = expression`` (or an integrator's derivative)."""

    name: str
    expression: sympy.Expr
    text: str = ""


@dataclass(frozen=True)
class BondGraph:
    """A validated bond graph with its parameters, inputs and outputs.

    Attributes
    ----------
    name, source
        The model's name and the file it came from (for messages).
    parameters, inputs, elements, bonds, outputs, integrators
        In model-file order.  An integrator is an extra state that stores no
        energy: ``d(name)/dt = expression``.
    state_order
        When given, the order of the state vector; otherwise storages in
        element order, then integrators.
    signed
        The parameters of its components whose values have a sign (:class:`SignedValue`), in file order.
    """

    name: str
    source: str
    parameters: tuple[Parameter, ...]
    inputs: tuple[Input, ...]
    elements: tuple[Element, ...]
    bonds: tuple[Bond, ...]
    outputs: tuple[Output, ...] = ()
    integrators: tuple[Output, ...] = ()
    doc: str | None = None
    state_order: tuple[str, ...] = ()  # optional order of the state vector (all state names)
    stages: tuple[Output, ...] = ()  # named stage powers of the energy analysis (the paper's Fig. 3)
    signed: tuple[SignedValue, ...] = ()  # component parameters with a sign (a piston area is positive)
    components: tuple[ComponentInstance, ...] = ()  # the [components] instances the elements came from
    content_hash: str = field(default="", compare=False)

    @cached_property
    def element(self) -> dict[str, Element]:
        """Elements by name."""
        return {e.name: e for e in self.elements}

    @cached_property
    def bonds_of(self) -> dict[str, tuple[Bond, ...]]:
        """The bonds at each element, in model-file order."""
        table: dict[str, list[Bond]] = {e.name: [] for e in self.elements}
        for bond in self.bonds:
            table[bond.tail].append(bond)
            table[bond.head].append(bond)
        return {name: tuple(bonds) for name, bonds in table.items()}

    def ports(self, element: str) -> tuple[Bond, Bond]:
        """Port 1 (the bond pointing in) and port 2 (pointing out) of a two-port."""
        bonds = self.bonds_of[element]
        port1 = next(b for b in bonds if b.head == element)
        port2 = next(b for b in bonds if b.tail == element)
        return port1, port2

    def instances_of(self, type_name: str) -> tuple[ComponentInstance, ...]:
        """The component instances of type ``type_name``, in model order."""
        return tuple(c for c in self.components if c.type == type_name)

    @property
    def storages(self) -> tuple[Element, ...]:
        return tuple(e for e in self.elements if e.kind.is_storage)

    @property
    def parameter_values(self) -> dict[str, float]:
        return {p.name: p.value for p in self.parameters}

    def with_parameter_values(self, values: dict[str, float]) -> "BondGraph":
        """A copy with some parameter values replaced (names must exist)."""
        parameters = tuple(
            replace(p, value=float(values[p.name])) if p.name in values else p for p in self.parameters
        )
        return replace(self, parameters=parameters)
