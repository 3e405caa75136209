"""Seal friction of a piston: Stribeck, Coulomb (tanh) and viscous.

    F = sqrt(2 e) (F_brk - F_C) exp(-(v/v_St)^2) v/v_St + F_C tanh(v/v_C) + f_v v

(the standard smooth law: the break-away force ``F_brk`` is reached at
``v = v_St/sqrt(2)``; ``v_C`` rounds the Coulomb step).  Odd; with ``F_brk >=
F_C`` it satisfies ``F v >= 0``: passive.  On the piston of mass ``m`` its
slope at rest, ``sqrt(2e)(F_brk - F_C)/v_St + F_C/v_C + f_v``, adds the
eigenvalue ``-slope/m``.  Resistance causality only (velocity in, force out):
on a piston junction whose mass sets the velocity.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def law(v, F_brk, F_C, v_St, v_C, f_v) -> sympy.Expr:
    """The friction force at velocity ``v``."""
    return (sympy.sqrt(2 * sympy.E) * (F_brk - F_C) * sympy.exp(-((v / v_St) ** 2)) * v / v_St
            + F_C * sympy.tanh(v / v_C) + f_v * v)


def equations() -> dict[str, sympy.Eq]:
    """The friction law in the port variables."""
    F, v, F_brk, F_C, v_St, v_C, f_v = laplace_symbols("F v F_brk F_C v_St v_C f_v")
    return {"friction": sympy.Eq(F, law(v, F_brk, F_C, v_St, v_C, f_v))}


SEAL_FRICTION = ComponentType(
    name="seal_friction",
    doc="seal friction: Stribeck + Coulomb (tanh) + viscous",
    parameters=(
        ComponentParameter("F_brk", "N", "break-away force", sign="nonnegative"),
        ComponentParameter("F_C", "N", "Coulomb force", sign="nonnegative"),
        ComponentParameter("v_St", "m/s", "Stribeck velocity", sign="positive"),
        ComponentParameter("v_C", "m/s", "Coulomb rounding velocity", sign="positive"),
        ComponentParameter("f_v", "N*s/m", "viscous coefficient", default=0.0, sign="nonnegative"),
    ),
    ports=(Port("rod", "sliding", "the sliding contact (force, velocity)"),),
    elements={
        "sliding": {"kind": "1", "doc": "sliding velocity"},
        "friction": {
            "kind": "R",
            "effort": "sqrt(2*exp(1))*(F_brk - F_C)*exp(-(f(friction)/v_St)**2)*f(friction)/v_St"
                      " + F_C*tanh(f(friction)/v_C) + f_v*f(friction)",
            "doc": "friction force F(v)",
        },
    },
    bonds=("sliding -> friction",),
    equations=equations,
)
