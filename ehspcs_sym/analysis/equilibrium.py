"""Whether the operating point of a linearisation is an equilibrium: the state rates ``f(x*, u*)`` there.

``analyse`` and ``sensitivity`` linearise at ``--at`` (every state and input
not named at 0).  A nonlinear model linearised where its rates do not
vanish is linearised about a moving state: its modes are those of the
small-signal motion about that instant, and its "DC gain" is not a gain
between steady states.  :func:`operating_point_check` gives the point (every
state and input) and, where the model is nonlinear and the rates do not
vanish beside the size of their own terms, a one-line warning naming the
largest.  A linear (or affine) model has the same matrices at every point:
no warning.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import sympy

from ehspcs_sym.graph import make_symbol

RELATIVE = 1e-6
"""A rate within this fraction of the sum of its terms' magnitudes counts as 0 (a point given to 7 digits)."""


@dataclass(frozen=True)
class OperatingPoint:
    """The point a linearisation was taken at, and why it is not an equilibrium (None where it is, or the
    model is linear)."""

    values: dict[str, float]
    warning: str | None


def row_terms(expression: sympy.Expr) -> tuple[sympy.Expr, ...]:
    """The terms of a sum whose magnitudes scale its value (products with a sum in them multiplied out once)."""
    terms = []
    for term in sympy.Add.make_args(expression):
        terms.extend(sympy.Add.make_args(sympy.expand_mul(term)) if term.is_Mul and any(f.is_Add for f in term.args)
                     else (term,))
    return tuple(terms)


def operating_point_check(system, parameters: Mapping[str, float], at: Mapping[str, float] | None,
                          linear: bool) -> OperatingPoint:
    """The point (every state and input by name, 0 where ``at`` does not name it) and, for a nonlinear model
    (``linear`` False), a warning where a state's rate there does not vanish beside its terms."""
    names = [s.name for s in system.states] + list(system.inputs)
    values = {name: float((at or {}).get(name, 0.0)) for name in names}
    if linear:
        return OperatingPoint(values, None)
    substitution = {make_symbol(k): sympy.Float(v, 17) for k, v in {**parameters, **values}.items()}
    worst = None
    for state, rate in zip(system.states, system.rhs):
        try:
            magnitudes = [abs(complex(term.xreplace(substitution).evalf(17))) for term in row_terms(rate)]
            value = complex(rate.xreplace(substitution).evalf(17))
        except (TypeError, ValueError, ZeroDivisionError):  # a law that does not evaluate there: nothing to say
            continue
        size = sum(magnitudes)
        if abs(value) > RELATIVE * size and (worst is None or abs(value) / size > worst[0]):
            worst = (abs(value) / size, state.name, value.real)
    if worst is None:
        return OperatingPoint(values, None)
    _, name, rate = worst
    return OperatingPoint(values, (
        f"the operating point is not an equilibrium: d{name}/dt = {rate:.4g} there (the largest rate beside its "
        "terms); the model is linearised about a moving state, so its DC gains are small-signal gains at that "
        "instant, not gains between steady states"))
