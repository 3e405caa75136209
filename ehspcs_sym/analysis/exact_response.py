"""The transfer function of one input-output pair over the rationals, evaluated exactly on the axis.

The frequency response is one linear solve per frequency in doubles
(:func:`ehspcs_sym.analysis.linear.frequency_response`).  Two places lose it,
and there the exact ``G = N / D`` of the matrices (each double a rational)
decides instead, rounded once:

* cancellation: ``G = d + c z`` far below the size of its terms (a force on a
  mass, ``m s^2 / (m s^2 + b s + k)``: ``1 - (b s + k) / (m s^2 + b s + k)``,
  whose rounding is ``eps`` where ``|G|`` is ``m w^2 / k``; at 1e-6 Hz with
  ``m = 1e-3, k = 1e6`` the solve gave 1e-26 for 3.9e-20);
* a defective pole at 0 (a chain of integrators): ``j w I - A`` is singular to
  working precision well away from 0 (its condition grows as ``w^-k``), so
  the reciprocal-condition rule called ``1 / (m s^2)`` infinite at 1e-9 Hz;
  the pole is exactly at 0 (the exact multiplicity), so any ``w > 0`` is off
  it.

``D(s) = det(s I - A)`` and ``N(s) = d D + det(s I - (A - b c)) - D``
(since ``det(s I - A + b c) = D (1 + c (s I - A)^-1 b)``); ``s = j w`` with
``w`` the double ``2 pi f`` the solve uses, so ``G(j w)`` is a Gaussian
rational, exact before its one rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

_ON_POLE = 1e3  # |D'(j w)| within this many n eps of its terms: j w is an eigenvalue off 0 to working precision


class ResponseRangeError(ArithmeticError):
    """The exact ``G(j w)`` is finite but beyond the double range (its ``log10 |G|`` in ``decades``)."""

    def __init__(self, decades: float):
        super().__init__(f"|G| about 1e{decades:.0f}")
        self.decades = decades


def _fraction(value) -> Fraction:
    """A rational of sympy's QQ (gmpy2 or its own) as a :class:`~fractions.Fraction`."""
    return Fraction(int(value.numerator), int(value.denominator))


def _lowest_power(coefficients: tuple[Fraction, ...]) -> int | None:
    """The lowest power with a non-zero coefficient (lowest power first), None for the zero polynomial."""
    return next((i for i, c in enumerate(coefficients) if c != 0), None)


def _on_axis(coefficients: tuple[Fraction, ...], omega: Fraction) -> tuple[Fraction, Fraction, Fraction]:
    """``(Re, Im)`` of ``sum_i a_i (j w)^i`` exactly, and the sum of the terms' sizes ``sum_i |a_i| w^i``."""
    real, imaginary, size, power = Fraction(0), Fraction(0), Fraction(0), Fraction(1)
    for i, a in enumerate(coefficients):
        term = a * power
        size += abs(term)
        if i % 2 == 0:
            real += term if i % 4 == 0 else -term
        else:
            imaginary += term if i % 4 == 1 else -term
        power *= omega
    return real, imaginary, size


def _decades(value: Fraction) -> float:
    """``log10 |value|`` of a non-zero rational of any size (its integers taken apart)."""
    return math.log10(abs(value.numerator)) - math.log10(value.denominator)


@dataclass(frozen=True)
class ExactTransfer:
    """``G(s) = N(s) / D(s)`` of one pair over the rationals (coefficients lowest power first).

    ``D = det(s I - A)``; ``N = d D + det(s I - (A - b c)) - D``, whose roots are the invariant zeros of the
    pair (the Rosenbrock determinant), modes the pair does not see included.
    """

    numerator: tuple[Fraction, ...]
    denominator: tuple[Fraction, ...]

    @classmethod
    def of(cls, denominator: list, shifted: list, feedthrough) -> "ExactTransfer":
        """From ``det(s I - A)``, ``det(s I - (A - b c))`` (sympy's QQ, highest power first) and ``d`` (a sympy
        rational)."""
        low = tuple(_fraction(p) for p in reversed(denominator))
        d = Fraction(int(feedthrough.p), int(feedthrough.q))
        numerator = tuple(d * p + _fraction(q) - p for p, q in zip(low, reversed(shifted)))
        return cls(numerator, low)

    @property
    def origin_poles(self) -> int:
        """The multiplicity of the eigenvalue 0 of ``A`` (the lowest power of ``s`` in ``D``)."""
        return _lowest_power(self.denominator) or 0

    @property
    def origin_zeros(self) -> int | None:
        """How many invariant zeros lie at ``s = 0`` (the lowest power of ``s`` in ``N``); None when ``N = 0``."""
        return _lowest_power(self.numerator)

    def near_axis_pole(self, omega: float) -> bool:
        """Whether ``j w`` is, to working precision, an eigenvalue of ``A`` other than 0: ``D(s) / s^p`` (``p``
        the exact multiplicity of 0) vanishes at ``j w`` to within ``1e3 n eps`` of the size of its terms (the
        LC's ``1 + s^2`` one ulp from ``w = 1``).  The eigenvalues at 0 are exactly there: no ``w > 0`` is on them."""
        rest = self.denominator[self.origin_poles:]
        real, imaginary, size = _on_axis(rest, Fraction(omega))
        bound = _ON_POLE * (len(self.denominator) - 1) * np.finfo(float).eps * size
        return real * real + imaginary * imaginary <= bound * bound

    def at(self, omega: float) -> complex | None:
        """``G(j w)`` exactly, rounded once to a complex double (``w`` is the double ``2 pi f``; 0 where it
        underflows); None where ``D(j w) = 0`` exactly (``j w`` is an eigenvalue: the caller's pole rule decides).

        Raises
        ------
        ResponseRangeError
            Where ``|G(j w)|`` is finite but above the double range (a chain of integrators at 1e-300 Hz).
        """
        real, imaginary = self._quotient(omega)
        if real is None:
            return None
        try:
            return complex(float(real), float(imaginary))
        except OverflowError:
            raise ResponseRangeError(_decades(max(abs(real), abs(imaginary)))) from None

    def angle(self, omega: float) -> float:
        """The angle [rad] of ``G(j w)`` from the exact value (also where ``|G|`` underflows); NaN for 0 or a pole."""
        real, imaginary = self._quotient(omega)
        if real is None or (real == 0 and imaginary == 0):
            return math.nan
        size = max(abs(real), abs(imaginary))
        return math.atan2(float(imaginary / size), float(real / size))

    def _quotient(self, omega: float) -> tuple[Fraction | None, Fraction | None]:
        """``(Re, Im)`` of ``N(j w) / D(j w)`` exactly; ``(None, None)`` where ``D(j w) = 0``."""
        w = Fraction(omega)
        n_re, n_im, _ = _on_axis(self.numerator, w)
        d_re, d_im, _ = _on_axis(self.denominator, w)
        modulus = d_re * d_re + d_im * d_im
        if modulus == 0:
            return None, None
        return (n_re * d_re + n_im * d_im) / modulus, (n_im * d_re - n_re * d_im) / modulus
