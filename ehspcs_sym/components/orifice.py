"""Turbulent orifice with a regularised square root.

    Q = Cd A_o sqrt(2/rho) dp / (dp^2 + p_cr^2)^(1/4)

For ``|dp| >> p_cr`` this is the turbulent law ``Cd A_o sqrt(2|dp|/rho)
sign(dp)``; near zero it is laminar with the conductance ``G0 = Cd A_o
sqrt(2/rho) / sqrt(p_cr)`` (finite, so the Jacobian exists everywhere).  Odd
and increasing: passive.  Between a node of capacitance ``C`` (= V/beta) and
a source it adds the eigenvalue ``-G0/C`` at ``dp = 0``.  Conductance causality
only (pressure in, flow out).
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """The regularised orifice law in the port variables."""
    Q, dp, Cd, A_o, rho, p_cr = laplace_symbols("Q dp C_d A_o rho p_cr")
    return {"orifice": sympy.Eq(Q, Cd * A_o * sympy.sqrt(2 / rho) * dp / sympy.sqrt(sympy.sqrt(dp**2 + p_cr**2)))}


ORIFICE = ComponentType(
    name="orifice",
    doc="turbulent orifice a -> b: Q = Cd A_o sqrt(2/rho) dp/(dp^2 + p_cr^2)^(1/4)",
    parameters=(
        ComponentParameter("C_d", "1", "discharge coefficient", default=0.61, sign="positive"),
        ComponentParameter("A_o", "m^2", "opening area", sign="nonnegative"),
        ComponentParameter("rho", "kg/m^3", "oil density", default=870.0, sign="positive"),
        ComponentParameter("p_cr", "Pa", "regularisation pressure (laminar below it)", sign="positive"),
    ),
    ports=(Port("a", "flow", "upstream (pressure p_a)"), Port("b", "flow", "downstream (pressure p_b)")),
    elements={
        "flow": {"kind": "1", "doc": "flow through the orifice"},
        "restriction": {
            "kind": "R",
            "flow": "C_d*A_o*sqrt(2/rho)*e(restriction)/sqrt(sqrt(e(restriction)**2 + p_cr**2))",
            "doc": "regularised turbulent law",
        },
    },
    bonds=("flow -> restriction",),
    equations=equations,
)
