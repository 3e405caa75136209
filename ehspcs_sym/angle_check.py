"""The plane angle in the constants of a model's elements, told from the units as written.

SI makes the radian 1, so the dimensional check of :mod:`ehspcs_sym.check` cannot tell ``kg`` from
``g*rad^2`` or ``N*s/m`` from ``kN*s/(m*deg)``; the second is 180/pi = 57.3 times the first in SI, and
``mm^2/rev`` is 2*pi from ``mm^2``.  The units keep the power of the angle beside the dimension
(:attr:`ehspcs_sym.units.Unit.angle`), and the bonds tell where an angle belongs: a shaft's bond
(:func:`rotary`) carries a torque in N*m (no angle) and a speed in rad/s (angle 1); every other bond
(hydraulic, translational, electrical) carries none.  Each element's constant must hold the angle its
bonds give it (docs/units.md, "Angles"):

- a TF or GY modulus between two bonds that are no shaft's none, one on a shaft what its ports give
  (:func:`modulus_problems`);
- a C, I or R constant (or the gain of its law) on a bond that is no shaft's none; on a shaft the angle
  of its bond (a compliance rad/(N*m), an inertia kg*m^2/rad, a damping N*m*s/rad), or none (``kg*m^2``,
  as datasheets write it), or twice it (from the energy: ``kg*m^2/rad^2``, ``N*m*s/rad^2``)
  (:func:`constant_problems`);
- a source's constant or input the angle of its effort (none) or of its flow (on a shaft a speed:
  ``rpm``, ``rad/s``, not ``1/min`` or ``Hz``, as a drive's speed limit).

On a shaft a literal pi factor of a TF modulus or a speed source's constant is a revolution
(:func:`literal_angle`): ``2*pi/V_m`` with ``V_m`` in ``cm^3`` holds its angle, with ``V_m`` in
``cm^3/rev`` converts it twice (2*pi off, reported).

A number, a constant with a parameter without a unit (or a state or an integrator), a bond whose units
do not propagate and, on a shaft, a law whose angles do not add up or whose parameters hold none
(``k*x**3``, ``k`` in ``N*m``) are not checked.
"""

from __future__ import annotations

from collections.abc import Mapping

import sympy

from ehspcs_sym.errors import ModelError
from ehspcs_sym.graph import BondGraph, ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.units import (ENERGY, TIME, Dimension, UnknownUnit, angle_problem, clock_problem, named_unit,
                              parse_unit_text)

_ROTARY_FLOW = TIME**-1
_SHAFT = "a shaft's (a shaft's bond carries a torque in N*m and a speed in rad/s)"
_TRIGONOMETRIC = sympy.functions.elementary.trigonometric.TrigonometricFunction
_NAMES = {ElementKind.C: "capacitance", ElementKind.I: "inertance", ElementKind.R: "resistance"}


class AngleMismatch(ValueError):
    """The angles of an expression do not add up (a sum of an angle and a length, sin of rad^2)."""


def rotary(units) -> bool:
    """A shaft's bond: a torque (N*m) and an angular speed (rad/s, which SI writes 1/s)."""
    return units.effort == ENERGY and units.flow == _ROTARY_FLOW


def shown(power) -> str:
    """``no angle``, ``rad`` or ``rad^-1``: an angle's power in words."""
    return "no angle" if power == 0 else ("rad" if power == 1 else f"rad^{power}")


def angle_power(expression: sympy.Expr, angles: Mapping[sympy.Symbol, sympy.Rational]) -> sympy.Rational:
    """The power of the plane angle in ``expression``, from the angles of its symbols.

    A trigonometric function takes an angle (``sin(alpha)``, ``alpha`` in ``deg``) or a number; every
    other function a number.  The angle of a sum is that of its terms, which must agree.

    Raises
    ------
    UnknownUnit
        For a symbol with no angle known (a parameter without a unit, a state).
    AngleMismatch
        Naming the terms or the argument whose angles do not add up.
    """
    if expression.is_Symbol:
        if expression not in angles:
            raise UnknownUnit(f"{expression} has no unit")
        return angles[expression]
    if not expression.free_symbols:  # a number, pi, True
        return sympy.Integer(0)
    if expression.is_Mul:
        return sum((angle_power(factor, angles) for factor in expression.args), sympy.Integer(0))
    if expression.is_Pow:
        base, exponent = expression.args
        if exponent.is_Number:
            return angle_power(base, angles) * exponent
        if angle_power(base, angles) != 0:
            raise AngleMismatch(f"{expression}: a base holding an angle with a symbolic exponent")
        return sympy.Integer(0)
    if expression.is_Add or isinstance(expression, (sympy.Abs, sympy.Min, sympy.Max)) or expression.is_Relational:
        powers = [angle_power(term, angles) for term in expression.args]
        for term, power in zip(expression.args[1:], powers[1:]):
            if power != powers[0]:
                raise AngleMismatch(f"{expression.args[0]} ({shown(powers[0])}) and {term} ({shown(power)}) differ")
        return sympy.Integer(0) if expression.is_Relational else powers[0]
    if isinstance(expression, sympy.Piecewise):
        powers = []
        for value, condition in expression.args:
            angle_power(condition, angles)
            powers.append((value, angle_power(value, angles)))
        for value, power in powers[1:]:
            if power != powers[0][1]:
                raise AngleMismatch(f"{powers[0][0]} ({shown(powers[0][1])}) and {value} ({shown(power)}) differ")
        return powers[0][1]
    trigonometric = isinstance(expression, _TRIGONOMETRIC)
    for argument in expression.args:
        power = angle_power(argument, angles)
        if power != 0 and not (trigonometric and power == 1):
            raise AngleMismatch(f"{expression}: its argument holds {shown(power)}")
    return sympy.Integer(0)


def pi_power(expression: sympy.Expr) -> sympy.Rational | None:
    """The power of the literal pi among the factors of ``expression``: 1 in ``2*pi/V_m`` and
    ``pi*(D**2 - d**2)/4``, -1 in ``D_p/(2*pi)``, 0 in ``n_p``; None where the terms of a sum differ.

    A pi inside a function (``sin(pi*t/T)``) is no factor of the value.
    """
    if expression is sympy.pi:
        return sympy.Integer(1)
    if expression.is_Mul:
        powers = [pi_power(factor) for factor in expression.args]
        return None if None in powers else sum(powers, sympy.Integer(0))
    if expression.is_Pow:
        base, exponent = expression.args
        power = pi_power(base)
        if power == 0:
            return power
        return power * exponent if power is not None and exponent.is_Rational else None
    if expression.is_Add:
        powers = {pi_power(term) for term in expression.args}
        return powers.pop() if len(powers) == 1 else None
    return sympy.Integer(0)


def literal_factor(expression: sympy.Expr) -> sympy.Expr:
    """The factor of ``expression`` that holds no symbol: ``2*pi`` of ``2*pi/V_m``, ``pi/30`` of ``pi*n/30``."""
    expression = sympy.factor_terms(expression)
    return expression.as_independent(*expression.free_symbols, as_Add=False)[0]


def literal_angle(expression: sympy.Expr, held, wanted) -> str | None:
    """What a literal pi factor of a constant on a shaft does to its angle, where ``wanted`` is not 0.

    ``"supplies"``: the parameters' units hold no angle and the power of pi is the angle wanted
    (``2*pi/V_m`` with ``V_m`` per revolution written in ``cm^3``, ``2*pi*n`` with ``n`` in ``1/min``:
    1 rev = 2*pi rad, so the value is right).  ``"twice"``: the parameters' units already hold the angle
    wanted and a pi factor converts again (``V_m`` in ``cm^3/rev`` with the 2*pi: 2*pi off).  None
    otherwise (no pi, or an angle that neither rule explains: left to the usual report).
    """
    power = pi_power(expression)
    if not power or wanted == 0:
        return None
    if held == 0 and power == wanted:
        return "supplies"
    return "twice" if held == wanted else None


def twice_line(graph: BondGraph, element, what: str, value, held,
               angles: Mapping[sympy.Symbol, sympy.Rational]) -> str:
    """The line for a constant whose parameters' units hold its angle and whose literal pi converts again."""
    literal = literal_factor(sympy.sympify(value))
    return (f"element {element.name!r}: {what} {value} converts the revolution twice: its parameters' units "
            f"hold {shown(held)}{_held_by(graph, value, angles)}, as {_a(element)} on a shaft's bond takes, and "
            f"the literal {literal} converts again (1 rev = 2*pi rad), so it is {literal} off: drop the literal "
            f"or write the unit without its angle")


def parameter_angles(graph: BondGraph) -> dict[sympy.Symbol, sympy.Rational]:
    """The angle of each parameter and input with a unit, from its unit as written."""
    angles = {}
    for item in (*graph.parameters, *graph.inputs):
        try:
            if item.unit is not None:
                angles[make_symbol(item.name)] = parse_unit_text(item.unit).angle
        except ModelError:
            continue
    return angles


def _single_unit(graph: BondGraph, expression) -> str | None:
    """The unit of the parameter that ``expression`` is, or None (an expression, a number, no unit)."""
    return next((p.unit for p in graph.parameters if make_symbol(p.name) == expression), None)


def _held_by(graph: BondGraph, expression, angles: Mapping[sympy.Symbol, sympy.Rational]) -> str:
    """`` (from A_p in 'mm^2/rev', ...)``: the parameters of ``expression`` whose units hold an angle."""
    units = {make_symbol(p.name): p.unit for p in graph.parameters}
    expression = sympy.sympify(expression)
    expression = expression.subs({call: 1 for call in expression.atoms(_TRIGONOMETRIC)})  # sin(alpha): no angle
    named = [f"{symbol} in {units[symbol]!r}" for symbol in sorted(expression.free_symbols, key=str)
             if angles.get(symbol, 0) != 0 and units.get(symbol) is not None]
    return f" (from {', '.join(named)})" if named else ""


def _accepted(strict) -> tuple:
    """The angles a C, I or R constant may hold on a bond where its strict angle is ``strict``."""
    return tuple(dict.fromkeys((sympy.Integer(0), sympy.Integer(strict), sympy.Integer(2 * strict))))


def _options(dimension: Dimension | None, accepted) -> str:
    words = [shown(power) + (f" ({named_unit(dimension, int(power))})" if dimension is not None else "")
             for power in accepted]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " or " + words[-1]


def _report(graph: BondGraph, element, what: str, value, held, accepted, dimension: Dimension | None,
            on_shaft: bool, angles: Mapping[sympy.Symbol, sympy.Rational]) -> str:
    """The line for a constant ``value`` of ``element`` holding ``held`` where ``accepted`` are taken."""
    where = "on a shaft's bond" if on_shaft else f"on a bond that is not {_SHAFT}"
    if element.kind.is_two_port:
        where = f"on bonds that are not {_SHAFT}"
    unit = _single_unit(graph, value)
    if unit is not None and len(accepted) == 1 and (accepted[0] == 0 or held == 0):  # say what to write
        expected = named_unit(dimension or parse_unit_text(unit).dimension, int(accepted[0]))
        why = angle_problem(unit, expected, f"the {what} of {element.kind.value} {element.name!r}, {where},", accepted)
        return f"parameter {str(value)!r}: {why}"
    return (f"element {element.name!r}: {what} {value} holds {shown(held)} in its parameters' units"
            f"{_held_by(graph, value, angles)}, but {_a(element)} {where} takes {_options(dimension, accepted)}")


def _bond_angles(graph: BondGraph, units) -> dict[sympy.Symbol, sympy.Rational]:
    """The angles of each one-port's effort (none), flow (1 on a shaft) and state (a C's on a shaft: rad)."""
    angles = {}
    for element in graph.elements:
        if not element.kind.is_one_port:
            continue
        (bond,) = graph.bonds_of[element.name]
        if units[bond.index].effort is None:
            continue
        flow = sympy.Integer(1 if rotary(units[bond.index]) else 0)
        angles[effort_symbol(element.name)], angles[flow_symbol(element.name)] = sympy.Integer(0), flow
        if element.state:
            angles[make_symbol(element.state)] = flow if element.kind is ElementKind.C else sympy.Integer(0)
    return angles


def modulus_problems(graph: BondGraph, units, angles: Mapping[sympy.Symbol, sympy.Rational]) -> list[str]:
    """Each TF or GY between two bonds that are no shaft's whose modulus holds an angle.

    (Those on a shaft are :func:`ehspcs_sym.check.angle_problems`'.)  ``1/A_p`` with ``A_p`` in
    ``mm^2/rev`` is 2*pi from the area in ``mm^2``: a piston's area holds no angle.
    """
    problems = []
    for element in graph.elements:
        if not element.kind.is_two_port or element.value is None:
            continue
        bonds = [units[b.index] for b in graph.ports(element.name)]
        if any(b.effort is None or rotary(b) for b in bonds):
            continue
        try:
            held = angle_power(sympy.sympify(element.value), angles)
        except UnknownUnit:
            continue
        except AngleMismatch as exc:
            problems.append(f"element {element.name!r}: the angles of its modulus {element.value} do not add up "
                            f"({exc}), and {_a(element)} on bonds that are not {_SHAFT} takes none")
            continue
        if held != 0:
            problems.append(_report(graph, element, "modulus", element.value, held, (0,), None, False, angles))
    return problems


def _law_gain(element, law, held, flow) -> sympy.Rational:
    """The angle of the constant a law stands for (``C = q/e``, ``I = p/f``, ``R = e/f``), from that of its output."""
    if element.kind is ElementKind.R:
        return held - flow if law.output is LawOutput.EFFORT else -held
    return (flow if element.kind is ElementKind.C else 0) - held


def constant_problems(graph: BondGraph, units, angles: Mapping[sympy.Symbol, sympy.Rational],
                      skip: frozenset[str] = frozenset()) -> list[str]:
    """Each C, I or R constant or law, and each source's constant, holding another angle than its bond gives it.

    The strict angle of a constant is that of its bond: ``C = q/e`` holds the flow's angle, ``I = p/f``
    and ``R = e/f`` minus it (no angle off a shaft).  On a shaft the constant may also hold none (an inertia
    in ``kg*m^2``, a damping in ``N*m*s``, as datasheets write them) or twice the strict one (from the
    energy ``J*omega^2/2``: ``kg*m^2/rad^2``).  A law stands for the constant of its output over its
    input (:func:`_law_gain`).  The elements named in ``skip`` (whose dimension is wrong, which is said
    first) are not checked: an angle's advice assumes the dimension is right.
    """
    problems = []
    own = _bond_angles(graph, units)
    for element in graph.elements:
        if not element.kind.is_one_port or element.name in skip:
            continue
        (bond,) = graph.bonds_of[element.name]
        bond_units = units[bond.index]
        if bond_units.effort is None:
            continue
        on_shaft = rotary(bond_units)
        flow = sympy.Integer(1 if on_shaft else 0)
        if element.kind.is_source:
            what, value, accepted = ("effort", element.value, (0,)) if element.kind is ElementKind.SE else (
                "flow", element.value, (flow,))
            dimension = bond_units.effort if element.kind is ElementKind.SE else bond_units.flow
            if element.input:  # a speed input in Hz or 1/s is refused as the same constant is
                problems += _input_problem(graph, element, what, accepted, dimension, on_shaft, angles)
                continue
            if element.value is None or not sympy.sympify(element.value).free_symbols:
                continue  # a number (Sf 0) is not checked
            try:
                held = angle_power(sympy.sympify(value), angles)
            except (UnknownUnit, AngleMismatch):
                continue
            literal = literal_angle(sympy.sympify(value), held, accepted[0])  # 2*pi*n_p: n_p in 1/min, not rpm
            if literal == "twice":
                problems.append(twice_line(graph, element, what, value, held, angles))
                continue
            if held not in accepted and literal != "supplies":
                problems.append(_report(graph, element, what, value, held, accepted, dimension, on_shaft, angles))
            continue
        if element.kind not in _NAMES or element.law is None:
            continue
        e, f = bond_units.effort, bond_units.flow
        dimension = {ElementKind.C: f * TIME / e, ElementKind.I: e * TIME / f, ElementKind.R: e / f}[element.kind]
        accepted = _accepted(flow if element.kind is ElementKind.C else -flow)
        law = element.law
        try:
            if law.linear_value is not None:
                value, held = law.linear_value, angle_power(law.linear_value, angles)
            else:
                value = law.expression
                if on_shaft and not any(angles.get(symbol, 0) for symbol in value.free_symbols):
                    continue  # no angle written (k*x**3, k in N*m): SI's convention, as kg*m^2 for an inertia
                held = _law_gain(element, law, angle_power(law.expression, {**angles, **own}), flow)
        except UnknownUnit:
            continue
        except AngleMismatch as exc:
            if not on_shaft:  # on a shaft a law may mix the conventions (tanh(f/w) with w in 1/s)
                problems.append(f"element {element.name!r}: the angles of its {_what(element)} {value} do not add "
                                f"up ({exc}), and {_a(element)} on a bond that is not {_SHAFT} takes none")
            continue
        if held in accepted:
            problems += _clock_problem(graph, element, value, held, dimension, on_shaft)
            continue
        if law.linear_value is not None:
            what = _NAMES[element.kind]
            problems.append(_report(graph, element, what, value, held, accepted, dimension, on_shaft, angles))
        elif on_shaft:
            problems.append(f"element {element.name!r}: its {law.output.value} law {value} holds {shown(held)} as a "
                            f"{_NAMES[element.kind]} in its parameters' units{_held_by(graph, value, angles)}, but "
                            f"{_a(element)} on a shaft's bond takes {_options(dimension, accepted)}")
        else:
            problems.append(f"element {element.name!r}: its {law.output.value} law {value} holds "
                            f"{shown(angle_power(law.expression, {**angles, **own}))} in its parameters' units"
                            f"{_held_by(graph, value, angles)}, but the {law.output.value} of {_a(element)} on a bond "
                            f"that is not {_SHAFT} holds none")
    return problems


def _input_problem(graph: BondGraph, element, what: str, accepted, dimension: Dimension, on_shaft: bool,
                   angles: Mapping[sympy.Symbol, sympy.Rational]) -> list[str]:
    """The line for a source's input whose unit holds another angle than the source's constant would take.

    An input in ``Hz`` or ``1/s`` driving a shaft's Sf is a speed without its revolution, refused as a
    constant ``n_p`` in ``1/min`` and ``omega_max`` in ``Hz`` are (write ``rev/s`` or ``rad/s``).
    """
    unit = next((i.unit for i in graph.inputs if i.name == element.input), None)
    if unit is None or make_symbol(element.input) not in angles:
        return []
    where = "on a shaft's bond" if on_shaft else f"on a bond that is not {_SHAFT}"
    expected = named_unit(dimension, int(accepted[0]))
    why = angle_problem(unit, expected, f"the {what} of {element.kind.value} {element.name!r}, {where},", accepted)
    return [f"input {element.input!r}: {why}"] if why else []


def _clock_problem(graph: BondGraph, element, value, held, dimension: Dimension, on_shaft: bool) -> list[str]:
    """The line for a shaft's damping of one parameter in ``N*m*min`` or ``N*m/Hz`` (no angle, per minute)."""
    unit = _single_unit(graph, value)
    if not on_shaft or held != 0 or element.kind is not ElementKind.R or unit is None:
        return []
    why = clock_problem(unit, named_unit(dimension, -1), f"the resistance of R {element.name!r}, on a shaft's bond,")
    return [f"parameter {str(value)!r}: {why}"] if why else []


def _a(element) -> str:
    """``a TF``, ``an I``: the element's kind with its article."""
    kind = element.kind.value
    return f"{'an' if kind[0] in 'AEFHILMNORSX' else 'a'} {kind}"


def _what(element) -> str:
    return _NAMES[element.kind] if element.law.linear_value is not None else f"{element.law.output.value} law"
