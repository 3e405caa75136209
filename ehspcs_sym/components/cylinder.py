"""Double-acting hydraulic cylinder, eqs. (9)-(11), (14), with compressible chambers.

Flow continuity, eq. (9): ``Q_1 = A v + k_c (p_1 - p_2)`` (no external
leakage); force balance, eq. (10): ``p_1 A - p_2 A - B v - F = M dv/dt``.
The chambers are capacitances ``C = V/beta_e`` (left out when not given, as
eq. (9) does).  Bond graph: chamber 0-junctions with their capacitances,
transformers of the area to the piston 1-junction (mass, viscous damping, and
the rod port where the load acts), and the cross-piston leakage.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """Eqs. (9) and (11) in the Laplace domain, in the port variables."""
    p_1, p_2, Q_1, F, v, s = laplace_symbols("p_1 p_2 Q_1 F v s")
    A, k_c, M, B = laplace_symbols("A k_c M B")
    return {
        "(9)": sympy.Eq(Q_1, A * v + k_c * (p_1 - p_2)),
        "(11)": sympy.Eq(p_1 * A - p_2 * A - F, (M * s + B) * v),
    }


CYLINDER = ComponentType(
    name="hydraulic_cylinder",
    doc="hydraulic cylinder, eqs. (9)-(11): area A, leakage k_c, chambers C_1, C_2 (V/beta_e), damping B, mass M",
    parameters=(
        ComponentParameter("A", "m^2", "effective piston area", sign="positive"),
        ComponentParameter("k_c", "m^3/(s*Pa)", "cross-piston leakage coefficient", sign="nonnegative"),
        ComponentParameter("M", "kg", "piston, rod and load mass", sign="positive"),
        ComponentParameter("B", "N*s/m", "viscous damping of the piston", default=0.0, sign="nonnegative"),
        ComponentParameter("C_1", "m^3/Pa", "capacitance V_1/beta_e of chamber 1", optional_element="chamber1_volume", sign="positive"),
        ComponentParameter("C_2", "m^3/Pa", "capacitance V_2/beta_e of chamber 2", optional_element="chamber2_volume", sign="positive"),
    ),
    ports=(
        Port("chamber1", "chamber1", "chamber 1 (pressure p_1, inflow)"),
        Port("chamber2", "chamber2", "chamber 2 (pressure p_2, outflow)"),
        Port("rod", "piston", "the rod (force, velocity)"),
    ),
    elements={
        "chamber1": {"kind": "0", "doc": "pressure of chamber 1"},
        "chamber1_volume": {"kind": "C", "value": "C_1", "state": "chamber1_volume", "doc": "oil stored in chamber 1"},
        "area1": {"kind": "TF", "value": "1/A", "doc": "chamber 1 -> piston: F = A*p_1, Q = A*v"},
        "piston": {"kind": "1", "doc": "piston velocity"},
        "mass": {"kind": "I", "value": "M", "state": "momentum", "doc": "piston and load momentum"},
        "damping": {"kind": "R", "effort": "B*f(damping)", "doc": "viscous friction force"},
        "area2": {"kind": "TF", "value": "A", "doc": "piston -> chamber 2: F = A*p_2, Q = A*v"},
        "chamber2": {"kind": "0", "doc": "pressure of chamber 2"},
        "chamber2_volume": {"kind": "C", "value": "C_2", "state": "chamber2_volume", "doc": "oil stored in chamber 2"},
        "leakage": {"kind": "1", "doc": "cross-piston leakage flow"},
        "leakage_R": {"kind": "R", "flow": "k_c*e(leakage_R)", "doc": "k_c*(p_1 - p_2)"},
    },
    bonds=(
        "chamber1 -> chamber1_volume", "chamber1 -> area1", "area1 -> piston", "piston -> mass", "piston -> damping",
        "piston -> area2", "area2 -> chamber2", "chamber1 -> leakage", "leakage -> leakage_R", "leakage -> chamber2",
        "chamber2 -> chamber2_volume",
    ),
    equations=equations,
)
