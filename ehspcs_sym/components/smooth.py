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
    return f"((({z}) + {root})/2 - ({width})**2/(4*{root}) - ({width})**4/(16*{root}**3))"


def tight_ramp(z: sympy.Expr, width: sympy.Expr) -> sympy.Expr:
    """``ramp(z) - w^2/(4 S) - w^4/(16 S^3)``, ``S = sqrt(z^2 + w^2)``: increasing, above 0, ``z`` for ``z >> w``."""
    root = sympy.sqrt(z**2 + width**2)
    return (z + root) / 2 - width**2 / (4 * root) - width**4 / (16 * root**3)


def seated_flow_text(dp: str, setting: str, band: str, gain: str, leakage: str) -> str:
    """A seated valve: ``Q = G_leak dp + K (tight_ramp(dp - p_set) - tight_ramp(-p_set))`` over the band."""
    return f"{leakage}*{dp} + {gain}*({tight_ramp_text(f'{dp} - {setting}', band)} - {tight_ramp_text(f'-{setting}', band)})"


def seated_flow(dp, setting, band, gain, leakage) -> sympy.Expr:
    """The sympy form of :func:`seated_flow_text`: increasing in ``dp`` and zero at ``dp = 0``, hence passive."""
    return leakage * dp + gain * (tight_ramp(dp - setting, band) - tight_ramp(-setting, band))
