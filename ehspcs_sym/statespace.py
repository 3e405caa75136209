"""SymbolicSystem -> StateSpace: the matrices A, B, C, D of eq. (16).

``A = df/dx``, ``B = df/du``, ``C = dg/dx``, ``D = dg/du``, taken row by row
and only with respect to the symbols each row actually contains, so a model
with thousands of states costs time in proportion to its non-zeros.  For a
linear model these are the exact matrices in the parameter symbols; for a
nonlinear one they are the Jacobians at an operating point (zero unless
given).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import ModelError, did_you_mean
from ehspcs_sym.graph import make_symbol

MATRIX_NAMES = ("A", "B", "C", "D")


@dataclass(frozen=True)
class NumericStateSpace:
    """A, B, C, D as numpy arrays for one set of parameter values."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]


@dataclass(frozen=True)
class StateSpace:
    """The linear (or linearised) state-space form ``dx = A x + B u``, ``y = C x + D u``.

    Attributes
    ----------
    entries
        For each of ``"A"``, ``"B"``, ``"C"``, ``"D"``: its non-zero entries
        ``{(row, col): expression}`` in the parameter symbols.
    states, inputs, outputs
        Names, in the order of the system (they give the shapes).
    operating_point
        The state and input values the Jacobians were taken at.
    linear
        True when the matrices do not depend on the operating point.

    ``A``, ``B``, ``C``, ``D`` are the same as sparse sympy matrices, built on
    first use.
    """

    entries: Mapping[str, Mapping[tuple[int, int], sympy.Expr]]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    operating_point: Mapping[str, float] = field(default_factory=dict)
    linear: bool = True

    def shape(self, name: str) -> tuple[int, int]:
        rows = self.states if name in ("A", "B") else self.outputs
        cols = self.states if name in ("A", "C") else self.inputs
        return len(rows), len(cols)

    def _matrix(self, name: str) -> sympy.ImmutableSparseMatrix:
        return sympy.ImmutableSparseMatrix(*self.shape(name), dict(self.entries[name]))

    @cached_property
    def A(self) -> sympy.ImmutableSparseMatrix:
        return self._matrix("A")

    @cached_property
    def B(self) -> sympy.ImmutableSparseMatrix:
        return self._matrix("B")

    @cached_property
    def C(self) -> sympy.ImmutableSparseMatrix:
        return self._matrix("C")

    @cached_property
    def D(self) -> sympy.ImmutableSparseMatrix:
        return self._matrix("D")

    def numeric(self, parameters: Mapping[str, float]) -> NumericStateSpace:
        """Evaluate the matrices for the given parameter values.

        Raises
        ------
        ModelError
            If an entry does not evaluate to a finite real number.
        """
        arrays = self._evaluate_fast(parameters)
        if arrays is not None:
            return NumericStateSpace(**arrays, states=self.states, inputs=self.inputs, outputs=self.outputs)
        values = {make_symbol(n): sympy.Float(v) for n, v in parameters.items()}
        arrays = {}
        for name in MATRIX_NAMES:
            array = np.zeros(self.shape(name))
            for (row, col), entry in self.entries[name].items():
                array[row, col] = _to_float(entry.xreplace(values), f"{name}[{row}, {col}]")
            arrays[name] = array
        return NumericStateSpace(**arrays, states=self.states, inputs=self.inputs, outputs=self.outputs)


    @cached_property
    def _evaluator(self):
        """``(parameter names, f)``: every non-zero entry as one lambdified function of the parameters, built once."""
        entries = [entry for name in MATRIX_NAMES for entry in self.entries[name].values()]
        symbols = sorted(set().union(*(e.free_symbols for e in entries)), key=lambda s: s.name)
        return tuple(s.name for s in symbols), sympy.lambdify(symbols, entries, "math")

    def _evaluate_fast(self, parameters: Mapping[str, float]) -> dict[str, np.ndarray] | None:
        """The matrices by the lambdified entries, or None when some entry is not a finite real number
        (then :meth:`numeric` takes the symbolic path, which names the entry)."""
        names, function = self._evaluator
        if any(n not in parameters for n in names):
            return None
        try:
            flat = function(*(float(parameters[n]) for n in names))
        except (ArithmeticError, ValueError, TypeError):
            return None
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in flat):
            return None
        arrays, position = {}, 0
        for name in MATRIX_NAMES:
            array = np.zeros(self.shape(name))
            for (row, col) in self.entries[name]:
                array[row, col] = flat[position]
                position += 1
            arrays[name] = array
        return arrays


def _to_float(value: sympy.Expr, where: str) -> float:
    try:
        number = complex(value)
    except (TypeError, ValueError, OverflowError):
        raise ModelError(f"matrix entry {where} = {value} does not evaluate to a number") from None
    if number.imag != 0 or not math.isfinite(number.real):
        raise ModelError(f"matrix entry {where} = {value} is not a finite real number")
    return number.real


def _exact(value: float) -> sympy.Expr:
    return sympy.Integer(int(value)) if float(value).is_integer() else sympy.Float(value)


def partial_derivative(expression: sympy.Expr, symbol: sympy.Symbol) -> sympy.Expr:
    """``d expression / d symbol``, with the sum and product rules taken directly.

    Derived equations are sums of products in which a state appears in one
    factor; for those the sum rule and the product rule with one dependent
    factor give the derivative without sympy's ``Derivative`` machinery,
    which costs about a hundred times more per call.  Anything else (powers,
    functions, a symbol in several factors) goes to ``sympy.diff``.
    """
    if expression == symbol:
        return sympy.Integer(1)
    if not expression.has_free(symbol):
        return sympy.Integer(0)
    if expression.is_Add:
        return sympy.Add(*(partial_derivative(term, symbol) for term in expression.args))
    if expression.is_Mul:
        dependent = [factor for factor in expression.args if factor.has_free(symbol)]
        if len(dependent) == 1:
            others = [factor for factor in expression.args if factor is not dependent[0]]
            return sympy.Mul(*others) * partial_derivative(dependent[0], symbol)
    return expression.diff(symbol)


def sparse_jacobian(
    expressions: Sequence[sympy.Expr], variables: Sequence[sympy.Symbol]
) -> dict[tuple[int, int], sympy.Expr]:
    """Non-zero entries of ``d expressions / d variables``, row by row.

    Only the variables each expression contains are differentiated, so the
    cost is proportional to the number of structural non-zeros.
    """
    column = {v: j for j, v in enumerate(variables)}
    entries = {}
    for i, expression in enumerate(expressions):
        for symbol in sorted(expression.free_symbols & column.keys(), key=column.__getitem__):
            derivative = partial_derivative(expression, symbol)
            if derivative != 0:
                entries[(i, column[symbol])] = derivative
    return entries


def linearise(system: SymbolicSystem, at: Mapping[str, float] | None = None) -> StateSpace:
    """The state-space matrices of ``system`` (Jacobians at ``at`` if nonlinear).

    Parameters
    ----------
    system
        The derived system.
    at
        Operating-point values of states and inputs by name; missing ones are
        zero.

    Raises
    ------
    ModelError
        If ``at`` names something that is neither a state nor an input.
    """
    at = dict(at or {})
    names = [s.name for s in system.states] + list(system.inputs)
    unknown = sorted(set(at) - set(names))
    if unknown:
        raise ModelError(f"--at {unknown[0]}: not a state or input{did_you_mean(unknown[0], names)} (valid: {', '.join(names)})")
    point = {make_symbol(n): _exact(at.get(n, 0.0)) for n in names}
    x, u = system.state_symbols, system.input_symbols
    blocks = {"A": (system.rhs, x), "B": (system.rhs, u), "C": (system.outputs, x), "D": (system.outputs, u)}
    linear = True
    matrices = {}
    for name, (expressions, variables) in blocks.items():
        entries = sparse_jacobian(expressions, variables)
        for key, entry in entries.items():
            if entry.free_symbols & point.keys():
                linear = False
                entries[key] = entry.xreplace(point)
        matrices[name] = {k: v for k, v in entries.items() if v != 0}
    return StateSpace(
        entries=matrices,
        states=tuple(s.name for s in system.states),
        inputs=system.inputs,
        outputs=system.output_names,
        operating_point={k: float(v) for k, v in at.items()},
        linear=linear,
    )
