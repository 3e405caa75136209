"""Constitutive-law checks for one set of parameter values and one operating point.

Values are run-time data: the same derived system is used with the file's
values, with ``--set`` overrides or with a fitted set, so these checks take
the values as an argument and are run by the pipeline for the values it
compiles with (:func:`ehspcs_sym.pipeline.compile_graph`), by
:func:`ehspcs_sym.statespace.linearise` at an operating point other than
zero, and by anyone holding a new parameter set (:func:`law_problems`).

Every C, I and R law is checked, a linear one (``value = "R"``) and one given
as ``effort =`` / ``flow =`` alike:

- the slope of the law at the operating point, from both sides, is not
  negative: for an R ``de/df >= 0`` (or ``df/de``), the local form of
  passivity ``e*f >= 0`` of the paper's resistive elements; for a C or I
  ``de/dq >= 0`` / ``df/dp >= 0`` (a positive stiffness, so that the stored
  energy is locally convex);
- the law, its slope and its stored energy are finite real doubles there;
- no law divides by a quantity that is zero for these values, e.g.
  ``flow = "e(R1)/R"`` with ``R = 0``;
- where the derivation solved an R law for its other variable (``f = e/R``
  from ``effort = "R*f(R1)"``), solved an algebraic loop, merged storages or
  used a modulated two-port, no bond variable, state equation or output
  divides by a parameter expression that is zero for these values.  (A
  solved law whose division cancels in the result, such as the outlet of an
  incompressible closed circuit, is not a division by zero.)

Element constants (a ``value``, a modulus) are checked by
:func:`ehspcs_sym.model.checks.parameter_problems`, which runs first.

A linear model of the fast path's class (:mod:`ehspcs_sym.linear`: every
C, I, R constant and TF, GY modulus a monomial in the parameters, sources
that are inputs, no loop, no merge) checked at the zero operating point is
decided without evaluating anything at 60 digits: its laws ``q/C``,
``p/I``, ``R*f`` are 0 there with a finite slope, so the only possible
problems are its constants', and the sign and size of a product of powers
follow exactly from the signs and magnitudes of the values
(:func:`ehspcs_sym.linear.monomial_is_safe`).  When that does not prove
every constant a positive (C, I, R) or non-zero (TF, GY) finite double, the
general checks run and word the problems.  In any other model, a linear C
or I whose state is 0 at the operating point and whose constant is so
proved needs no evaluation either (:func:`proved_storages`); the rest is
evaluated.
"""

from __future__ import annotations

import logging
import math
import sys
from collections import ChainMap
from collections.abc import Iterable, Mapping

import sympy

from ehspcs_sym.causality import StorageCausality
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import ModelError
from ehspcs_sym.graph import BondGraph, Element, ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.model.checks import parameter_problems
from ehspcs_sym.derivatives import NON_SMOOTH, partial_derivative
from ehspcs_sym.linear import element_constants, monomial_is_safe, monomial_of

SLOPE_OFFSETS = tuple(sympy.Rational(1, 10**k) for k in range(40, 301, 10))
"""Offsets from rest, in the law's own variable, at which a law's one-sided slopes must not be negative (exact;
evaluated with 60 significant digits): 1e-40, 1e-50, ..., 1e-300; at 1e-40 they must also be finite (the rule
before), nearer a NaN or an infinity is left to the other offsets and to the slope at rest.  With the slope at
rest itself (not negative where it is a number) a smooth transition of any width is seen (``tanh(f/vs)``, ``atan``,
``f/sqrt(f**2 + eps)``, ``erf``): one narrower than 1e-300 by the slope at rest, one between by the offset at or
below its width.  (1e-40 was the single offset of the check before: ``tanh(f/vs)`` with ``vs = 1e-50`` was flat
there, so an active ``Fc < 0`` passed.)  The rule stays local: a slope that turns negative only farther than
1e-40 from rest (the falling Stribeck branch of the library's ``seal_friction``, a softening spring) is a law's
shape away from rest, judged where the model is linearised, not here.  A law holding a non-smooth function of
its own variable must also rise across the point: ``law(v + o) - law(v - o)`` not negative at each offset
(``-F_c*sign(f)``, whose slope is 0 beside rest, generates ``F_c |f|``)."""

logger = logging.getLogger(__name__)

ONE_SIDED_STEP = SLOPE_OFFSETS[0]
"""The largest of :data:`SLOPE_OFFSETS` (1e-40)."""

RESOLVED_DECADES = 20
"""Beside an operating point ``v`` other than rest, the offsets nearer than ``10**-20 |v|`` are not looked at
(:func:`offsets_beside`): a point that near ``v`` lies between ``v`` and the next double (2.2e-16 |v| away), so no
run's numbers reach it, and the slope at ``v`` itself, which the linearisation uses, is checked exactly."""


def offsets_beside(own_value: sympy.Expr) -> tuple[sympy.Rational, ...]:
    """The offsets at which a law's slope is checked beside its own variable's value ``own_value``.

    At rest (0), all of :data:`SLOPE_OFFSETS` (a step of any width down to 1e-300 centred on rest).  Beside a
    value ``v`` other than 0, those of them at least ``10**-RESOLVED_DECADES |v|``; where none is (``|v|`` above
    1e-20), the one decade ``10**-k`` nearest above ``10**-RESOLVED_DECADES |v|``: finite and not negative one
    step beside ``v`` on each side, at about 50 digits, not at the 350 that ``v + 1e-300`` needs (0.2 s of the
    rig's 0.47 s of law checks, all of it below what a double resolves).  The first offset is the one where
    the slope must also be finite (:data:`ONE_SIDED_STEP` at rest)."""
    size = abs(float(own_value))
    if size == 0:  # (sympy's Float(0.0) != 0 is True: compare the double)
        return SLOPE_OFFSETS
    floor = sympy.Rational(size) / 10**RESOLVED_DECADES
    kept = tuple(offset for offset in SLOPE_OFFSETS if offset >= floor)
    if kept:
        return kept
    decade = math.floor(RESOLVED_DECADES - math.log10(size))  # 10**-decade >= size * 1e-20, within a factor 10
    while sympy.Integer(10) ** -decade < floor:  # (the double's log10 rounded down)
        decade -= 1
    return (sympy.Integer(10) ** -decade,)

NARROW_WIDTH = sympy.Rational(1, 10**15)
"""A smooth law whose slope at rest is more than twice its slope this far from rest, on both sides, is a step in
effect (:func:`narrow_steps`): 1e-15 in its own variable's SI unit is below what a run's doubles resolve in it
(a tester's ``Fc*tanh(f/vs)`` friction: at ``vs = 1e-20`` to ``1e-50`` the position was 9.3e-5 of its largest
value off an exact stick-slip reference, with no warning; at ``vs = 0.01``, 5.7e-9)."""

_WHAT = {
    ElementKind.R: ("resistor", "a resistor must not generate power (passivity)"),
    ElementKind.C: ("capacitance", "a negative stiffness stores negative energy"),
    ElementKind.I: ("inertance", "a negative stiffness stores negative energy"),
}


class LocallyActive(str):
    """A law problem that is only a negative slope at a chosen operating point (a softening spring past its peak,
    a friction on its falling branch, where neither the stored energy nor the law's own power is negative): the
    linearisation there is locally active and legitimate, with growing or saddle modes.  ``check_laws(...,
    active=True)`` (``--at``) warns of it instead of refusing; a run from rest still refuses it."""


def law_problems(
    system: SymbolicSystem, values: Mapping[str, float] | None = None, at: Mapping[str, float] | None = None
) -> list[str]:
    """Problems of the system's laws for one parameter set at one operating point.

    Parameters
    ----------
    system
        The derived system.
    values
        Parameter values by name; missing ones take the model's values.
    at
        State and input values of the operating point; missing ones are zero.

    Returns
    -------
    list of str
        One line per problem, naming the file and the element.
    """
    graph = system.graph
    merged = {**graph.parameter_values, **dict(values or {})}
    unknown = sorted(set(merged) - set(graph.parameter_values))
    if unknown:
        return [f"{graph.source}: {unknown[0]!r} is not a parameter"]
    if passes_exactly(system, merged, at):
        return []
    return _evaluated_problems(system, merged, at, proved_storages(system, merged, at))


def passes_exactly(system: SymbolicSystem, values: Mapping[str, float], at: Mapping[str, float] | None = None) -> bool:
    """True when :func:`law_problems` is proved empty without evaluating: a linear model of the fast class at zero.

    False means "not proved" (the general checks decide), never "fails".
    ``values`` holds every parameter's value.
    """
    if any(at.values()) if at else False:
        return False
    return not (system.algebraic_loops or system.merged) and constants_proved(system.graph, values)


def _divides(expression: sympy.Expr) -> bool:
    """True when ``expression`` has a division (a power with a negative exponent) anywhere."""
    return any(node.is_Pow and node.exp.is_negative for node in sympy.preorder_traversal(expression))


def own_divisions(graph: BondGraph) -> bool:
    """True when an output, integrator or stage of the model's own divides (``e(C1)/K``): the law checks then look
    at every derived denominator, which may be zero for the values (``K = 0``)."""
    return any(_divides(o.expression) for o in (*graph.outputs, *graph.integrators, *graph.stages))


def constants_proved(graph: BondGraph, values: Mapping[str, float]) -> bool:
    """True when ``graph`` is of the fast class and every constant is proved a positive (C, I, R) or non-zero (TF, GY) finite double.

    With no loop and no merge (the caller's part), that proves every law
    check at the zero operating point passes (see the module docstring).
    """
    if not all(map(math.isfinite, values.values())):
        return False
    if own_divisions(graph):
        return False  # an output, integrator or stage of its own may divide by zero: the general checks see it
    constants = element_constants(graph)
    if constants is None:
        return False
    kinds = {e.name: e.kind for e in graph.elements}
    claims = {(c, m, kinds[name] in _WHAT) for name, (c, m) in constants.items()}  # each distinct claim decided once
    return all(monomial_is_safe(c, m, values, positive=positive) for c, m, positive in claims)


def proved_storages(system: SymbolicSystem, values: Mapping[str, float], at: Mapping[str, float] | None = None) -> frozenset[str]:
    """The linear C and I whose law and energy checks are proved to pass, in any model.

    A C or I in integral causality with a constant ``value`` that is a
    monomial proved a positive finite double (:func:`~ehspcs_sym.linear.monomial_is_safe`),
    at an operating point where its state is 0: its law ``q/C`` is 0 there,
    its slope the constant, its energy ``q**2/(2*C)`` 0, and no denominator
    of its law (the constant's parameters) is zero.  The other checks
    (parameter values, resistors, nonlinear laws, derived denominators) run
    as always.
    """
    if not all(map(math.isfinite, values.values())):
        return frozenset()
    parameters = frozenset(values)
    causal, point = system.causal, at or {}
    proved = set()
    for element in system.graph.storages:
        law = element.law
        if law.linear_value is None or law.energy is not None or point.get(element.state, 0) != 0:
            continue
        if causal.storage_causality(element.name) is not StorageCausality.INTEGRAL:
            continue
        constant = monomial_of(law.linear_value, parameters)
        if constant is not None and monomial_is_safe(*constant, values, positive=True):
            proved.add(element.name)
    return frozenset(proved)


def _evaluated_problems(
    system: SymbolicSystem, merged: Mapping[str, float], at: Mapping[str, float] | None, proved: frozenset[str] = frozenset()
) -> list[str]:
    """:func:`law_problems` by evaluating every law, energy and denominator at 60 digits, except the ``proved`` storages'."""
    graph = system.graph
    problems = [f"{graph.source}: {p}" for p in parameter_problems(graph, merged)]
    if problems:
        return problems
    numbers = {make_symbol(n): _exact(v) for n, v in merged.items()}
    point = {make_symbol(n): _exact(v) for n, v in (at or {}).items()}
    point.update({s: sympy.Integer(0) for s in (*system.state_symbols, *system.input_symbols) if s not in point})
    context = _Context(system, {**numbers, **point})
    for element in graph.elements:
        if element.law is not None and element.name not in proved:
            problems += context.law(element)
    for name, energy in zip(system.storages, system.stored_energy):
        if name not in proved:
            problems += context.energy(name, energy)
    modulated = any(e.kind in (ElementKind.MTF, ElementKind.MGY) for e in graph.elements)
    if system.algebraic_loops or system.merged or modulated or own_divisions(graph) or context.solved_laws():  # e(C1)/K
        problems += context.derived_denominators()
    return problems


def check_laws(system: SymbolicSystem, values: Mapping[str, float] | None = None, at: Mapping[str, float] | None = None,
               active: bool = False) -> None:
    """Raise :class:`~ehspcs_sym.errors.ModelError` with every :func:`law_problems` found; at rest (``at`` None),
    log a warning for each law of :func:`narrow_steps`.  ``active`` (a linearisation at a chosen ``--at``): the
    problems that are only a negative slope there (:class:`LocallyActive`) are logged as warnings, not raised."""
    problems = law_problems(system, values, at)
    if active and at and any(at.values()):
        for line in problems:
            if isinstance(line, LocallyActive):
                logger.warning("%s; the linearisation there is locally active (its eigenvalues may grow or form a saddle)", line)
        problems = [line for line in problems if not isinstance(line, LocallyActive)]
    if problems:
        raise ModelError(problems)
    if at is None:
        for line in narrow_steps(system, values):
            logger.warning("%s", line)


def narrow_steps(system: SymbolicSystem, values: Mapping[str, float] | None = None) -> list[str]:
    """One line per smooth law (no ``sign``, ``abs``, ``max``, ...) whose slope at rest is more than twice its
    slope :data:`NARROW_WIDTH` from rest on both sides: a step narrower than a run resolves (``tanh(f/vs)`` with
    ``vs = 1e-50``).  The generated step locates the switches of a law written as a step (``STEPPED``), not of
    this one, so its run may be off by far more than the tolerance: the line says so and names the law.

    ``values`` as :func:`law_problems`; call it for values that function accepts.
    """
    graph = system.graph
    merged = {**graph.parameter_values, **dict(values or {})}
    numbers = {make_symbol(n): _exact(v) for n, v in merged.items()}
    numbers.update({s: sympy.Integer(0) for s in (*system.state_symbols, *system.input_symbols)})
    context = _Context(system, numbers)
    lines = []
    for element in graph.elements:
        law = element.law
        if law is None or law.linear_value is not None or element.kind not in _WHAT or law.expression.has(*NON_SMOOTH):
            continue
        own, law_expression = context._own_variable(element)
        own_value = context._own_value(element, own)
        slope = partial_derivative(law_expression, own)
        at_rest = _evaluate(slope, ChainMap({own: own_value}, numbers))
        beside = [_evaluate(slope, ChainMap({own: own_value + side * NARROW_WIDTH}, numbers)) for side in (1, -1)]
        if not (_finite(at_rest) and at_rest.real > 0 and all(map(_finite, beside))):
            continue
        if max(side.real for side in beside) * 2 < at_rest.real:
            lines.append(
                f"{graph.source}: element {element.name!r}: its law's slope d/d{own} is {at_rest.real:.3g} at rest but "
                f"{min(side.real for side in beside):.3g} at {_show(NARROW_WIDTH)} from it: a smooth step narrower than "
                f"a run resolves, which the generated step does not treat as a step (its switches are not located); "
                f"the run may be off by far more than its tolerance (1e-4 of the position for a tanh friction); "
                f"write it as a step (sign(...)) or widen it")
    return lines


class _Context:
    """The numbers of one check: parameter values and the operating point, by symbol."""

    def __init__(self, system: SymbolicSystem, numbers: Mapping[sympy.Symbol, sympy.Expr]):
        self.system = system
        self.numbers = dict(numbers)
        self.where = system.graph.source

    def law(self, element: Element) -> list[str]:
        own, law_expression = self._own_variable(element)
        where = f"{self.where}: element {element.name!r}"
        own_value = self._own_value(element, own)
        at = ChainMap({own: own_value}, self.numbers)  # no copy of every value per law: linear in the model size
        problems = [f"{where}: its law {why}" for why in self._denominators(law_expression, at)]
        if problems:
            return problems
        value = _evaluate(law_expression, at)
        if not _finite(value):
            return [f"{where}: its law is {_describe(value)} at the operating point ({own} = {_show(own_value)})"]
        if element.law.linear_value is not None:
            return []  # a positive constant (checked with the values); the slope is that constant
        slope = partial_derivative(law_expression, own)
        at_rest = _evaluate(slope, at)
        if at_rest.imag == 0 and at_rest.real < 0:  # -inf too: b + Fc/vs at vs = 1e-320 and Fc < 0
            return [self._negative_slope(element, law_expression, own, own_value, at_rest.real, at_rest.real)]
        found = self._ladder(slope, own, own_value)
        if found is None:
            return self._secant(element, law_expression, own, own_value)
        sides, offset = found
        for side in sides:
            if not _finite(side):
                what = "does not fit a double" if side.imag == 0 and math.isinf(side.real) else f"is {_describe(side)}"
                return [f"{where}: the slope of its law {what} at the operating point ({own} = {_show(own_value)})"]
        above, below = (side.real < 0 for side in sides)
        lowest = min(side.real for side in sides)
        return [self._negative_slope(element, law_expression, own, own_value, lowest, at_rest, (above, below, offset))]

    def _ladder(self, slope: sympy.Expr, own: sympy.Symbol, own_value: sympy.Expr) -> tuple[list[complex], sympy.Rational] | None:
        """The first offset of :func:`offsets_beside` where ``slope`` fails (not finite at the first, 1e-40 at
        rest, negative on a side at any), with its two sides, or None where it passes at every one.  A pure function of the slope and
        the numbers it uses, so kept in :data:`_LADDERS` (a law is checked again, with the same numbers, when
        its model is linearised at its rest point, or its values are set again)."""
        used = sorted(slope.free_symbols - {own}, key=str)
        key = (slope, own, own_value, tuple((symbol, self.numbers.get(symbol)) for symbol in used))
        if key in _LADDERS:
            return _LADDERS[key]
        screen = _SlopeScreen.of(slope, own, self.numbers)
        found = None
        offsets = offsets_beside(own_value)
        for offset in offsets:  # 1e-40 first (at rest): a law refused before is refused with the same numbers
            sides = [self._beside(slope, own, own_value, side * offset, screen) for side in (1, -1)]
            if offset != offsets[0]:  # nearer: only a negative slope is refused (-inf too), as at rest
                sides = [side if side.imag == 0 and not math.isnan(side.real) else complex(0.0, 0.0) for side in sides]
            if not all(_finite(side) for side in sides) or min(side.real for side in sides) < 0:
                found = (sides, offset)
                break
        if len(_LADDERS) >= LADDER_MEMORY:
            _LADDERS.pop(next(iter(_LADDERS)))
        _LADDERS[key] = found
        return found

    def _secant(self, element: Element, law_expression: sympy.Expr, own: sympy.Symbol, own_value: sympy.Expr) -> list[str]:
        """The line for a law that steps down across the operating point, or none: where the law holds a
        non-smooth function of its own variable (:data:`~ehspcs_sym.derivatives.NON_SMOOTH`), whose slope is 0
        or undefined across its step (``-F_c*sign(f)``: 0 beside rest, though ``e f = -F_c |f|``), its secant
        ``law(v + o) - law(v - o)`` must not be negative at each offset ``o`` of :func:`offsets_beside`."""
        if not any(own in function.free_symbols for function in law_expression.atoms(*NON_SMOOTH)):
            return []
        used = sorted(law_expression.free_symbols - {own}, key=str)
        key = ("secant", law_expression, own, own_value, tuple((symbol, self.numbers.get(symbol)) for symbol in used))
        if key not in _LADDERS:
            if len(_LADDERS) >= LADDER_MEMORY:
                _LADDERS.pop(next(iter(_LADDERS)))
            _LADDERS[key] = _first_step_down(law_expression, own, own_value, used, self.numbers)
        found = _LADDERS[key]
        if found is None:
            return []
        offset, secant = found
        kind, reason = _WHAT[element.kind]
        output = "e" if element.law.output is LawOutput.EFFORT else "f"
        return [f"{self.where}: element {element.name!r}: its law steps down across the operating point "
                f"({own} = {_show(own_value)}): {output} at {own} = {_show(own_value)} + {_show(offset)} minus {output} at "
                f"{_show(own_value)} - {_show(offset)} is {secant:.6g}: {reason}"]

    def _beside(self, slope: sympy.Expr, own: sympy.Symbol, own_value: sympy.Expr, offset: sympy.Rational,
                screen: "_SlopeScreen | None" = None) -> complex:
        """``slope`` at ``own_value + offset``, with 60 digits plus twice the offset's decades beyond 1e-20: terms
        of about 1/offset that cancel (``f/sqrt(f**2 + vs**2)`` far outside its width) keep about 60 digits.
        A value the ``screen`` finds finite and not negative at those digits is taken; any other is sympy's."""
        digits = 60 + max(0, 2 * (len(str(abs(offset).q)) - 21))
        if screen is not None and (screened := screen(own_value, offset, digits)) is not None:
            return complex(screened, 0.0)
        if digits == 60:
            return _evaluate(slope, ChainMap({own: own_value + offset}, self.numbers))
        values = {s: sympy.Float(self.numbers[s], digits) for s in slope.free_symbols if s in self.numbers and s != own}
        values[own] = sympy.Float(own_value, digits) + offset
        return _evaluate(slope, values, digits)

    def _negative_slope(self, element: Element, law_expression: sympy.Expr, own: sympy.Symbol, own_value: sympy.Expr,
                        lowest: float, at_rest: complex, beside: tuple[bool, bool, sympy.Expr] | None = None) -> str:
        """The line for a law whose slope is negative at the operating point or ``beside`` it (which sides, the offset)."""
        where = f"{self.where}: element {element.name!r}"
        kind, reason = _WHAT[element.kind]
        output = "e" if element.law.output is LawOutput.EFFORT else "f"
        if beside is not None and _finite(at_rest) and at_rest.real >= 0:  # 0 at the point, negative on one side
            above, below, _ = beside  # (k x^2 at 0): the side's value is only the offset's size (-2e-38)
            side = "on both sides of" if above and below else "just above" if above else "just below"
            return (f"{where}: the slope d{output}/d{own} of its law is {_show(at_rest.real)} at the operating "
                    f"point ({own} = {_show(own_value)}) and negative {side} it: {reason}")
        active = False
        if element.kind is ElementKind.R and not self._generates(law_expression, own, own_value):
            reason = ("a negative incremental resistance: its linearisation about this point generates power, "
                      "though the law's own power e f does not turn negative here (a falling friction branch)")
            active = beside is None
        elif element.kind is not ElementKind.R and float(sympy.Abs(own_value)) != 0:
            reason = ("a negative incremental stiffness: the law's force falls as its state grows here (past a "
                      "softening spring's peak)")
            active = beside is None
        line = (f"{where}: the slope d{output}/d{own} of its law is {lowest:.6g} at the operating point "
                f"({own} = {_show(own_value)}): {reason}")
        return LocallyActive(line) if active else line

    def _generates(self, law_expression: sympy.Expr, own: sympy.Symbol, own_value: sympy.Expr) -> bool:
        """Whether a resistor's power ``own * law(own)`` is negative at the operating point or just beside it (as
        ``R |f|`` is below ``f = 0``): then its law generates power, not only its slope."""
        for at in (own_value, *(own_value + side * offset for offset in SLOPE_OFFSETS for side in (1, -1))):
            value = _evaluate(law_expression, ChainMap({own: at}, self.numbers))
            if _finite(value) and float(sympy.sign(at)) * value.real < 0:  # the sign of own * law(own)
                return True
        return False

    def energy(self, name: str, energy: sympy.Expr) -> list[str]:
        where = f"{self.where}: element {name!r}"
        if energy.has(sympy.oo, -sympy.oo, sympy.zoo, sympy.nan):
            return [f"{where}: its stored energy {_short(energy)} is not finite; give energy = \"...\" explicitly"]
        value = _evaluate(energy, self.numbers)
        if not _finite(value):
            return [f"{where}: its stored energy is {_describe(value)} at the operating point"]
        return []

    def derived_denominators(self) -> list[str]:
        """Divisions by zero in what reaches the generated code: bond variables, equations, outputs."""
        problems = []
        system = self.system
        solved = {system.graph.bonds_of[name][0].index for name in self.solved_laws()}
        bonds = sorted(system.graph.bonds, key=lambda b: b.index not in solved)  # solved R laws first
        rows = [(f"the effort of {b.label()}", system.efforts[b.index]) for b in bonds]
        rows += [(f"the flow of {b.label()}", system.flows[b.index]) for b in bonds]
        rows += [(f"the equation of d{s.name}/dt", e) for s, e in zip(system.states, system.rhs) if s.kind != "integrator"]
        rows += [(f"output {n!r}", e) for n, e in zip(system.output_names, system.outputs)]
        # an integrator's rate and a stage power are run from the operating point (rest): a state or input
        # there in a denominator is a division by zero too (1/q_C: an infinite power; 1/p_L: an infinite rate)
        at_point = [(f"integrator {s.name!r}", e) for s, e in zip(system.states, system.rhs) if s.kind == "integrator"]
        at_point += [(f"stage {n!r}", e) for n, e in zip(system.stage_names, system.stage_powers)]
        for name, expression in at_point:
            for why in self._denominators(expression, self.numbers, say_point=True):
                problems.append(f"{self.where}: {name} {why}")
                break
        for name, expression in rows:
            for why in self._denominators(expression, self.numbers, parameters_only=True):
                problems.append(f"{self.where}: {name} {why}")
                break
        return problems

    def _own_variable(self, element: Element) -> tuple[sympy.Symbol, sympy.Expr]:
        """The law's own variable (a state, or the port variable it is a function of) and its expression."""
        law = element.law
        if element.kind.is_storage:
            return make_symbol(element.state), law.expression
        own = flow_symbol(element.name) if law.output is LawOutput.EFFORT else effort_symbol(element.name)
        return own, law.expression

    def solved_laws(self) -> list[str]:
        """The R laws (given as ``effort =``/``flow =``) that causality solved for their other variable."""
        causal, names = self.system.causal, []
        for element in self.system.graph.elements:
            if element.kind is not ElementKind.R or element.law.linear_value is not None:
                continue
            (bond,) = causal.graph.bonds_of[element.name]
            if (causal.effort_setter(bond) == element.name) != (element.law.output is LawOutput.EFFORT):
                names.append(element.name)
        return names

    def _own_value(self, element: Element, own: sympy.Symbol) -> sympy.Expr:
        """The own variable at the operating point (a state, or the resistor's bond variable)."""
        if element.kind.is_storage:
            if self.system.causal.storage_causality(element.name) is StorageCausality.DERIVATIVE:
                return sympy.Integer(0)
            return self.numbers.get(own, sympy.Integer(0))
        (bond,) = self.system.graph.bonds_of[element.name]
        variables = self.system.flows if own == flow_symbol(element.name) else self.system.efforts
        return self._evaluate_expr(variables[bond.index], self.numbers)

    def _evaluate_expr(self, expression: sympy.Expr, values) -> sympy.Expr:
        number = _evaluate(expression, values)
        return _exact(number.real) if _finite(number) else sympy.Integer(0)

    def _denominators(self, expression: sympy.Expr, values, parameters_only: bool = False,
                      say_point: bool = False) -> Iterable[str]:
        """``divides by zero`` lines for every denominator of ``expression`` that vanishes at ``values``
        (``say_point``: one with a state or input in it says ``at the operating point``)."""
        parameters = set(self.system.parameter_symbols)
        seen = set()
        for node in sympy.preorder_traversal(expression):
            if not (node.is_Pow and node.exp.is_negative) or node.base in seen:
                continue
            seen.add(node.base)
            if parameters_only and not node.base.free_symbols <= parameters:
                continue
            if _evaluate(node.base, values) == 0:
                zero = sorted(s.name for s in node.base.free_symbols & parameters if self.numbers.get(s) == 0)
                because = f" (with {', '.join(f'{n} = 0' for n in zero)})" if zero else ""
                if say_point and not node.base.free_symbols <= parameters:
                    because += " at the operating point"
                yield f"divides by zero: {_short(node.base)} is 0{because}"


LADDER_MEMORY = 4096
"""Most ladder verdicts (:meth:`_Context._ladder`) kept in a process, the oldest dropped first."""

_LADDERS: dict = {}
"""The ladder verdicts of this process by slope, own variable, its value and the numbers the slope uses: a
memo of a pure function (the same arguments give the same verdict), not a state that changes a result."""


_MPMATH_FUNCTIONS: dict = {}
"""The mpmath functions of this process's law checks by arguments and expression (lambdify took 11 ms a law,
and a law is checked at rest and again where its model is linearised): a memo of a pure function."""


def _mpmath_function(arguments: tuple[sympy.Symbol, ...], expression: sympy.Expr):
    """``expression`` as an mpmath function of ``arguments`` (kept in :data:`_MPMATH_FUNCTIONS`), or None where
    mpmath's printer cannot print it."""
    from ehspcs_sym.lambdified import lambdified

    key = (arguments, expression)
    if key not in _MPMATH_FUNCTIONS:
        if len(_MPMATH_FUNCTIONS) >= LADDER_MEMORY:
            _MPMATH_FUNCTIONS.pop(next(iter(_MPMATH_FUNCTIONS)))
        try:
            _MPMATH_FUNCTIONS[key] = lambdified(list(arguments), expression, "mpmath")
        except Exception:  # a function mpmath's printer cannot print
            _MPMATH_FUNCTIONS[key] = None
    return _MPMATH_FUNCTIONS[key]


class _SlopeScreen:
    """A law's slope as an mpmath function of its own variable, the other values bound: a fast screen for the
    ladder of offsets (:data:`SLOPE_OFFSETS`, 54 points a law), evaluated at the digits sympy's ``evalf`` would
    be asked for.  Only a value that is real, finite and not negative is taken from it (the slope passes
    there); any other, and any error, is left to sympy's ``evalf``, so every refusal and its numbers are
    sympy's as before.  (``xreplace`` and ``evalf`` at up to 620 digits took 1.2 s of CPU for the rig's 18
    laws.)"""

    def __init__(self, function, values: list):
        self._function, self._values = function, values

    @classmethod
    def of(cls, slope: sympy.Expr, own: sympy.Symbol, numbers: Mapping[sympy.Symbol, sympy.Expr]) -> "_SlopeScreen | None":
        """The screen of ``slope``, or None where a value is missing or mpmath cannot take the expression."""
        symbols = sorted(slope.free_symbols - {own}, key=str)
        if any(symbol not in numbers for symbol in symbols):
            return None
        function = _mpmath_function((own, *symbols), slope)
        if function is None:  # a function mpmath's printer cannot print: sympy decides every point
            return None
        return cls(function, [numbers[symbol] for symbol in symbols])

    def __call__(self, own_value: sympy.Expr, offset: sympy.Rational, digits: int) -> float | None:
        """The slope at ``own_value + offset`` where two evaluations agree on a value that is real, finite and
        not negative, else None: at 30 significant digits beyond the point's own (the offset held exactly
        beside the value), then 20 more; two that agree to 1e-12 settle it, cancellation or not (as stated
        energies are settled).  Where they do not, at ``digits`` (sympy's count), and then sympy decides."""
        import mpmath

        decades, point = 0, abs(_to_mpmath(own_value))  # decades of |own_value| / offset (1e10 beside 1e-300)
        if point != 0:  # (sympy's Float(0.0) != 0 is True)
            decades = max(0, math.ceil(float(mpmath.log10(point))) + len(str(offset.q)) - 1)
        low = 30 + decades
        first, second = self._at(own_value, offset, low), self._at(own_value, offset, low + 20)
        if first is not None and second is not None and abs(first - second) <= 1e-12 * abs(second):
            return float(second)
        if digits <= low + 20:
            return None
        value = self._at(own_value, offset, digits)
        return None if value is None else float(value)

    def _at(self, own_value: sympy.Expr, offset: sympy.Rational, digits: int):
        """The slope at ``own_value + offset`` with ``digits`` significant digits, as an mpmath number, where it
        is real, finite and not negative; else None."""
        import mpmath

        with mpmath.workdps(digits):
            try:
                point = _to_mpmath(own_value) + mpmath.mpf(offset.p) / offset.q
                value = self._function(point, *(_to_mpmath(v) for v in self._values))
                if isinstance(value, mpmath.mpc):
                    if value.imag != 0:
                        return None
                    value = value.real
                value = mpmath.mpf(value)
            except Exception:  # a domain error, a function mpmath does not define: sympy decides
                return None
            if not mpmath.isfinite(value) or value < 0:
                return None
            return value


def _first_step_down(law_expression: sympy.Expr, own: sympy.Symbol, own_value: sympy.Expr, used: list,
                     numbers: Mapping[sympy.Symbol, sympy.Expr]) -> tuple[sympy.Rational, float] | None:
    """The first offset ``o`` of :func:`offsets_beside` where ``law(v + o) - law(v - o)`` is negative beyond
    its rounding, with that secant, or None.  In mpmath at 30 digits beyond the offset's and the point's decades
    (both points and their difference resolved); a law mpmath cannot take, or a value missing, is sympy's evalf."""
    import mpmath

    function = None  # a function mpmath's printer cannot print, or a value missing: sympy evaluates
    if all(symbol in numbers for symbol in used):
        function = _mpmath_function((own, *used), law_expression)
    size = abs(float(own_value))
    decades = math.ceil(math.log10(size)) if size > 0 else 0
    for offset in offsets_beside(own_value):
        digits = 30 + len(str(offset.q)) + max(0, decades)
        sides = []
        for side in (1, -1):
            value = None
            if function is not None:
                with mpmath.workdps(digits):
                    try:
                        point = _to_mpmath(own_value) + side * mpmath.mpf(offset.p) / offset.q
                        number = mpmath.mpmathify(function(point, *(_to_mpmath(numbers[s]) for s in used)))
                        if not isinstance(number, mpmath.mpc) or number.imag == 0:
                            value = mpmath.mpf(number.real)
                    except Exception:  # a domain error: sympy decides
                        value = None
            if value is None:
                at = ChainMap({own: sympy.Float(own_value, digits) + side * offset}, numbers)
                number = _evaluate(law_expression, at, digits)
                value = mpmath.mpf(number.real) if _finite(number) else None
            if value is None or not mpmath.isfinite(value):
                break  # not a number here: the law's other checks speak for it
            sides.append(value)
        if len(sides) < 2:
            continue
        with mpmath.workdps(digits):
            secant = sides[0] - sides[1]
            if secant < -mpmath.mpf(10) ** (10 - digits) * max(abs(sides[0]), abs(sides[1])):
                return offset, float(secant)
    return None


def _to_mpmath(value: sympy.Expr):
    """An exact sympy number (Integer, Rational, Float) as an mpmath number at the working precision."""
    import mpmath

    number = sympy.sympify(value)
    if number.is_Rational:
        return mpmath.mpf(int(number.p)) / int(number.q)
    if number.is_Float:
        return mpmath.mpf(number._mpf_)
    raise TypeError(f"not an exact number: {number}")


def _evaluate(expression: sympy.Expr, values: Mapping[sympy.Symbol, sympy.Expr], digits: int = 60) -> complex:
    """``expression`` at ``values`` as a complex double (NaN if it is not a number, inf if it overflows)."""
    try:
        number = expression.xreplace(values).evalf(digits)
    except (TypeError, ValueError, ZeroDivisionError):
        return complex(math.nan, 0.0)
    if number.has(sympy.zoo, sympy.oo, -sympy.oo):
        return complex(math.inf, 0.0)
    if number.has(sympy.nan) or not number.is_number:
        return complex(math.nan, 0.0)
    try:
        real, imag = (float(part) for part in number.as_real_imag())
    except (TypeError, ValueError, OverflowError):
        return complex(math.nan, 0.0)
    return complex(real, imag if abs(imag) > 1e-40 * max(abs(real), sys.float_info.min) else 0.0)


def _finite(number: complex) -> bool:
    return number.imag == 0 and math.isfinite(number.real)


def _describe(number: complex) -> str:
    if number.imag != 0:
        return "not real"
    return "not finite" if math.isinf(number.real) else "not a number"


def _show(value: sympy.Expr) -> str:
    return f"{float(value):g}"


def _short(expression: sympy.Expr) -> str:
    text = str(expression)
    return text if len(text) <= 60 else text[:57] + "..."


def _exact(value: float) -> sympy.Expr:
    """A parameter's double, exact, as a 60-digit Float: evaluated at 60 digits, a cancellation keeps about 60
    (with a 30-digit Float it kept 30: the slope of ``f/sqrt(f**2 + vs**2)`` 1e-40 from rest at ``vs = 1e-120``,
    two terms of 2e40 that cancel to 2e-120, came out -2e9, and a passive law was refused).  Not a Rational:
    sympy's adaptive precision then returns noise for a cancellation below any precision (``1 - tanh(u)**2``
    at ``u = 1e210``)."""
    return sympy.Float(value, 60)
