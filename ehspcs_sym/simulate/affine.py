"""The constant terms of a model that is linear but not homogeneous (an affine model).

``A, B, C, D`` (eq. (16)) are Jacobians: they describe ``dx/dt = A x + B u + c``,
``y = C x + D u + d`` only up to the constants ``c = f(0, 0)`` and
``d = g(0, 0)``.  A constant effort or flow source (``Se``/``Sf`` with a
``value``, the library's ``gravity`` and ``constant_force``) puts a term in
``c``; an output with a constant term (``e(C1) + 1.5``) puts one in ``d``.
This module finds them symbolically, once per model structure
(:func:`constant_terms`), and evaluates them at a run's values
(:meth:`ConstantTerms.at`): the exact zero-order hold takes ``c`` as one more
input held at 1 (:func:`~ehspcs_sym.simulate.integrators.affine_hold`) and adds
``d`` to the outputs, so an affine model keeps the exact hold.  Which
integrator a run takes is :func:`plant_integrator`'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import ElementKind, make_symbol


class AffineModelError(EhspcsError):
    """The constant terms of an affine model do not evaluate to finite numbers at a run's values."""


@dataclass(frozen=True)
class ConstantVectors:
    """``c = f(0, 0)`` (one entry per state) and ``d = g(0, 0)`` (one per output) at one set of parameter values."""

    rates: np.ndarray
    outputs: np.ndarray

    @property
    def has_rates(self) -> bool:
        """True when some state equation has a constant term (the hold then needs ``c``)."""
        return bool(np.any(self.rates != 0))


@dataclass(frozen=True)
class ConstantTerms:
    """The non-zero ``f(0, 0)`` and ``g(0, 0)`` of a model, and the constant sources behind them.

    Attributes
    ----------
    rates
        ``(state, f_i(0, 0))`` for every state equation with a constant term.
    outputs
        ``(output, g_j(0, 0))`` for every output with a constant term.
    sources
        ``(element, value)`` of every ``Se``/``Sf`` with a non-zero constant value.
    """

    rates: tuple[tuple[str, sympy.Expr], ...]
    outputs: tuple[tuple[str, sympy.Expr], ...]
    sources: tuple[tuple[str, sympy.Expr], ...]

    @property
    def affine(self) -> bool:
        """True when some state equation or output has a term constant in ``x`` and ``u``."""
        return bool(self.rates or self.outputs)

    def describe(self) -> str:
        """The constant terms by name: ``source E0 (V0), output voff (3/2)``.

        The rates are named by the constant sources that feed them, or by
        their state equations when no source is constant (an offset in a law).
        """
        named = [f"source {name} ({value})" for name, value in self.sources] if self.rates else []
        if self.rates and not named:
            named = [f"the equation of d{name}/dt ({value})" for name, value in self.rates]
        return ", ".join(named + [f"output {name} ({value})" for name, value in self.outputs])

    def at(self, system: SymbolicSystem, values: Mapping[str, float]) -> ConstantVectors:
        """``c`` and ``d`` at the parameter ``values`` (every parameter of ``system`` by name).

        Raises
        ------
        AffineModelError
            When a constant term is not a finite number there (``1/V0`` at ``V0 = 0``).
        """
        table = {make_symbol(name): sympy.Float(value) for name, value in values.items()}
        states = {s.name: i for i, s in enumerate(system.states)}
        outputs = {name: j for j, name in enumerate(system.output_names)}
        rates, offsets = np.zeros(len(states)), np.zeros(len(outputs))
        for vector, index, terms in ((rates, states, self.rates), (offsets, outputs, self.outputs)):
            for name, term in terms:
                value = _number(term.xreplace(table))
                if not np.isfinite(value):
                    raise AffineModelError(f"the constant term {term} of {name} is not a finite real number at these "
                                           f"values; check the parameter values")
                vector[index[name]] = value
        return ConstantVectors(rates, offsets)


def _number(value: sympy.Expr) -> float:
    """``value`` as a float; NaN for a symbol left over, a complex value or an infinity."""
    try:
        number = complex(value)
    except (TypeError, ValueError):
        return float("nan")
    return number.real if number.imag == 0 else float("nan")


def _constant(expression: sympy.Expr, zero: dict) -> sympy.Expr:
    """``expression`` at ``x = 0, u = 0``; 0 only when it is exactly zero (an undecided form counts as non-zero)."""
    value = expression.xreplace(zero)
    if value == 0:
        return sympy.Integer(0)
    if value.is_zero is None and sympy.expand(value) == 0:  # a cancellation the substitution left unmerged
        return sympy.Integer(0)
    return value


def constant_terms(system: SymbolicSystem) -> ConstantTerms:
    """``f(0, 0)`` and ``g(0, 0)`` of ``system``, symbolic in the parameters (true for every value set).

    A term whose value is zero only at particular parameter values
    (``V0 = 0``) still counts: the decision is the structure's, so every run
    of one structure takes the same integrator.
    """
    zero = {symbol: sympy.Integer(0) for symbol in (*system.state_symbols, *system.input_symbols)}
    rates = tuple((s.name, c) for s, f in zip(system.states, system.rhs) if (c := _constant(f, zero)) != 0)
    outputs = tuple((n, c) for n, g in zip(system.output_names, system.outputs) if (c := _constant(g, zero)) != 0)
    sources = tuple(
        (e.name, e.value) for e in system.graph.elements
        if e.kind in (ElementKind.SE, ElementKind.SF) and e.input is None and e.value is not None and e.value != 0
    )
    return ConstantTerms(rates, outputs, sources)


def plant_integrator(requested: str, linear: bool) -> str:
    """The integrator a run takes: ``auto`` is ``zoh`` for a linear model (affine or not), else ``radau``.

    The exact hold carries an affine model's constants (:meth:`ConstantTerms.at`), so
    whether a model is affine no longer decides the integrator; whether it is linear does.
    """
    if requested == "auto":
        return "zoh" if linear else "radau"
    return requested
