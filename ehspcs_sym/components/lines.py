"""The lines and the compliant shaft of eq. (15).

A hydraulic line is a resistance (R_g1, R_g2) on a 1-junction between two
pressure nodes; the PMSM shaft is a compliance C_k on a 0-junction between
the two rotors (the torsion mode near 131 kHz).
"""

from __future__ import annotations

from ehspcs_sym.components.base import ComponentParameter, ComponentType, Port

LINE = ComponentType(
    name="hydraulic_line",
    doc="hydraulic line or channel: a flow resistance R (R_g1, R_g2 of eq. (15))",
    parameters=(ComponentParameter("R", "Pa*s/m^3", "flow resistance", sign="nonnegative"),),
    ports=(Port("a", "flow", "upstream end (pressure, flow)"), Port("b", "flow", "downstream end (pressure, flow)")),
    elements={"flow": {"kind": "1", "doc": "flow through the line"}, "R": {"kind": "R", "value": "R", "doc": "pressure drop R*Q"}},
    bonds=("flow -> R",),
)

SHAFT = ComponentType(
    name="compliant_shaft",
    doc="torsionally compliant shaft between two rotors: compliance C_k of eq. (15)",
    parameters=(ComponentParameter("C_k", "rad/(N*m)", "torsional compliance", sign="positive"),),
    ports=(Port("a", "torque", "driving end (torque, speed)"), Port("b", "torque", "driven end (torque, speed)")),
    elements={"torque": {"kind": "0", "doc": "shaft torque"}, "twist": {"kind": "C", "value": "C_k", "state": "twist", "doc": "shaft twist"}},
    bonds=("torque -> twist",),
)
