"""Can the drive hold a constant load still?  The speed at which the load wins at the voltage limit.

Linearised where the run starts (a nonlinear model at its rest state, with
voltage ``u_rest`` and no load), the model settles under a constant voltage
``U`` and load ``F`` to the piston speed

    v(U) = G_U(0) (U - u_rest) + G_F(0) F + v_c,

``G_U(0)``, ``G_F(0)`` the DC gains ``D - C A^D B`` of the voltage and the load
to the velocity (eq. (15)-(16) of the paper for its model) and ``v_c`` the share
of an affine model's constant terms (gravity on a vertical drive).  Some
voltage within ``+/-u_max`` holds the piston when ``|v(u_rest)| <= |G_U| u_max``;
otherwise the load pushes it back at the difference, even at the limit.

That difference is only worth stating when it is not rounding.  A model with a
spring to ground (or any model whose piston comes to rest under a constant
force) has ``G_U(0) = G_F(0) = 0`` exactly, and the modal sums give 1e-18
instead, of either sign.  So it is decided in three steps:

1. in doubles, from the modal residues (:func:`~ehspcs_sym.simulate.reduced.seen_modes`),
   against the size of the terms that cancel in it (``sum |r_i / lambda_i|``
   times ``u_max``, ``|u_rest|`` and ``|F|``): a difference above
   :data:`DOUBLE_RESOLUTION` of that size is a number;
2. otherwise from the DC gains of the exact matrices (rationals, or 60 and 90
   digits for laws that are not rational: :class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`,
   :class:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices`), the sum
   rounded against its terms (not for an affine model: those matrices do not
   hold its constants);
3. otherwise (no exact matrices for the model, or undecided) there is no
   speed to state, and no warning is given.

A difference of 0 (the load held exactly at the limit, or a spring that stops
the piston) is no warning.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ehspcs_sym.simulate.reduced import DesignError, seen_modes
from ehspcs_sym.statespace import NumericStateSpace

DOUBLE_RESOLUTION = 1e-9
"""Relative size (to the terms that cancel) below which a creep speed in doubles is not trusted
(the residues of an ill-conditioned eigenbasis: the rule :func:`~ehspcs_sym.simulate.reduced.seen_modes`
uses to leave modes out)."""

SUM_ROUNDING = 8 * np.finfo(float).eps
"""Relative rounding of ``a + b`` of two doubles rounded once from exact values (with margin)."""


@dataclass(frozen=True)
class HoldQuestion:
    """What :func:`pushed_back_speed` is asked: the drive's limit and operating point and the load.

    ``columns``: the voltage and load inputs; ``output``: the velocity; ``u_rest``: the voltage of the
    point the matrices are linearised at (a nonlinear model's rest state, where the load is 0);
    ``constant``: the constant rates ``c`` of an affine model's ``dx/dt = A x + B u + c`` and the
    constant term of its velocity (gravity on a vertical drive), None when there are none.
    """

    columns: tuple[int, int]
    output: int
    u_max: float
    load: float
    u_rest: float = 0.0
    constant: tuple[np.ndarray, float] | None = None


def pushed_back_speed(numeric: NumericStateSpace, question: HoldQuestion, exact: Callable[[], object | None]) -> float | None:
    """The speed [m/s] at which the load pushes the piston back at the best voltage within ``+/-u_max``.

    The steady speed is ``v(U) = G_U (U - u_rest) + G_F F + v_c`` (``v_c`` the constants' share); some
    ``|U| <= u_max`` holds the piston when ``|G_F F + v_c - G_U u_rest| <= |G_U| u_max``, and otherwise
    the load wins by the difference.  Returns 0.0 when the drive holds (or the difference is rounding),
    that difference otherwise, and None when there is no finite steady speed or it cannot be decided;
    ``exact()`` gives the exact or precise matrices, asked only when doubles cannot decide.
    """
    q = question
    try:
        (gain_u, scale_u), (gain_f, scale_f) = (_modal_gain(numeric, column, q.output) for column in q.columns)
        offset, scale_c = (0.0, 0.0) if q.constant is None else _constant_speed(numeric, q.output, *q.constant)
    except DesignError:  # a seen pole at 0: no finite steady speed
        return None
    rest = gain_f * q.load + offset - gain_u * q.u_rest
    margin = abs(rest) - abs(gain_u) * q.u_max
    scale = scale_f * abs(q.load) + scale_c + scale_u * (abs(q.u_rest) + q.u_max)
    if abs(margin) > DOUBLE_RESOLUTION * scale:
        return max(margin, 0.0)
    if q.constant is not None:  # the exact matrices hold A, B, C, D only, not the constants
        return None
    return _exact_margin(exact(), q)


def creep_signs(numeric: NumericStateSpace, question: HoldQuestion) -> tuple[int, int] | None:
    """``(speed, voltage)``: the signs of the steady speed the load wins at and of the limit voltage that opposes it
    (``U = -sign(v_rest G_U) u_max``, ``v_rest = G_F F + v_c - G_U u_rest``), from the modal gains in doubles; None
    where those cannot tell the signs from rounding (:data:`DOUBLE_RESOLUTION`)."""
    q = question
    try:
        (gain_u, scale_u), (gain_f, scale_f) = (_modal_gain(numeric, column, q.output) for column in q.columns)
        offset, scale_c = (0.0, 0.0) if q.constant is None else _constant_speed(numeric, q.output, *q.constant)
    except DesignError:
        return None
    rest = gain_f * q.load + offset - gain_u * q.u_rest
    if abs(rest) <= DOUBLE_RESOLUTION * (scale_f * abs(q.load) + scale_c + scale_u * abs(q.u_rest)) or \
            abs(gain_u) <= DOUBLE_RESOLUTION * scale_u:
        return None
    speed = 1 if rest > 0 else -1
    return speed, -speed * (1 if gain_u > 0 else -1)


def _modal_gain(numeric: NumericStateSpace, column: int, output: int) -> tuple[float, float]:
    """``(G(0), sum |r_i / lambda_i|)`` of one input: the DC gain from the modal residues and the size of its terms."""
    r, lam = seen_modes(numeric, column, output)
    return float(np.real(-(r / lam).sum())), float(np.abs(r / lam).sum())


def _constant_speed(numeric: NumericStateSpace, output: int, rates: np.ndarray, offset: float) -> tuple[float, float]:
    """The steady velocity the constant rates ``c`` (and the output's own constant) give, with the size of its terms."""
    extended = replace(numeric, B=np.asarray(rates, dtype=float).reshape(-1, 1), D=np.zeros((numeric.C.shape[0], 1)),
                       inputs=("constant",))
    gain, scale = _modal_gain(extended, 0, output)
    return gain + offset, scale + abs(offset)


def _exact_margin(matrices, q: HoldQuestion) -> float | None:
    """The pushed-back speed from the DC gains of the exact (or precise) matrices; None when they cannot say."""
    from ehspcs_sym.analysis.linear import AnalysisError

    if matrices is None:
        return None
    try:
        gain_u, gain_f = (matrices.dc_gain(column, q.output) for column in q.columns)
    except AnalysisError:  # undecided at 60 and 90 digits
        return None
    if gain_u is None or gain_f is None:
        return None
    parts = (gain_f * q.load, gain_u * q.u_rest, abs(gain_u) * q.u_max)
    margin = abs(parts[0] - parts[1]) - parts[2]
    return 0.0 if abs(margin) <= SUM_ROUNDING * sum(map(abs, parts)) else max(margin, 0.0)
