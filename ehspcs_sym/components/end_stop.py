"""End stops of a cylinder: a stiff spring and damper at each end, switched on smoothly by contact.

With the rod position ``x`` (0 at mid-stroke), the stops at ``+-s/2``, the
penetrations ``z+ = x - s/2`` and ``z- = -x - s/2``, and the smooth
``ramp``/``switch`` of :mod:`ehspcs_sym.components.smooth` over ``w``:

    F_spring = k (ramp(z+) switch(z+) - ramp(z-) switch(z-))        (a storage)
    H        = k/2 (ramp(z+)^2 + ramp(z-)^2)                        (its energy)
    F_damper = c (switch(z+) + switch(z-)) v                         (dissipates c switch v^2 >= 0)

The spring is a C whose state is the rod position itself (the integral of
the velocity of the junction it sits on), so the stored energy of the
stops enters the balance and the balance closes; the damper is an R
modulated by that state.  Deep in contact the stop is the linear spring
``k z`` and the damper ``c v``: a mass ``m`` on it adds the eigenvalues of
``m s^2 + c s + k/2`` at the contact point and of ``m s^2 + c s + k`` deeper;
away from the stops both vanish like ``w^2/z^2``.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components import smooth
from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols

_PLUS, _MINUS = "position - stroke/2", "-position - stroke/2"


def spring_force(x, stroke, k, w) -> sympy.Expr:
    plus, minus = x - stroke / 2, -x - stroke / 2
    return k * (smooth.ramp(plus, w) * smooth.switch(plus, w) - smooth.ramp(minus, w) * smooth.switch(minus, w))


def equations() -> dict[str, sympy.Eq]:
    """Spring force, its energy and the damper force in the rod position and velocity."""
    F_s, F_d, H, x, v, stroke, k, c, w = laplace_symbols("F_s F_d H x v stroke k_stop c_stop w")
    plus, minus = x - stroke / 2, -x - stroke / 2
    return {
        "spring": sympy.Eq(F_s, spring_force(x, stroke, k, w)),
        "energy": sympy.Eq(H, k / 2 * (smooth.ramp(plus, w) ** 2 + smooth.ramp(minus, w) ** 2)),
        "damper": sympy.Eq(F_d, c * (smooth.switch(plus, w) + smooth.switch(minus, w)) * v),
    }


def _text(f):
    return f(_PLUS, "w"), f(_MINUS, "w")


(_RAMP_PLUS, _RAMP_MINUS), (_SWITCH_PLUS, _SWITCH_MINUS) = _text(smooth.ramp_text), _text(smooth.switch_text)

END_STOP = ComponentType(
    name="end_stop",
    doc="end stops at +-stroke/2 of a rod position 0 at mid-stroke: stiff spring (stored) and damper, smooth contact",
    parameters=(
        ComponentParameter("stroke", "m", "stroke; the stops are at +-stroke/2", sign="positive"),
        ComponentParameter("k_stop", "N/m", "contact stiffness of a stop", sign="nonnegative"),
        ComponentParameter("c_stop", "N*s/m", "contact damping of a stop", sign="nonnegative"),
        ComponentParameter("w", "m", "width of the smooth contact switch", sign="positive"),
    ),
    ports=(Port("rod", "contact", "the rod (force, velocity)"),),
    elements={
        "contact": {"kind": "1", "doc": "rod velocity"},
        "spring": {
            "kind": "C",
            "state": "position",
            "effort": f"k_stop*({_RAMP_PLUS}*{_SWITCH_PLUS} - {_RAMP_MINUS}*{_SWITCH_MINUS})",
            "energy": f"k_stop/2*(({_RAMP_PLUS})**2 + ({_RAMP_MINUS})**2)",
            "doc": "stop springs; the state is the rod position (0 at mid-stroke)",
        },
        "damper": {
            "kind": "R",
            "effort": f"c_stop*({_SWITCH_PLUS} + {_SWITCH_MINUS})*f(damper)",
            "doc": "stop damping, acting only in contact",
        },
    },
    bonds=("contact -> spring", "contact -> damper"),
    equations=equations,
)
