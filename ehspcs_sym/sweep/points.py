"""The points of a sweep: a Cartesian grid, or samples of parameter distributions.

A grid axis is a list of values (``NAME=v1,v2,...``) or an evenly spaced
range (``NAME=start:stop:num``, or ``...:log`` for geometric spacing); the
points are the Cartesian product of the axes, the first axis varying
slowest.  A Monte Carlo sweep draws ``N`` points from independent
distributions, ``uniform(a,b)``, ``normal(mu,sigma)`` or
``lognormal(mu,sigma)`` (``mu`` and ``sigma`` of the logarithm), either as
plain pseudo-random draws or as a Latin hypercube (one draw in each of ``N``
equal-probability strata of every parameter, McKay, Beckman and Conover
1979); both map uniform numbers ``w`` in ``(0, 1)`` through the inverse
distribution function, so a seed gives the same points on every machine.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.numbers import read_count, read_number

RESERVED_COLUMNS = frozenset({"sample", "status", "message"})
DISTRIBUTIONS = ("uniform", "normal", "lognormal")
EXTREME_DRAWS = (2.0**-53, 1.0 - 2.0**-53)
"""The smallest positive and the largest uniform draw of numpy's generators (53-bit doubles in [0, 1)):
a distribution whose quantiles there are not finite doubles would give a point that fails."""
METHODS = ("random", "lhs")
_CALL = re.compile(r"\s*([a-z]+)\s*\(\s*([^,()]+?)\s*,\s*([^,()]+?)\s*\)\s*\Z")


class SweepError(EhspcsError):
    """A sweep cannot be set up or did not produce a single result."""


@dataclass(frozen=True)
class SweepPoints:
    """The parameter values of every point: ``values[k, j]`` is parameter ``names[j]`` at point ``k``.

    Attributes
    ----------
    names
        The swept parameters, in column order.
    values
        ``(points, len(names))`` float64 array.
    kind
        ``"grid"`` or ``"samples"``.
    axes
        For a grid, the values along each axis (in ``names`` order); empty otherwise.
    """

    names: tuple[str, ...]
    values: np.ndarray
    kind: str
    axes: tuple[tuple[float, ...], ...] = ()

    def __len__(self) -> int:
        return self.values.shape[0]

    def point(self, index: int) -> dict[str, float]:
        return {name: float(v) for name, v in zip(self.names, self.values[index])}


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: ``kind`` in :data:`DISTRIBUTIONS` with its two numbers."""

    kind: str
    first: float
    second: float

    def __post_init__(self) -> None:
        if self.kind not in DISTRIBUTIONS:
            raise SweepError(f"unknown distribution {self.kind!r} (valid: {', '.join(DISTRIBUTIONS)})")
        if not (math.isfinite(self.first) and math.isfinite(self.second)):
            raise SweepError(f"{self}: the numbers must be finite")
        if self.kind == "uniform" and not self.first < self.second:
            raise SweepError(f"uniform({self.first:g}, {self.second:g}): needs a < b")
        if self.kind != "uniform" and not self.second > 0:
            raise SweepError(f"{self.kind}({self.first:g}, {self.second:g}): sigma must be positive")
        low, high = (float(v) for v in self.quantile(np.array(EXTREME_DRAWS)))
        if not (math.isfinite(low) and math.isfinite(high)):
            raise SweepError(f"{self}: its samples overflow a double (from {low:g} to {high:g} at the extreme draws)")
        if self.kind == "lognormal" and low < sys.float_info.min:
            raise SweepError(f"{self}: its samples underflow a double (down to {low:g} at the extreme draws)")

    def quantile(self, w: np.ndarray) -> np.ndarray:
        """The inverse distribution function at ``w`` in ``(0, 1)``."""
        from scipy.special import ndtri

        with np.errstate(over="ignore", under="ignore", invalid="ignore"):  # out of range: refused in __post_init__
            if self.kind == "uniform":
                return self.first + (self.second - self.first) * w
            z = self.first + self.second * ndtri(w)
            return z if self.kind == "normal" else np.exp(z)

    def __str__(self) -> str:
        return f"{self.kind}({self.first:g},{self.second:g})"


@dataclass(frozen=True)
class MonteCarlo:
    """``count`` points drawn from ``distributions`` with ``seed``; ``method`` ``"random"`` or ``"lhs"``."""

    count: int
    distributions: Mapping[str, Distribution]
    seed: int = 0
    method: str = "random"


MAX_POINTS = 10_000_000
"""Most points one sweep takes (about 6 hours at 26,000 points a minute, a table of about 2 GB): more is
refused before any point is made, so a typo such as ``R_w=1:2:100000000`` is one line, not a hang."""


def _check_count(count: int, where: str) -> None:
    if count > MAX_POINTS:
        raise SweepError(f"{where}: {count} points, more than a sweep takes (at most {MAX_POINTS})")


def _number(text: str, where: str) -> float:
    """A grid value or distribution argument, read strictly (:func:`ehspcs_sym.numbers.read_number`)."""
    return read_number(text.strip(), where, SweepError)


def _check_name(name: str, where: str) -> str:
    name = name.strip()
    if not name:
        raise SweepError(f"{where}: expected NAME=...")
    if name in RESERVED_COLUMNS:
        raise SweepError(f"{where}: {name!r} is a column of the result, not a parameter")
    return name


def parse_axis(text: str) -> tuple[str, tuple[float, ...]]:
    """``NAME=v1,v2,...`` or ``NAME=start:stop:num[:log]`` -> (name, values)."""
    where = f"--grid {text!r}"
    name, sep, spec = text.partition("=")
    if not sep:
        raise SweepError(f"{where}: expected NAME=v1,v2,... or NAME=start:stop:num[:log]")
    name = _check_name(name, where)
    if ":" in spec:
        parts = spec.split(":")
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3].strip() != "log"):
            raise SweepError(f"{where}: a range is start:stop:num or start:stop:num:log")
        start, stop = _number(parts[0], where), _number(parts[1], where)
        count = read_count(parts[2].strip(), f"{where}: num", SweepError)
        if count < 1:
            raise SweepError(f"{where}: num must be at least 1")
        _check_count(count, where)
        if len(parts) == 4:
            if start <= 0 or stop <= 0:
                raise SweepError(f"{where}: a log range needs positive start and stop")
            values = np.geomspace(start, stop, count)
        else:
            values = np.linspace(start, stop, count)
        return name, tuple(float(v) for v in values)
    values = tuple(_number(item, where) for item in spec.split(","))
    return name, values


def parse_distribution(text: str) -> tuple[str, Distribution]:
    """``NAME=uniform(a,b)``, ``NAME=normal(mu,sigma)`` or ``NAME=lognormal(mu,sigma)``."""
    where = f"--dist {text!r}"
    name, sep, spec = text.partition("=")
    match = _CALL.match(spec) if sep else None
    if match is None:
        raise SweepError(f"{where}: expected NAME=uniform(a,b), NAME=normal(mu,sigma) or NAME=lognormal(mu,sigma)")
    kind, first, second = match.groups()
    first, second = _number(first, where), _number(second, where)
    try:
        return _check_name(name, where), Distribution(kind, first, second)
    except SweepError as exc:
        raise SweepError(f"{where}: {exc.problems[0]}") from None


def grid_points(axes: Mapping[str, Sequence[float]]) -> SweepPoints:
    """The Cartesian product of the axes (the first varying slowest)."""
    if not axes:
        raise SweepError("a grid needs at least one axis")
    names = tuple(axes)
    _check_count(math.prod(len(axes[n]) for n in names), "--grid")
    columns = [np.asarray(axes[n], dtype=float) for n in names]
    for name, column in zip(names, columns):
        if column.ndim != 1 or column.size == 0 or not np.all(np.isfinite(column)):
            raise SweepError(f"grid axis {name}: needs one or more finite values")
    mesh = np.meshgrid(*columns, indexing="ij")
    values = np.column_stack([m.ravel() for m in mesh])
    return SweepPoints(names, values, "grid", tuple(tuple(float(v) for v in c) for c in columns))


def sample_points(plan: MonteCarlo) -> SweepPoints:
    """``plan.count`` points, pseudo-random or Latin hypercube, reproducible from ``plan.seed``."""
    if plan.method not in METHODS:
        raise SweepError(f"unknown sampling method {plan.method!r} (valid: {', '.join(METHODS)})")
    if plan.count < 1:
        raise SweepError("--sample needs a positive number of points")
    _check_count(plan.count, f"--sample {plan.count}")
    if not plan.distributions:
        raise SweepError("--sample needs at least one --dist NAME=...")
    names = tuple(plan.distributions)
    if plan.method == "lhs":
        from scipy.stats import qmc

        uniforms = qmc.LatinHypercube(d=len(names), seed=np.random.default_rng(plan.seed)).random(plan.count)
    else:
        uniforms = np.random.default_rng(plan.seed).random((plan.count, len(names)))
    uniforms = np.clip(uniforms, np.finfo(float).tiny, 1 - np.finfo(float).eps)  # the quantiles stay finite
    values = np.column_stack([plan.distributions[n].quantile(uniforms[:, j]) for j, n in enumerate(names)])
    return SweepPoints(names, values, "samples")
