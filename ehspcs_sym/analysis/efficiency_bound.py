"""The best efficiency of a linear drive at any steady motion: the largest output / input over every load and voltage.

In a linear model the steady motion (every derivative 0 but the positions')
is linear in the load and the speed, ``z(F, v) = F z_F + v z_v`` with
``z = [x; u]`` (:func:`~ehspcs_sym.analysis.capability.steady_motion`), and
every stage power is a quadratic form of ``z``, so a stage power at a steady
motion is a quadratic form of ``w = (F, v)``: ``P(w) = w^T M w``.  The ratio
of two such stages (cylinder output over electric input) depends only on the
direction of ``w``, and its largest value over the directions where the input
is positive is the largest root ``eta`` of ``det(M_out - eta M_in) = 0`` (the
stationary points of a ratio of quadratic forms).  Three steady motions give
the two ``2 x 2`` matrices exactly; a fourth checks that the map is linear
and the powers quadratic, and the bound is refused otherwise (a nonlinear
model has no such bound from three points).  For the paper's model the
bound is a hand formula: with ``dp = F/A + (R_g1 + R_g2) Q``, ``Q = A v +
(F/A)/R_c``, ``i = D_p dp/K_t`` and ``U = R_w i + K_t (Q + dp/R_p)/D_p``, the
largest ``F v / (U i)`` (tests/test_report_text.py).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.analysis.capability import CapabilityError, SteadyEquations, steady_motion
from ehspcs_sym.equations import SymbolicSystem

Powers = Callable[[np.ndarray, np.ndarray], dict[str, np.ndarray]]
"""Stage powers ``P_<stage>`` at rows of states and inputs (:func:`~ehspcs_sym.analysis.energy.stage_power_rows`)."""

BASIS = ((1e3, 0.0), (0.0, 1e-2), (1e3, 1e-2), (1e3, -1e-2))
"""The steady motions solved: (load [N], speed [m/s]); the first two span the map, the others check it."""


@dataclass(frozen=True)
class EfficiencyBound:
    """The largest steady ``output / input`` and the motion that reaches it (per newton of load)."""

    efficiency: float
    speed_per_newton: float  # v / F at the best motion [m/s per N]
    voltage_per_newton: float  # U / F there [V per N]
    output_stage: str
    input_stage: str


def steady_efficiency_bound(system: SymbolicSystem, powers: Powers, equations: SteadyEquations | None = None,
                            output_stage: str = "cylinder_output", input_stage: str = "electric_input") -> EfficiencyBound:
    """The largest ``P_output_stage / P_input_stage`` of ``system`` at any steady motion (any load, any voltage).

    Raises
    ------
    CapabilityError
        Where the model has no steady motion, or its steady stage powers are not quadratic in the load and speed.
    """
    names = [*(s.name for s in system.states), *system.inputs]
    table = np.array([[point[n] for n in names] for point in
                      (steady_motion(system, load, speed, equations) for load, speed in BASIS)])
    combined = np.array([table[0] + table[1], table[0] - table[1]])  # what a linear map gives at the last two
    if np.any(np.abs(table[2:] - combined) > 1e-6 * (np.abs(table).max(axis=0) + 1e-300)):
        raise CapabilityError(f"{system.graph.source}: the steady motion is not linear in the load and speed: "
                              "no efficiency bound from three motions")
    n = len(system.states)
    rows = powers(table[:, :n], table[:, n:])
    best = _largest_ratio(_form(rows[f"P_{output_stage}"]), _form(rows[f"P_{input_stage}"]))
    if best is None:
        raise CapabilityError(f"{system.graph.source}: no steady motion draws power from the {input_stage} stage")
    eta, (a, b) = best
    load, speed = a * BASIS[0][0], b * BASIS[1][1]
    voltage = a * table[0, names.index("U")] + b * table[1, names.index("U")]
    return EfficiencyBound(eta, float(speed / load), float(voltage / load), output_stage, input_stage)


def _form(values: np.ndarray) -> np.ndarray:
    """``M`` of ``P(a, b) = [a b] M [a b]^T`` from ``P`` at (1, 0), (0, 1), (1, 1) and (1, -1); refused when the
    last disagrees (the power is not a quadratic form of the motion)."""
    p10, p01, p11, p1m = map(float, values)
    cross = (p11 - p10 - p01) / 2
    if abs(p10 + p01 - 2 * cross - p1m) > 1e-6 * max(abs(p10), abs(p01), abs(p11), abs(p1m), 1e-300):
        raise CapabilityError("a steady stage power is not a quadratic form of the load and speed: no bound from three motions")
    return np.array([[p10, cross], [cross, p01]])


def _largest_ratio(out: np.ndarray, into: np.ndarray) -> tuple[float, np.ndarray] | None:
    """The largest ``w^T out w / w^T into w`` over the directions ``w`` with ``w^T into w > 0`` and ``w[0] != 0``
    (a load), and its ``w``: a stationary ratio ``eta`` makes ``out - eta into`` singular, and ``w`` is its null
    vector."""
    a = into[0, 0] * into[1, 1] - into[0, 1] ** 2
    b = -(out[0, 0] * into[1, 1] + out[1, 1] * into[0, 0] - 2 * out[0, 1] * into[0, 1])
    c = out[0, 0] * out[1, 1] - out[0, 1] ** 2
    roots = np.roots([a, b, c])
    candidates = []
    for eta in roots[np.isreal(roots)].real:
        pencil = out - eta * into
        row = max(pencil, key=lambda r: np.abs(r).sum())  # the null vector of a singular 2 x 2: normal to a row
        w = np.array([-row[1], row[0]])
        if w @ into @ w > 0 and w[0] != 0:
            candidates.append((float(w @ out @ w / (w @ into @ w)), w))
    return max(candidates, key=lambda candidate: candidate[0]) if candidates else None
