"""What a component is: parameters with units, named ports, equations, and a bond-graph fragment.

A fragment is written in the model format's own terms (element tables and
``"a -> b"`` bonds with local names), so an instance expands into ordinary
elements that the one validator checks.  Its expressions name the
component's parameters; expansion substitutes the instance's values.
"""

from __future__ import annotations

import enum
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import sympy


class Sign(str, enum.Enum):
    """The sign a component parameter's value must have, by what it means (an area, a damping, ...).

    The rule is the component's, not the bond graph's: a plain TF or GY a
    model writes may have either sign (a convention of its own graph), but a
    piston area, a pump displacement or a motor constant is a positive
    magnitude, and a damping or leakage coefficient is never negative.
    :func:`ehspcs_sym.model.checks.sign_problem` applies it wherever a value
    enters (the model file, ``--set``, a sweep's points, the generated
    ``params_check``).
    """

    POSITIVE = "positive"        # strictly > 0: areas, displacements, motor constants, masses, lengths, capacities
    NONNEGATIVE = "nonnegative"  # >= 0: damping and leakage coefficients, preloads, where 0 means "none"

    @property
    def phrase(self) -> str:
        """``must be positive`` or ``must not be negative``, as a message says it."""
        return "must be positive" if self is Sign.POSITIVE else "must not be negative"

    def holds(self, value: float) -> bool:
        """True when the finite ``value`` has this sign (``-0.0`` is 0)."""
        return value > 0 if self is Sign.POSITIVE else value >= 0


@dataclass(frozen=True)
class ComponentParameter:
    """A parameter of a component type.

    Attributes
    ----------
    name, unit, doc
        Its local name, its unit (checked against the value given) and meaning.
    default
        Used when an instance omits it; None makes it required.
    optional_element
        If set, omitting the parameter leaves this element (and its bond) out.
    angles
        The powers of the plane angle the unit of a value may hold (``(0, -1)`` for a motor constant:
        N*m/A as a torque constant, V*s/rad or V/krpm as a back-EMF constant); None: that of
        ``unit`` only (``m^3/rad``: -1, ``1``: 0), see :func:`ehspcs_sym.units.angle_problem`.
    sign
        The sign its value must have (:class:`Sign`), or None where either sign means something
        (a position, a force that may aid or oppose).
    """

    name: str
    unit: str
    doc: str
    default: float | None = None
    optional_element: str | None = None
    angles: tuple[int, ...] | None = None
    sign: Sign | None = None

    def __post_init__(self) -> None:
        if self.sign is not None and not isinstance(self.sign, Sign):
            object.__setattr__(self, "sign", Sign(self.sign))  # "positive" is Sign.POSITIVE; anything else is refused


@dataclass(frozen=True)
class Port:
    """A named connection point: a junction of the fragment that model bonds may attach to."""

    name: str
    junction: str
    doc: str


@dataclass(frozen=True)
class ComponentType:
    """A component: its parameters, ports, equations and fragment.

    Attributes
    ----------
    name, doc
        The ``type`` a model file names, and a description citing the paper.
    parameters, ports
        Its parameters and ports.
    states
        Local state keys (``state`` of its storages) an instance may rename.
    elements, bonds
        The fragment, with local element names and expressions in the
        parameter names.
    equations
        The paper's equations of the component, as sympy equalities in its
        parameter symbols and port variables (Laplace variable ``s``).
    """

    name: str
    doc: str
    parameters: tuple[ComponentParameter, ...]
    ports: tuple[Port, ...]
    elements: Mapping[str, Mapping[str, str]]
    bonds: tuple[str, ...]
    equations: Callable[[], dict[str, sympy.Eq]] = field(compare=False, default=dict)

    @property
    def states(self) -> tuple[str, ...]:
        return tuple(spec["state"] for spec in self.elements.values() if "state" in spec)

    def parameter(self, name: str) -> ComponentParameter | None:
        return next((p for p in self.parameters if p.name == name), None)


class ComponentLibrary:
    """A set of component types by name, passed to the model parser."""

    def __init__(self, types: list[ComponentType]):
        self._types = {t.name: t for t in types}

    def __contains__(self, name: object) -> bool:
        return name in self._types

    def __getitem__(self, name: str) -> ComponentType:
        return self._types[name]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(sorted(self._types))


def default_library() -> ComponentLibrary:
    """The components of the seed paper: PMSM, pump, cylinder, lines and shaft."""
    from ehspcs_sym.components import (
        accumulator, check_valve, cylinder, end_stop, lines, loads, orifice, pmsm, pump, relief_valve, seal_friction,
    )

    return ComponentLibrary([
        pmsm.PMSM, pump.PUMP, cylinder.CYLINDER, lines.LINE, lines.SHAFT,
        relief_valve.RELIEF_VALVE, check_valve.CHECK_VALVE, orifice.ORIFICE, end_stop.END_STOP,
        seal_friction.SEAL_FRICTION, accumulator.ACCUMULATOR, loads.POLE_PIECE, loads.CONSTANT_FORCE, loads.GRAVITY,
    ])


def laplace_symbols(names: str) -> tuple[sympy.Symbol, ...]:
    """Real symbols for component equations (the same symbols the pipeline uses)."""
    return sympy.symbols(names, real=True)
