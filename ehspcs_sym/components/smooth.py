"""Smooth regularisations shared by the nonlinear components (no branches, so nothing chatters).

With a width ``w > 0``:

* ``ramp(z) = (z + sqrt(z^2 + w^2)) / 2``: ``max(z, 0)`` rounded over ``|z| ~ w``
  (``ramp(0) = w/2``, ``ramp(z) -> w^2/(4|z|)`` for ``z << -w``);
* ``switch(z) = d ramp/dz = (1 + z / sqrt(z^2 + w^2)) / 2``: a step from 0 to 1;
* ``ramp(z) * switch(z) = d(ramp(z)^2/2)/dz``, so a force ``k ramp switch`` stores
  the energy ``k ramp^2 / 2``: springs written this way have a closed-form energy;
* ``tight_ramp(z) = ramp(z) - w^2/(4 S) - w^4/(16 S^3)``, ``S = sqrt(z^2 + w^2)``: the
  same rounding with a tail ``w^6/(32 |z|^5)`` instead of ``w^2/(4 |z|)`` (its slope
  ``1/2 + (15 s - 10 s^3 + 3 s^5)/16``, ``s = z/S``, the quintic smoothstep of
  ``switch``'s ``s``, rises from 0 to 1 and is flat to fourth order at both ends), for
  a valve whose closed seat must pass next to nothing: ``tight_ramp(0) = 3 w/16``.
  Below the seat those terms of about ``|z|`` cancel to ``w^6/(32 |z|^5)``: summed in doubles
  they leave an error of about ``|z| eps``, far above the value (333 times it at ``z = -1000 w``;
  on a closed relief at 10 MPa with ``K`` = 3.3e-10 m^3/(s Pa), 1e-19 m^3/s of rounding, more than
  Newton can correct a chamber at rest by).  With ``P = (z + S)^2 + w^2`` (``= 2 S (z + S)``, a
  sum of positive terms, at least ``w^2``) the same function is
  ``P^2 (P^2/(4 S^2) + 2 w^2) / (64 S^5)``, positive factors only (``S^5``, not ``S^7``: the C
  prints it as a square and a square root, no ``pow``): that is the form evaluated, within
  8 ulps of the value from ``z = -1e12 w`` to ``1e12 w`` (tests/test_seated_rounding.py).  Below
  the seat ``z + S`` is all rounding (``|z| eps``, against ``w^2/(2|z|)``), but it enters ``P``
  squared beside ``w^2``, where it is ``eps w^2`` at most.  Only ``sqrt`` and rational
  operations: smooth to the tool (no ``sign``, ``abs``, branch), its symbolic derivatives are
  those of the same function.  ``P^4/S^2`` overflows a double for ``|z|`` above about ``1e51``.

Each helper exists twice: as model-file text (for a component's fragment) and
as a sympy function (for its equations and tests); they are the same formula.
"""

from __future__ import annotations

import sympy


def ramp_text(z: str, width: str) -> str:
    return f"(({z}) + sqrt(({z})**2 + ({width})**2))/2"


def switch_text(z: str, width: str) -> str:
    return f"(1 + ({z})/sqrt(({z})**2 + ({width})**2))/2"


def ramp(z: sympy.Expr, width: sympy.Expr) -> sympy.Expr:
    """``(z + sqrt(z^2 + w^2))/2``."""
    return (z + sympy.sqrt(z**2 + width**2)) / 2


def switch(z: sympy.Expr, width: sympy.Expr) -> sympy.Expr:
    """``(1 + z/sqrt(z^2 + w^2))/2``, the derivative of :func:`ramp`."""
    return (1 + z / sympy.sqrt(z**2 + width**2)) / 2


def tight_ramp_text(z: str, width: str) -> str:
    root = f"sqrt(({z})**2 + ({width})**2)"
    seat = f"((({z}) + {root})**2 + ({width})**2)"
    return f"({seat}**2*({seat}**2/(4*{root}**2) + 2*({width})**2)/(64*{root}**5))"


def tight_ramp(z: sympy.Expr, width: sympy.Expr) -> sympy.Expr:
    """``P^2 (P^2/(4 S^2) + 2 w^2)/(64 S^5)``, ``P = (z + S)^2 + w^2``, ``S = sqrt(z^2 + w^2)``: increasing, above 0, ``z`` for ``z >> w``.

    The same function as ``(z + S)/2 - w^2/(4 S) - w^4/(16 S^3)``, written with positive terms only
    (module docstring).
    """
    root = sympy.sqrt(z**2 + width**2)
    seat = (z + root) ** 2 + width**2
    return seat**2 * (seat**2 / (4 * root**2) + 2 * width**2) / (64 * root**5)


def seated_flow_text(dp: str, setting: str, band: str, gain: str, leakage: str) -> str:
    """A seated valve: ``Q = G_leak dp + K (tight_ramp(dp - p_set) - tight_ramp(-p_set))`` over the band."""
    return f"{leakage}*{dp} + {gain}*({tight_ramp_text(f'{dp} - {setting}', band)} - {tight_ramp_text(f'-{setting}', band)})"


def seated_flow(dp, setting, band, gain, leakage) -> sympy.Expr:
    """The sympy form of :func:`seated_flow_text`: increasing in ``dp`` and zero at ``dp = 0``, hence passive."""
    return leakage * dp + gain * (tight_ramp(dp - setting, band) - tight_ramp(-setting, band))
