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

from ehspcs_sym.collection import paused_collection
from ehspcs_sym.derivatives import NON_SMOOTH, partial_derivative
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import ModelError, did_you_mean
from ehspcs_sym.graph import effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.sech_squared import sech_squared

MATRIX_NAMES = ("A", "B", "C", "D")
MAX_DENSE_STATES = 5000
"""Largest dimension of the dense numeric matrices (A alone: 200 MB at 5000 states)."""


class EntriesAtPoint(Mapping):
    """:attr:`StateSpace.exact_entries`: the Jacobians' entries with the operating point put in as exact rationals,
    each matrix's substituted when it is first read (a decision reads ``A`` alone, most runs none: a double's
    rational in ``sqrt(...)`` makes sympy ask its assumptions, 0.1 s of the rig's linearisation at rest).

    Parameters
    ----------
    jacobians
        For each matrix name, its entries ``{(row, col): expression}`` in the states and inputs.
    point
        The rationals of the operating point, by state and input symbol.
    """

    def __init__(self, jacobians: Mapping[str, Mapping[tuple[int, int], sympy.Expr]], point: Mapping[sympy.Symbol, sympy.Expr]):
        self._jacobians, self._point = jacobians, point
        self._substituted: dict[str, dict[tuple[int, int], sympy.Expr]] = {}

    def __getitem__(self, name: str) -> Mapping[tuple[int, int], sympy.Expr]:
        if name not in self._substituted:
            self._substituted[name] = {key: entry.xreplace(self._point) if entry.free_symbols & self._point.keys() else entry
                                       for key, entry in self._jacobians[name].items()}
        return self._substituted[name]

    def __iter__(self):
        return iter(self._jacobians)

    def __len__(self) -> int:
        return len(self._jacobians)


class NonSmoothError(ModelError):
    """A law has no derivative at the operating point asked for."""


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
class SparseNumericStateSpace:
    """A, B, C, D as ``scipy.sparse`` CSR arrays for one set of parameter values.

    The structural non-zeros of :attr:`StateSpace.entries` are all stored
    (an entry whose value is 0 at these parameters stays explicit).
    """

    A: "scipy.sparse.csr_array"
    B: "scipy.sparse.csr_array"
    C: "scipy.sparse.csr_array"
    D: "scipy.sparse.csr_array"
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
    source
        The model file, named in a refusal of an entry's value.
    exact_entries
        The same entries with the operating point put in as the exact
        rationals of its doubles (a function of a state, ``cos(th)``, left
        unevaluated, so it is evaluated at whatever precision a decision
        works at), each matrix's substituted when it is first read
        (:class:`EntriesAtPoint`); None when no entry depends on the point
        (then they are :attr:`entries`).  :attr:`entries` hold the point as 15-digit
        floats (``cos(0.7)`` evaluated), as printed; the decisions about
        ``s = 0`` and the DC gains read :attr:`decision_entries`.

    ``A``, ``B``, ``C``, ``D`` are the same as sparse sympy matrices, built on
    first use.
    """

    entries: Mapping[str, Mapping[tuple[int, int], sympy.Expr]]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    operating_point: Mapping[str, float] = field(default_factory=dict)
    linear: bool = True
    source: str = field(default="", compare=False)
    exact_entries: Mapping[str, Mapping[tuple[int, int], sympy.Expr]] | None = field(default=None, compare=False)

    @property
    def decision_entries(self) -> Mapping[str, Mapping[tuple[int, int], sympy.Expr]]:
        """The entries the exact and high-precision decisions take: :attr:`exact_entries` where the point enters."""
        return self.entries if self.exact_entries is None else self.exact_entries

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
        """Evaluate the matrices for the given parameter values, as dense arrays.

        Raises
        ------
        ModelError
            If an entry does not evaluate to a finite real number, or the
            model has more than :data:`MAX_DENSE_STATES` states (the dense
            arrays would not fit in memory; :meth:`numeric_sparse` has no
            such limit).
        """
        largest = max(len(self.states), len(self.inputs), len(self.outputs))
        if largest > MAX_DENSE_STATES:
            gigabytes = 8 * largest**2 / 2**30
            raise ModelError(
                f"{largest} states, inputs or outputs: the dense numeric A, B, C, D would take about {gigabytes:.1f} GB "
                f"(the limit is {MAX_DENSE_STATES}); the symbolic matrices, inspect --json --sparse and generate have no such limit"
            )
        arrays = {}
        for name, (rows, cols, values) in self._entry_values(parameters).items():
            array = np.zeros(self.shape(name))
            array[rows, cols] = values
            arrays[name] = array
        return NumericStateSpace(**arrays, states=self.states, inputs=self.inputs, outputs=self.outputs)

    def numeric_sparse(self, parameters: Mapping[str, float]) -> SparseNumericStateSpace:
        """Evaluate the matrices for the given parameter values, as ``scipy.sparse`` CSR arrays.

        Memory and time are proportional to the number of non-zero entries;
        nothing of size states x states is allocated.  Every structural
        non-zero of :attr:`entries` is stored, even one whose value is 0.

        Raises
        ------
        ModelError
            If an entry does not evaluate to a finite real number.
        """
        from scipy import sparse

        arrays = {
            name: sparse.csr_array((values, (rows, cols)), shape=self.shape(name))
            for name, (rows, cols, values) in self._entry_values(parameters).items()
        }
        return SparseNumericStateSpace(**arrays, states=self.states, inputs=self.inputs, outputs=self.outputs)

    @cached_property
    def _distinct_entries(self) -> tuple[tuple[sympy.Expr, ...], dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]]:
        """``(distinct expressions, {matrix: (rows, cols, index of each entry's expression)})``.

        A model built of repeated parts (the N-lump line) has few distinct
        entries among many non-zeros: each is evaluated once.
        """
        distinct: dict[sympy.Expr, int] = {}
        positions = {}
        for name in MATRIX_NAMES:
            entries = self.entries[name]
            rows = np.fromiter((r for r, _ in entries), dtype=np.int64, count=len(entries))
            cols = np.fromiter((c for _, c in entries), dtype=np.int64, count=len(entries))
            index = np.fromiter((distinct.setdefault(e, len(distinct)) for e in entries.values()), dtype=np.int64, count=len(entries))
            positions[name] = (rows, cols, index)
        return tuple(distinct), positions

    @cached_property
    def _evaluator(self):
        """``(parameter names, f)``: every distinct entry as one lambdified function of the parameters, built once."""
        expressions, _ = self._distinct_entries
        symbols = sorted(set().union(*(e.free_symbols for e in expressions)), key=lambda s: s.name)
        return tuple(s.name for s in symbols), lambdified(symbols, list(expressions), "math")

    def _entry_values(self, parameters: Mapping[str, float]) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """``{matrix: (rows, cols, values)}`` of the non-zero entries at the parameter values.

        The lambdified doubles first; the entries they leave non-finite or at 0 are evaluated by
        sympy (unbounded exponents), which names an entry that overflows, or underflows to a 0
        the model does not have (``1/(R*C)`` at ``R = C = 1e200``: the doubles make it 1/inf = 0).
        """
        expressions, positions = self._distinct_entries
        values = self._evaluate_fast(parameters)
        suspect = None if values is None else set(np.flatnonzero(values == 0).tolist())
        if values is None or suspect:
            symbols = {make_symbol(n): sympy.Float(v) for n, v in parameters.items()}
            found: dict[int, float] = {}
            for name in MATRIX_NAMES:
                for ((row, col), entry), k in zip(self.entries[name].items(), positions[name][2].tolist()):
                    if k not in found and (suspect is None or k in suspect):
                        found[k] = _entry_float(entry, symbols, self._entry_name(name, row, col))
            if values is None:
                values = np.array([found[k] for k in range(len(expressions))], dtype=float)
        return {name: (rows, cols, values[index]) for name, (rows, cols, index) in positions.items()}

    def _entry_name(self, name: str, row: int, col: int) -> str:
        """``model.toml: matrix entry A[x, v]``: the model file (when known) and the entry by its names."""
        rows = self.states if name in ("A", "B") else self.outputs
        cols = self.states if name in ("A", "C") else self.inputs
        return f"{self.source + ': ' if self.source else ''}matrix entry {name}[{rows[row]}, {cols[col]}]"

    def _evaluate_fast(self, parameters: Mapping[str, float]) -> np.ndarray | None:
        """The distinct entries by the lambdified function, or None when some entry is not a finite real number
        (then :meth:`_entry_values` takes the symbolic path, which names the entry)."""
        names, function = self._evaluator
        if any(n not in parameters for n in names):
            return None
        try:
            flat = function(*(float(parameters[n]) for n in names))
        except (ArithmeticError, ValueError, TypeError):
            return None
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in flat):
            return None
        return np.array(flat, dtype=float)


def _entry_float(entry: sympy.Expr, symbols: Mapping[sympy.Symbol, sympy.Expr], where: str) -> float:
    """The double of one entry at the parameter values ``symbols`` (:func:`_to_float`), or 0 where only
    the slope of a saturated ``tanh`` takes it below the double range.

    ``F_c*sech(v/v_s)**2/(m*v_s)`` sliding at ``v = 1000 v_s`` is 1e-860: it underflows, but not by the
    model's scales (``F_c/(m*v_s)`` is a double, as it is not for ``1/(R*C)`` at ``R = C = 1e200``, which
    is refused): the law is saturated there, and 0 is the double nearest to its slope.
    """
    value = entry.xreplace(symbols)
    if entry.has(sech_squared) and _saturated(entry, value, symbols):
        return 0.0
    return _to_float(value, where)


def _saturated(entry: sympy.Expr, value: sympy.Expr, symbols: Mapping[sympy.Symbol, sympy.Expr]) -> bool:
    """Whether ``value`` (``entry`` at ``symbols``) is 0 in doubles while ``entry`` with each
    :class:`~ehspcs_sym.sech_squared.sech_squared` taken as 1 is a finite non-zero double."""
    try:
        if complex(value) != 0 or value.is_zero:
            return False
        scales = complex(entry.replace(sech_squared, lambda z: sympy.Integer(1)).xreplace(symbols))
    except (TypeError, ValueError, OverflowError):
        return False
    return scales != 0 and math.isfinite(abs(scales))


def _to_float(value: sympy.Expr, where: str) -> float:
    """The double of one entry, or a refusal naming it: an entry beyond the double range overflows, one
    below it underflows to 0 (a 0 that is not the model's: ``1/(R*C)`` at ``R = C = 1e200``)."""
    from ehspcs_sym.model.checks import double_value

    number, fault = double_value(value)
    if fault is not None:
        raise ModelError(f"{where}{fault}")
    return number.real


def _exact(value: float) -> sympy.Expr:
    """A point's value as the printed matrices take it (a 15-digit float: ``cos`` of it is evaluated)."""
    return sympy.Integer(int(value)) if float(value).is_integer() else sympy.Float(value)


def _rational(value: float) -> sympy.Rational:
    """A point's value as the decisions take it: the exact rational of the double (``cos`` of it stays unevaluated)."""
    return sympy.Rational(float(value))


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
        linear = _linear_coefficients(expression, column)
        if linear is not None:
            for j, coefficient in sorted(linear.items()):
                if coefficient != 0:
                    entries[(i, j)] = coefficient
            continue
        for symbol in sorted(expression.free_symbols & column.keys(), key=column.__getitem__):
            derivative = partial_derivative(expression, symbol)
            if derivative != 0:
                entries[(i, column[symbol])] = derivative
    return entries


def _linear_coefficients(expression: sympy.Expr, column: Mapping[sympy.Symbol, int]) -> dict[int, sympy.Expr] | None:
    """``{column: coefficient}`` of an expression linear in the variables, or None.

    Linear here means a sum of terms, each either free of the variables or a
    product with exactly one factor that holds them, that factor being a
    variable or (recursively) such a sum: ``-R*p/I + (V2/C_a - V3/C_c)/R_g``.
    The partial derivative by ``v`` is then the sum over the terms of (the
    other factors) times (the factor's coefficient of ``v``): exactly the
    expressions :func:`partial_derivative` builds by the sum and product
    rules (the same canonical sympy sums and products), without visiting
    every term once per variable.  None when some term is not of that form
    (then the caller differentiates).
    """
    terms = expression.args if expression.is_Add else (expression,)
    coefficients: dict[int, list[sympy.Expr]] = {}
    for term in terms:
        found = _term_coefficients(term, column)
        if found is None:
            return None
        for j, coefficient in found.items():
            coefficients.setdefault(j, []).append(coefficient)
    return {j: sympy.Add(*parts) for j, parts in coefficients.items()}


def _term_coefficients(term: sympy.Expr, column: Mapping[sympy.Symbol, int]) -> dict[int, sympy.Expr] | None:
    """The coefficients of one term of :func:`_linear_coefficients` (``{}`` if it is free of the variables)."""
    if term in column:
        return {column[term]: sympy.Integer(1)}
    factors = term.args if term.is_Mul else (term,)
    dependent = [k for k, factor in enumerate(factors) if factor in column or factor.free_symbols & column.keys()]
    if not dependent:
        return {}
    if len(dependent) > 1:
        return None
    (k,) = dependent
    factor = factors[k]
    if factor in column:
        inner = {column[factor]: sympy.Integer(1)}
    elif factor.is_Add:
        inner = _linear_coefficients(factor, column)
        if inner is None:
            return None
    else:
        return None  # a variable inside a power or a function: differentiate
    rest = sympy.Mul(*factors[:k], *factors[k + 1:])
    return {j: rest if coefficient == 1 else rest * coefficient for j, coefficient in inner.items()}


def _steps_in(system: SymbolicSystem, variables, laws: bool) -> bool:
    """Whether an equation or output holds a non-smooth function of a state or input (``100 sign(x)``): its
    derivative is 0 away from the step, so the Jacobian alone would call the model linear and its exact hold
    would drop the step's force.  The equations are read only where a law or an integrator's rate is non-smooth
    (``laws``); the outputs, which may write their own, always."""
    variables = set(variables)
    for expression in (*(system.rhs if laws else ()), *system.outputs):
        for function in expression.atoms(*NON_SMOOTH):
            if function.free_symbols & variables:
                return True
    return False


@paused_collection()
def linearise(system: SymbolicSystem, at: Mapping[str, float] | None = None, movable: bool = False) -> StateSpace:
    """The state-space matrices of ``system`` (Jacobians at ``at`` if nonlinear).

    Parameters
    ----------
    system
        The derived system.
    at
        Operating-point values of states and inputs by name; missing ones are
        zero.
    movable
        True when ``at`` is the user's choice (``--at``): a refusal at a kink
        then also suggests linearising elsewhere.  A run that starts from
        ``x = 0`` (``simulate``) cannot move its point.

    Raises
    ------
    ModelError
        If ``at`` names something that is neither a state nor an input, or
        a law fails :func:`ehspcs_sym.laws.check_laws` there.
    NonSmoothError
        If a law is at a kink there (``abs``, ``sign``, ``min``, ``max``,
        piecewise) and the Jacobian has no value: the one-sided derivatives
        differ or are not finite (the turbulent orifice ``sign(dp)*sqrt(|dp|)``
        at ``dp = 0``); and, where ``movable`` (an analysis), if a law steps
        there (``F_c*sign(v)`` at rest) or its kink is within rounding of the
        point (:mod:`ehspcs_sym.law_kinks`).
    """
    at = dict(at or {})
    names = [s.name for s in system.states] + list(system.inputs)
    unknown = sorted(set(at) - set(names))
    if unknown:
        raise ModelError(f"--at {unknown[0]}: not a state or input{did_you_mean(unknown[0], names)} (valid: {', '.join(names)})")
    if any(at.values()):
        from ehspcs_sym.laws import check_laws  # the zero point was checked when the system was compiled

        check_laws(system, at=at, active=movable)  # (--at: a negative slope there is warned of: locally active)
    point = {make_symbol(n): _exact(at.get(n, 0.0)) for n in names}
    rational_point = {make_symbol(n): _rational(at.get(n, 0.0)) for n in names}
    x, u = system.state_symbols, system.input_symbols
    blocks = {"A": (system.rhs, x), "B": (system.rhs, u), "C": (system.outputs, x), "D": (system.outputs, u)}
    linear = independent = True
    matrices, jacobians = {}, {}
    kinked = _non_smooth_elements(system)
    for name, (expressions, variables) in blocks.items():
        entries = sparse_jacobian(expressions, variables)
        if kinked:
            _check_derivatives_exist(system, name, expressions, variables, entries, rational_point, kinked, movable)
        jacobians[name] = dict(entries)
        for key, entry in entries.items():
            if entry.free_symbols & point.keys():
                linear = independent = False
                entries[key] = entry.xreplace(point)
        matrices[name] = entries  # every structural non-zero, even one whose value is 0 at the point
    if kinked and movable:
        _check_laws_beside_kinks(system, point)
    stepped = bool(kinked) or any(i.expression.has(*NON_SMOOTH) for i in system.graph.integrators)  # sign(f) rates too
    linear = linear and not _steps_in(system, point.keys(), stepped)
    return StateSpace(
        entries=matrices,
        states=tuple(s.name for s in system.states),
        inputs=system.inputs,
        outputs=system.output_names,
        operating_point={k: float(v) for k, v in at.items()},
        linear=linear,
        source=system.graph.source,
        exact_entries=None if independent else EntriesAtPoint(jacobians, rational_point),  # (None: no entry depends on the point)
    )


# -- kinks at the operating point ---------------------------------------------------
ONE_SIDED_STEP = sympy.Rational(1, 10**40)
"""The offset at which one-sided derivatives are compared (exact, evaluated to 60 digits)."""


def _non_smooth_elements(system: SymbolicSystem) -> tuple[str, ...]:
    """Elements whose law or value uses a non-smooth function."""
    names = []
    for element in system.graph.elements:
        expressions = [element.value, element.law.expression if element.law else None]
        if any(e is not None and e.has(*NON_SMOOTH) for e in expressions):
            names.append(element.name)
    return tuple(names)


def _kink_arguments(expression: sympy.Expr) -> list[sympy.Expr]:
    """The quantities whose sign switches a non-smooth function in ``expression``."""
    arguments = []
    for node in sympy.preorder_traversal(expression):
        if isinstance(node, (sympy.sign, sympy.Abs, sympy.Heaviside)):
            arguments.append(node.args[0])
        elif isinstance(node, (sympy.Min, sympy.Max)):
            arguments += [a - b for k, a in enumerate(node.args) for b in node.args[k + 1:]]
        elif isinstance(node, sympy.Piecewise):
            for _, condition in node.args:
                arguments += [r.lhs - r.rhs for r in sympy.preorder_traversal(condition) if isinstance(r, sympy.core.relational.Relational)]
    return arguments


def _check_derivatives_exist(system, matrix, expressions, variables, entries, point, kinked, movable) -> None:
    """Refuse a Jacobian entry taken at a kink whose one-sided derivatives differ or are infinite (``movable``: the
    caller's point is the user's ``--at``, so the refusal suggests moving it)."""
    values = {make_symbol(n): sympy.Float(v, 30) for n, v in system.graph.parameter_values.items()}
    at_point = {**values, **point}
    names = system.states if matrix in ("A", "C") else system.inputs
    rows = [s.name for s in system.states] if matrix in ("A", "B") else list(system.output_names)
    for row, expression in enumerate(expressions):
        if not expression.has(*NON_SMOOTH):
            continue
        for argument in _kink_arguments(expression):
            if _evaluate(argument, at_point) != 0:
                continue
            for col, variable in enumerate(variables):
                if not argument.has_free(variable):
                    continue
                entry = entries.get((row, col), sympy.Integer(0))
                sides = [_evaluate(entry, {**at_point, variable: point[variable] + side * ONE_SIDED_STEP}) for side in (1, -1)]
                exact = _evaluate(entry, at_point)
                if _agree(*sides) and _finite(exact):
                    continue
                column = names[col] if isinstance(names[col], str) else names[col].name
                kinked = _at_their_kink(system, kinked, at_point)
                if all(map(_finite, sides)) and _finite(exact):
                    detail = f"is {sides[1].real:.6g} on one side and {sides[0].real:.6g} on the other"
                else:
                    detail = "is not finite"
                raise NonSmoothError(
                    f"{system.graph.source}: {matrix}[{rows[row]}, {column}] at the operating point: the law of "
                    f"{', '.join(map(repr, kinked))} has no derivative there (the derivative {detail}); give it a law "
                    f"that is smooth there (a regularised one, as the root G*e/(e**2 + p_cr**2)**(1/4) of the library's "
                    f"orifice component)", advice=[("--at", ", or linearise elsewhere (--at NAME=VALUE)")] if movable else ()
                )


def _check_laws_beside_kinks(system: SymbolicSystem, point: Mapping[sympy.Symbol, sympy.Expr]) -> None:
    """Refuse an analysis (``inspect``, ``analyse``, ``sensitivity``: a linearisation the user may move) at a step
    or kink of a law that the Jacobian's own test passes (:mod:`ehspcs_sym.law_kinks`: ``F_c*sign(f)`` at rest, a
    kink reached by a decimal ``--at``).  A run from rest keeps its Jacobian: its step is located by the run."""
    from ehspcs_sym.law_kinks import law_kink

    values = {make_symbol(n): sympy.Float(v, 60) for n, v in system.graph.parameter_values.items()}
    line = law_kink(system, {**values, **point})
    if line is not None:
        raise NonSmoothError(f"{line}; give it a law that is smooth there, or linearise beside it",
                             advice=[("--at", " (--at NAME=VALUE)")])


def _at_their_kink(system, kinked: tuple[str, ...], at_point: Mapping[sympy.Symbol, sympy.Expr]) -> tuple[str, ...]:
    """Those of the ``kinked`` elements one of whose own kink arguments is 0 at the point (the law in its bond's
    effort and flow as the equations give them): a model's relief valve and end stop, smooth at rest, were named
    beside the orifice whose root law has no derivative there.  All of them where none can be told."""
    found = []
    for name in kinked:
        element = system.graph.element[name]
        expression = element.law.expression if element.law is not None else None
        bonds = system.graph.bonds_of[name]
        if expression is None or len(bonds) != 1:
            return kinked
        ports = {effort_symbol(name): system.efforts[bonds[0].index], flow_symbol(name): system.flows[bonds[0].index]}
        values = [_evaluate(argument.xreplace(ports), at_point) for argument in _kink_arguments(expression)]
        if any(v == 0 for v in values):
            found.append(name)
        elif not all(_finite(v) for v in values):
            return kinked
    return tuple(found) or kinked


def _evaluate(expression: sympy.Expr, values: Mapping[sympy.Symbol, sympy.Expr]):
    try:
        return complex(expression.xreplace(values).evalf(60))
    except (TypeError, ValueError, OverflowError, ZeroDivisionError):
        return complex(math.nan, 0.0)


def _finite(number: complex) -> bool:
    return number.imag == 0 and math.isfinite(number.real)


def _agree(right: complex, left: complex) -> bool:
    if not (_finite(right) and _finite(left)):
        return False
    return abs(right - left) <= 1e-9 * max(abs(right), abs(left)) or abs(right - left) < 1e-300
