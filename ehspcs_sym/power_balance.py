"""The powers of the energy balance, in the one order the energy analysis and the generated C share.

The bond graph's power identity ``dH/dt = P_supplied - P_absorbed - sum_r P_r``
(:func:`ehspcs_sym.analysis.energy.energy_identity`) is integrated term by
term: the power of the sources whose bonds point out of them, of those whose
bonds point into them, of every R, then the model's ``[stages]``, then the
power of each source on its own bond (element order), so that the analysis
can say what each source supplied or absorbed (a weight lifted is work done
on its source, not a negative supply).  The generated
``<prefix>_balance_powers`` writes these in this order at a state and input,
so the closed loop can integrate them on the Radau stages it takes
(``templates/closed_loop.c.j2``) and the analysis reads them by position.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy

from ehspcs_sym.equations import SymbolicSystem


@dataclass(frozen=True)
class SourcePower:
    """One source: its name, whether its bond points out of it (``outward``), and ``e * f`` on that bond."""

    name: str
    outward: bool
    power: sympy.Expr


def sources(system: SymbolicSystem) -> tuple[SourcePower, ...]:
    """Every source element of the model, in element order, with its bond's power (positive tail to head)."""
    found = []
    for element in system.graph.elements:
        if element.kind.is_source:
            (bond,) = system.graph.bonds_of[element.name]
            found.append(SourcePower(element.name, bond.tail == element.name,
                                     system.efforts[bond.index] * system.flows[bond.index]))
    return tuple(found)


def source_powers(system: SymbolicSystem) -> tuple[list[sympy.Expr], list[sympy.Expr]]:
    """Powers of the supplying sources (bond out of the source) and of the absorbing ones (bond into it)."""
    found = sources(system)
    return [s.power for s in found if s.outward], [s.power for s in found if not s.outward]


def balance_powers(system: SymbolicSystem) -> tuple[sympy.Expr, ...]:
    """``(P_supplied, P_absorbed, P_r for every R in resistors order, every stage power, every source's power)``."""
    supplied, absorbed = source_powers(system)
    return (sympy.Add(*supplied), sympy.Add(*absorbed), *system.dissipation, *system.stage_powers,
            *(s.power for s in sources(system)))


def power_count(system: SymbolicSystem) -> int:
    """The length of :func:`balance_powers` (``NPOWERS`` of the generated C), without deriving any power."""
    count = sum(1 for element in system.graph.elements if element.kind.is_source)
    return 2 + len(system.resistors) + len(system.stage_powers) + count


def first_source(system: SymbolicSystem) -> int:
    """The index in :func:`balance_powers` of the first source's own power (after the stages)."""
    return 2 + len(system.resistors) + len(system.stage_powers)
