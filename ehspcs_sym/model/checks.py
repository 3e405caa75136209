"""Checks shared by the model reader and the code generators: names, free text, element values.

Names reach generated C, XML and file names, so they must be plain
identifiers; doc and unit strings reach comments and XML attributes, so they
must not carry comment delimiters or control characters; C, I and R
constants must be positive and finite, and fixed moduli non-zero; a
component's parameter has the sign its type declares (a piston area is
positive, a damping not negative: :func:`sign_problem`).
"""

from __future__ import annotations

import enum
import keyword
import math
import re
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass

import sympy

from ehspcs_sym.components.base import Sign
from ehspcs_sym.errors import ModelError, Problems, did_you_mean
from ehspcs_sym.graph import BondGraph, ElementKind, SignedValue, make_symbol
from ehspcs_sym.model.expressions import FUNCTIONS
from ehspcs_sym.units import range_problem

MAX_NAME_LENGTH = 64
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_C_KEYWORDS = frozenset(
    """auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef union
    unsigned void volatile while _Bool _Complex _Imaginary bool true false NULL main
    _Alignas _Alignof _Atomic _BitInt _Generic _Noreturn _Static_assert _Thread_local alignas alignof constexpr
    nullptr static_assert thread_local typeof typeof_unqual asm
    catch char8_t char16_t char32_t class concept consteval constinit const_cast co_await co_return co_yield
    decltype delete dynamic_cast explicit export friend mutable namespace new noexcept operator private
    protected public reinterpret_cast requires static_cast template this throw try typeid typename using
    virtual wchar_t and and_eq bitand bitor compl not not_eq or or_eq xor xor_eq""".split()
)
"""C99's keywords, C11/C23's and GNU C's (``typeof``, ``asm``: gcc's default mode, which an importer rebuilding
an FMU's sources may use), and C++'s with its alternative tokens (the headers declare ``extern "C"`` for C++;
``xor`` and the like are macros of ``<iso646.h>``): a parameter is a struct field, so a name among them does
not compile somewhere."""
_C_RESERVED = {"main": "the program's entry point", "NULL": "the null pointer"}
"""Names of C that are not keywords but must not be a struct field or function of the generated code."""
RESERVED = frozenset(FUNCTIONS) | {"e", "f"}
"""Names no parameter, input, state or output may take."""


MAX_TEXT_LENGTH = 500
MAX_ELEMENTS = 300_000
"""Elements of one model (after its components are expanded).

The pipeline's time and memory grow about linearly in the model size up to
here (README, "Model size": on the N-lump line, 40 000 states through
``inspect --json --sparse`` in well under 1 GiB); larger models are refused.
"""


def refuse_oversized(elements: object, source: str) -> None:
    """Raise ModelError for a model with more than :data:`MAX_ELEMENTS` elements."""
    if isinstance(elements, Mapping) and len(elements) > MAX_ELEMENTS:
        raise ModelError(
            f"{source}: {len(elements)} elements, more than the limit of {MAX_ELEMENTS} "
            "(the pipeline is linear up to it: see the README, model size)"
        )


def text_problem(text: str) -> str | None:
    """Why a doc or unit string is unsafe to carry into generated files, or None."""
    if len(text) > MAX_TEXT_LENGTH:
        return f"longer than {MAX_TEXT_LENGTH} characters"
    if any((ord(ch) < 32 and ch != "\t") or ord(ch) == 127 for ch in text):
        return "contains control characters"
    for marker in ("*/", "/*", "\\"):
        if marker in text:
            return f"contains {marker!r}, which generated C or XML must not carry"
    return None


def with_article(kind: ElementKind | str) -> str:
    """The kind with its article as the letters are spoken: ``an I``, ``an R``, ``an Se``, ``an MTF``, ``a C``, ``a TF``."""
    text = kind.value if isinstance(kind, ElementKind) else str(kind)
    return f"{'an' if text[:1] in 'AEFHILMNORSX' else 'a'} {text}"


def check_name(name: object, what: str) -> str | None:
    """Why ``name`` is not a usable identifier, or None if it is."""
    if not isinstance(name, str) or not _IDENTIFIER.match(name):
        shown = repr(name)[:40]
        return f"{what} {shown} is not an identifier (a letter or _, then letters, digits or _)"
    if len(name) > MAX_NAME_LENGTH:
        return f"{what} {name[:20]!r}... is longer than {MAX_NAME_LENGTH} characters"
    if name in _C_RESERVED:
        return f"{what} {name!r} is reserved in C ({_C_RESERVED[name]})"
    if keyword.iskeyword(name) or name in _C_KEYWORDS:
        return f"{what} {name!r} is a C, C++ or Python keyword"
    return None


class Requirement(str, enum.Enum):
    """What an element constant must be, besides a finite double (:func:`constant_rules`)."""

    POSITIVE = "positive"   # a capacitance, inertance or resistance
    NONZERO = "non-zero"    # a fixed TF or GY modulus
    FINITE = "finite"       # any other value (a source's)


@dataclass(frozen=True)
class ConstantRule:
    """One element constant and what it must be: the rule list of ``--set`` and of the generated ``params_check``."""

    element: str
    kind: ElementKind
    expression: sympy.Expr
    requirement: Requirement

    @property
    def what(self) -> str:
        """``capacitance``, ``inertance``, ``resistance``, ``modulus`` or ``value``."""
        return {ElementKind.C: "capacitance", ElementKind.I: "inertance", ElementKind.R: "resistance"}.get(
            self.kind, "modulus" if self.kind.is_two_port else "value")


def constant_rules(graph: BondGraph) -> tuple[ConstantRule, ...]:
    """The element constants a parameter set must keep usable, in element order.

    The linear value of a C, I or R (a law's, else the element's) is
    positive, a fixed TF or GY modulus non-zero (modulated ones, MTF and
    MGY, are checked with their laws), any other value (a source's) finite;
    each is a finite double.  A resistance may be 0 where causality makes it
    ``e = R*f`` (:func:`zero_resistance_problem`).  :func:`parameter_problems`
    (``--set``, the reader, a fit) evaluates these rules; the generated
    ``<prefix>_params_check`` prints them
    (:mod:`ehspcs_sym.codegen.parameter_rules`), so the two refuse the same values.
    """
    rules = []
    for element in graph.elements:
        expression = element.law.linear_value if element.law is not None else element.value
        if expression is None or element.kind in (ElementKind.MTF, ElementKind.MGY):
            continue
        if element.kind in (ElementKind.C, ElementKind.I, ElementKind.R):
            requirement = Requirement.POSITIVE
        else:
            requirement = Requirement.NONZERO if element.kind.is_two_port else Requirement.FINITE
        rules.append(ConstantRule(element.name, element.kind, sympy.sympify(expression), requirement))
    return tuple(rules)


def sign_problem(signed: SignedValue | Sequence[SignedValue], number: float) -> str | None:
    """Why the finite ``number`` is no value of the component parameter ``signed``, or None: the one sign rule.

    ``parameter 'A' (hydraulic_cylinder 'cylinder': effective piston area) must be positive, got -0.0002 m^2``;
    a value given as an expression of the model's parameters is named by it (``k_c = 1/R_c (...)``).  Several
    component parameters of one value (``p_relief`` of two relief valves) are one line naming each.  The
    reader and ``--set`` (:func:`parameter_problems`), a sweep's fast check
    (:func:`ehspcs_sym.sweep.values.compile_value_check`) and the generated ``params_check``
    (:mod:`ehspcs_sym.codegen.parameter_rules`) apply it.
    """
    claims = [signed] if isinstance(signed, SignedValue) else list(signed)
    broken = [c for c in claims if not Sign(c.sign).holds(number)]
    if not broken:
        return None
    first = broken[0]
    sign = Sign.POSITIVE if any(Sign(c.sign) is Sign.POSITIVE for c in broken) else Sign.NONNEGATIVE
    expression = first.expression
    what = f"parameter {str(expression)!r}" if expression.is_Symbol else f"{first.name} = {expression}"
    groups: dict[tuple[str, str], list[str]] = {}
    for claim in broken:
        names = groups.setdefault((claim.component_type, claim.doc), [])
        if repr(claim.component) not in names:
            names.append(repr(claim.component))
    whose = "; ".join(f"{kind} {' and '.join(names)}: {doc}" for (kind, doc), names in groups.items())
    return f"{what} ({whose}) {sign.phrase}, got {number:g} {first.unit}"


def _sign_problems(graph: BondGraph, parameter_values: Mapping[str, float], values: Mapping[sympy.Symbol, sympy.Expr],
                   numbers: dict, skipped: set[sympy.Symbol]) -> list[tuple[sympy.Expr, str]]:
    """``(expression, why)`` for each value of the graph's signed component parameters that breaks a sign.

    A value that is no finite double (``1/R_c`` at ``R_c = 0``) is left to the element constant it makes
    (its own message says why); one holding a ``skipped`` (swept) parameter or a name that is no parameter
    is not checked.  ``numbers`` is :func:`parameter_problems`'s evaluation of each distinct expression.
    """
    claims: dict[sympy.Expr, list[SignedValue]] = {}
    for signed in graph.signed:
        symbols = signed.expression.free_symbols
        if not symbols & skipped and symbols <= values.keys():
            claims.setdefault(signed.expression, []).append(signed)
    found = []
    for expression, group in claims.items():
        if expression.is_Symbol:
            number = parameter_values[expression.name]  # the value itself: nothing to evaluate
        else:
            if expression not in numbers:
                numbers[expression] = double_value(expression.xreplace(values))
            value, fault = numbers[expression]
            if fault is not None:
                continue
            number = value.real
        if (why := sign_problem(group, number)) is not None:
            found.append((expression, why))
    return found


def value_problems(graph: BondGraph, varying: Collection[str] = ()) -> list[str]:
    """:func:`parameter_problems` for the parameter values in ``graph``."""
    return parameter_problems(graph, graph.parameter_values, varying)


def parameter_problems(graph: BondGraph, parameter_values: Mapping[str, float], varying: Collection[str] = ()) -> list[str]:
    """Problems with the numbers of C/I/R constants and TF/GY moduli for one parameter set.

    A constant that involves a ``varying`` parameter is not checked (a
    sweep checks it at each point, with that point's value).

    A drive limit (``i_max``, ``omega_max``) must be positive and finite
    (:func:`ehspcs_sym.drive_limits.limit_value_problem`).
    A capacitance, inertance or resistance must be positive and finite, a
    fixed modulus non-zero and finite, every value a finite double.  A
    resistance may be 0 where the causality assigned makes it ``e = R*f``
    (:func:`zero_resistance_problem`): an undamped element divides nothing.
    A component's parameter has the sign its type declares (:func:`sign_problem`):
    said before the element constants, and an element constant of the same
    component that holds a parameter so refused is not said again (a mass
    of -150 kg is one line, the mass's, not also the inertance's).
    The laws given as ``effort =`` / ``flow =`` are checked at an operating
    point by :func:`ehspcs_sym.laws.law_problems`.
    """
    problems = [f"parameter {n!r}: value {v!r} is not finite" for n, v in parameter_values.items() if not math.isfinite(v)]
    if problems:
        return problems
    from ehspcs_sym.drive_limits import limit_value_problem  # the drive limits' one rule (it imports the units only)

    problems = [f"parameter {n!r} = {v!r}: {why}" for n, v in parameter_values.items()
                if n not in varying and (why := limit_value_problem(n, v)) is not None]
    values = {make_symbol(name): sympy.Float(value) for name, value in parameter_values.items()}
    numbers: dict[sympy.Expr, complex | None] = {}  # each distinct value evaluated once (a line: one C, I, R each)
    skipped = {make_symbol(name) for name in varying}
    signs = _sign_problems(graph, parameter_values, values, numbers, skipped)
    problems += [why for _, why in signs]
    said: dict[str, set[sympy.Symbol]] = {}  # per component, the parameters whose sign was refused
    for signed in graph.signed:
        if any(signed.expression == expression for expression, _ in signs):
            said.setdefault(signed.component, set()).update(signed.expression.free_symbols)
    for rule in constant_rules(graph):
        expression = rule.expression
        if expression.free_symbols & skipped:
            continue
        if expression.free_symbols & said.get(graph.element[rule.element].component, set()):
            continue  # its component's own sign rule said it
        if expression not in numbers:
            numbers[expression] = double_value(expression.xreplace(values))
        number, fault = numbers[expression]
        if fault is not None:
            problems.append(f"element {rule.element!r}: value {expression}{fault}")
        elif rule.kind is ElementKind.R and number.real == 0 and number.imag == 0:
            if (why := zero_resistance_problem(graph, rule.element)) is not None:
                problems.append(f"element {rule.element!r}: {why}")
        elif rule.requirement is Requirement.POSITIVE and number.real <= 0:
            if rule.kind is ElementKind.R and zero_resistance_problem(graph, rule.element) is None:  # 0 allowed
                problems.append(f"element {rule.element!r}: resistance must be not negative (0 allowed: it sets its "
                                f"effort, e = R*f), got {number.real:g}")
            else:
                problems.append(f"element {rule.element!r}: {rule.what} must be positive, got {number.real:g}")
        elif rule.requirement is Requirement.NONZERO and number.real == 0:
            problems.append(f"element {rule.element!r}: modulus must be non-zero")
    return problems


def zero_resistance_problem(graph: BondGraph, name: str) -> str | None:
    """Why the linear resistor ``name`` may not have the value 0, or None when it may.

    In resistance causality (the resistor sets its bond's effort, ``e = R*f``)
    a zero resistance is a lossless element and divides nothing.  In
    conductance causality (``f = e/R``) it divides by zero.  Where causality
    cannot be assigned, 0 is refused (the assignment's own error follows).
    """
    from ehspcs_sym.causality import assign_causality  # only a zero resistance needs the causality
    from ehspcs_sym.errors import CausalityError

    try:
        causal = assign_causality(graph)
    except (CausalityError, ModelError):
        return "resistance must be positive, got 0"
    (bond,) = graph.bonds_of[name]
    if causal.effort_setter(bond) == name:
        return None
    return ("resistance 0 divides by zero: the causality assigned gives it conductance causality (f = e/R); "
            "a zero resistance is allowed only where it sets its effort (e = R*f)")


def double_value(value: sympy.Expr) -> tuple[complex | None, str | None]:
    """``value`` (an expression of numbers) as a double, or None and why it is not one.

    The expression is evaluated by sympy, whose floats have an unbounded
    exponent, so a value beyond the double range is told from one that is
    infinite: ``R**2`` at ``R = 1e200`` is 1e400, which *overflows*, and
    ``C**3`` at ``C = 1e-120`` is 1e-360, which *underflows* to 0 (not a 0
    the model wrote).  The reason starts with what follows the expression in a
    message (" = 1e+400 overflows the double range ...").
    """
    try:
        number = complex(value)
    except (TypeError, ValueError, OverflowError):
        return None, " does not evaluate to a number"
    if value.has(sympy.zoo):  # sympy's complex infinity: what 1/0 gives
        return None, " divides by zero (the value is infinite)"
    if value.has(sympy.nan):
        return None, " is undefined (0/0, or infinity minus infinity)"
    if value.has(sympy.oo, -sympy.oo):
        return None, " is infinite"
    finite = bool(value.is_finite)
    if number.imag != 0 or value.is_real is False or not (finite or math.isfinite(number.real)):
        return None, f" = {str(value)[:60]} is not a finite real number"
    exact = _shown(value)
    if not math.isfinite(number.real):
        return None, f"{exact} overflows the double range (|value| above 1.8e308)"
    if number.real == 0 and value.is_zero is False:
        return None, f"{exact} underflows to 0 in double precision (|value| below 4.9e-324; it is not a 0 of the model)"
    return number, None


def _shown(value: sympy.Expr) -> str:
    """`` = 1e+400`` for a value outside the double range (nothing when its exponent is absurd)."""
    import mpmath

    try:
        text = mpmath.nstr(sympy.Float(value)._to_mpmath(53), 3)
    except (TypeError, ValueError, AttributeError):
        return ""
    return f" = {text}" if len(text) < 16 else ""


def override_parameters(graph: BondGraph, values: Mapping[str, float], varying: Collection[str] = (),
                        given: str = "--set") -> BondGraph:
    """``graph`` with some parameter values replaced (the CLI's ``--set``).

    The constants and stated energies that involve a ``varying`` parameter
    are left unchecked: a sweep checks them at each point, whose values
    replace the ``varying`` ones (the fixed values alone are refused only
    where no point's values can change the verdict).  ``given`` names where
    the values came from in a refusal (a sweep's point: its ``--grid`` or
    ``--sample`` values, not ``--set``).

    Raises
    ------
    ModelError
        For an unknown name, a non-finite value, or values that make a C, I
        or R constant non-positive or a modulus zero.
    """
    problems = Problems(graph.source)
    known = {p.name for p in graph.parameters}
    for name, value in values.items():
        if name not in known:
            valid = f"valid: {', '.join(sorted(known))}" if known else "the model has no parameters"
            problems.add(f"{given} {name}", f"not a parameter{did_you_mean(name, known)} ({valid})")
        elif (why := range_problem(value)) is not None:
            problems.add(f"{given} {name}", f"value {value!r} {why}")
    problems.raise_if_any()
    updated = graph.with_parameter_values(dict(values))
    for problem in value_problems(updated, varying):
        problems.add(given, problem)
    for where, problem in stated_energy_problems(updated, set(values), varying):
        problems.add(where, problem)
    problems.raise_if_any()
    return updated


def stated_energy_problems(graph: BondGraph, changed: set[str], varying: Collection[str] = ()) -> list[tuple[str, str]]:
    """``(where, why)`` for each stated stored energy (``energy = "..."`` beside a C's or I's law) that is no
    longer its law's integral at ``graph``'s values, where a ``changed`` parameter enters its law or energy.

    The reader checks ``d energy / d state = law`` at the file's values
    (:func:`~ehspcs_sym.model.format.energy_problem`); an energy that is the
    law's integral there need not be at others (a saturating spring's with its
    limit made negative), and every stored energy, balance and stage of a run
    would then be wrong.
    """
    from ehspcs_sym.model.format import energy_problem  # the reader's own check (it imports this module)

    changed_symbols = {make_symbol(name) for name in changed}
    varying_symbols = {make_symbol(name) for name in varying}
    numbers = {make_symbol(name): value for name, value in graph.parameter_values.items()}
    found = []
    for element in graph.elements:
        law = element.law
        if law is None or law.energy is None or not (law.energy.free_symbols | law.expression.free_symbols) & changed_symbols:
            continue
        if (law.energy.free_symbols | law.expression.free_symbols) & varying_symbols:
            continue
        why = energy_problem(law.energy, law.expression, make_symbol(element.state), numbers)
        if why is not None:
            found.append((f"--set: element {element.name!r}", why))
    return found
