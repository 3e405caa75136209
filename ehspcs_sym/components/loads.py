"""Loads on the rod: the battery pole piece pressed between rolls, a constant force, gravity.

Pole piece (acts only in contact, from the rod position ``x_c`` on), with the
penetration ``z = x - x_c`` and the smooth ``ramp``/``switch`` over ``w``:

    F = F_pre switch(z) + k ramp(z) switch(z) + c switch(z) v
    H = F_pre ramp(z) + k/2 ramp(z)^2        (the spring part, a storage)

(preload, stiffness and damping).  The spring is a C whose state is the rod
position, so the work done on the pole piece is stored until it is released.

Constant force and gravity are effort sources on the rod, pointing into the
source: they absorb ``F v`` and oppose extension (``F = F_0``; ``F = M g``).
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components import smooth
from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """The pole piece's force and energy, in the rod position and velocity."""
    F, H, x, v, x_c, F_pre, k, c, w = laplace_symbols("F H x v x_c F_pre k c w")
    z = x - x_c
    return {
        "force": sympy.Eq(F, F_pre * smooth.switch(z, w) + k * smooth.ramp(z, w) * smooth.switch(z, w) + c * smooth.switch(z, w) * v),
        "energy": sympy.Eq(H, F_pre * smooth.ramp(z, w) + k / 2 * smooth.ramp(z, w) ** 2),
    }


_Z = "position - x_c"
_RAMP, _SWITCH = smooth.ramp_text(_Z, "w"), smooth.switch_text(_Z, "w")

POLE_PIECE = ComponentType(
    name="pole_piece",
    doc="battery pole piece between rolls: preload, stiffness and damping acting in contact from x_c on",
    parameters=(
        ComponentParameter("x_c", "m", "rod position at first contact"),
        ComponentParameter("F_pre", "N", "preload once in contact", sign="nonnegative"),
        ComponentParameter("k", "N/m", "stiffness of the pole piece and rolls", sign="nonnegative"),
        ComponentParameter("c", "N*s/m", "damping in contact", sign="nonnegative"),
        ComponentParameter("w", "m", "width of the smooth contact switch", sign="positive"),
    ),
    ports=(Port("rod", "contact", "the rod (force, velocity)"),),
    elements={
        "contact": {"kind": "1", "doc": "rod velocity"},
        "spring": {
            "kind": "C",
            "state": "position",
            "effort": f"F_pre*{_SWITCH} + k*{_RAMP}*{_SWITCH}",
            "energy": f"F_pre*{_RAMP} + k/2*({_RAMP})**2",
            "doc": "preload and stiffness; the state is the rod position",
        },
        "damper": {"kind": "R", "effort": f"c*{_SWITCH}*f(damper)", "doc": "damping in contact"},
    },
    bonds=("contact -> spring", "contact -> damper"),
    equations=equations,
)

CONSTANT_FORCE = ComponentType(
    name="constant_force",
    doc="constant force F_0 on the rod, opposing extension",
    parameters=(ComponentParameter("F_0", "N", "the force"),),
    ports=(Port("rod", "rod", "the rod (force, velocity)"),),
    elements={"rod": {"kind": "1", "doc": "rod velocity"}, "force": {"kind": "Se", "value": "F_0", "doc": "the force"}},
    bonds=("rod -> force",),
)

GRAVITY = ComponentType(
    name="gravity",
    doc="weight M g of a load on a vertical rod, opposing extension",
    parameters=(
        ComponentParameter("M", "kg", "mass lifted", sign="positive"),
        ComponentParameter("g", "m/s^2", "gravitational acceleration", default=9.80665),
    ),
    ports=(Port("rod", "rod", "the rod (force, velocity)"),),
    elements={"rod": {"kind": "1", "doc": "rod velocity"}, "weight": {"kind": "Se", "value": "M*g", "doc": "the weight"}},
    bonds=("rod -> weight",),
)
