"""Smooth regularisations shared by the nonlinear components (no branches, so nothing chatters).

With a width ``w > 0``:

* ``ramp(z) = (z + sqrt(z^2 + w^2)) / 2``: ``max(z, 0)`` rounded over ``|z| ~ w``
  (``ramp(0) = w/2``, ``ramp(z) -> w^2/(4|z|)`` for ``z << -w``);
* ``switch(z) = d ramp/dz = (1 + z / sqrt(z^2 + w^2)) / 2``: a step from 0 to 1;
* ``ramp(z) * switch(z) = d(ramp(z)^2/2)/dz``, so a force ``k ramp switch`` stores
  the energy ``k ramp^2 / 2``: springs written this way have a closed-form energy.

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


def opening_flow_text(dp: str, setting: str, band: str, gain: str, leakage: str) -> str:
    """A pressure-opened valve: ``Q = G_leak dp + K (ramp(dp - p_set) - ramp(-p_set))`` over the band."""
    return f"{leakage}*{dp} + {gain}*({ramp_text(f'{dp} - {setting}', band)} - {ramp_text(f'-{setting}', band)})"


def opening_flow(dp, setting, band, gain, leakage) -> sympy.Expr:
    """The sympy form of :func:`opening_flow_text`: increasing in ``dp`` and zero at ``dp = 0``, hence passive."""
    return leakage * dp + gain * (ramp(dp - setting, band) - ramp(-setting, band))
