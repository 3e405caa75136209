"""Pressure relief valve: a static opening law with a smooth transition and a leakage floor.

    Q = G_leak dp + K_open (tight_ramp(dp - p_set) - tight_ramp(-p_set)),
    tight_ramp(z) = (z + S)/2 - w^2/(4 S) - w^4/(16 S^3),   S = sqrt(z^2 + w^2)
                  = P^2 (P^2/(4 S^2) + 2 w^2)/(64 S^5),   P = (z + S)^2 + w^2   (the form evaluated)

(``w``: the transition band; the seated rounding of
:func:`ehspcs_sym.components.smooth.tight_ramp`, as the check valve's).

``dp`` is the pressure from port ``a`` to port ``b`` [Pa], ``Q`` the flow from
``a`` to ``b`` [m^3/s].  Below the setting only the leakage ``G_leak dp`` passes;
above it the flow rises with the override gradient ``K_open`` (the valve's
pressure-flow characteristic); over ``|dp - p_set| ~ w`` the two join
smoothly.  ``Q`` is increasing with ``Q(0) = 0``, so ``Q dp >= 0``: the valve only
dissipates.  A cross-port pair is two instances with their ports swapped.

Closed, the rounded seat passes ``K_open (tight_ramp(dp - p_set) -
tight_ramp(-p_set))`` beside the leakage, a tail that falls as
``w^6/(32 |z|^5)`` below the setting: on the rig (``w`` = 0.5 MPa, ``p_set`` =
31.5 MPa, ``K_open`` = 2e-9 m^3/(s Pa)) 1.8e-13 m^3/s at ``dp`` = 10 MPa, against
the leakage floor's 1e-7.  The plain rounding ``ramp(z) = (z + S)/2``, this law
until the check valve's seat was carried over to it, falls only as
``w^2/(4 |z|)``: 1.8e-6 m^3/s at 10 MPa, and the rig's cross-port pair passed
from the high to the low chamber 13 % of the cylinder's own leakage (``1/R_c``
= 2e-12 m^3/(s Pa)) at a small pressure difference, 14 % at 10 MPa and 21 % at
20 MPa, with neither valve open.

Causality: conductance only (pressure in, flow out); the law has no closed-form
inverse, so the valve sits between two pressure nodes (0-junctions with
capacitances or sources), as in a hydraulic circuit.  Linearised at ``dp``,
its conductance ``dQ/ddp`` with a chamber's capacitance ``C`` adds the
eigenvalue ``-(dQ/ddp)/C``.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components import smooth
from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """The opening law in the port variables."""
    Q, dp, p_set, band, K, G = laplace_symbols("Q dp p_set band K_open G_leak")
    return {"opening": sympy.Eq(Q, smooth.seated_flow(dp, p_set, band, K, G))}


RELIEF_VALVE = ComponentType(
    name="relief_valve",
    doc="pressure relief valve a -> b: leakage floor G_leak, opening above p_set with gradient K_open over a band",
    parameters=(
        ComponentParameter("p_set", "Pa", "cracking (setting) pressure", sign="nonnegative"),
        ComponentParameter("K_open", "m^3/(s*Pa)", "flow gain above the setting (pressure override gradient)", sign="nonnegative"),
        ComponentParameter("band", "Pa", "width of the smooth transition at the setting", sign="positive"),
        ComponentParameter("G_leak", "m^3/(s*Pa)", "leakage conductance of the closed valve", default=1e-14, sign="nonnegative"),
    ),
    ports=(Port("a", "flow", "inlet, the protected side (pressure p_a)"), Port("b", "flow", "outlet, the side relieved into (pressure p_b)")),
    elements={
        "flow": {"kind": "1", "doc": "flow through the valve"},
        "valve": {
            "kind": "R",
            "flow": smooth.seated_flow_text("e(valve)", "p_set", "band", "K_open", "G_leak"),
            "doc": "opening law Q(dp)",
        },
    },
    bonds=("flow -> valve",),
    equations=equations,
)
