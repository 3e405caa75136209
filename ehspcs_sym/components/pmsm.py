"""Permanent magnet synchronous motor under i_d = 0 vector control, eqs. (1)-(5), (12).

With i_d = 0 the d-axis equation of (1) carries no power and the q-axis one
becomes eq. (2), ``U_q = L_q di_q/dt + R_s i_q + K_e p omega_m``; the torque
is ``T_m = K_t i_q`` (``K_t = K_e p`` in SI units, Table 1's "armature
coefficient"); the rotor obeys eq. (3), ``T_m - B_m omega_m - T_L =
J_m d omega_m/dt``.  Bond graph: a 1-junction of the current with the winding
R and L, a gyrator ``K_t``, and a 1-junction of the rotor speed with its
inertia and viscous damping.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port, laplace_symbols


def equations() -> dict[str, sympy.Eq]:
    """Eqs. (4), (5) in the Laplace domain and the torque law, in the port variables."""
    U, I, T_m, T_L, w, s = laplace_symbols("U I T_m T_L omega_m s")
    R_s, L_q, K_t, J_m, B_m = laplace_symbols("R_s L_q K_t J_m B_m")
    return {
        "(4)": sympy.Eq(U - K_t * w, (L_q * s + R_s) * I),
        "(5)": sympy.Eq(T_m - T_L, (J_m * s + B_m) * w),
        "torque": sympy.Eq(T_m, K_t * I),
    }


PMSM = ComponentType(
    name="pmsm",
    doc="PMSM with i_d = 0 vector control, eqs. (1)-(5): winding R_s, L_q, torque constant K_t = K_e*p, rotor J_m, B_m",
    parameters=(
        ComponentParameter("R_s", "ohm", "stator (armature) resistance", sign="nonnegative"),
        ComponentParameter("L_q", "H", "q-axis (armature) inductance", sign="positive"),
        ComponentParameter("K_t", "N*m/A", "torque and back-EMF constant K_e*p", angles=(0, -1), sign="positive"),
        ComponentParameter("J_m", "kg*m^2", "rotor inertia", sign="positive"),
        ComponentParameter("B_m", "N*m*s/rad", "viscous damping of the rotor", default=0.0, sign="nonnegative"),
    ),
    ports=(
        Port("electric", "current", "the q-axis circuit (effort: voltage, flow: current)"),
        Port("shaft", "speed", "the rotor (effort: torque, flow: angular speed)"),
    ),
    elements={
        "current": {"kind": "1", "doc": "q-axis current"},
        "R": {"kind": "R", "value": "R_s", "doc": "winding resistance"},
        "L": {"kind": "I", "value": "L_q", "state": "flux", "doc": "q-axis flux linkage"},
        "GY": {"kind": "GY", "value": "K_t", "doc": "T = K_t*i, back-EMF = K_t*omega"},
        "speed": {"kind": "1", "doc": "rotor speed"},
        "rotor": {"kind": "I", "value": "J_m", "state": "momentum", "doc": "rotor angular momentum"},
        "damping": {"kind": "R", "effort": "B_m*f(damping)", "doc": "viscous friction torque"},
    },
    bonds=("current -> R", "current -> L", "current -> GY", "GY -> speed", "speed -> rotor", "speed -> damping"),
    equations=equations,
)
