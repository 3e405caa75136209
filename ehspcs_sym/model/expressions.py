"""Whitelist parser for the expressions in model files.

Model files are data, never code: an expression is parsed with Python's
:mod:`ast` (which only builds a syntax tree, it runs nothing) and every node
is checked against a short whitelist before a sympy expression is built from
it.  Allowed: numbers, names of the model, ``+ - * / **``, parentheses, the
functions in :data:`FUNCTIONS`, the constants in :data:`CONSTANTS` (``pi``;
a parameter, input or state of the model named the same is what the name
means in that model), and ``e(X)`` / ``f(X)`` for the effort / flow
of element ``X`` where the context permits.  Nothing is passed to ``eval`` or
``sympify``.

Every expression has a budget, checked while it is built so that nothing
large is ever computed: at most :data:`MAX_LENGTH` characters and
:data:`MAX_NODES` syntax nodes nested at most :data:`MAX_DEPTH` deep; a
numeric exponent at most :data:`MAX_EXPONENT` in size, also after sympy has
combined nested powers (``(a**64)**64`` is ``a**4096``); a power of two
numbers must fit a double (so the left-nested tower ``((2**2)**2)**...``
stops at the step that would leave the double range instead of computing a
number of millions of digits); at most :data:`MAX_SYMBOLIC_POWERS` powers
with a non-numeric exponent, stacked at most two high (``a**b`` but not
``a**b**c``).  Every constant must be a finite, real double: ``1e300*1e300``,
``sqrt(-1)``, ``log(-1)`` or ``min(a, sqrt(-1))`` are refused.  Decimal literals are exact
rationals (``0.1`` is 1/10), so derived coefficients cancel exactly.
"""

from __future__ import annotations

import ast
import math
import sys
from collections.abc import Callable, Container, Mapping
from dataclasses import dataclass, field

import sympy

from ehspcs_sym.graph import effort_symbol, flow_symbol
from ehspcs_sym.numbers import DECIMAL
from ehspcs_sym.units import range_problem, resolve_name

MAX_LENGTH = 4000
MAX_DEPTH = 60
MAX_EXPONENT = 64
MAX_NODES = 1000
MAX_SYMBOLIC_POWERS = 8
DOUBLE_MAX_LOG10 = math.log10(sys.float_info.max)

FUNCTIONS: Mapping[str, tuple[Callable[..., sympy.Expr], int]] = {
    "sqrt": (sympy.sqrt, 1),
    "abs": (sympy.Abs, 1),
    "sign": (sympy.sign, 1),
    "exp": (sympy.exp, 1),
    "log": (sympy.log, 1),
    "tanh": (sympy.tanh, 1),
    "sin": (sympy.sin, 1),
    "cos": (sympy.cos, 1),
    "atan": (sympy.atan, 1),
    "min": (sympy.Min, 2),
    "max": (sympy.Max, 2),
}
"""Functions an expression may call, with their argument counts."""

PORT_FUNCTIONS = {"e": effort_symbol, "f": flow_symbol}

CONSTANTS: Mapping[str, sympy.Expr] = {"pi": sympy.pi}
"""Named constants, exact (``lead/(2*pi)``); a model's own name ``pi`` takes precedence, so
a file that declared one before the constant existed keeps its meaning."""

_BINARY = {
    ast.Add: lambda a, b: a + b,
    ast.Sub: lambda a, b: a - b,
    ast.Mult: lambda a, b: a * b,
    ast.Div: lambda a, b: a / b,
    ast.Pow: lambda a, b: a**b,
}


class ExpressionError(ValueError):
    """An expression is not in the whitelist; the message says where."""


@dataclass(frozen=True)
class Scope:
    """What names an expression may use.

    Attributes
    ----------
    symbols
        Names usable bare (parameters, inputs, states), mapped to symbols.
    elements
        Element names usable inside ``e(...)`` and ``f(...)``; empty to
        forbid port references.
    """

    symbols: Mapping[str, sympy.Symbol]
    elements: Container[str] = field(default_factory=frozenset)


def parse_expression(text: object, scope: Scope) -> sympy.Expr:
    """Parse one model-file expression into a sympy expression.

    Parameters
    ----------
    text
        A number or the expression's source text.
    scope
        The names it may refer to.

    Returns
    -------
    sympy.Expr

    Raises
    ------
    ExpressionError
        With a one-line reason: syntax, a forbidden construct, an unknown
        name, a non-finite number, an oversized exponent or nesting.
    """
    if isinstance(text, bool):
        raise ExpressionError("expected a number or an expression, got a boolean")
    if isinstance(text, (int, float)):
        return _number(text)
    if not isinstance(text, str):
        raise ExpressionError(f"expected a number or an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    if not text.strip():
        raise ExpressionError("empty expression")
    if not text.isascii() or any(ch < " " and ch not in "\t" for ch in text):
        raise ExpressionError("expression contains non-ASCII or control characters")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, ValueError, RecursionError, MemoryError) as exc:
        reason = getattr(exc, "msg", None) or type(exc).__name__
        raise ExpressionError(f"cannot parse {text.strip()!r}: {reason}") from None
    nodes = sum(1 for _ in ast.walk(tree))
    if nodes > MAX_NODES:
        raise ExpressionError(f"expression has {nodes} syntax nodes, more than the budget of {MAX_NODES}")
    try:
        result = _Builder(scope, text.strip()).build(tree.body, 0)
    except RecursionError:
        raise ExpressionError("expression nested too deeply") from None
    if result.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise ExpressionError(f"{text.strip()!r} divides by zero or is not finite")
    _check_budget(result, text.strip())
    return result


def _check_budget(result: sympy.Expr, text: str) -> None:
    """Refuse what the node-by-node checks cannot see: combined exponents, symbolic towers, constants."""
    symbolic_powers = 0
    for node in sympy.preorder_traversal(result):
        if node.is_Number and not _fits_double(node):
            raise ExpressionError(f"{text[:60]!r}: the constant {_short(node)} does not fit a double")
        if not node.is_Pow:
            continue
        exponent = node.exp
        if exponent.is_Number and abs(exponent) > MAX_EXPONENT:
            raise ExpressionError(f"{text[:60]!r}: exponent {_short(exponent)} is larger than {MAX_EXPONENT}")
        if not exponent.is_Number:
            symbolic_powers += 1
            if any(p.is_Pow and not p.exp.is_Number for p in sympy.preorder_traversal(exponent)):
                raise ExpressionError(f"{text[:60]!r}: symbolic power towers (a**b**c) are not allowed")
    if symbolic_powers > MAX_SYMBOLIC_POWERS:
        raise ExpressionError(f"{text[:60]!r}: more than {MAX_SYMBOLIC_POWERS} powers with a symbolic exponent")


def _fits_double(number: sympy.Number) -> bool:
    """Whether a sympy number is a finite double, and non-zero if it is non-zero."""
    if number.is_zero:
        return True
    magnitude = abs(number)
    if magnitude.is_Rational:
        digits = math.log10(magnitude.p) - math.log10(magnitude.q) if magnitude.q != 1 else math.log10(magnitude.p)
    else:
        digits = float(sympy.log(magnitude, 10))
    return -307.0 < digits < DOUBLE_MAX_LOG10


def _short(number: sympy.Expr) -> str:
    text = str(number)
    if len(text) > 30 and number.is_Rational:  # an exact decimal literal such as 1e-320: said with 6 digits
        return str(sympy.Float(number, 6))
    return text if len(text) <= 30 else f"{text[:12]}...({len(text)} characters)"


def _check_numeric_power(base: sympy.Expr, exponent: sympy.Expr) -> None:
    """A power of two numbers must stay within the double range (checked before computing it)."""
    if not (base.is_Number and exponent.is_Number) or base.is_zero or abs(base) == 1:
        return
    digits = float(exponent) * float(sympy.log(abs(base), 10))
    if abs(digits) >= DOUBLE_MAX_LOG10:
        raise ExpressionError(f"{_short(base)}**{_short(exponent)} does not fit a double")


def _refuse_complex(result: sympy.Expr, what: str | Callable[[], str]) -> sympy.Expr:
    """``result`` if it is real (and, when it is a number, a finite double); refused otherwise.

    ``what`` names it in the refusal: a string, or a function giving one, called only to refuse (printing the
    operands of every node of every expression took a tenth of the rig's model reading)."""
    def refused(why: str) -> ExpressionError:
        return ExpressionError(f"{what() if callable(what) else what} {why}")

    if result.has(sympy.I):
        raise refused("is not a real number")
    if result.is_number and not result.is_Number:
        try:
            value = complex(result.evalf(20))
        except (TypeError, ValueError, OverflowError):
            raise refused("does not evaluate to a number") from None
        if value.imag != 0:
            raise refused("is not a real number")
        if not math.isfinite(value.real) or (value.real != 0 and abs(value.real) < sys.float_info.min):
            raise refused("does not fit a double")
    return result


def _number(value: int | float, written: str | None = None) -> sympy.Expr:
    """An exact sympy number for a literal: a decimal literal is the rational number it writes.

    ``17.0`` is 17 and ``1e-3`` is 1/1000 (read from the shortest decimal that
    round-trips the double, which is the literal as written for any literal of at
    most 17 significant digits), so that derived coefficients cancel exactly: a
    floating-point literal left a remainder of about 2**-50 of a term where two
    merged storages' terms cancel, which at magnitudes 1e14 apart flipped the sign
    of an eigenvalue.  Its double is the literal's double (both correctly rounded
    from the same decimal).
    """
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ExpressionError(f"number {value!r} is not finite")
        written = getattr(value, "text", written)  # a TOML number keeps its text when it left the range
        if value == 0 and written and (why := range_problem(written)) is not None:
            raise ExpressionError(f"number {written} {why}")  # not the 0 it rounds to
        return sympy.Rational(repr(value))
    if abs(value) > 10**18:
        raise ExpressionError("integer literal too large")
    return sympy.Integer(value)


class _Builder:
    """Walks a checked syntax tree and builds the sympy expression."""

    def __init__(self, scope: Scope, source: str = ""):
        self.scope = scope
        self.source = source  # the text, for a literal as written (1e-400, which Python reads as 0.0)

    def build(self, node: ast.AST, depth: int) -> sympy.Expr:
        if depth > MAX_DEPTH:
            raise ExpressionError(f"expression nested deeper than {MAX_DEPTH} levels")
        if isinstance(node, ast.Constant):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                raise ExpressionError(f"literal {node.value!r} is not a real number")
            written = ast.get_source_segment(self.source, node)
            if written is not None and not DECIMAL.fullmatch(written):  # Python reads 1_0 as 10 and 0x10 as 16
                raise ExpressionError(f"number {written!r} is not a decimal number (write it such as 1.5 or 2e-3)")
            return _number(node.value, written)
        if isinstance(node, ast.Name):
            return self._name(node.id)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            operand = self.build(node.operand, depth + 1)
            return -operand if isinstance(node.op, ast.USub) else operand
        if isinstance(node, ast.BinOp) and type(node.op) in _BINARY:
            left = self.build(node.left, depth + 1)
            right = self.build(node.right, depth + 1)
            if not isinstance(node.op, ast.Pow):
                return _refuse_complex(_BINARY[type(node.op)](left, right), "a constant")
            if right.is_Number and abs(right) > MAX_EXPONENT:
                raise ExpressionError(f"exponent {_short(right)} is larger than {MAX_EXPONENT} in size")
            _check_numeric_power(left, right)
            return _refuse_complex(left**right, lambda: f"({_short(left)})**({_short(right)})")
        if isinstance(node, ast.Call):
            return self._call(node, depth)
        raise ExpressionError(f"{type(node).__name__} is not allowed in an expression")

    def _name(self, name: str) -> sympy.Expr:
        symbol = self.scope.symbols.get(name, CONSTANTS.get(name))
        if symbol is None:
            known = sorted({*self.scope.symbols, *CONSTANTS})
            hint = ", ".join(known[:12]) + (", ..." if len(known) > 12 else "")
            unit = "" if resolve_name(name) is None else (
                f"; if {name!r} is meant as a unit: expressions take none, give a parameter its value and unit")
            raise ExpressionError(f"unknown name {name!r} (known: {hint or 'none'}){unit}")
        return symbol

    def _call(self, node: ast.Call, depth: int) -> sympy.Expr:
        if not isinstance(node.func, ast.Name):
            raise ExpressionError("only plain function names may be called")
        name = node.func.id
        if node.keywords:
            raise ExpressionError(f"{name}() takes no keyword arguments")
        if name in PORT_FUNCTIONS:
            return self._port(name, node.args)
        if name not in FUNCTIONS:
            raise ExpressionError(f"unknown function {name!r} (allowed: {', '.join(FUNCTIONS)}, e, f)")
        function, arity = FUNCTIONS[name]
        if len(node.args) != arity:
            raise ExpressionError(f"{name}() takes {arity} argument{'s' * (arity > 1)}")
        arguments = [self.build(arg, depth + 1) for arg in node.args]
        for argument in arguments:
            _refuse_complex(argument, lambda: f"the argument {_short(argument)} of {name}()")
        try:
            result = function(*arguments)
        except (TypeError, ValueError) as exc:
            raise ExpressionError(f"{name}() of {', '.join(map(_short, arguments))}: {exc}") from None
        return _refuse_complex(result, lambda: f"{name}({', '.join(map(_short, arguments))})")

    def _port(self, name: str, args: list[ast.expr]) -> sympy.Expr:
        if len(args) != 1 or not isinstance(args[0], ast.Name):
            raise ExpressionError(f"{name}() takes one element name")
        element = args[0].id
        if element not in self.scope.elements:
            raise ExpressionError(f"{name}({element}) does not name an element usable here")
        return PORT_FUNCTIONS[name](element)
