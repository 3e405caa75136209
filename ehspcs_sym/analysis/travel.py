"""How the piston's position enters the steady equations, and the force it leaves far along a motion.

A steady motion at speed ``v != 0`` carries every position (the states whose
derivative is the piston velocity) along with it, ``x(t) = x_0 + v t``, while
the other states stay constant.  So where a position enters a steady equation
through a law that is not a constant stiffness (a hardening or a saturating
spring to ground, an end stop), the equation only has a steady solution if the
position-dependent part tends to a finite limit along the motion; the motion
then meets that limit, not the value at the hold's position.  Each quantity
``q`` of the steady equations is split as ``q(x_0 + s) = q(x_0) + h(s)`` with
the positions moved together by the travel ``s`` (from 0); ``h`` must depend on
the travel alone (a force on the piston's junction, not a force times a speed
or a pressure), and its limit as ``s -> +inf`` or ``-inf`` is taken by
:func:`sympy.limit` at the model's values and checked against ``h`` at a far
travel (``1e12`` in the model's units).
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy

from ehspcs_sym.graph import make_symbol

TRAVEL = sympy.Dummy("travel", real=True)
"""The travel ``s`` of the positions from 0 along the motion."""

FAR = 10**12
"""The travel at which a limit is checked against the law (model units: m for a linear drive)."""

LIMIT_CHECK = 1e-6
"""Relative agreement of the law at :data:`FAR` with its limit for the limit to be trusted."""


@dataclass(frozen=True)
class TravelTerms:
    """The position-dependent parts ``h_r(s) = q_r(s) - q_r(0)`` of the steady quantities, value-free.

    Attributes
    ----------
    rows
        Quantity row -> ``h_r`` (a function of :data:`TRAVEL` and the parameters), only the rows that depend on it.
    coupled
        Row -> the other states and inputs its ``h_r`` also depends on (the split does not hold for it).
    laws
        ``(position, element, law)`` of each storage whose state is a position and whose law is not linear.
    """

    rows: dict[int, sympy.Expr]
    coupled: dict[int, tuple[str, ...]]
    laws: tuple[tuple[str, str, sympy.Expr], ...]

    def named(self) -> str:
        """The positions and their laws, as the messages name them."""
        return ", ".join(f"the position {name} (the law of {element}: {_short(law)})" for name, element, law in self.laws) or (
            "the positions")


def _short(law: sympy.Expr, width: int = 120) -> str:
    """A law as the messages show it: at most ``width`` characters."""
    text = str(law)
    return text if len(text) <= width else text[:width - 3] + "..."


def travel_terms(system, positions: list[int], quantities: list[sympy.Expr]) -> TravelTerms:
    """The split of each quantity in ``quantities`` along a motion of the ``positions`` (state indices) together."""
    symbols = [system.state_symbols[k] for k in positions]
    moved = {x: TRAVEL for x in symbols}
    rest = {x: sympy.Integer(0) for x in symbols}
    others = {*system.state_symbols, *system.input_symbols} - set(symbols)
    rows, coupled = {}, {}
    for r, q in enumerate(quantities):
        if not set(symbols) & q.free_symbols:
            continue
        h = sympy.expand(q.xreplace(moved) - q.xreplace(rest))  # expanded: the terms without the travel cancel
        if TRAVEL not in h.free_symbols:  # the positions cancel (x - x_pole: moved together)
            continue
        rows[r] = h
        if h.free_symbols & others:
            coupled[r] = tuple(sorted(str(v) for v in h.free_symbols & others))
    names = {system.states[k].name for k in positions}
    laws = tuple((e.state, e.name, e.law.expression) for e in system.graph.elements
                 if e.state in names and e.law is not None and e.law.linear_value is None)
    return TravelTerms(rows, coupled, laws)


def far_branches(expression: sympy.Expr, variable: sympy.Symbol, direction: int) -> sympy.Expr:
    """``expression`` with each ``Max`` and ``Min`` (innermost first) replaced by the argument it equals far
    along ``variable -> direction * inf``, which :func:`sympy.limit` cannot take through (an end stop
    ``k max(x - x_e, 0)``: the limit raised NotImplementedError, so the drive's motion into it was "none
    decided").

    Of two arguments ``a``, ``b`` the one ``lim (b - a)`` says is larger (smaller for ``Min``) is kept; where
    the difference tends to 0 either is (they agree far along; the caller checks the limit against the law
    itself far out).

    Raises
    ------
    NotImplementedError
        Where the order of two arguments far along has no limit sympy can take (an oscillating difference).
    """
    def branch(node: sympy.Expr) -> sympy.Expr:
        chosen = node.args[0]
        for other in node.args[1:]:
            difference = sympy.limit(other - chosen, variable, direction * sympy.oo)
            if difference.has(sympy.AccumBounds) or not (difference.is_extended_real and difference.is_comparable
                                                         or difference in (sympy.oo, -sympy.oo)):
                raise NotImplementedError(f"the order of {chosen} and {other} far along")
            if (difference > 0) == isinstance(node, sympy.Max) and difference != 0:
                chosen = other
        return chosen

    return expression.replace(lambda node: isinstance(node, (sympy.Max, sympy.Min)), branch)


def far_offsets(terms: TravelTerms, values: dict[str, float], direction: int) -> tuple[dict[int, float] | None, str]:
    """The limits of the position-dependent parts as the travel goes to ``direction * inf``, or None and why not.

    Returns
    -------
    offsets, said
        Row -> ``lim h_r`` (added to the quantity evaluated with the positions at 0) and a phrase of what the
        limit is (``"tends to a finite limit"``), or None and the phrase of why there is none.
    """
    if terms.coupled:
        with_ = sorted({v for names in terms.coupled.values() for v in names})
        return None, f"enters together with {', '.join(with_)}, so its limit is not decided"
    numbers = {make_symbol(k): sympy.Float(v, 30) for k, v in values.items()}
    offsets = {}
    for r, h in terms.rows.items():
        law = h.xreplace(numbers)
        try:
            limit = sympy.limit(far_branches(law, TRAVEL, direction), TRAVEL, direction * sympy.oo)
        except (NotImplementedError, ValueError, TypeError, RecursionError):
            return None, "has no limit sympy can take"
        if limit.has(sympy.oo, -sympy.oo, sympy.zoo) or limit.has(sympy.AccumBounds) or not limit.is_number:
            return None, "has no finite limit"
        limit = complex(limit.evalf(30))
        far = complex(law.xreplace({TRAVEL: sympy.Integer(direction * FAR)}).evalf(30))
        sizes = [abs(limit)] + [abs(complex(law.xreplace({TRAVEL: sympy.Float(direction * 10.0**p)}).evalf(30))) for p in (-3, 0, 3)]
        if limit.imag != 0 or abs(far - limit) > LIMIT_CHECK * max(sizes) or not max(sizes) < float("inf"):
            return None, f"has a limit that the law at {direction * FAR:g} does not confirm"
        offsets[r] = limit.real
    return offsets, "tends to a finite limit"


def law_limit(terms: TravelTerms, values: dict[str, float], direction: int) -> dict[str, float]:
    """The limit of each named law (a function of its position alone) as the position goes to ``direction * inf``,
    by element, where sympy finds a finite one (for the messages only)."""
    numbers = {make_symbol(k): v for k, v in values.items()}
    found = {}
    for name, element, law in terms.laws:
        expression = law.xreplace(numbers)
        if expression.free_symbols != {make_symbol(name)}:
            continue
        try:
            far = far_branches(expression, make_symbol(name), direction)
            limit = sympy.limit(far, make_symbol(name), direction * sympy.oo)
        except (NotImplementedError, ValueError, TypeError, RecursionError):
            continue
        if limit.is_number and limit.is_finite and limit.is_real:
            found[element] = float(limit)
    return found
