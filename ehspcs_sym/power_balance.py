"""The powers of the energy balance, in the one order the energy analysis and the generated C share.

The bond graph's power identity ``dH/dt = P_supplied - P_absorbed - sum_r P_r``
(:func:`ehspcs_sym.analysis.energy.energy_identity`) is integrated term by
term: the power of the sources whose bonds point out of them, of those whose
bonds point into them, of every R, and then the model's ``[stages]``.  The
generated ``<prefix>_balance_powers`` writes these in this order at a state
and input, so the closed loop can integrate them on the Radau stages it takes
(``templates/closed_loop.c.j2``) and the analysis reads them by position.
"""

from __future__ import annotations

import sympy

from ehspcs_sym.equations import SymbolicSystem


def source_powers(system: SymbolicSystem) -> tuple[list[sympy.Expr], list[sympy.Expr]]:
    """Powers of the supplying sources (bond out of the source) and of the absorbing ones (bond into it)."""
    supplied, absorbed = [], []
    for element in system.graph.elements:
        if element.kind.is_source:
            (bond,) = system.graph.bonds_of[element.name]
            power = system.efforts[bond.index] * system.flows[bond.index]
            (supplied if bond.tail == element.name else absorbed).append(power)
    return supplied, absorbed


def balance_powers(system: SymbolicSystem) -> tuple[sympy.Expr, ...]:
    """``(P_supplied, P_absorbed, P_r for every R in resistors order, every stage power)``."""
    supplied, absorbed = source_powers(system)
    return (sympy.Add(*supplied), sympy.Add(*absorbed), *system.dissipation, *system.stage_powers)
