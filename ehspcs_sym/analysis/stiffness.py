"""The stiffness a regularised law brings, at an operating point: slopes of the nonlinear resistors and fast eigenvalues.

A smooth law replaces a corner (a valve opening, Coulomb friction, a contact)
by a steep slope: the orifice's ``G0 = Cd A sqrt(2/rho)/sqrt(p_cr)``, the
friction's ``F_C/v_C``, a stop's contact stiffness.  On the storage next to
it, that slope becomes an eigenvalue (``-G0/C`` for a valve on a chamber,
``-slope/m`` for friction on a mass).  :func:`regularisation_notes` lists,
at the operating point, the exact slope of every nonlinear resistor's law
(its derivative with respect to its own port variable) and the eigenvalues of
the linearisation, and warns when one is faster than ``FAST`` 1/s, which a
fixed-step integrator at the controller's sample time cannot follow.
"""

from __future__ import annotations

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol

FAST = 1e7
"""Eigenvalues faster than this [1/s] are warned about."""


def regularisation_notes(system: SymbolicSystem, space, numeric) -> tuple[list[str], list[str]]:
    """``(lines, warnings)``: slopes of the nonlinear resistors and the eigenvalues at the operating point."""
    values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()}
    point = {make_symbol(k): sympy.Float(v) for k, v in space.operating_point.items()}
    zero = sympy.Float(0)
    state_point = {s.symbol: point.get(s.symbol, zero) for s in system.states}
    state_point.update({make_symbol(n): point.get(make_symbol(n), zero) for n in system.inputs})
    lines = []
    for element in system.graph.elements:
        if element.kind is not ElementKind.R or element.law is None or element.law.linear_value is not None:
            continue
        own = flow_symbol(element.name) if element.law.output is LawOutput.EFFORT else effort_symbol(element.name)
        derivative = sympy.diff(element.law.expression, own)
        if not derivative.free_symbols & ({own} | set(state_point)):
            continue  # a linear law written out (B*f(R)): no regularisation
        (bond,) = system.graph.bonds_of[element.name]
        port = (system.flows if element.law.output is LawOutput.EFFORT else system.efforts)[bond.index]
        at = float(port.xreplace(values).xreplace(state_point))
        slope = float(derivative.xreplace(values).xreplace({**state_point, own: sympy.Float(at)}))
        what = "damping d effort/d flow" if element.law.output is LawOutput.EFFORT else "conductance d flow/d effort"
        lines.append(f"nonlinear {element.name}: {what} = {slope:.4g} at {own.name} = {at:.4g}")
    eigenvalues = np.linalg.eigvals(numeric.A) if numeric.A.size else np.array([])
    fastest = float(np.abs(eigenvalues).max()) if eigenvalues.size else 0.0
    if lines:
        lines.append("eigenvalues at the operating point: " + ", ".join(f"{complex(v):.4g}" for v in sorted(eigenvalues, key=abs)))
    warnings = []
    if lines and fastest > FAST:
        warnings.append(f"an eigenvalue of {fastest:.3g} 1/s at the operating point is faster than {FAST:g} 1/s: a "
                        "regularisation is too steep for a fixed step; widen its band or width")
    return lines, warnings
