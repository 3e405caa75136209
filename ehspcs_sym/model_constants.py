"""The constant terms ``c`` and ``d`` that complete ``A, B, C, D`` into the model ``inspect`` prints.

``A, B, C, D`` are Jacobians.  With the constants

    c = f(x0, u0) - A x0 - B u0,    d = g(x0, u0) - C x0 - D u0

at the operating point ``(x0, u0)`` (zero unless ``--at`` moves it), the model is

    dx/dt = A x + B u + c,    y = C x + D u + d,

exactly for a linear model (then ``c = f(0, 0)`` and ``d = g(0, 0)``, the
constant terms of ``docs/affine.md``: a constant source, an output offset)
and to first order about the point for a nonlinear one.  A model whose ``c``
and ``d`` are both zero is linear in the strict sense; one with a term that
is not identically zero is *affine* (:attr:`ModelConstants.affine`), whatever
the parameter values (``V0 = 0`` still counts, as for the integrator's choice).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.statespace import StateSpace, _exact, _to_float


@dataclass(frozen=True)
class ModelConstants:
    """``c`` (one entry per state) and ``d`` (one per output), symbolic in the parameters.

    Attributes
    ----------
    rates
        ``c``, in state order.
    outputs
        ``d``, in output order.
    """

    rates: tuple[sympy.Expr, ...]
    outputs: tuple[sympy.Expr, ...]

    @classmethod
    def none(cls, space: StateSpace) -> ModelConstants:
        """The constants of a model that has none (the exact linear path's class: every source an input)."""
        return cls((sympy.Integer(0),) * len(space.states), (sympy.Integer(0),) * len(space.outputs))

    @property
    def affine(self) -> bool:
        """True when some entry of ``c`` or ``d`` is not identically zero."""
        return any(term != 0 for term in (*self.rates, *self.outputs))

    def numeric(self, parameters: Mapping[str, float], source: str = "") -> tuple[list[float], list[float]]:
        """``c`` and ``d`` as doubles at the parameter values.

        Raises
        ------
        ModelError
            When an entry does not evaluate to a finite double there (naming it, as a matrix entry is named).
        """
        table = {make_symbol(name): sympy.Float(value) for name, value in parameters.items()}
        where = f"{source}: " if source else ""
        return tuple(  # type: ignore[return-value]
            [0.0 if term == 0 else _to_float(term.xreplace(table), f"{where}constant term {label}[{k}]") + 0.0
             for k, term in enumerate(terms)]
            for label, terms in (("c", self.rates), ("d", self.outputs)))


def _remainder(expression: sympy.Expr, point: dict, row: Mapping[int, sympy.Expr], at: list[sympy.Expr]) -> sympy.Expr:
    """``expression(point) - sum(row[j] at[j])``; exactly 0 when it cancels (an undecided form counts as non-zero)."""
    value = expression.xreplace(point) - sympy.Add(*(coefficient * at[j] for j, coefficient in row.items() if at[j] != 0))
    if value == 0:
        return sympy.Integer(0)
    if value.is_zero is None and sympy.expand(value) == 0:  # a cancellation the substitution left unmerged
        return sympy.Integer(0)
    return value


def model_constants(system: SymbolicSystem, space: StateSpace) -> ModelConstants:
    """``c`` and ``d`` of ``system`` at the operating point of ``space`` (its :func:`~ehspcs_sym.statespace.linearise`)."""
    names = [s.name for s in system.states] + list(system.inputs)
    symbols = [*system.state_symbols, *system.input_symbols]
    at = [_exact(space.operating_point.get(name, 0.0)) for name in names]  # as linearise puts the point
    point = dict(zip(symbols, at))
    n = len(system.states)
    result = []
    for expressions, (left, right) in ((system.rhs, ("A", "B")), (system.outputs, ("C", "D"))):
        rows: list[dict[int, sympy.Expr]] = [{} for _ in expressions]
        for name, offset in ((left, 0), (right, n)):
            for (r, c), entry in space.entries[name].items():
                rows[r][offset + c] = entry
        result.append(tuple(_remainder(e, point, rows[k], at) for k, e in enumerate(expressions)))
    return ModelConstants(*result)
