"""The linear fast path: CausalGraph -> exact A, B, C, D without building sympy expressions.

A bond graph whose every C, I and R has a constant ``value`` (``q/C``,
``p/I``, ``e = R*f``), whose TF and GY moduli are fixed, whose sources are
inputs, and whose causality leaves no algebraic loop and no storage in
derivative causality, has state equations (eq. (15)) that are *linear* in
the states and inputs.  When every such constant is a monomial (a rational
number times a product of integer powers of parameters: ``C_a``, ``1/A``,
``2*R/L**2``), every bond variable is a linear form in the states and
inputs whose coefficients are Laurent polynomials in the parameters: a
junction adds forms, an element multiplies one by a monomial.  This module
carries those forms as coefficient maps with exact rational coefficients
(``fractions.Fraction``), in the order causality gives, and reads the
matrices of eq. (16) off them: ``A[i, j]`` is the coefficient of state
``j`` in the equation of state ``i``.

Nothing here guesses: a model outside that class (a law given as
``effort =``/``flow =``, a non-monomial value, a modulated two-port, a
constant source, a loop, a merge, an output that is not linear in the
states and inputs with monomial coefficients, a row too large for the
general path's budget) gets ``None`` from :func:`linear_state_space`, and
the caller takes the general sympy path of :mod:`ehspcs_sym.equations` and
:mod:`ehspcs_sym.statespace`, which decides it (and words any refusal).
The matrices are the same as that path's, as exact expressions: the tests
compare them entry by entry.  :meth:`ExactStateSpace.to_state_space` turns
them into sympy (a separate, measured step).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction

import sympy
from sympy.core.add import _addsort
from sympy.core.mul import _mulsort

from ehspcs_sym.budget import MAX_DERIVED_NODES
from ehspcs_sym.causality import CausalGraph
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.graph import BondGraph, Element, ElementKind, make_symbol

Monomial = tuple[tuple[str, int], ...]
"""A product of parameter powers: ``(name, exponent)`` pairs sorted by name, exponents non-zero."""

Rational = int | Fraction
"""An exact rational: an ``int`` when it is an integer (most coefficients are +-1), else a ``Fraction``."""

Polynomial = dict[Monomial, Rational]
"""A Laurent polynomial in the parameters: ``{monomial: rational coefficient}``, no zero coefficient."""

_LINEAR_KINDS = frozenset({ElementKind.C, ElementKind.I, ElementKind.R})
_FIXED_TWO_PORTS = frozenset({ElementKind.TF, ElementKind.GY})
_LARGEST_EXPONENT = 2**20  # a larger exponent in a value is left to the general path


# -- monomials -------------------------------------------------------------------------
def monomial_of(expression: sympy.Expr, parameters: frozenset[str]) -> tuple[Rational, Monomial] | None:
    """``(c, m)`` with ``expression == c*m`` when it is a rational times parameter powers, else None.

    Only the forms the model reader builds are recognised (a parameter, an
    integer power of one, a rational, a product of those); anything else
    (a sum, a float, a function) is None: not a monomial, the general path.
    """
    return _monomial_of_factors(expression.args if expression.is_Mul else (expression,), parameters)


def _monomial_of_factors(factors, parameters: frozenset[str]) -> tuple[Rational, Monomial] | None:
    """:func:`monomial_of` for the product of ``factors``."""
    coefficient: Rational = 1
    powers: dict[str, int] = {}
    for factor in factors:
        if factor.is_Rational:
            coefficient = _exact(coefficient * Fraction(int(factor.p), int(factor.q)))
            continue
        base, exponent = (factor.args if factor.is_Pow else (factor, sympy.Integer(1)))
        if not (base.is_Symbol and base.name in parameters and exponent.is_Integer):
            return None
        if abs(int(exponent)) > _LARGEST_EXPONENT:
            return None
        powers[base.name] = powers.get(base.name, 0) + int(exponent)
    if coefficient == 0:
        return None
    return coefficient, tuple(sorted((n, k) for n, k in powers.items() if k))


def _exact(value: Rational) -> Rational:
    """``value`` as an ``int`` when it is one (cheaper arithmetic), else as a ``Fraction``."""
    if isinstance(value, Fraction) and value.denominator == 1:
        return value.numerator
    return value


def _reciprocal(value: Rational) -> Rational:
    return value if value in (1, -1) else _exact(Fraction(1) / value)


def _times(left: Monomial, right: Monomial) -> Monomial:
    if not left:
        return right
    if not right:
        return left
    powers = dict(left)
    for name, k in right:
        powers[name] = powers.get(name, 0) + k
    return tuple(sorted((n, k) for n, k in powers.items() if k))


def _inverse(monomial: Monomial) -> Monomial:
    return tuple((n, -k) for n, k in monomial)


def monomial_is_safe(coefficient: Rational, monomial: Monomial, values: Mapping[str, float], positive: bool) -> bool:
    """True when ``c*m`` at ``values`` is certainly a finite, non-zero double (and positive, if asked).

    Decided from the signs of the values and the sum of ``k*log2|value|``,
    with a wide margin from the limits of a double (2**-1000 to 2**1000), so
    that evaluating it in any order of rounding gives such a number.  False
    means "not certain", never "wrong": the caller then evaluates it the
    general way.
    """
    negative = coefficient < 0
    scale = math.log2(abs(coefficient.numerator)) - math.log2(coefficient.denominator)
    for name, k in monomial:
        value = values.get(name)
        if value is None or value == 0 or not math.isfinite(value):
            return False
        negative ^= value < 0 and k % 2 == 1
        scale += k * math.log2(abs(value))
    if not -1000.0 < scale < 1000.0:
        return False
    return not (positive and negative)


# -- linear forms --------------------------------------------------------------------------
@dataclass(frozen=True)
class LinearForm:
    """``sum_j coefficients[j] * v_j`` over the columns ``v`` (states, then inputs).

    ``leaves`` counts the variable occurrences of the same quantity written
    out as the general path writes it (before like terms are combined): a
    bound on the size of its sympy expression.
    """

    coefficients: Mapping[int, Polynomial]
    leaves: int

    @staticmethod
    def variable(column: int, coefficient: Rational, monomial: Monomial) -> "LinearForm":
        return LinearForm({column: {monomial: coefficient}}, 1)

    def scaled(self, coefficient: Rational, monomial: Monomial) -> "LinearForm":
        """This form times ``coefficient * monomial`` (itself when that is 1: forms are never changed in place)."""
        if coefficient == 1 and not monomial:
            return self
        return LinearForm(
            {j: {_times(m, monomial): _exact(c * coefficient) for m, c in p.items()} for j, p in self.coefficients.items()},
            self.leaves,
        )


def _sum(terms: list[tuple[int, LinearForm]]) -> LinearForm:
    """``sum(sign * form)``, like terms combined exactly (a zero coefficient is dropped)."""
    total: dict[int, Polynomial] = {}
    for sign, form in terms:
        for j, polynomial in form.coefficients.items():
            target = total.setdefault(j, {})
            for m, c in polynomial.items():
                value = _exact(target.get(m, 0) + sign * c)
                if value:
                    target[m] = value
                else:
                    target.pop(m, None)
    return LinearForm({j: p for j, p in total.items() if p}, sum(f.leaves for _, f in terms))


# -- the class and its derivation ------------------------------------------------------------
@dataclass(frozen=True)
class _Constants:
    """Every element's constant as ``(c, m)``, or None when the graph is outside the class."""

    values: Mapping[str, tuple[Rational, Monomial]]
    largest: int  # the most factors in one constant

    @staticmethod
    def of(graph: BondGraph) -> "_Constants | None":
        parameters = frozenset(p.name for p in graph.parameters)
        values, largest = {}, 1
        distinct: dict[sympy.Expr, tuple[Rational, Monomial]] = {}  # each distinct constant read once (a line: 4)
        for element in graph.elements:
            if element.kind.is_junction:
                continue
            if element.kind.is_source:
                if element.input is None:
                    return None  # a constant source: an affine term, the general path
                continue
            if element.kind in _LINEAR_KINDS:
                if element.law is None or element.law.linear_value is None or element.law.energy is not None:
                    return None
                expression = element.law.linear_value
            elif element.kind in _FIXED_TWO_PORTS:
                expression = element.value
            else:
                return None  # a modulated two-port
            found = distinct.get(expression)
            if found is None:
                found = monomial_of(expression, parameters)
                if found is None:
                    return None
                distinct[expression] = found
            values[element.name] = found
            largest = max(largest, len(found[1]))
        return _Constants(values, largest)


def element_constants(graph: BondGraph) -> Mapping[str, tuple[Rational, Monomial]] | None:
    """Every C, I, R constant and TF, GY modulus as ``(c, m)`` when ``graph`` is of the fast path's class, else None.

    Causality is not considered here (a loop or a merge also puts a model
    outside the class).
    """
    constants = _Constants.of(graph)
    return None if constants is None else constants.values


@dataclass(frozen=True)
class ExactStateSpace:
    """A, B, C, D of a linear model as exact coefficient maps.

    Attributes
    ----------
    entries
        For each of ``"A"``, ``"B"``, ``"C"``, ``"D"``: ``{(row, col): polynomial}``,
        the non-zero entries.
    states, inputs, outputs
        Names, in the order of the general path's :class:`~ehspcs_sym.statespace.StateSpace`.
    """

    entries: Mapping[str, Mapping[tuple[int, int], Polynomial]]
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    @paused_collection()
    def to_sympy(self) -> dict[str, dict[tuple[int, int], sympy.Expr]]:
        """The entries as sympy expressions in the real parameter symbols, canonical as sympy builds them.

        Each entry is a sum of distinct monomials, so sympy's own
        construction (``Add(*(Mul(c, *powers)))``) has nothing to combine:
        it only sorts the factors and the terms.  That sorting is done here
        with sympy's own orderings and the canonical objects are made
        directly, which is several times cheaper in a fresh process; the
        tests check the result against sympy's construction, argument by
        argument.
        """
        names = {n for entries in self.entries.values() for p in entries.values() for m in p for n, _ in m}
        build = _SympyBuilder({n: make_symbol(n) for n in names})
        return {name: {key: build.polynomial(p) for key, p in entries.items()} for name, entries in self.entries.items()}

    def to_state_space(self, source: str = ""):
        """The same matrices as a :class:`~ehspcs_sym.statespace.StateSpace` (sympy entries; ``source``: the model file)."""
        from ehspcs_sym.statespace import StateSpace

        return StateSpace(entries=self.to_sympy(), states=self.states, inputs=self.inputs, outputs=self.outputs,
                          operating_point={}, linear=True, source=source)


@paused_collection()
class _SympyBuilder:
    """Canonical sympy sums of monomials, made without re-deriving what is already canonical."""

    def __init__(self, symbols: Mapping[str, sympy.Symbol]):
        self.symbols = symbols
        self.powers: dict[tuple[str, int], sympy.Expr] = {}

    def power(self, name: str, exponent: int) -> sympy.Expr:
        key = (name, exponent)
        found = self.powers.get(key)
        if found is None:
            symbol = self.symbols[name]
            found = self.powers[key] = symbol if exponent == 1 else sympy.Pow(symbol, sympy.Integer(exponent))
        return found

    def term(self, monomial: Monomial, coefficient: Rational) -> sympy.Expr:
        """``c * m`` as ``Mul(c, *powers)`` builds it: the number first (omitted if 1), the powers in sympy's order."""
        number = Fraction(coefficient)
        rational = sympy.Rational(number.numerator, number.denominator)
        factors = [self.power(n, k) for n, k in monomial]
        if not factors:
            return rational
        if len(factors) == 1 and number == 1:
            return factors[0]
        _mulsort(factors)
        if number != 1:
            factors.insert(0, rational)
        return sympy.Mul._from_args(factors)

    def polynomial(self, polynomial: Polynomial) -> sympy.Expr:
        """``Add(*terms)`` as sympy builds it from distinct monomials: the number first, the rest in sympy's order."""
        terms = [self.term(m, c) for m, c in polynomial.items()]
        if len(terms) == 1:
            return terms[0]
        numbers = [t for t in terms if t.is_Number]
        others = [t for t in terms if not t.is_Number]
        _addsort(others)
        return sympy.Add._from_args(numbers + others)


@paused_collection()
def linear_state_space(causal: CausalGraph) -> ExactStateSpace | None:
    """Exact A, B, C, D of a causal graph in the fast path's class, or None (then take the general path).

    The rows are the general path's: storages in integral causality in
    model order, then integrators, sorted by ``state_order`` when the model
    gives one; outputs in model order.
    """
    graph = causal.graph
    constants = _Constants.of(graph)
    if constants is None or causal.derivative_storages:
        return None
    storages = [s for s in graph.storages]
    states = [s.state for s in storages] + [i.name for i in graph.integrators]
    inputs = [i.name for i in graph.inputs]
    column = {name: j for j, name in enumerate(states + inputs)}
    forms = _bond_forms(causal, constants.values, column)
    if forms is None:
        return None
    efforts, flows = forms
    rows = [efforts[b.index] if s.kind is ElementKind.I else flows[b.index] for s in storages for b in graph.bonds_of[s.name]]
    ports = _Ports(graph, efforts, flows)
    parameters = frozenset(p.name for p in graph.parameters)
    for integrator in graph.integrators:
        rows.append(_expression_form(integrator.expression, ports, column, parameters))
    outputs = [_expression_form(o.expression, ports, column, parameters) for o in graph.outputs]
    if any(form is None for form in rows + outputs):
        return None
    if graph.state_order:
        position = {name: k for k, name in enumerate(graph.state_order)}
        order = sorted(range(len(states)), key=lambda k: position[states[k]])
        states, rows = [states[k] for k in order], [rows[k] for k in order]
        rows = [_renumber(f, order, len(states)) for f in rows]
        outputs = [_renumber(f, order, len(states)) for f in outputs]
    # the general path's expressions stay within its budget: a generous bound on their size from the leaves
    bound = 30 * (1 + constants.largest)
    if any(f.leaves * bound > MAX_DERIVED_NODES for f in rows + outputs):
        return None
    n = len(states)
    entries: dict[str, dict[tuple[int, int], Polynomial]] = {m: {} for m in "ABCD"}
    for (state_block, input_block), forms_of in ((("A", "B"), rows), (("C", "D"), outputs)):
        for i, form in enumerate(forms_of):
            for j in sorted(form.coefficients):
                block = state_block if j < n else input_block
                entries[block][(i, j if j < n else j - n)] = form.coefficients[j]
    return ExactStateSpace(entries, tuple(states), tuple(inputs), tuple(o.name for o in graph.outputs))


def _renumber(form: LinearForm, order: list[int], n: int) -> LinearForm:
    """Columns after the states are put in ``order`` (``order[new] = old``)."""
    new_of = {old: new for new, old in enumerate(order)}
    return LinearForm({new_of.get(j, j) if j < n else j: p for j, p in form.coefficients.items()}, form.leaves)


def _bond_forms(causal: CausalGraph, constants, column) -> tuple[list[LinearForm], list[LinearForm]] | None:
    """Every bond's effort and flow as a linear form, in dependency order; None on a loop.

    Each variable is defined by exactly one element (as in
    :func:`ehspcs_sym.equations._element_equations`); the definitions are
    evaluated depth first with an explicit stack, so a long chain does not
    exhaust Python's recursion, and a cycle (an algebraic loop) is found.
    """
    graph = causal.graph
    definitions: dict[tuple[str, int], tuple] = {}
    for element in graph.elements:
        for variable, definition in _definitions(causal, element, constants, column):
            definitions[variable] = definition
    values: dict[tuple[str, int], LinearForm] = {}
    active: set[tuple[str, int]] = set()
    for root in definitions:
        if root in values:
            continue
        stack = [root]
        while stack:
            variable = stack[-1]
            if variable in values:
                stack.pop()
                continue
            definition = definitions[variable]
            pending = [d for d in _dependencies(definition) if d not in values]
            if pending:
                if variable in active:
                    return None  # revisited while its dependencies are open: a loop
                active.add(variable)
                for d in pending:
                    if d in active:
                        return None
                stack.extend(pending)
                continue
            values[variable] = _evaluate(definition, values)
            active.discard(variable)
            stack.pop()
    bonds = range(len(graph.bonds))
    return [values[("e", k)] for k in bonds], [values[("f", k)] for k in bonds]


def _dependencies(definition) -> list[tuple[str, int]]:
    kind = definition[0]
    if kind == "sum":
        return [v for _, v in definition[1]]
    if kind == "scale":
        return [definition[1]]
    return []


def _evaluate(definition, values) -> LinearForm:
    kind = definition[0]
    if kind == "sum":
        return _sum([(sign, values[v]) for sign, v in definition[1]])
    if kind == "scale":
        _, variable, coefficient, monomial = definition
        return values[variable].scaled(coefficient, monomial)
    return definition[1]  # "form": a state or an input


def _definitions(causal: CausalGraph, element: Element, constants, column):
    """``((variable, definition), ...)`` of one element, ``variable = ("e"|"f", bond index)``.

    Definitions: ``("form", LinearForm)``, ``("scale", variable, c, m)`` or
    ``("sum", ((sign, variable), ...))``; the same equations, with the same
    signs, as :mod:`ehspcs_sym.equations` writes.
    """
    graph, name, kind = causal.graph, element.name, element.kind
    bonds = graph.bonds_of[name]
    one = 1
    if kind.is_junction:
        zero = kind is ElementKind.ZERO
        if zero:
            strong = next(b for b in bonds if causal.effort_setter(b) != name)
            common, summed = "e", "f"
        else:
            strong = next(b for b in bonds if causal.effort_setter(b) == name)
            common, summed = "f", "e"
        others = [b for b in bonds if b is not strong]
        sign = -strong.sign_at(name)
        yield from (((common, b.index), ("scale", (common, strong.index), one, ())) for b in others)
        yield (summed, strong.index), ("sum", tuple((sign * b.sign_at(name), (summed, b.index)) for b in others))
        return
    if kind.is_two_port:
        port1, port2 = graph.ports(name)
        c, m = constants[name]
        inverse = (_reciprocal(c), _inverse(m))
        e1, f1, e2, f2 = ("e", port1.index), ("f", port1.index), ("e", port2.index), ("f", port2.index)
        sets_e1 = causal.effort_setter(port1) == name
        if kind is ElementKind.TF:
            pairs = [(e1, e2, (c, m)), (f2, f1, (c, m))] if sets_e1 else [(e2, e1, inverse), (f1, f2, inverse)]
        else:
            pairs = [(e1, f2, (c, m)), (e2, f1, (c, m))] if sets_e1 else [(f2, e1, inverse), (f1, e2, inverse)]
        yield from ((target, ("scale", source, *scale)) for target, source, scale in pairs)
        return
    (bond,) = bonds
    if kind.is_source:
        variable = ("e" if kind is ElementKind.SE else "f", bond.index)
        yield variable, ("form", LinearForm.variable(column[element.input], one, ()))
        return
    c, m = constants[name]
    if kind.is_storage:  # integral causality (the caller refused derivative causality)
        output = ("e" if kind is ElementKind.C else "f", bond.index)
        yield output, ("form", LinearForm.variable(column[element.state], _reciprocal(c), _inverse(m)))
        return
    if causal.effort_setter(bond) == name:  # e = R*f
        yield ("e", bond.index), ("scale", ("f", bond.index), c, m)
    else:  # f = e/R
        yield ("f", bond.index), ("scale", ("e", bond.index), _reciprocal(c), _inverse(m))


@dataclass(frozen=True)
class _Ports:
    """``e(X)``/``f(X)`` placeholders -> forms, as :func:`ehspcs_sym.equations._port_values` resolves them.

    ``e(X)`` is the effort of a one-port or a 0-junction, ``f(X)`` the flow
    of a one-port or a 1-junction (of its first bond); anything else is None.
    """

    graph: BondGraph
    efforts: list[LinearForm]
    flows: list[LinearForm]

    def get(self, name: str) -> LinearForm | None:
        if len(name) < 4 or name[1] != "(" or name[-1] != ")" or name[0] not in "ef":
            return None
        element = self.graph.element.get(name[2:-1])
        if element is None or not self.graph.bonds_of[element.name]:
            return None
        first = self.graph.bonds_of[element.name][0].index
        if name[0] == "e" and (element.kind.is_one_port or element.kind is ElementKind.ZERO):
            return self.efforts[first]
        if name[0] == "f" and (element.kind.is_one_port or element.kind is ElementKind.ONE):
            return self.flows[first]
        return None


def _expression_form(expression: sympy.Expr, ports, column, parameters) -> LinearForm | None:
    """An output or integrator expression as a linear form, or None when it is not linear with monomial coefficients.

    Accepted: a sum of terms, each a monomial times one variable (a state, an
    input or a resolved ``e(X)``/``f(X)``); a constant term or anything else
    is left to the general path.
    """
    terms = expression.args if expression.is_Add else (expression,)
    parts = []
    for term in terms:
        factors = term.args if term.is_Mul else (term,)
        variables = [f for f in factors if f.is_Symbol and f.name not in parameters]
        if len(variables) != 1:
            return None
        (variable,) = variables
        found = _monomial_of_factors([f for f in factors if f is not variable], parameters)
        if found is None:
            return None
        if variable.name in column:
            parts.append((1, LinearForm.variable(column[variable.name], *found)))
        elif (port := ports.get(variable.name)) is not None:
            parts.append((1, port.scaled(*found)))
        else:
            return None
    return _sum(parts)
