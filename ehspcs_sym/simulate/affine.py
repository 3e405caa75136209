"""The constant terms of a model that is linear but not homogeneous (an affine model).

``A, B, C, D`` (eq. (16)) are Jacobians: they describe ``dx/dt = A x + B u + c``,
``y = C x + D u + y0`` only up to the constants ``c = f(0, 0)`` and
``y0 = g(0, 0)``.  A constant effort or flow source (``Se``/``Sf`` with a
``value``, the library's ``gravity`` and ``constant_force``) puts a term in
``c``; an output with a constant term (``e(C1) + 1.5``) puts one in ``y0``.
The exact zero-order-hold transition ``x+ = Phi x + Gamma u`` and the exact
energy quadrature on it know only ``A, B, C, D``: on an affine model they
would drop those terms and give a silently wrong trajectory.  This module
decides, symbolically and once per model structure, whether the constants
are there (:func:`constant_terms`), and refuses the exact hold on such a
model (:func:`refuse_exact_hold`); ``--integrator auto`` takes the Radau
step instead (:func:`plant_integrator`), which integrates ``f`` itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import ElementKind


class AffineModelError(EhspcsError):
    """The exact zero-order hold was asked for a model with constant terms it would drop."""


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


def refuse_exact_hold(terms: ConstantTerms) -> None:
    """Refuse the exact zero-order hold (and its exact energy quadrature) on an affine model.

    Raises
    ------
    AffineModelError
        Naming the constant terms that the transition of ``A, B, C, D`` would drop.
    """
    if terms.affine:
        raise AffineModelError(
            f"the exact zero-order-hold transition uses only A, B, C, D and would drop the model's constant terms "
            f"({terms.describe()}); use --integrator radau (auto chooses it for such a model)"
        )


def plant_integrator(requested: str, linear: bool, terms_of) -> str:
    """The integrator a run takes: ``auto`` is ``zoh`` for a linear model without constant terms, else ``radau``.

    ``terms_of`` (a callable returning :class:`ConstantTerms`) is only called
    when the exact hold is in question, so a nonlinear model never pays for it.

    Raises
    ------
    AffineModelError
        For an explicit ``zoh`` on an affine model.
    """
    if requested == "radau" or not linear:
        return "radau" if requested == "auto" else requested
    terms = terms_of()
    if requested == "zoh":
        refuse_exact_hold(terms)
        return "zoh"
    return "radau" if terms.affine else "zoh"
