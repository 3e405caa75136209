"""The phase of a frequency response, continuous in frequency from its low-frequency asymptote.

The angle of ``G(j w)`` is known only modulo ``2 pi``; which branch is the phase must not depend on the
grid it is asked on (unwrapped along the asked grid alone, ``--freq 50`` gave +34 deg where a grid from
1 Hz gave -326 deg for the same pure lag).  The convention is Bode's: as ``w -> 0+`` the phase is that of
the leading low-frequency term ``K_0 s^-r`` (``K_0 < 0``: -180 deg, each integrator -90 deg, each
differentiator +90 deg), then continuous in ``w``; a pole or a zero on the imaginary axis is taken as the
limit of a damped one (a pole adds -180 deg where it is crossed, a zero +180 deg).

The branch at each asked frequency is found by following ``G`` along an internal grid from below every
pole and zero up to it.  Along ``w`` the angle of each factor ``j w - p`` of a pole or zero off the axis,
``p = sigma + j omega``, changes at the rate ``|sigma| / (sigma^2 + (w - omega)^2)``, so by at most
``pi`` in all; the sum of these variations, ``V(w)``, is monotone and is cut at every multiple of
``pi / 4`` (bisection, to neighbouring doubles): between two successive points of the grid (those cuts,
the asked frequencies) the phase of the rational function changes by at most ``pi / 4`` apart from the
jumps at the axis, however lightly damped a mode (a damping ratio of 1e-12 needs points 1e-12 apart near
it; at most ``4 (poles + zeros)`` cuts whatever the damping, and of their points the walk evaluates ``G``
only where the asked grid is coarser than the bound, :meth:`PhaseGuide.needed`).  Each step takes the
branch of the computed angle nearest to the previous phase plus the change the poles and zeros predict
(that change is at most ``pi / 4``, or the axis jumps, so a misplaced zero cannot move the branch: the
computed ``G`` decides it).
"""

from __future__ import annotations

import math

import numpy as np

_STEP = math.pi / 4  # the largest change of the poles' and zeros' phase between two points of the walk
_BELOW = 1e-4  # the walk starts this far below the smallest pole or zero off 0 (its asymptote is then exact to ~1e-4 rad)
_AXIS_CLUSTER = 1e-6  # poles and zeros on the axis this close (relative) are one crossing (an unseen mode cancels)


def root_tolerance(roots: np.ndarray, rank_tolerance: float, n: int) -> np.ndarray:
    """Below which ``|Re r|`` a root lies on the axis (and ``|r|`` at the origin): the rank tolerance of ``A``,
    or for a root larger than ``A`` (a zero) ``1e3 n eps |r|``, what doubles resolve of it."""
    return np.maximum(rank_tolerance, 1e3 * n * np.finfo(float).eps * np.abs(roots))


class PhaseGuide:
    """The phase change the poles and zeros predict from ``0+`` to ``w``, and the internal grid of the walk."""

    def __init__(self, poles: np.ndarray, zeros: np.ndarray, rank_tolerance: float, n: int):
        roots = np.concatenate([np.asarray(poles, dtype=complex), np.asarray(zeros, dtype=complex)])
        signs = np.concatenate([-np.ones(len(poles)), np.ones(len(zeros))])  # a zero adds its angle, a pole takes it
        tolerance = root_tolerance(roots, rank_tolerance, n)
        origin = np.abs(roots) <= tolerance
        axis = ~origin & (np.abs(roots.real) <= tolerance)
        off = ~origin & ~axis
        self.origin_order = int(np.sum(origin & (signs < 0)) - np.sum(origin & (signs > 0)))  # net poles at s = 0
        self.sigma, self.omega, self.sign = np.abs(roots.real[off]), roots.imag[off], signs[off]
        self.direction = -np.sign(roots.real[off])  # the angle of j w - r rises for a stable root, falls for an unstable one
        self.crossings = _axis_crossings(roots.imag[axis], signs[axis])
        moduli = np.abs(roots[~origin])
        self.lowest = float(moduli.min()) if len(moduli) else None
        self.highest = float(moduli.max()) if len(moduli) else None

    def variation(self, w: np.ndarray) -> np.ndarray:
        """``V(w)``: the summed (unsigned) change of the angles of the factors off the axis from 0 to ``w``."""
        w = np.asarray(w, dtype=float)[..., None]
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # arctan(inf) is pi/2
            return np.sum(np.arctan((w - self.omega) / self.sigma) + np.arctan(self.omega / self.sigma), axis=-1)

    def change(self, w: np.ndarray) -> np.ndarray:
        """The phase change [rad] of the poles and zeros from ``0+`` to ``w``: the continuous angle of each factor
        and ``pi`` per zero (``-pi`` per pole) on the axis below ``w`` (half of it at the crossing itself)."""
        w = np.asarray(w, dtype=float)
        columns = w[..., None]
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):  # arctan(inf) is pi/2
            steady = np.sum(self.sign * self.direction * (np.arctan((columns - self.omega) / self.sigma)
                                                          + np.arctan(self.omega / self.sigma)), axis=-1)
        jumps = np.zeros(w.shape)
        for place, net in self.crossings:
            jumps += math.pi * net * np.where(w > place, 1.0, np.where(w == place, 0.5, 0.0))
        return steady + jumps

    def grid(self, lowest_asked: float) -> np.ndarray:
        """The internal points [rad/s]: the start ``w_0`` and ``10 w_0`` (below every pole and zero off 0, and below
        the asked frequencies) and the cuts of ``V`` at every multiple of ``pi / 4``, both sides of each."""
        if self.lowest is None:
            return np.array([lowest_asked, 10 * lowest_asked])
        start = min(_BELOW * self.lowest, lowest_asked)
        top = min(self.highest / _BELOW, 1e300)
        targets = _STEP * np.arange(1, int(self.variation(np.array([top]))[0] / _STEP) + 1)
        low, high = np.full(len(targets), math.log(start)), np.full(len(targets), math.log(top))
        for _ in range(80):  # halves a log range of at most ~1500 to below the spacing of doubles
            middle = 0.5 * (low + high)
            below = self.variation(np.exp(middle)) < targets
            low, high = np.where(below, middle, low), np.where(below, high, middle)
        return np.concatenate([[start, 10 * start], np.exp(low), np.exp(high)])


    def needed(self, internal: np.ndarray, asked: np.ndarray) -> np.ndarray:
        """The points of ``internal`` the walk needs beside ``asked``: its first two (the start) and those without
        which two successive points would be more than ``pi / 4`` of ``V`` apart (a grid fine enough already,
        such as the paper model's 400 points below its shaft mode, needs none of them)."""
        points = np.concatenate([internal, asked])
        kinds = np.concatenate([np.arange(len(internal)), np.full(len(asked), -1)])
        order = np.lexsort((kinds >= 0, points))
        points, kinds = points[order], kinds[order]
        variation = self.variation(points)
        keep, last = [0, 1], variation[0]  # (the start is the lowest point)
        for i, kind in enumerate(kinds):
            if kind < 0 or kind in (0, 1):  # asked, or the start: always there
                last = variation[i]
            elif i + 1 < len(points) and variation[i + 1] - last > _STEP:  # without it the next step would be too long
                keep.append(int(kind))
                last = variation[i]
        return internal[np.unique(keep)]


def _axis_crossings(omegas: np.ndarray, signs: np.ndarray) -> list[tuple[float, int]]:
    """``(omega, zeros - poles)`` of the roots on the positive imaginary axis, those within ``_AXIS_CLUSTER``
    of each other one crossing (an undamped mode the pair does not see is a pole and a zero there: none)."""
    keep = omegas > 0
    order = np.argsort(omegas[keep])
    places, nets = omegas[keep][order], signs[keep][order]
    crossings: list[tuple[list[float], int]] = []
    for place, net in zip(places, nets):
        if crossings and place - crossings[-1][0][-1] <= _AXIS_CLUSTER * place:
            crossings[-1][0].append(float(place))
            crossings[-1] = (crossings[-1][0], crossings[-1][1] + int(net))
        else:
            crossings.append(([float(place)], int(net)))
    return [(float(np.mean(group)), net) for group, net in crossings if net]


def low_frequency_phase(near: complex, beyond: complex, origin_order: int) -> tuple[float, bool]:
    """The phase [rad] of the leading low-frequency term ``K_0 s^-r`` from ``G`` at ``w_0`` and ``10 w_0``, and
    whether the sign of ``K_0`` is in it: ``r`` from the slope of ``|G|`` (``|G(w_0) / G(10 w_0)| = 10^r``; the
    net count of poles at 0 where the slope is not a whole number or ``G`` is not finite there), the sign of
    ``K_0`` from the angle at ``w_0``: ``-r pi/2``, or ``-pi - r pi/2`` for ``K_0 < 0`` (``-r pi/2`` and False
    where ``G(w_0)`` is not a finite non-zero number: the first point of the walk with an angle decides)."""
    order = origin_order
    usable = all(np.isfinite(g) and g != 0 for g in (near, beyond))
    if usable:
        decades = math.log10(abs(near) / abs(beyond))
        if abs(decades - round(decades)) < 1e-2:
            order = round(decades)
    base = -order * math.pi / 2
    if not (np.isfinite(near) and near != 0):
        return base, False
    return base - math.pi if _opposite(math.atan2(near.imag, near.real), base) else base, True


def _opposite(angle: float, phase: float) -> bool:
    """Whether ``angle`` is nearer ``phase + pi`` than ``phase`` (modulo ``2 pi``)."""
    return abs(math.remainder(angle - phase, 2 * math.pi)) > math.pi / 2


def continuous_phase(guide: PhaseGuide, omegas: np.ndarray, angles: np.ndarray, internal: np.ndarray,
                     internal_response: np.ndarray) -> np.ndarray:
    """The phase [rad] at ``omegas`` (their angles ``angles``, NaN where unknown: on a pole, an underflow of
    unknown phase) continuous from the low-frequency asymptote, followed along ``internal`` (whose first two
    points are ``w_0`` and ``10 w_0``, :meth:`PhaseGuide.grid`) with the response ``internal_response`` there."""
    start, signed = low_frequency_phase(complex(internal_response[0]), complex(internal_response[1]), guide.origin_order)
    with np.errstate(invalid="ignore"):
        internal_angles = np.angle(internal_response)
    internal_angles = np.where(np.isfinite(internal_response) & (np.abs(internal_response) >= np.finfo(float).tiny),
                               internal_angles, np.nan)
    points = np.concatenate([omegas, internal])
    known = np.concatenate([angles, internal_angles])
    asked = np.concatenate([np.arange(len(omegas)), np.full(len(internal), -1)])
    order = np.lexsort((asked < 0, points))  # by frequency; an asked point before an internal one at the same w
    predicted = guide.change(points[order])
    phase = np.full(len(omegas), np.nan)
    previous, previous_change = start, 0.0
    for index, angle, change in zip(asked[order], known[order], predicted):
        if not np.isfinite(angle):
            continue
        if not signed:  # the sign of K_0 from the first angle known
            previous, signed = previous - math.pi if _opposite(angle, previous + change) else previous, True
        target = previous + change - previous_change
        value = angle + 2 * math.pi * round((target - angle) / (2 * math.pi))
        previous, previous_change = value, change
        if index >= 0:
            phase[index] = value
    return phase
