"""Stored energy of a nonlinear C or I law: integrated within budget, or given and checked.

The energy of a storage with law ``z = phi(x)`` (effort of a C in its
charge, flow of an I in its momentum) is ``H(x) = integral_0^x phi(s) ds``
(the stored energies the paper's power analysis sums).  It is found by
sympy's rule-based ``manualintegrate``, or, for a rational law, by its
rational-function algorithm; the integrand's size is bounded and the
result must use only functions the C printer knows.  A law outside that
reach takes ``energy = "..."`` in the model file, which is checked against
the law: ``dH/dx = phi(x)`` (exactly, or at sample states for the model's
parameter values) and ``H(0) = 0``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import sympy

from ehspcs_sym.budget import MAX_INTEGRAND_NODES, BudgetError, bounded_cancel, node_count
from ehspcs_sym.errors import ModelError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.derivatives import partial_derivative
from ehspcs_sym.log_cosh import log_cosh, stable_logarithms
from ehspcs_sym.sech_squared import as_tanh

PRINTABLE = (
    sympy.exp, sympy.log, sympy.sin, sympy.cos, sympy.tan, sympy.sinh, sympy.cosh, sympy.tanh, sympy.asin,
    sympy.acos, sympy.atan, sympy.asinh, sympy.acosh, sympy.atanh, sympy.Abs, sympy.sign, sympy.Min, sympy.Max,
    sympy.Piecewise, sympy.erf, log_cosh,
)
"""Functions an integrated energy may contain (the C printer has them all)."""

SAMPLE_STATES = (-2.3, -0.71, -0.013, 0.0097, 0.43, 1.9)
"""States at which a given energy's derivative is compared with the law, when sympy cannot decide."""


def integrate_law(law: sympy.Expr, state: sympy.Symbol, where: str = "law") -> sympy.Expr | None:
    """``integral_0^state law ds`` within budget, or None when it is out of reach.

    The result is real (:func:`real_energy`): sympy's antiderivatives may
    hold ``log`` of a negative argument (``log(tanh(z)**2 - 1)`` for
    ``tanh(z)**3``) and ``I*pi`` constants that are real only on paper.
    ``log(cosh(z))`` and the logarithms of ``1 - tanh(z)**2``, ``1 - tanh(z)``
    and ``1 + tanh(z)`` are written with :class:`~ehspcs_sym.log_cosh.log_cosh`,
    which every backend evaluates without overflow at large ``|z|``.

    Raises
    ------
    ModelError
        When the integral is complex and no real form is found (``where``
        names the element).
    """
    if node_count(law, MAX_INTEGRAND_NODES) > MAX_INTEGRAND_NODES:
        return None
    energy = _integral(law, state)
    if energy is None:
        return None
    if energy.has(sympy.I):
        real = real_energy(energy, state)
        if real is None:
            real = _integral_with_nonzero_divisors(law, state)
        if real is None:
            shown = str(energy)
            raise ModelError(
                f"{where}: sympy's integral of its law is complex "
                f"({shown if len(shown) <= 120 else shown[:117] + '...'}) and no real form was found; "
                f'give energy = "..." explicitly (a real function of {state} whose derivative is the law)'
            )
        energy = real
    return stable_logarithms(energy)


def _integral(law: sympy.Expr, state: sympy.Symbol) -> sympy.Expr | None:
    """``integral_0^state law ds`` by sympy (rational algorithm or rules), or None when out of reach."""
    from sympy.integrals.manualintegrate import manualintegrate  # imported here: a model of linear laws never
    from sympy.integrals.rationaltools import ratint  # integrates one, and the module takes a tenth of sympy's start

    dummy = sympy.Dummy("s", real=True)
    integrand = law.xreplace({state: dummy})
    try:
        if integrand.is_rational_function(dummy):
            antiderivative = ratint(integrand, dummy)
        else:
            antiderivative = manualintegrate(integrand, dummy)
    except (ValueError, TypeError, NotImplementedError, ZeroDivisionError, RecursionError):
        return None
    if antiderivative.has(sympy.Integral) or not _printable(antiderivative):
        return None
    energy = antiderivative.xreplace({dummy: state}) - antiderivative.xreplace({dummy: 0})
    return bounded_cancel(energy) if energy.is_rational_function(state) else energy


def _integral_with_nonzero_divisors(law: sympy.Expr, state: sympy.Symbol) -> sympy.Expr | None:
    """The real integral of ``law`` found with each parameter it divides by taken as non-zero, or None.

    The law is not defined where such a parameter is 0 (the law check
    refuses that value), so neither is its energy; sympy, not told, splits
    the integral on it into a ``Piecewise`` whose other branch is complex
    (``k x0 log(1 + a + a^2/2)``, ``a = x/x0``: ``atan`` for ``x0**2 > 0``, a
    difference of complex logarithms otherwise).  The result is kept only
    when its derivative is the law, simplified to 0, and it holds no ``I``.
    """
    divisors = sorted({power.base for power in law.atoms(sympy.Pow)
                       if power.exp.is_negative and power.base.is_Symbol and power.base != state}, key=str)
    if not divisors:
        return None
    nonzero = {symbol: sympy.Dummy(symbol.name, real=True, nonzero=True) for symbol in divisors}
    energy = _integral(law.xreplace(nonzero), state)
    if energy is None or energy.has(sympy.I) or energy.has(sympy.Piecewise):
        return None
    energy = energy.xreplace({dummy: symbol for symbol, dummy in nonzero.items()})
    try:
        exact = sympy.simplify(as_tanh(partial_derivative(energy, state)) - law) == 0
    except (TypeError, ValueError, NotImplementedError, RecursionError):
        return None
    return energy if exact else None


_SIGN_PARAMETERS = (0.37, 1.0, 2.9, 41.0)
"""Parameter values (each symbol but the state takes one, in turn) at which a logarithm's argument is sampled."""

_SIGN_STATES = (-7.3, -1.9, -0.41, -0.013, 0.0071, 0.29, 1.3, 6.1)


def real_energy(energy: sympy.Expr, state: sympy.Symbol) -> sympy.Expr | None:
    """``energy`` without sympy's imaginary unit, or None when no real form is found.

    Each ``log(a)`` whose argument is negative at every sampled state and
    parameter value (and positive at none) is ``log(-a) + I*pi``; the energy
    is then ``A + I*B`` and must have ``B = 0`` exactly (the constants of
    ``F(x) - F(0)`` cancel), leaving the real ``A``, still 0 at a zero state.
    """
    flips = {}
    for logarithm in energy.atoms(sympy.log):
        (argument,) = logarithm.args
        signs = _signs(argument, state)
        if signs == {-1}:
            flips[logarithm] = sympy.log(bounded_cancel(-argument)) + sympy.I * sympy.pi
        elif -1 in signs:
            return None
    unit = sympy.Dummy("j")
    candidate = sympy.expand_mul(energy.xreplace(flips)).xreplace({sympy.I: unit})
    imaginary = sympy.diff(candidate, unit)
    if imaginary.has(unit) or bounded_cancel(sympy.expand(imaginary)) != 0:
        return None
    real = candidate.xreplace({unit: sympy.Integer(0)})
    return None if real.has(sympy.I) else real


def _signs(argument: sympy.Expr, state: sympy.Symbol) -> set[int]:
    """The signs ``argument`` takes at the sample points where it is real, finite and not 0.

    Evaluated and compared in mpmath (30 digits), never rounded to a double: ``tanh(z)**2 - 1`` is
    -4e-588 at z = 676, which a double makes -0.0 (and the sign +1: a state over two parameters, z up to
    676 at these samples, was refused as complex)."""
    import mpmath

    others = sorted(argument.free_symbols - {state}, key=str)
    function = sympy.lambdify([state, *others], argument, "mpmath")
    signs = set()
    with mpmath.workdps(30):
        for index, value in enumerate(_SIGN_PARAMETERS):
            for sample in _SIGN_STATES:
                parameters = [_SIGN_PARAMETERS[(index + k) % len(_SIGN_PARAMETERS)] for k in range(len(others))]
                try:
                    number = mpmath.mpmathify(function(mpmath.mpf(sample * value), *(mpmath.mpf(p) for p in parameters)))
                except (TypeError, ValueError, OverflowError, ZeroDivisionError):
                    continue
                if mpmath.im(number) == 0 and mpmath.isfinite(number) and number != 0:
                    signs.add(-1 if mpmath.re(number) < 0 else 1)
    return signs


def _printable(expression: sympy.Expr) -> bool:
    return all(isinstance(f, PRINTABLE) for f in expression.atoms(sympy.Function))


def check_given_energy(
    energy: sympy.Expr, law: sympy.Expr, state: sympy.Symbol, parameters: Mapping[str, float], where: str
) -> None:
    """Refuse an ``energy`` that is not the integral from zero of ``law``.

    Raises
    ------
    ModelError
        If ``d energy/d state`` differs from the law, ``energy`` is not zero at
        a zero state, or neither can be decided.
    """
    if node_count(energy, MAX_INTEGRAND_NODES) > MAX_INTEGRAND_NODES:
        raise BudgetError(f"{where}: energy has more than {MAX_INTEGRAND_NODES} nodes (the budget)")
    values = {make_symbol(n): sympy.Float(v, 30) for n, v in parameters.items()}
    difference = bounded_cancel(as_tanh(partial_derivative(energy, state)) - law)
    if difference != 0:
        checked = 0
        for sample in SAMPLE_STATES:
            at = {**values, state: sympy.Float(sample, 30)}
            slope, target = _number(partial_derivative(energy, state), at), _number(law, at)
            if slope is None or target is None:
                continue
            if abs(slope - target) > 1e-9 * max(abs(slope), abs(target), 1e-300):
                raise ModelError(
                    f"{where}: energy is not the integral of its law: d/d{state} of it is {slope:.6g} "
                    f"but the law is {target:.6g} at {state} = {sample}"
                )
            checked += 1
        if checked < 2:
            raise ModelError(f"{where}: cannot check energy against its law (not finite at the sample states)")
    at_zero = _number(energy, {**values, state: sympy.Integer(0)})
    if at_zero is None or at_zero != 0 and abs(at_zero) > 1e-12 * _scale(energy, state, values):
        raise ModelError(f"{where}: energy must be 0 at {state} = 0 (it is {at_zero})")


def _number(expression: sympy.Expr, values) -> float | None:
    try:
        number = complex(expression.xreplace(values).evalf(30))
    except (TypeError, ValueError, OverflowError, ZeroDivisionError):
        return None
    if number.imag != 0 or not math.isfinite(number.real):
        return None
    return number.real


def _scale(energy: sympy.Expr, state: sympy.Symbol, values) -> float:
    samples = [_number(energy, {**values, state: sympy.Float(s, 30)}) for s in SAMPLE_STATES]
    return max([abs(s) for s in samples if s is not None] or [1.0])
