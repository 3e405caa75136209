"""Can the drive hold a constant load still?  The sign of the steady creep speed at the voltage limit.

With the voltage at its limit ``U = u_max sign(F)`` pushing against the load
``F``, the linear model settles to the piston speed

    v_creep = G_U(0) u_max sign(F) + G_F(0) F,

``G_U(0)`` and ``G_F(0)`` the DC gains ``D - C A^D B`` of the voltage and the
load to the velocity (eq. (15)-(16) of the paper for its model).  The drive
cannot hold the load when ``v_creep sign(F) < 0``: even the full voltage lets
the load push the piston back.

The sign is only worth stating when it is not rounding.  A model with a
spring to ground (or any model whose piston comes to rest under a constant
force) has ``G_U(0) = G_F(0) = 0`` exactly, and the modal sums give 1e-18
instead, of either sign.  So the speed is decided in three steps:

1. in doubles, from the modal residues (:func:`~ehspcs_sym.simulate.reduced.seen_modes`),
   against the size of the terms that cancel in it (``sum |r_i / lambda_i|``
   times ``u_max`` and ``|F|``): a speed above :data:`DOUBLE_RESOLUTION` of
   that size is a number;
2. otherwise from the DC gains of the exact matrices (rationals, or 60 and 90
   digits for laws that are not rational: :class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`,
   :class:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices`), the sum
   rounded against its two terms;
3. otherwise (no exact matrices for the model, or undecided) there is no
   speed to state, and no warning is given.

A speed of 0 (the load held exactly at the limit, or a spring that stops the
piston) is no warning.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ehspcs_sym.simulate.reduced import DesignError, seen_modes
from ehspcs_sym.statespace import NumericStateSpace

DOUBLE_RESOLUTION = 1e-9
"""Relative size (to the terms that cancel) below which a creep speed in doubles is not trusted
(the residues of an ill-conditioned eigenbasis: the rule :func:`~ehspcs_sym.simulate.reduced.seen_modes`
uses to leave modes out)."""

SUM_ROUNDING = 8 * np.finfo(float).eps
"""Relative rounding of ``a + b`` of two doubles rounded once from exact values (with margin)."""


def creep_speed(numeric: NumericStateSpace, columns: tuple[int, int], output: int, u_max: float, load: float,
                exact: Callable[[], object | None]) -> float | None:
    """``v_creep`` of the module: the steady piston speed [m/s] at ``U = u_max sign(load)`` under ``load``.

    ``columns``: the voltage and load inputs; ``output``: the velocity; ``exact()`` gives the exact or
    precise matrices (or None), asked only when doubles cannot decide.  Returns 0.0 for a speed that is
    0 to rounding and None when there is no finite steady speed or it cannot be decided.
    """
    sign = float(np.sign(load))
    weights = (u_max * sign, load)
    try:
        terms = [seen_modes(numeric, column, output) for column in columns]
    except DesignError:  # a seen pole at 0: no finite steady speed
        return None
    speed = sum(w * float(np.real(-(r / lam).sum())) for w, (r, lam) in zip(weights, terms))
    scale = sum(abs(w) * float(np.abs(r / lam).sum()) for w, (r, lam) in zip(weights, terms))
    if abs(speed) > DOUBLE_RESOLUTION * scale:
        return speed
    return _exact_speed(exact(), columns, output, weights)


def _exact_speed(matrices, columns: tuple[int, int], output: int, weights: tuple[float, float]) -> float | None:
    """The creep speed from the DC gains of the exact (or precise) matrices; None when they cannot say."""
    from ehspcs_sym.analysis.linear import AnalysisError

    if matrices is None:
        return None
    try:
        gains = [matrices.dc_gain(column, output) for column in columns]
    except AnalysisError:  # undecided at 60 and 90 digits
        return None
    if any(g is None for g in gains):
        return None
    parts = [w * g for w, g in zip(weights, gains)]
    speed = parts[0] + parts[1]
    return 0.0 if abs(speed) <= SUM_ROUNDING * (abs(parts[0]) + abs(parts[1])) else speed


def has_leaking_pump(graph) -> bool:
    """True when the model contains the library's pump (whose internal and external leakage the hydraulic
    explanation of a creep speaks of): its transformer and its internal leakage under one instance's prefix."""
    names = {element.name: element.component for element in graph.elements}
    instances = {component for component in names.values() if component}
    return any(all(names.get(f"{instance}_{local}") == instance for local in ("TF", "internal_leakage"))
               for instance in instances)
