"""``sech(z)**2``, the derivative of ``tanh(z)``, as one function evaluated without cancellation.

sympy writes ``d tanh(z)/dz`` as ``1 - tanh(z)**2``, which cancels in
doubles: ``tanh(18)`` is 1 to 15 digits, so ``1 - tanh(18)**2`` is
8.88e-16 where the value is 9.278e-16 (4.3 % off), and it is exactly 0
from ``|z| = 19.1`` on, where the value is 1e-16 and below.  A saturated
friction ``F_c*tanh(v/v_s)`` sliding at 18 ``v_s`` then had an eigenvalue
4.3 % off, and from 19 ``v_s`` on an eigenvalue 0.  :class:`sech_squared` is
the derivative :mod:`ehspcs_sym.derivatives` and
:mod:`ehspcs_sym.analysis.sympy_rules` give ``tanh`` (its own derivative
``-2*tanh(z)*sech_squared(z)``, which does not cancel either); it is
evaluated as

* ``4*exp(-2|z|)/(1 + exp(-2|z|))**2`` by numpy and ``math``
  (``sympy.lambdify``, through :attr:`sech_squared._imp_`): a few units in
  the last place at every ``z``, no overflow, and the limit 0 where
  ``exp(-2|z|)`` underflows (``|z| > 373``),
* ``pow(cosh(z), -2)`` in C (:func:`c_source`): ``cosh`` overflows to
  ``inf`` beyond ``|z| = 710`` and ``pow(inf, -2)`` is ``+0``, the limit; no
  division by 0 and no ``inf*0``,
* ``1/cosh(z)**2`` below ``|z| = 20`` and the numpy form from there on by
  CasADi (:func:`casadi_value`: its CasADi derivative is NaN-free and
  does not cancel either),
* ``1/cosh(z)**2`` by mpmath and ``evalf`` (their exponent range does not
  overflow).

CasADi differentiates a ``tanh`` itself into ``1 - sq(tanh(z))``: the CasADi
functions write ``tanh`` as :func:`casadi_tanh`, whose derivative by CasADi's
rules is ``sech(z)**2`` without cancellation.
"""

from __future__ import annotations

import sympy

__all__ = ["as_tanh", "c_source", "casadi_tanh", "casadi_value", "sech_squared"]

SMALL = 20.0
"""CasADi's form changes here (:func:`casadi_value`): ``1/cosh(z)**2`` below, ``4 e/(1 + e)**2`` from it on."""


def _value(z):
    """The numeric ``sech(z)**2`` of a float, a numpy array or an mpmath number."""
    if type(z).__module__.startswith("mpmath"):
        import mpmath

        return mpmath.sech(z) ** 2
    import numpy as np  # here: deriving a model needs no numpy

    array = np.asarray(z, dtype=float)
    with np.errstate(under="ignore"):  # exp(-2|z|) underflows to 0 harmlessly: the limit
        small = np.exp(-2.0 * np.abs(array))
        result = 4.0 * small / (1.0 + small) ** 2
    return float(result) if result.ndim == 0 and not isinstance(z, np.ndarray) else result


class sech_squared(sympy.Function):  # noqa: N801 (sympy's own function names are lower case)
    """``sech(z)**2 = 1/cosh(z)**2``: the derivative of ``tanh(z)``; 1 at 0, even, in (0, 1] for a real ``z``."""

    nargs = 1
    _imp_ = staticmethod(_value)  # what sympy.lambdify calls, for every module it is given

    @classmethod
    def eval(cls, z):
        if z.is_zero:
            return sympy.Integer(1)
        if z.is_Float:
            return 1 / sympy.cosh(z) ** 2
        if z.could_extract_minus_sign():
            return cls(-z)
        return None

    def fdiff(self, argindex=1):
        (z,) = self.args
        return -2 * sympy.tanh(z) * sech_squared(z)

    def _eval_is_extended_real(self):
        return self.args[0].is_extended_real

    def _eval_is_extended_positive(self):
        return True if self.args[0].is_extended_real else None

    def _eval_is_finite(self):
        return True if self.args[0].is_extended_real else None

    def _eval_rewrite_as_cosh(self, z, **hints):
        return 1 / sympy.cosh(z) ** 2

    def _eval_rewrite_as_tanh(self, z, **hints):
        return 1 - sympy.tanh(z) ** 2

    def _eval_rewrite_as_sech(self, z, **hints):
        return sympy.sech(z) ** 2

    def _eval_evalf(self, prec):
        return (1 / sympy.cosh(self.args[0]) ** 2)._eval_evalf(prec)

    def _sympystr(self, printer) -> str:
        return f"sech({printer._print(self.args[0])})**2"  # what a matrix entry shows (inspect)

    def _latex(self, printer) -> str:
        return printer._print(sympy.sech(self.args[0]) ** 2)  # inspect --latex: \operatorname{sech}^{2}

    def _pretty(self, printer):
        return printer._print(sympy.sech(self.args[0]) ** 2)


def c_source(argument: str) -> str:
    """The C99 expression of ``sech(argument)**2`` (``argument`` is C source): 0, not NaN, where ``cosh`` overflows."""
    return f"pow(cosh({argument}), -2)"


def casadi_value(argument):
    """The CasADi expression of ``sech(argument)**2`` (a CasADi SX), and of its derivative by CasADi, without NaN.

    ``1/cosh(z)**2`` below ``|z| = 20`` (CasADi's derivative ``-2 sinh/cosh**3`` has no cancellation), and
    ``4 e/(1 + e)**2`` with ``e = exp(-2|z|)`` from there on, where ``cosh`` would overflow (``inf/inf``, NaN, in
    that derivative) and the derivative of this form, ``-8 sign(z) e (1 - e)/(1 + e)**3``, does not cancel
    (``e <= 4.3e-18``).  ``if_else`` drops the branch not taken.
    """
    import casadi

    size = casadi.fabs(argument)
    small = casadi.exp(-2.0 * size)
    return casadi.if_else(size < SMALL, 1.0 / casadi.cosh(argument) ** 2, 4.0 * small / (1.0 + small) ** 2)


def as_tanh(expression: sympy.Expr) -> sympy.Expr:
    """``expression`` with every :class:`sech_squared` written as sympy's ``1 - tanh(z)**2``.

    For the symbolic identities only (a derivative simplified against a law, which sympy knows
    in ``tanh``); never for numbers, where it cancels.
    """
    if not expression.has(sech_squared):
        return expression
    return expression.replace(sech_squared, lambda z: 1 - sympy.tanh(z) ** 2)


def casadi_tanh(argument):
    """``tanh(argument)`` for CasADi (a CasADi SX) whose algorithmic derivative is ``sech(argument)**2``.

    CasADi differentiates its own ``tanh`` into ``1 - sq(tanh(z))``, the cancellation of sympy's.
    ``tanh(z) = -expm1(-2z)/(2 + expm1(-2z))`` for ``z >= 0`` (and the mirror for ``z < 0``) is
    the same value to a few units in the last place, never overflows (``exp(-2|z|) <= 1``), and
    its derivative by CasADi's rules is ``4 exp(-2|z|)/(1 + exp(-2|z|))**2`` term by term, with
    no difference of nearly equal numbers: 9.278091320974275e-16 at ``z = 18``, 0 where
    ``exp(-2|z|)`` underflows.  ``if_else`` drops the branch not taken (NaN beyond ``z = 355``).
    """
    import casadi

    above = casadi.expm1(-2.0 * argument)
    below = casadi.expm1(2.0 * argument)
    return casadi.if_else(argument >= 0, -above / (2.0 + above), below / (2.0 + below))
