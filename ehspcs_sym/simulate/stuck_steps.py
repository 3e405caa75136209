"""A resistor whose law is a step of its own flow cannot hold a load: such a run is refused where it sticks.

Coulomb friction written as a step, ``F_c*sign(f(fr))``, holds any load up to
``F_c`` at rest in the physical model, but the law gives no force at its step
(``sign(0) = 0``), so a stuck state is no solution of the equations.  The
Radau IIA step then finds collocation stages on both sides of the step with
the flow exactly 0 at the step's end: the flow stays 0 at every sample while
the position creeps by a distance of order ``h`` (a mass of 1 kg held by
``F_c = 100`` N under 50 N: ``F h / (4 m)`` a second, 1.25e-4 m in 0.1 s at
``h = 1e-4`` s, 1.25e-3 m at ``h = 1e-3`` s, where it does not move at all).
The regularised law ``F_c*tanh(f(fr)/v_s)`` creeps at the law's own
``v_s atanh(F/F_c)``.  Since the generated step iterates Newton on a model
with a step (``<prefix>_STEPPED``), a run stuck from its start mostly ends in
a step that does not converge instead: that is refused the same way
(:func:`refuse_diverged_step`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import ElementKind


def step_resistors(system: SymbolicSystem) -> list[tuple[str, int, sympy.Expr]]:
    """``(element, bond index, law)`` of each resistor whose law has a ``sign`` of its own flow ``f(R)``."""
    found = []
    for element in system.graph.elements:
        if element.kind is not ElementKind.R or element.law is None:
            continue
        own = f"f({element.name})"
        steps = element.law.expression.atoms(sympy.sign)
        if any(own in {str(s) for s in step.free_symbols} for step in steps):
            bond = next(b.index for b in system.graph.bonds if element.name in (b.head, b.tail))
            found.append((element.name, bond, element.law.expression))
    return found


def refuse_stuck_steps(system: SymbolicSystem, flows: np.ndarray, states: np.ndarray, rates: Callable[[int], np.ndarray],
                       t: np.ndarray) -> None:
    """Refuse a run in which a resistor's step law of its own flow sticks (:func:`step_resistors`).

    ``flows``: the bond flows at every sample (rows); ``rates(k)``: ``dx/dt`` at sample ``k``.  It sticks where
    that flow is exactly 0 at two successive samples after the start while a state keeps its value exactly
    between them against a rate that would move it by more than doubles resolve (``|dx/dt| h > 1e-12 |x|``):
    the step's stages straddle the step.  A run at rest (nothing pushing: every rate 0) is not refused.

    Raises
    ------
    EhspcsError
        One line naming the element, its law, the time and the regularised law to use instead.
    """
    h = float(t[1] - t[0]) if len(t) > 1 else 0.0
    for name, bond, law in step_resistors(system):
        for k in np.flatnonzero((flows[1:-1, bond] == 0) & (flows[2:, bond] == 0)) + 1:
            held = states[k + 1] == states[k]
            if np.any(held & (np.abs(rates(int(k))) * h > 1e-12 * np.abs(states[k]))):
                raise EhspcsError(_stuck(name, law, float(t[k]), "stays exactly 0 there against a force that would move it"))


def refuse_diverged_step(system: SymbolicSystem, time: float) -> None:
    """Where the Radau step does not converge at ``time`` on a model with a step law of a resistor's own flow
    (:func:`step_resistors`), say that law is why: Newton on its stages chases the step, whose force at 0 is 0
    (the generated step iterates a model with a step, so a stuck start ends there, not in a creep)."""
    for name, _, law in step_resistors(system)[:1]:
        raise EhspcsError(_stuck(name, law, time, "has no steady value there: the Radau step does not converge"))


def _stuck(name: str, law: sympy.Expr, time: float, what: str) -> str:
    regularised = law.replace(sympy.sign, lambda argument: sympy.tanh(argument / sympy.Symbol("v_s")))
    return (f"the run sticks on a step law at t = {time:.6g} s: {name}'s law {law} is a step in its own flow, which "
            f"{what}: a step gives no force at 0 (sign(0) = 0), so it cannot hold the load; "
            f"regularise it, e.g. {regularised} with a small v_s")
