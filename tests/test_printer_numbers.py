"""The C printer writes every number as the value sympy means, and the build refuses a truncated one.

gcc reads an integer constant beyond 64 bits truncated, with only a warning
(``integer constant is too large for its type``): a model whose decimal
literals meet a merged storage has integers like
9869604401089357120529513782849 in its exact coefficients, and the generated
C then computed other numbers than the numpy path.  Each number is printed
into a C function of ``x``, compiled with strict warnings as errors, and the
value the C computes at ``x = 1`` must be the double nearest to the exact
number (Python's ``float`` of an ``int`` or a ``Fraction`` rounds correctly;
a number symbol is evaluated to 30 digits by mpmath first).
"""

from __future__ import annotations

import ctypes
import subprocess
from fractions import Fraction

import casadi
import pytest
import sympy

from ehspcs_sym.codegen.build import compile_shared, compiler
from ehspcs_sym.codegen.casadi_functions import to_casadi
from ehspcs_sym.codegen.printer import CPrinter
from ehspcs_sym.errors import CodegenError

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-fPIC", "-shared"]
X = sympy.Symbol("x", real=True)

INTEGERS = [0, 1, -1, 2**31 - 1, 2**31, -(2**31), 2**32 + 1, 2**53 - 1, 2**53, -(2**53), 2**53 + 1, 2**53 + 3,
            2**63 - 1, 2**63, -(2**63), 2**64 + 1, 10**30, -(10**30), 9869604401089357120529513782849]
RATIONALS = [Fraction(1, 3), Fraction(-7, 9), Fraction(2**53 + 1, 3), Fraction(1, 2**53 + 1), Fraction(10**30 + 7, 10**29),
             Fraction(-1, 10**30), Fraction(152415787526596567801, 100000000000000000000), Fraction(3, 2**63 + 5)]
NUMBER_SYMBOLS = [sympy.pi, sympy.E, sympy.EulerGamma, sympy.GoldenRatio, sympy.Catalan, sympy.TribonacciConstant]


def _exact(value) -> sympy.Expr:
    return sympy.Rational(value.numerator, value.denominator) if isinstance(value, Fraction) else sympy.Integer(value)


def _cases() -> list[tuple[str, sympy.Expr, float]]:
    """(label, expression of x, the double the C must compute at x = 1)."""
    cases = [(f"integer {n}", _exact(n) * X, float(n)) for n in INTEGERS]
    cases += [(f"integer {n} alone", _exact(n), float(n)) for n in INTEGERS]
    cases += [(f"rational {r}", _exact(r) * X, float(r)) for r in RATIONALS]
    cases += [(f"rational {r} alone", _exact(r), float(r)) for r in RATIONALS]
    cases += [(f"{c}", c * X, float(sympy.N(c, 30))) for c in NUMBER_SYMBOLS]
    cases += [(f"{c} alone", c, float(sympy.N(c, 30))) for c in NUMBER_SYMBOLS]
    cases += [("atan(1) = pi/4", sympy.atan(1) * X, float(sympy.N(sympy.pi / 4, 30))),
              ("sqrt of a big integer", sympy.sqrt(sympy.Integer(10**40)) * X, 1e20),
              ("big integer over x", sympy.Integer(10**30) / X, 1e30),
              ("big integer power", X ** sympy.Integer(2**60) * sympy.Integer(10**25), 1e25),
              # products sympy did not fold (C would compute 3/2 = 1 and overflow 65536*65536 as int)
              ("unevaluated 3/2", sympy.Mul(3, sympy.Pow(2, -1, evaluate=False), evaluate=False), 1.5),
              ("unevaluated 3/2 x", sympy.Mul(3, X, sympy.Pow(2, -1, evaluate=False), evaluate=False), 1.5),
              ("unevaluated 65536*65536 x", sympy.Mul(65536, 65536, X, evaluate=False), 2.0**32),
              ("unevaluated x/2**2", sympy.Mul(X, sympy.Pow(2, -2, evaluate=False), evaluate=False), 0.25)]
    return cases


@pytest.fixture(scope="module")
def compiled_cases(tmp_path_factory):
    """Every case printed as ``double case<k>(double x)`` in one C file, compiled with -Wall -Wextra -Werror -pedantic."""
    cases = _cases()
    printer = CPrinter({X: "x"})
    body = "#include <math.h>\n" + "".join(f"double case{k}(double x);\ndouble case{k}(double x) {{ (void)x; return {printer.expression(e)}; }}\n"
                   for k, (_, e, _) in enumerate(cases))
    folder = tmp_path_factory.mktemp("numbers")
    (folder / "numbers.c").write_text(body)
    result = subprocess.run([*compiler(), *STRICT, "numbers.c", "-o", "libnumbers.so", "-lm"], cwd=folder, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[:2000]
    library = ctypes.CDLL(str(folder / "libnumbers.so"))
    functions = []
    for k in range(len(cases)):
        function = getattr(library, f"case{k}")
        function.argtypes, function.restype = [ctypes.c_double], ctypes.c_double
        functions.append(function)
    return cases, functions, body


def test_every_number_compiles_to_the_nearest_double(compiled_cases):
    """Integers around 2**31, 2**53, 2**63 and 10**30 (both signs), rationals with parts beyond 2**53
    and the number symbols sympy folds constants to: the C value is the nearest double, bit for bit."""
    cases, functions, _ = compiled_cases
    wrong = [(label, function(1.0), expected) for (label, _, expected), function in zip(cases, functions)
             if function(1.0) != expected]
    assert not wrong, wrong


def test_integers_a_double_holds_exactly_stay_integers(compiled_cases):
    """Up to 2**53 an integer is printed as written (exact as a C integer and as a double); beyond, never."""
    printer = CPrinter({X: "x"})
    assert printer.expression(sympy.Integer(2**53) * X) == f"{2**53}*x"
    assert printer.expression(sympy.Integer(-(2**31)) * X) == f"-{2**31}*x"
    assert printer.expression(sympy.Rational(1, 3) * X) == "(1.0/3.0)*x"
    _, _, body = compiled_cases
    for n in INTEGERS + [r.numerator for r in RATIONALS] + [r.denominator for r in RATIONALS]:
        if abs(n) > 2**53:
            assert str(abs(n)) not in body, n
    assert "const" not in body  # sympy's own way with pi: a 'const double pi = ...;' line inside the expression


def test_a_number_beyond_a_double_is_refused():
    printer = CPrinter({X: "x"})
    for number in (sympy.Integer(10**400), sympy.Rational(1, 10**400), sympy.Rational(10**400, 3), sympy.Float("1e400")):
        with pytest.raises(CodegenError, match="beyond the range of a double"):
            printer.expression(number * X)


@pytest.mark.parametrize("source, words", [
    ("double f(double x);\ndouble f(double x) { return 9869604401089357120529513782849*x; }\n", "integer constant is too large"),
    ("double f(double x);\ndouble f(double x) { return 18446744073709551615*x; }\n", "so large that it is unsigned"),
    ("double f(void);\ndouble f(void) { return 1e400; }\n", "exceeds range"),
])
def test_the_build_refuses_a_number_the_compiler_would_change(tmp_path, source, words):
    """A printer slip fails the build loudly, in one line naming the file, instead of a silently truncated constant."""
    with pytest.raises(CodegenError, match=words) as caught:
        compile_shared({"slip.c": source}, tmp_path / "libslip.so")
    message = str(caught.value)
    assert "\n" not in message and message.startswith("C compiler failed: slip.c:") and str(tmp_path) not in message
    assert not (tmp_path / "libslip.so").exists()


def test_casadi_reads_the_same_doubles():
    """The CasADi translation of the same numbers (CasADi prints its own C from these doubles)."""
    x = casadi.SX.sym("x")
    expected = [(e, value) for _, e, value in _cases()]
    function = casadi.Function("numbers", [x], [casadi.vertcat(*(to_casadi(e, {X: x}) for e, _ in expected))])
    computed = [float(v) for v in casadi.DM(function(1.0)).full().ravel()]
    wrong = [(e, c, v) for (e, v), c in zip(expected, computed) if c != v]
    assert not wrong, wrong
