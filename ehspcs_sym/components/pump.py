"""Fixed displacement pump, eqs. (6)-(8), (13), with the capacitances of its two sides.

Flow continuity, eq. (6): ``Q_a = D_p omega_p - k_ip (p_a - p_b) - k_ep
(p_a - p_0)``; torque balance, eq. (7): ``T_L + D_p p_b - D_p p_a - B_p
omega_p = J_p d omega_p/dt``.  Bond graph: a 1-junction of the pump speed
(inertia, damping), a transformer ``D_p`` to the flow junction across
``p_a - p_b``, the outlet and inlet 0-junctions with the channel-and-chamber
capacitances C_a, C_b (the paper's assumption (2)), internal leakage between
them and external leakage from the outlet to the case at ``p_0 = 0``.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """Eqs. (6) and (8) in the Laplace domain, in the port variables."""
    T_L, w, p_a, p_b, p_0, Q_a, s = laplace_symbols("T_L omega_p p_a p_b p_0 Q_a s")
    D_p, J_p, B_p, k_ip, k_ep = laplace_symbols("D_p J_p B_p k_ip k_ep")
    return {
        "(6)": sympy.Eq(Q_a, D_p * w - k_ip * (p_a - p_b) - k_ep * (p_a - p_0)),
        "(8)": sympy.Eq(T_L + D_p * p_b - D_p * p_a, (J_p * s + B_p) * w),
    }


PUMP = ComponentType(
    name="fixed_displacement_pump",
    doc="fixed displacement pump, eqs. (6)-(8): displacement D_p, leakage k_ip, k_ep, rotor J_p, B_p, side capacitances C_a, C_b",
    parameters=(
        ComponentParameter("D_p", "m^3/rad", "displacement", sign="positive"),
        ComponentParameter("J_p", "kg*m^2", "rotor inertia", sign="positive"),
        ComponentParameter("B_p", "N*m*s/rad", "viscous damping of the rotor", default=0.0, sign="nonnegative"),
        ComponentParameter("k_ip", "m^3/(s*Pa)", "internal leakage coefficient (outlet to inlet)", sign="nonnegative"),
        ComponentParameter("k_ep", "m^3/(s*Pa)", "external leakage coefficient (outlet to case)", default=0.0, sign="nonnegative"),
        ComponentParameter("C_a", "m^3/Pa", "capacitance of the outlet channel and chamber", optional_element="outlet_volume", sign="positive"),
        ComponentParameter("C_b", "m^3/Pa", "capacitance of the inlet channel, accumulator and chamber", optional_element="inlet_volume", sign="positive"),
    ),
    ports=(
        Port("shaft", "speed", "the rotor (torque, angular speed)"),
        Port("outlet", "outlet", "high-pressure port (pressure p_a, flow)"),
        Port("inlet", "inlet", "low-pressure port (pressure p_b, flow)"),
    ),
    elements={
        "speed": {"kind": "1", "doc": "pump speed"},
        "rotor": {"kind": "I", "value": "J_p", "state": "momentum", "doc": "rotor angular momentum"},
        "damping": {"kind": "R", "effort": "B_p*f(damping)", "doc": "viscous friction torque"},
        "TF": {"kind": "TF", "value": "D_p", "doc": "T = D_p*(p_a - p_b), Q = D_p*omega"},
        "displacement": {"kind": "1", "doc": "displaced flow, across p_a - p_b"},
        "outlet": {"kind": "0", "doc": "outlet pressure p_a"},
        "outlet_volume": {"kind": "C", "value": "C_a", "state": "outlet_volume", "doc": "oil stored on the high-pressure side"},
        "inlet": {"kind": "0", "doc": "inlet pressure p_b"},
        "inlet_volume": {"kind": "C", "value": "C_b", "state": "inlet_volume", "doc": "oil stored on the low-pressure side"},
        "internal": {"kind": "1", "doc": "internal leakage flow"},
        "internal_leakage": {"kind": "R", "flow": "k_ip*e(internal_leakage)", "doc": "k_ip*(p_a - p_b)"},
        "external_leakage": {"kind": "R", "flow": "k_ep*e(external_leakage)", "doc": "k_ep*(p_a - p_0), p_0 = 0"},
    },
    bonds=(
        "speed -> rotor", "speed -> damping", "speed -> TF", "TF -> displacement", "displacement -> outlet",
        "inlet -> displacement", "outlet -> outlet_volume", "outlet -> internal", "internal -> internal_leakage",
        "internal -> inlet", "inlet -> inlet_volume", "outlet -> external_leakage",
    ),
    equations=equations,
)
