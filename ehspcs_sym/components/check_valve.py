"""Check valve: make-up and anti-cavitation flow from a charge-pressure source.

    Q = G_leak dp + K_open (tight_ramp(dp - p_crack) - tight_ramp(-p_crack)),
    tight_ramp(z) = (z + S)/2 - w^2/(4 S) - w^4/(16 S^3),   S = sqrt(z^2 + w^2)
                  = P^2 (P^2/(4 S^2) + 2 w^2)/(64 S^5),   P = (z + S)^2 + w^2   (the form evaluated)

with ``dp = p_a - p_b`` from the charge side ``a`` to the protected node ``b``.
When a chamber falls below the charge pressure by more than ``p_crack``, oil
flows in and holds it there.  Increasing with ``Q(0) = 0``: passive.  Closed,
it passes ``G_leak dp`` and a constant ``-K_open tight_ramp(-p_crack)``, the
flow of the rounded seat at ``dp = 0`` (about ``-K_open w^6/(32 p_crack^5)``
for ``w << p_crack``; the rig's checks: 4.1e-8 m^3/s, against the leakage's
9.6e-9 m^3/s at their 0.96 MPa at rest and 3.2e-7 m^3/s at 31.5 MPa).  The
plain rounding, ``ramp(z) = (z + S)/2``, left ``K_open w^2/(4 p_crack)``
there, 3.0e-6 m^3/s on the rig: with the other check a bypass across the
piston of three times the cylinder's own leakage.  No analytic law can pass
exactly ``G_leak dp`` backwards: the valve's own flow ``Q - G_leak dp``,
increasing, 0 at ``dp = 0`` and 0 as ``dp -> -inf``, would be 0 on the whole
reverse half-line, which only the zero function is; the tail is made small
instead (``tight_ramp``'s slope is the quintic smoothstep of ``z/S``).
Conductance causality only (pressure in, flow out).  Open, it adds the
eigenvalue ``-K_open/C`` of the node's capacitance ``C`` (and about
``-5 K_open w^6/(32 p_crack^6 C)`` closed).
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components import smooth
from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """The check law in the port variables."""
    Q, dp, p_crack, band, K, G = laplace_symbols("Q dp p_crack band K_open G_leak")
    return {"check": sympy.Eq(Q, smooth.seated_flow(dp, p_crack, band, K, G))}


CHECK_VALVE = ComponentType(
    name="check_valve",
    doc="check valve a -> b (charge side to node): cracking pressure p_crack, flow gain K_open, back leakage G_leak",
    parameters=(
        ComponentParameter("p_crack", "Pa", "cracking pressure", sign="nonnegative"),
        ComponentParameter("K_open", "m^3/(s*Pa)", "flow gain of the open valve", sign="nonnegative"),
        ComponentParameter("band", "Pa", "width of the smooth transition at the cracking pressure", sign="positive"),
        ComponentParameter("G_leak", "m^3/(s*Pa)", "leakage conductance of the closed valve", default=1e-14, sign="nonnegative"),
    ),
    ports=(Port("a", "flow", "charge side (pressure p_a)"), Port("b", "flow", "protected node (pressure p_b)")),
    elements={
        "flow": {"kind": "1", "doc": "make-up flow"},
        "valve": {
            "kind": "R",
            "flow": smooth.seated_flow_text("e(valve)", "p_crack", "band", "K_open", "G_leak"),
            "doc": "check law Q(dp)",
        },
    },
    bonds=("flow -> valve",),
    equations=equations,
)
