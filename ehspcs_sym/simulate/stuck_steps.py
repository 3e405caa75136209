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
(:func:`refuse_diverged_step`), but only where the generated rule
``<prefix>_step_law_sticks`` says the law sticks there (Filippov's sliding
condition).  A step of ``h/4096`` also fails where the flow reverses (the load beyond the
law's bound) just before the step's end, its last stage past the switch
(measured: ``stop_friction_mass`` under 12 N at ``t = 0.2494`` s, ``h = 1e-4``,
the reversal at 0.24945 s under 8.6 N against ``F_c = 0.5`` N): such a
sample is taken again in halves (``<prefix>_advance_halved``), which move the
reversal away from the steps' ends, and the motion goes on the other way.

Where the rule says the law sticks, the stick is located inside the failed sample (:func:`held_stick`,
``<prefix>_step_law_stick``: sub-samples from the sample's start bisected to 1e-9 ``h``): the refusal names
its time, not the sample's start (``coast_friction`` under 0.3 N after 2 N to 0.5 s: 4.172375802 s, the closed
form's 4.1723758022 s; before, 4.1723 s).  Where nothing loads the law's flow there (its rate with the flow
exactly 0, ``sign(0) = 0``, within 1e-12 of its rate before the stick, as Model Exchange's event decides), the
law holds the model at rest and the run goes on: a Coulomb coast-down under no load ends at rest, ``x``
constant (before, it was refused as a stick that "cannot hold the load").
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


def held_stick(system: SymbolicSystem, library, x: np.ndarray, u: np.ndarray, time: float, h: float,
               energy: np.ndarray | None = None) -> np.ndarray | None:
    """Where the Radau sample of ``h`` from ``x`` under ``u`` at ``time`` fails on a step law of a resistor's own flow
    that sticks in it (``<prefix>_step_law_sticks``), the stick located in the sample (``<prefix>_step_law_stick``:
    sub-samples bisected to 1e-9 ``h``): the state at the sample's end where nothing loads the law's flow there
    (a Coulomb coast-down with nothing pushing ends at rest and stays there, as Model Exchange's event decides;
    ``energy`` receives the sample's integrals), None where no stick was located.

    Raises
    ------
    EhspcsError
        Where the load is within the law's bound, which ``sign(0) = 0`` cannot hold: one line naming the stick's
        time (to 1e-9 ``h`` in the sample, not the sample's start), the element, its law and the regularised law.
    """
    laws = step_resistors(system)
    if not laws:
        return None
    verdict, state, at = library.step_law_stick(x, u, h, energy)
    if verdict > 0:
        return state
    if verdict == 0:
        k = library.step_law_sticks(x, u, h)
        name, _, law = laws[k - 1]
        raise EhspcsError(f"the run sticks on a step law at t = {time + at:.10g} s: {stuck_reason(name, law, system=system)}")
    return None


def refuse_diverged_step(system: SymbolicSystem, library, x: np.ndarray, u: np.ndarray, time: float, h: float) -> None:
    """Where the Radau sample of ``h`` from ``x`` under ``u`` at ``time`` fails, in halves too, on a model with a step
    law of a resistor's own flow (:func:`step_resistors`), refuse it as a stick when the generated rule says
    that law sticks there (``<prefix>_step_law_sticks``, by which the FMU's ``fmi2DoStep`` says it too).

    The rule is Filippov's sliding condition: ``x`` is moved along the gradient of the law's flow ``f`` to
    ``f = +eta`` and to ``f = -eta`` (``eta`` 1e-9 of the sizes of ``f``'s terms), and the law sticks when the
    rate of ``f`` there is ``<= 0`` above and ``>= 0`` below: the rest of the model pushes ``f`` back to 0 from
    both sides, the load within the law's bound; only where ``f`` is at its switch within the sample (``|f|`` at
    most ``2 h`` times its rate, moving to 0): a sample that fails far from it is no stick.  A reversal (the load beyond the bound: both rates of one
    sign) passes through 0: it is no stick, and is not refused here.

    ``library``: the :class:`~ehspcs_sym.codegen.build.CompiledModel` of ``system``.

    Raises
    ------
    EhspcsError
        One line naming the time, the element, its law and the regularised law to use instead.
    """
    laws = step_resistors(system)
    k = library.step_law_sticks(x, u, h) if laws else 0
    if k:
        name, _, law = laws[k - 1]
        raise EhspcsError(f"the run sticks on a step law at t = {time:.6g} s: {stuck_reason(name, law, system=system)}")


STICKS = ("holds its flow at 0 there (the rest of the model pushes that flow back to 0 from both sides: "
          "the load is within the law's bound), a state the Radau step has no solution for")
"""What a law that sticks does (:func:`stuck_reason`)."""

def stuck_reason(name: str, law: sympy.Expr, what: str = STICKS, system: SymbolicSystem | None = None) -> str:
    """Why a run sticks on ``name``'s step law ``law`` and what to write instead (no time: the C has it too).

    The regularised law's new parameter is ``v_s``, or ``v_s_``, ... where ``system`` has a symbol of that name.
    """
    regularised, width = _regularised(law, system)
    return (f"{name}'s law {law} is a step in its own flow, which {what}: a step gives no force at 0 "
            f"(sign(0) = 0), so it cannot hold the load; regularise it, e.g. {regularised} with a new parameter "
            f"{width} small against the flow's typical size")


def event_stuck_reason(name: str, law: sympy.Expr, system: SymbolicSystem | None = None) -> str:
    """Why a Model Exchange run sticks on ``name``'s step law at an event (``fmi2NewDiscreteStates``), short
    enough for an importer's log line (FMPy's holds 476 characters)."""
    regularised, width = _regularised(law, system)
    return (f"{name}'s law {law} is a step in its own flow: its event indicator at 0 (crossed, or at the start) with the load within the "
            f"law's bound, which sign(0) = 0 cannot hold; regularise it, e.g. {regularised} ({width} a new "
            f"parameter, small against the flow's typical size)")


def _regularised(law: sympy.Expr, system: SymbolicSystem | None) -> tuple[sympy.Expr, str]:
    taken = {str(s) for s in law.free_symbols} | (set(system.parameters) if system is not None else set())
    width = "v_s"
    while width in taken:
        width += "_"
    return law.replace(sympy.sign, lambda argument: sympy.tanh(argument / sympy.Symbol(width))), width


def _stuck(name: str, law: sympy.Expr, time: float, what: str) -> str:
    return f"the run sticks on a step law at t = {time:.6g} s: {stuck_reason(name, law, what)}"
