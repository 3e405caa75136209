"""The table form of the generated functions of a large model.

A model of more than :data:`TABLE_LIMIT` states gets its linear rows as
tables instead of straight-line code.  A row of a generated function (a
right-hand side ``f_i``, an effort or a flow of a bond, a Jacobian entry)
that is an affine form of the states and inputs,

    f_i = sum_j a_ij x_j + sum_k b_ik u_k + c_i          (eq. (16): A x + B u)

with coefficients of the parameters alone, is stored as the indices of its
coefficients and columns; a row that is a sum of products of two such forms
(a bond power ``e f``, a dissipation ``e f``, a stored energy
``q^2/(2C)``) as its products.  The coefficients are derived coefficients
(:mod:`.coefficients`): each distinct coefficient expression (a uniform
N-lump line has a handful) is computed once by ``<prefix>_params_update``,
and the functions are loops over static index arrays
(``ehspcs_rt_table.c``).  The C is then a few hundred kilobytes of integers,
which render and compile in about a second, where straight-line code of one
expression per entry took minutes for 4,000 states.

Rows that are not of these forms (nonlinear laws) stay straight-line,
hoisted and chunked as for small models; one function can hold both.  Below
the limit everything is straight-line, which keeps the small models' RHS at
the speed of hand-written code.

The table form evaluates each row as its sum in column order; the
straight-line form evaluates the expression as sympy printed it.  Both are
exact in real arithmetic; in floating point they differ by rounding (a few
units in the last place of the row's largest term), never more.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import sympy

from ehspcs_sym.codegen.coefficients import CoefficientTable

TABLE_LIMIT = 100
"""Most states for which every generated function is straight-line code; above it the affine and
bilinear rows are tables (the same size as :data:`~ehspcs_sym.codegen.c_functions.DENSE_LIMIT`)."""

CONSTANT = -1
"""The column key of the constant term of an affine form."""

ZERO, ONE = sympy.S.Zero, sympy.S.One  # sympy's singletons: a sum that cancels is ZERO itself

class CodeForm(str, enum.Enum):
    """How the generated functions are written: straight-line code, or tables for their linear rows."""

    STRAIGHT = "straight"
    TABLES = "tables"

    @classmethod
    def for_states(cls, states: int) -> "CodeForm":
        """The form by model size: tables above :data:`TABLE_LIMIT` states."""
        return cls.TABLES if states > TABLE_LIMIT else cls.STRAIGHT


Affine = dict[int, sympy.Expr]  # column (x: 0..nx-1, u: nx..nx+nu-1, CONSTANT) -> coefficient


class Decomposer:
    """Splits expressions into affine forms (and products of two) of the variables.

    One pass over each expression tree, memoised by subtree (the rows of a
    model built of repeated parts share most of theirs).

    Parameters
    ----------
    variables
        The states, then the inputs: column ``j`` of the combined vector.
    parameters
        The symbols a coefficient may hold.
    """

    def __init__(self, variables: Iterable[sympy.Symbol], parameters: frozenset[sympy.Symbol]):
        self.column = {v: j for j, v in enumerate(variables)}
        self.parameters = parameters
        self._memo: dict[sympy.Basic, Affine | None] = {}
        self._scaled: dict[tuple[sympy.Expr, sympy.Expr], sympy.Expr] = {}

    def affine(self, expression: sympy.Expr) -> Affine | None:
        """``{column: coefficient}`` of an expression affine in the variables, or None.

        Affine: a variable, an expression of parameters and numbers alone
        (the key :data:`CONSTANT`), a sum of affine terms, or a product of
        such constants with one affine factor.  Zero coefficients are left out.
        """
        found = self._memo.get(expression, self)
        if found is self:
            found = self._memo[expression] = self._affine(expression)
        return found

    def _constant(self, node: sympy.Basic, parts: list[Affine | None]) -> Affine | None:
        return {CONSTANT: node} if all(p is not None and p.keys() <= {CONSTANT} for p in parts) else None

    def _affine(self, node: sympy.Basic) -> Affine | None:
        if node in self.column:
            return {self.column[node]: ONE}
        if node.is_Symbol:
            return {CONSTANT: node} if node in self.parameters else None
        if node.is_Number:
            return {} if node.is_zero else {CONSTANT: node}
        parts = [self.affine(a) for a in node.args]
        if not isinstance(node, sympy.Expr) or not parts or any(p is None for p in parts):
            return None
        if node.is_Add:
            if all(p.keys() <= {CONSTANT} for p in parts):
                return {CONSTANT: node}
            collected: dict[int, list[sympy.Expr]] = {}
            for part in parts:
                for j, c in part.items():
                    collected.setdefault(j, []).append(c)
            summed = {j: cs[0] if len(cs) == 1 else sympy.Add(*cs) for j, cs in collected.items()}
            return {j: c for j, c in summed.items() if c is not ZERO}
        if node.is_Mul:
            varying = [k for k, p in enumerate(parts) if not p.keys() <= {CONSTANT}]
            if not varying:
                return {CONSTANT: node}
            if len(varying) > 1:
                return None
            (k,) = varying
            scale = sympy.Mul(*node.args[:k], *node.args[k + 1:])
            return {j: self._scale(scale, c) for j, c in parts[k].items()}
        return self._constant(node, parts)  # a power or a function: affine only of constants

    def _scale(self, scale: sympy.Expr, coefficient: sympy.Expr) -> sympy.Expr:
        if coefficient is ONE:
            return scale
        key = (scale, coefficient)
        if key not in self._scaled:
            self._scaled[key] = scale * coefficient
        return self._scaled[key]

    def product(self, term: sympy.Expr) -> tuple[sympy.Expr, Affine, Affine] | None:
        """``(coefficient, a, b)`` with ``term = coefficient * a * b`` for two affine forms, or None."""
        rest: list[sympy.Expr] = []
        forms: list[Affine] = []
        for factor in sympy.Mul.make_args(term):
            inner = self.affine(factor)
            if inner is not None and inner.keys() <= {CONSTANT}:
                rest.append(factor)
                continue
            if inner is None and factor.is_Pow and factor.exp == 2:
                inner = self.affine(factor.base)
                forms.append(inner)
            forms.append(inner)
            if inner is None or len(forms) > 2:
                return None
        if len(forms) != 2:
            return None
        return sympy.Mul(*rest), forms[0], forms[1]

    def row(self, expression: sympy.Expr) -> tuple[Affine, list[tuple[sympy.Expr, Affine, Affine]]] | None:
        """An expression as an affine form plus products of two forms, or None (it stays straight-line)."""
        whole = self.affine(expression)
        if whole is not None:
            return whole, []
        linear: dict[int, list[sympy.Expr]] = {}
        products = []
        for term in sympy.Add.make_args(expression):
            inner = self.affine(term)
            if inner is not None:
                for j, c in inner.items():
                    linear.setdefault(j, []).append(c)
                continue
            found = self.product(term)
            if found is None:
                return None
            products.append(found)
        summed = {j: sympy.Add(*cs) for j, cs in linear.items()}
        return {j: c for j, c in summed.items() if c is not ZERO}, products


@dataclass(frozen=True)
class RowTable:
    """The tabled rows of one generated function (``ehspcs_rt_rows``)."""

    target: tuple[int, ...]
    linear: tuple[int, ...]          # form of each row's affine part, -1 for none
    product_start: tuple[int, ...]   # [rows + 1]
    products: tuple[int, ...]        # (coefficient index, form a, form b) triples


@dataclass(frozen=True)
class FormTable:
    """The affine forms of every tabled row, as the static arrays of ``ehspcs_rt_forms``."""

    start: tuple[int, ...]
    x_end: tuple[int, ...]
    u_end: tuple[int, ...]
    terms: tuple[int, ...]


@dataclass
class TableBuilder:
    """The affine forms of every tabled row, shared by all functions (``ehspcs_rt_forms``)."""

    coefficients: CoefficientTable
    inputs_from: int  # the first input column (the number of states)
    start: list[int] = field(default_factory=lambda: [0])
    x_end: list[int] = field(default_factory=list)
    u_end: list[int] = field(default_factory=list)
    terms: list[int] = field(default_factory=list)
    _forms: dict[tuple[tuple[int, int], ...], int] = field(default_factory=dict)
    _by_identity: dict[int, tuple[Mapping[int, sympy.Expr], int]] = field(default_factory=dict)

    def form(self, affine: Mapping[int, sympy.Expr]) -> int:
        """The index of the form of ``affine`` (stored once however many rows use it)."""
        seen = self._by_identity.get(id(affine))
        if seen is not None and seen[0] is affine:  # the decomposer hands out one dict per distinct subexpression
            return seen[1]
        index = self._form(affine)
        self._by_identity[id(affine)] = (affine, index)  # the dict kept alive, so its id stays its own
        return index

    def _form(self, affine: Mapping[int, sympy.Expr]) -> int:
        ordered = sorted(affine.items(), key=lambda jc: (jc[0] == CONSTANT, jc[0]))
        key = tuple((self.coefficients.index(c), j) for j, c in ordered)
        if key not in self._forms:
            self._forms[key] = len(self.x_end)
            for k, j in key:
                self.terms += [k, 0 if j == CONSTANT else j - (self.inputs_from if j >= self.inputs_from else 0)]
            count = len(self.terms) // 2
            self.x_end.append(self.start[-1] + sum(1 for _, j in key if 0 <= j < self.inputs_from))
            self.u_end.append(count - sum(1 for _, j in key if j == CONSTANT))
            self.start.append(count)
        return self._forms[key]

    def frozen(self) -> FormTable:
        """The forms found so far, as a :class:`FormTable`."""
        return FormTable(tuple(self.start), tuple(self.x_end), tuple(self.u_end), tuple(self.terms))

    def rows(self, decomposed: Iterable[tuple[int, Affine, list[tuple[sympy.Expr, Affine, Affine]]]]) -> RowTable:
        """The row table of ``(target, affine part, products)`` rows."""
        target, linear, start, products = [], [], [0], []
        for index, affine, terms in decomposed:
            target.append(index)
            linear.append(self.form(affine) if affine else -1)
            for coefficient, a, b in terms:
                products += [self.coefficients.index(coefficient), self.form(a), self.form(b)]
            start.append(len(products) // 3)
        return RowTable(tuple(target), tuple(linear), tuple(start), tuple(products))


def c_integers(values: Iterable[int], per_line: int = 24) -> str:
    """Integers for a C initialiser, compactly: lines of ``1,2,3`` (``0`` for an empty array)."""
    items = [str(v) for v in values]
    if not items:
        return "0"
    return ",\n    ".join(",".join(items[i : i + per_line]) for i in range(0, len(items), per_line))
