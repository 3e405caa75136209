"""``log(cosh(z))`` as one function, evaluated without overflow by every backend.

The energy of a saturating spring ``k*tanh(x/x0)`` is ``k*x0*log(cosh(x/x0))``;
``cosh`` overflows a double for ``|z| > 710`` (a screw axis with ``x0 = 1e-6``
reaches that at a millimetre), and ``log(1 - tanh(z)**2)`` goes to ``log(0)``
sooner.  :class:`log_cosh` keeps the exact function for sympy (its
derivative is ``tanh``, it is 0 at 0, real and even) and is evaluated as

* ``log1p(2*sinh(z/2)**2)`` for ``|z| < 20`` (exact: ``cosh z - 1 =
  2 sinh(z/2)**2``, and accurate to the last digits at small ``z``, where
  ``log(cosh z)`` rounds ``cosh z`` to 1),
* ``|z| - log(2) + log1p(exp(-2|z|))`` beyond (no overflow),

by numpy and ``math`` (``sympy.lambdify``, through :attr:`log_cosh._imp_`),
the C printer (:func:`c_source`) and CasADi (:func:`casadi_value`).  mpmath
and ``evalf`` take ``log(cosh(z))`` at their own precision (their exponent
range does not overflow).
"""

from __future__ import annotations

import math

import sympy

SMALL = 20.0
"""Below this ``|z|``, ``log1p(2*sinh(z/2)**2)``; from it on, ``|z| - log 2 + log1p(exp(-2|z|))``."""

LOG_2 = "0.69314718055994531"
"""``log(2)`` as a 17-digit C literal."""


def _value(z):
    """The numeric ``log(cosh(z))`` of a float, a numpy array or an mpmath number."""
    if type(z).__module__.startswith("mpmath"):
        import mpmath

        return mpmath.log(mpmath.cosh(z))
    import numpy as np  # here: deriving a model needs no numpy

    array = np.asarray(z, dtype=float)
    size = np.abs(array)
    small = size < SMALL
    with np.errstate(over="ignore", under="ignore"):  # exp(-2|z|) underflows to 0 harmlessly
        large = size - math.log(2.0) + np.log1p(np.exp(-2.0 * size))
    near = np.log1p(2.0 * np.sinh(0.5 * np.where(small, array, 0.0)) ** 2)
    result = np.where(small, near, large)
    return float(result) if result.ndim == 0 and not isinstance(z, np.ndarray) else result


class log_cosh(sympy.Function):  # noqa: N801 (sympy's own function names are lower case)
    """``log(cosh(z))``: derivative ``tanh(z)``, 0 at 0, even, real and non-negative for a real ``z``."""

    nargs = 1
    _imp_ = staticmethod(_value)  # what sympy.lambdify calls, for every module it is given

    @classmethod
    def eval(cls, z):
        if z.is_zero:
            return sympy.Integer(0)
        if z.is_Float:
            return sympy.log(sympy.cosh(z))
        if z.could_extract_minus_sign():
            return cls(-z)
        return None

    def fdiff(self, argindex=1):
        return sympy.tanh(self.args[0])

    def _eval_is_extended_real(self):
        return self.args[0].is_extended_real

    def _eval_is_extended_nonnegative(self):
        return True if self.args[0].is_extended_real else None

    def _eval_rewrite_as_log(self, z, **hints):
        return sympy.log(sympy.cosh(z))

    _eval_rewrite_as_cosh = _eval_rewrite_as_log

    def _eval_evalf(self, prec):
        return sympy.log(sympy.cosh(self.args[0]))._eval_evalf(prec)


def c_source(argument: str) -> str:
    """The C99 expression of ``log(cosh(argument))`` (``argument`` is C source), without overflow."""
    size = f"fabs({argument})"
    return (f"({size} < {SMALL!r} ? log1p(2.0*pow(sinh(0.5*({argument})), 2)) "
            f": {size} - {LOG_2} + log1p(exp(-2.0*{size})))")


def casadi_value(argument):
    """The CasADi expression of ``log(cosh(argument))`` (a CasADi SX), without overflow."""
    import casadi

    size = casadi.fabs(argument)
    near = casadi.log1p(2.0 * casadi.sinh(0.5 * argument) ** 2)
    large = size - math.log(2.0) + casadi.log1p(casadi.exp(-2.0 * size))
    return casadi.if_else(size < SMALL, near, large)


def stable_logarithms(energy: sympy.Expr) -> sympy.Expr:
    """``energy`` with the logarithms that overflow at large ``|z|`` written with :class:`log_cosh`.

    ``log(cosh(z))`` is ``log_cosh(z)``; ``log(1 - tanh(z)**2)`` is
    ``-2*log_cosh(z)``, ``log(1 - tanh(z))`` is ``-z - log_cosh(z)`` and
    ``log(1 + tanh(z))`` is ``z - log_cosh(z)`` (exact for a real ``z``).
    An argument that is a sum of exponentials, as a model file may state an
    energy (``log((exp(z) + exp(-z))/2)``), is first written with sympy's
    ``exptrigsimp`` (``cosh(z)``), and ``log(c*cosh(z))`` of a positive number
    ``c`` is ``log(c) + log_cosh(z)``.
    """
    replacements = {}
    for logarithm in energy.atoms(sympy.log):
        (argument,) = logarithm.args
        if argument.has(sympy.exp) and sympy.count_ops(argument) <= 40:  # exp(z)/2 + exp(-z)/2, as a file states it
            argument = sympy.exptrigsimp(argument)
        factor, rest = argument.as_coeff_Mul()
        if isinstance(rest, sympy.cosh) and factor.is_positive:  # c*cosh(z): log(c) + log_cosh(z)
            replacements[logarithm] = sympy.log(factor) + log_cosh(rest.args[0])
            continue
        for tanh in argument.atoms(sympy.tanh):
            (z,) = tanh.args
            t = sympy.Dummy("t")
            shape = sympy.expand(argument.xreplace({tanh: t}))
            if shape == 1 - t**2:
                replacements[logarithm] = -2 * log_cosh(z)
            elif shape == 1 - t:
                replacements[logarithm] = -z - log_cosh(z)
            elif shape == 1 + t:
                replacements[logarithm] = z - log_cosh(z)
            else:
                continue
            break
    if not replacements:
        return energy
    return sympy.expand_mul(energy.xreplace(replacements))
