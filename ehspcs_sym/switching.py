"""The switching functions of a model: where its right-hand side has a kink or a step.

A law written with ``sign``, ``abs``, ``min``, ``max`` (or a ``Heaviside`` or
``Piecewise`` of sympy's) is smooth except where one argument of such a
function crosses a threshold: ``sign(v)`` and ``|v|`` at ``v = 0``,
``max(x - x_s, 0)`` at ``x = x_s``, a branch of a piecewise law at its
condition's boundary.  An integrator that steps over such a point has only its
error control to find it, so the FMU hands these functions to its importer as
event indicators (FMI 2.0 section 3.1: ``fmi2GetEventIndicators``), whose zero
crossings the importer locates and restarts at, and an event where a step law
sticks ends the run with its reason (``fmi2NewDiscreteStates``).  With FMPy's
CVode the end-stop model's accuracy changed little (2.2e-6 -> 1.8e-6 of its
peak position at rtol 1e-8): its error control had resolved the switches.

Each switching function is a real expression of the states, inputs and
parameters that changes sign where the law switches:

* ``sign(a)``, ``Abs(a)``, ``Heaviside(a)``: ``a``;
* ``Max(a_1, ..., a_n)``, ``Min(...)``: ``a_i - a_j`` for each pair of arguments;
* ``Piecewise((e_1, c_1), ...)``: ``lhs - rhs`` of each relation in the conditions.

Only the functions of a state or input are kept (a step of parameters alone is
a constant between parameter changes), each once: ``a`` and ``-a`` switch at
the same place.
"""

from __future__ import annotations

from collections.abc import Iterable
from itertools import combinations

import sympy

from ehspcs_sym.derivatives import NON_SMOOTH


def switching_functions(expressions: Iterable[sympy.Expr], varying: Iterable[sympy.Symbol]) -> tuple[sympy.Expr, ...]:
    """The switching functions of ``expressions`` that depend on a symbol of ``varying`` (states, inputs).

    Parameters
    ----------
    expressions
        The right-hand side ``dx/dt = f(x, u)`` of the model (the state equations of eq. (15)'s form,
        nonlinear laws kept), or any expressions whose kinks matter.
    varying
        The symbols that change during a run: the states and inputs.

    Returns
    -------
    tuple of sympy.Expr
        One expression per switching surface, in the order first met (expressions in order, the
        functions of each in sympy's sorted order), none repeated up to its sign.
    """
    varying = frozenset(varying)
    found: dict[sympy.Expr, None] = {}
    for expression in expressions:
        for function in sorted(sympy.sympify(expression).atoms(*NON_SMOOTH), key=sympy.default_sort_key):
            for candidate in _surfaces(function):
                if candidate.free_symbols & varying:
                    candidate = -candidate if candidate.could_extract_minus_sign() else candidate
                    found.setdefault(candidate, None)
    return tuple(found)


def _surfaces(function: sympy.Expr) -> list[sympy.Expr]:
    """The expressions whose zero crossings switch ``function`` (one of :data:`~ehspcs_sym.derivatives.NON_SMOOTH`)."""
    if isinstance(function, (sympy.Max, sympy.Min)):
        return [a - b for a, b in combinations(function.args, 2)]
    if isinstance(function, sympy.Piecewise):
        relations = set()
        for _, condition in function.args:
            if isinstance(condition, sympy.Basic):
                relations |= condition.atoms(sympy.core.relational.Relational)
        return [relation.lhs - relation.rhs for relation in sorted(relations, key=sympy.default_sort_key)]
    return [function.args[0]]  # sign, Abs, Heaviside (its second argument is the value at 0)


def mode_symbols(count: int) -> tuple[sympy.Symbol, ...]:
    """The frozen sign of each switching function (``mode[j]`` in ``<prefix>_rhs_frozen``): +1, -1 or 0."""
    return tuple(sympy.Symbol(f"mode_{j}_", real=True) for j in range(count))


def frozen_signs(expressions: Iterable[sympy.Expr], surfaces: tuple[sympy.Expr, ...]) -> list[sympy.Expr]:
    """``expressions`` with each ``sign(a)`` of a switching function ``a = +-surfaces[j]`` replaced by ``+-mode_j``.

    Model Exchange keeps the right-hand side smooth between events (FMI 2.0: a discontinuity only at an event):
    its ``sign`` of a state or input is the mode that the last event set (``fmi2NewDiscreteStates``), so the
    importer's integrator passes the switch smoothly, locates the indicator's crossing, and the event decides
    the new mode, or that a step law sticks.  The other non-smooth functions (``abs``, ``min``, ``max``:
    continuous; ``Heaviside``, ``Piecewise``) are kept as they are.
    """
    modes = mode_symbols(len(surfaces))
    index = {surface: j for j, surface in enumerate(surfaces)}

    def frozen(argument: sympy.Expr) -> sympy.Expr:
        if argument in index:
            return modes[index[argument]]
        if -argument in index:
            return -modes[index[-argument]]
        return sympy.sign(argument)

    return [sympy.sympify(e).replace(sympy.sign, frozen) for e in expressions]


def surface_of_sign(argument: sympy.Expr, surfaces: tuple[sympy.Expr, ...]) -> int:
    """The index in ``surfaces`` of ``sign(argument)``'s switching function (up to its sign), or -1."""
    argument = sympy.sign(argument)
    if not isinstance(argument, sympy.sign):
        return -1
    argument = argument.args[0]
    for j, surface in enumerate(surfaces):
        if argument == surface or -argument == surface:
            return j
    return -1
