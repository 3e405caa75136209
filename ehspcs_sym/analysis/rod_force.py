"""The force the rod delivers to what it drives: capability's ``rod_force_N`` and ``max_hold_force_N``.

The load's source (input ``F``) is bonded to a 1-junction, the rod, which the
drive (the source of the input ``U``) reaches through one or more bonds.  The
rod delivers the load and every other force on that junction that is not the
drive's and not a mass's (a weight, a spring or its preload, a damper), signed
as the load:

    F_rod = F + s_F sum_o s_o e_o

over those other bonds ``o`` (``s`` +1 for a bond into the junction): with
nothing but the load it is ``F``; under a weight ``Fg`` it is ``F + Fg``.  Held
still (a capability hold), a mass or damper takes nothing, and this is the
force the drive holds.  A model's output ``F_rod`` is taken as it is (the rig's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import BondGraph, ElementKind, make_symbol


@dataclass(frozen=True)
class RodBonds:
    """The load's bond and the other forces' bonds on its 1-junction, each as ``(bond index, s)``."""

    load: tuple[int, int]
    others: tuple[tuple[int, int], ...]


def rod_bonds(graph: BondGraph) -> RodBonds | None:
    """The bonds of :func:`rod_force`; None where the load's source is not on a 1-junction the drive reaches (the
    rod force is then the load itself)."""
    source = next((e.name for e in graph.elements if e.input == "F"), None)
    drive = next((e.name for e in graph.elements if e.input == "U"), None)
    if source is None or drive is None:
        return None
    (bond,) = graph.bonds_of[source]
    junction = bond.other_end(source)
    if graph.element[junction].kind is not ElementKind.ONE:
        return None
    others, driven = [], False
    for b in graph.bonds_of[junction]:
        far = b.other_end(junction)
        if b is bond or graph.element[far].kind is ElementKind.I:
            continue
        if _reaches(graph, far, drive, junction):
            driven = True
        else:
            others.append((b.index, b.sign_at(junction)))
    return RodBonds((bond.index, bond.sign_at(junction)), tuple(others)) if driven else None


def rod_force(system: SymbolicSystem) -> sympy.Expr:
    """``F_rod`` in the states and inputs: the output ``F_rod``, else :func:`rod_bonds`' forces, else ``F``
    (0 without a load input)."""
    outputs = dict(zip(system.output_names, system.outputs))
    if "F_rod" in outputs:
        return outputs["F_rod"]
    if "F" not in system.inputs:
        return sympy.Integer(0)
    bonds = rod_bonds(system.graph)
    load = make_symbol("F")
    if bonds is None:
        return load
    return load + bonds.load[1] * sympy.Add(*(sign * system.efforts[index] for index, sign in bonds.others))


def rod_force_samples(graph: BondGraph, efforts: np.ndarray) -> np.ndarray:
    """``F_rod`` at every sample from the bond efforts (one column per bond) of a model with a load input."""
    bonds = rod_bonds(graph)
    if bonds is None:
        source = next(e.name for e in graph.elements if e.input == "F")
        return efforts[:, graph.bonds_of[source][0].index]
    return efforts[:, bonds.load[0]] + bonds.load[1] * sum((sign * efforts[:, index] for index, sign in bonds.others),
                                                          np.zeros(len(efforts)))


def _reaches(graph: BondGraph, start: str, target: str, blocked: str) -> bool:
    """Whether a path of bonds leads from element ``start`` to ``target`` without passing ``blocked``."""
    seen, frontier = {start, blocked}, [start]
    while frontier:
        name = frontier.pop()
        if name == target:
            return True
        for bond in graph.bonds_of[name]:
            if (other := bond.other_end(name)) not in seen:
                seen.add(other)
                frontier.append(other)
    return False


def load_units(system: SymbolicSystem) -> tuple[str, str]:
    """The SI units of the load ``F`` and of the speed ``v`` it acts against: ``("N", "m/s")`` for a linear
    drive, ``("N*m", "rad/s")`` for a rotary one (a torque load), from the unit the model declares for ``F``
    (``N`` where it declares none); the speed is power over the load's unit."""
    from ehspcs_sym.units import si_unit

    declared = next((i.unit for i in system.graph.inputs if i.name == "F"), None)
    force = si_unit(declared) or "N"
    return force, {"N": "m/s", "N*m": "rad/s"}.get(force, f"W/({force})")


@dataclass(frozen=True)
class DriveUnits:
    """The units and words a model's position, speed and load are printed in (:func:`drive_units`).

    Attributes
    ----------
    load, speed, position
        SI units of the load ``F``, of the speed it acts against and of the position ``x``: ``N``, ``m/s``, ``m``
        for a linear drive (the paper's), ``N*m``, ``rad/s``, ``rad`` for a rotary one.
    """

    load: str = "N"
    speed: str = "m/s"
    position: str = "m"

    @property
    def rotary(self) -> bool:
        """True for a torque load or an angle: the rod is a shaft."""
        return self.load == "N*m" or self.position == "rad"

    @property
    def member(self) -> str:
        """What the load acts on: ``rod`` (a cylinder's) or ``shaft``."""
        return "shaft" if self.rotary else "rod"

    @property
    def force_words(self) -> str:
        """``rod force`` or ``shaft torque``: what the rod (shaft) delivers."""
        return "shaft torque" if self.rotary else "rod force"

    @property
    def speed_words(self) -> str:
        """``piston speed`` or ``shaft speed``."""
        return "shaft speed" if self.rotary else "piston speed"

    def step_words(self, metres: float) -> str:
        """A position step as the paper writes it for its model (``3 mm``), else in the model's position unit."""
        return f"{metres * 1e3:g} mm" if self.position == "m" else f"{metres:g} {self.position}"


def drive_units(system: SymbolicSystem | None) -> DriveUnits:
    """The units of ``system``'s load (:func:`load_units`) and position: the load's speed unit times seconds where
    the model declares the unit of ``F`` (``N*m``: ``rad``), else the unit the bond-unit propagation gives the
    output ``x`` (an angle, dimensionless, is ``rad``).  ``None`` (the built-in models) is the paper's linear drive."""
    if system is None:
        return DriveUnits()
    load, speed = load_units(system)
    declared = next((i.unit for i in system.graph.inputs if i.name == "F"), None) is not None
    position = None
    if not declared and "x" in system.output_names:  # the propagation only where F does not say (a few ms)
        from ehspcs_sym.check import variable_units

        position = variable_units(system).units.get("x", (None, None))[0]
    if position is None:
        position = speed[:-2] if speed.endswith("/s") else f"({speed})*s"
    return DriveUnits(load, speed, {"1": "rad", "m": "m"}.get(position, position))


def load_text(load: float, system: SymbolicSystem | None) -> str:
    """A scenario's load in a figure's title: ``load 70000 N`` in the unit of the model's input ``F`` (``N*m``
    for a torque), or ``no load input F`` (``system`` None: a built-in model, in newtons)."""
    if system is not None and "F" not in system.inputs:
        return "no load input F"
    return f"load {load:g} {load_units(system)[0] if system is not None else 'N'}"
