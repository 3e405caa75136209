"""Check valve: make-up and anti-cavitation flow from a charge-pressure source.

    Q = G_leak dp + K_open (ramp(dp - p_crack) - ramp(-p_crack)),
    ramp(z) = (z + sqrt(z^2 + w^2)) / 2

with ``dp = p_a - p_b`` from the charge side ``a`` to the protected node ``b``.
It is the relief valve's law with a small cracking pressure and a large flow
gain: when a chamber falls below the charge pressure by more than
``p_crack``, oil flows in and holds it there.  Increasing with ``Q(0) = 0``:
passive.  Closed it is not shut: backwards it passes ``G_leak dp`` and, from
the smooth ramp's tail, a nearly constant ``-K_open ramp(-p_crack)``, about
``-K_open w^2 / (4 p_crack)`` for ``w << p_crack`` (the rig's checks: 3.0e-6
m^3/s, 0.18 L/min, out of each chamber into the charge line at rest, 1.3 W
dissipated at 0.96 MPa; an analytic law cannot be both 0 at ``dp = 0`` and
exactly 0 for every ``dp < 0``).  A narrower band shrinks it as ``w^2``.
Conductance causality only (pressure in, flow out).  Open, it adds the
eigenvalue ``-K_open/C`` of the node's capacitance ``C`` (and
``-K_open w^2/(4 p_crack^2 C)`` closed).
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components import smooth
from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """The check law in the port variables."""
    Q, dp, p_crack, band, K, G = laplace_symbols("Q dp p_crack band K_open G_leak")
    return {"check": sympy.Eq(Q, smooth.opening_flow(dp, p_crack, band, K, G))}


CHECK_VALVE = ComponentType(
    name="check_valve",
    doc="check valve a -> b (charge side to node): cracking pressure p_crack, flow gain K_open, back leakage G_leak",
    parameters=(
        ComponentParameter("p_crack", "Pa", "cracking pressure"),
        ComponentParameter("K_open", "m^3/(s*Pa)", "flow gain of the open valve"),
        ComponentParameter("band", "Pa", "width of the smooth transition at the cracking pressure"),
        ComponentParameter("G_leak", "m^3/(s*Pa)", "leakage conductance of the closed valve", default=1e-14),
    ),
    ports=(Port("a", "flow", "charge side (pressure p_a)"), Port("b", "flow", "protected node (pressure p_b)")),
    elements={
        "flow": {"kind": "1", "doc": "make-up flow"},
        "valve": {
            "kind": "R",
            "flow": smooth.opening_flow_text("e(valve)", "p_crack", "band", "K_open", "G_leak"),
            "doc": "check law Q(dp)",
        },
    },
    bonds=("flow -> valve",),
    equations=equations,
)
