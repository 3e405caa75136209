"""Gas-charged accumulator, polytropic.

With the oil volume ``V`` taken in (the state), the precharge pressure ``p_0``
at the gas volume ``V_0`` and the polytropic exponent ``n`` (1 isothermal,
1.4 adiabatic):

    p = p_0 (V_0 / (V_0 - V))^n,
    H = p_0 V_0 / (n - 1) ((V_0 / (V_0 - V))^(n - 1) - 1)     (n != 1)

the work done on the gas from ``V = 0``.  Its capacitance at ``V`` is
``dV/dp = (V_0 - V) / (n p)``; on a node it adds the storage of that
capacitance.  A C in integral causality (flow in, pressure out); the
derivative form ``V(p) = V_0 (1 - (p_0/p)^(1/n))`` exists but the model format
keeps storages integral.  Valid for ``V < V_0``; ``n = 1`` would need the
logarithmic energy, so ``n`` must differ from 1.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """Pressure and stored energy in the oil volume."""
    p, H, V, p_0, V_0, n = laplace_symbols("p H V p_0 V_0 n")
    ratio = V_0 / (V_0 - V)
    return {
        "pressure": sympy.Eq(p, p_0 * ratio**n),
        "energy": sympy.Eq(H, p_0 * V_0 / (n - 1) * (ratio ** (n - 1) - 1)),
    }


ACCUMULATOR = ComponentType(
    name="accumulator",
    doc="gas accumulator, polytropic: p = p_0 (V_0/(V_0 - V))^n",
    parameters=(
        ComponentParameter("p_0", "Pa", "precharge pressure", sign="positive"),
        ComponentParameter("V_0", "m^3", "gas volume at the precharge", sign="positive"),
        ComponentParameter("n", "1", "polytropic exponent (not 1)", default=1.4, sign="positive"),
    ),
    ports=(Port("port", "port", "the oil port (pressure, flow in)"),),
    elements={
        "port": {"kind": "0", "doc": "accumulator pressure"},
        "gas": {
            "kind": "C",
            "state": "volume",
            "effort": "p_0*(V_0/(V_0 - volume))**n",
            "energy": "p_0*V_0/(n - 1)*((V_0/(V_0 - volume))**(n - 1) - 1)",
            "doc": "gas spring; the state is the oil volume taken in",
        },
    },
    bonds=("port -> gas",),
    equations=equations,
)
