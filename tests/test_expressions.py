"""The whitelist expression parser builds sympy expressions and refuses everything else."""

from __future__ import annotations

import re

import pytest
import sympy

from ehspcs_sym.model.expressions import ExpressionError, Scope, parse_expression

a, b = sympy.symbols("a b", real=True)
SCOPE = Scope({"a": a, "b": b}, {"R1"})


@pytest.mark.parametrize(
    "text, expected",
    [
        ("a + b", a + b),
        ("-a*b/2", -a * b / 2),
        ("a**2 - (b - 1)", a**2 - b + 1),
        ("sqrt(abs(a))*sign(b)", sympy.sqrt(sympy.Abs(a)) * sympy.sign(b)),
        ("exp(a) + tanh(b) + log(2)", sympy.exp(a) + sympy.tanh(b) + sympy.log(2)),
        ("1/a", 1 / a),
        ("1e-3*a", sympy.Float(1e-3) * a),
        (2.5, sympy.Float(2.5)),
        (3, sympy.Integer(3)),
    ],
)
def test_allowed_expressions(text, expected):
    assert sympy.simplify(parse_expression(text, SCOPE) - expected) == 0


def test_port_references_become_placeholders():
    result = parse_expression("f(R1)*abs(f(R1)) + e(R1)", SCOPE)
    assert {s.name for s in result.free_symbols} == {"f(R1)", "e(R1)"}


@pytest.mark.parametrize(
    "text, reason",
    [
        ("__import__('os').system('true')", "plain function names"),
        ("__import__('os')", "unknown function"),
        ("a.real", "Attribute is not allowed"),
        ("(lambda: 1)()", "plain function names"),
        ("'text'", "not a real number"),
        ("a if b else 1", "IfExp is not allowed"),
        ("[a, b]", "List is not allowed"),
        ("a[0]", "Subscript is not allowed"),
        ("a < b", "Compare is not allowed"),
        ("True", "not a real number"),
        ("1j", "not a real number"),
        ("2**1000", "exponent"),
        ("9**9**9", "exponent"),
        ("c + 1", "unknown name 'c'"),
        ("f(Q9)", "does not name an element"),
        ("e(a, b)", "takes one element name"),
        ("sqrt(a, b)", "takes 1 argument"),
        ("sqrt(x=a)", "no keyword"),
        ("a +", "cannot parse"),
        ("", "empty expression"),
        ("a/0", "divides by zero"),
        ("1e999", "not finite"),
        ("-(" * 100 + "a" + ")" * 100, "nested"),
        ("+".join(["a"] * 3000), "longer than"),
        ("a\x00", "control characters"),
        ("(" * 40 + "2" + "**2)" * 40, "does not fit a double"),  # left-nested tower: refused at 2**1024
        ("((9**9)**9)**9", "does not fit a double"),
        ("a**b**a", "symbolic power towers"),
        ("((a+1)**64)**64", "exponent 4096 is larger than 64"),
        ("+".join(f"{k + 2}**a" for k in range(9)), "symbolic exponent"),
        ("1e300*1e300*a", "does not fit a double"),
        ("a*1e-320", "does not fit a double"),
        ("a*exp(1000)", "exp(1000) does not fit a double"),
        ("a*10**-400", "exponent -400"),
        ("max(a, sqrt(-1))", "sqrt(-1) is not a real number"),
        ("min(a, log(-1))", "log(-1) is not a real number"),
        ("a*(-8)**(1/3)", "is not a real number"),
        ("+".join(["a*(1+b)"] * 150), "syntax nodes"),
        ("a + \u00e9", "non-ASCII"),
    ],
)
def test_refused_expressions(text, reason):
    with pytest.raises(ExpressionError, match=re.escape(reason)):
        parse_expression(text, SCOPE)


def test_non_string_values_are_refused():
    with pytest.raises(ExpressionError):
        parse_expression({"value": 1}, SCOPE)
    with pytest.raises(ExpressionError):
        parse_expression(float("nan"), SCOPE)


def test_a_left_nested_tower_is_refused_without_computing_it():
    """60 levels would be a number of 2**60 bits; the refusal comes at the step leaving the double range."""
    import time

    start = time.process_time()
    with pytest.raises(ExpressionError, match="does not fit a double"):
        parse_expression("(" * 59 + "2" + "**2)" * 59, SCOPE)
    assert time.process_time() - start < 2.0


@pytest.mark.parametrize("text", ["sign(a)*sqrt(abs(a))", "a/(a**2 + b**2)**(1/4)", "min(a, 2) + max(b, 0)", "a**b", "1e300*a", "exp(-1000)*a"])
def test_non_smooth_and_large_but_representable_expressions_are_accepted(text):
    assert parse_expression(text, SCOPE).free_symbols
