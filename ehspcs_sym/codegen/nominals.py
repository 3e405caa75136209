"""The nominal of each continuous state of an FMU: the typical magnitude of the state in operation.

An importer scales its absolute tolerance by the nominal (FMPy's CVode: ``atol_i = rtol * nominal_i``,
FMI 2.0 section 2.2.7); the FMI default of 1 is as large as the built-in model's volume states
(1e-10..1e-7 m^3) and shaft twist (1e-8 rad) are small, so CVode held them to no digits at all.  A
nominal too large loosens the importer's tolerance (wrong numbers), one too small only costs it steps,
so the rule below errs small where it must guess.

The rule (:func:`state_nominals`), derived from the model at build time:

* the linearisation at rest (``x = 0, u = 0``; the model's constant sources included as the
  response they drive) is stepped from rest, each input on its own to its reference magnitude;
* the reference magnitude of an input is 1 in the unit the model writes it in (1 V, 1 N, 1 L/min;
  1 in SI for an input without a unit); where the model declares drive limits (``i_max``,
  ``omega_max`` of :mod:`ehspcs_sym.drive_limits`) every input's is scaled by one factor, the
  largest that keeps each limited output (``i``, ``omega``) within its limit under each input
  stepped alone (one factor, not one per input: a load that a spring carries hardly moves the
  drive's current, and its own factor would be a step of meganewtons);
* the response is followed by backward Euler steps on a geometric time grid (ratio 2^(1/4), from
  2^-40 of the horizon) with a sparse LU of ``I - h A`` per step, so the work is linear in the
  states for a banded model and no dense ``NX x NX`` matrix is formed; the steps are L-stable,
  so a mode faster than the grid is damped and its overshoot not counted (within about a factor
  2 of the exact peak, on the small side);
* the horizon is the model's slowest time scale: until every state's rate has stopped changing
  (within :data:`SETTLED` of its peak over each of two octaves) after some rate has changed from
  its first value (a state whose rate never changes, a free integrator of a constant input, has
  no time scale of its own), bounded by the FMU's default stop time; a free integrator (a
  position) so gets the distance covered in that time;
* a state's nominal is its largest ``|x_i|`` over those responses, rounded to 2 significant digits.

A state the responses do not reach (zero, or not finite: an unstable or singular linearisation,
one that has no value at a kink) gets the smallest nominal of the states of its unit, else
:data:`FALLBACK` (FMI's value for a state of unknown size); :func:`fallback_warning` names them.
``ehspcs-gen fmu --nominal NAME=VALUE`` replaces any state's nominal (in the state's SI unit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError, did_you_mean

RATIO = 2.0 ** 0.25
"""Ratio of consecutive times of the grid (four steps an octave)."""
OCTAVES = 40
"""The grid starts this many octaves below the horizon (2^-40 of 2 s: 1.8e-12 s)."""
SETTLED = 1e-2
"""A state's rate has settled when it moves by less than this fraction of its peak over an octave."""
FALLBACK = 1.0
"""The nominal of a state no response reaches and no state of its unit scales: FMI 2.0's value for a state of
unknown size."""


@dataclass(frozen=True)
class StateNominals:
    """The nominals of a model's states and how they were found.

    Attributes
    ----------
    values
        One positive finite nominal per state, in state order.
    magnitudes
        The reference magnitude (SI) each input was stepped to.
    horizon
        The time [s] the responses were followed for.
    fallback
        The states that got a fallback nominal (not reached by any response), in state order.
    reason
        Why no response was computed at all (the linearisation at rest has no finite value), or None.
    """

    values: tuple[float, ...]
    magnitudes: Mapping[str, float]
    horizon: float
    fallback: tuple[str, ...] = ()
    reason: str | None = None


def check_overrides(system: SymbolicSystem, overrides: Mapping[str, float]) -> None:
    """Refuse a ``--nominal NAME=VALUE`` whose name is not a state or whose value is not positive and finite.

    Raises
    ------
    EhspcsError
        In one line naming the assignment.
    """
    names = [s.name for s in system.states]
    for name, value in overrides.items():
        if name not in names:
            raise EhspcsError(f"--nominal {name}: not a state{did_you_mean(name, names)} "
                              f"(states: {', '.join(names[:12])}{', ...' if len(names) > 12 else ''})")
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise EhspcsError(f"--nominal {name}={value!r}: a nominal must be a positive finite number (in the unit of {name})")


def state_nominals(system: SymbolicSystem, stop_time: float, overrides: Mapping[str, float] | None = None) -> StateNominals:
    """The nominal of each state of ``system`` (the module's rule), ``overrides`` (checked) replacing the rule's.

    Parameters
    ----------
    system
        The derived model, at the parameter values the FMU starts with.
    stop_time
        The FMU's default stop time: the longest horizon of the responses.
    overrides
        State name -> nominal, given by the user.
    """
    overrides = dict(overrides or {})
    check_overrides(system, overrides)
    names = [s.name for s in system.states]
    peaks, magnitudes, horizon, reason = _response_peaks(system, stop_time)
    values, fallback = [], []
    for i, name in enumerate(names):
        peak = float(peaks[i]) if peaks is not None else 0.0
        if math.isfinite(peak) and peak > 0:
            values.append(float(f"{peak:.2g}"))
        else:
            values.append(0.0)
            if name not in overrides:
                fallback.append(i)
    units = _state_units(system)
    for i in fallback:
        same = [values[k] for k, unit in enumerate(units) if unit is not None and unit == units[i] and values[k] > 0]
        values[i] = min(same) if same else FALLBACK
    for name, value in overrides.items():
        values[names.index(name)] = float(value)
    return StateNominals(tuple(values), magnitudes, horizon, tuple(names[i] for i in fallback), reason)


def fallback_warning(nominals: StateNominals) -> str | None:
    """The one-line warning of ``ehspcs-gen fmu`` for states whose nominal is a fallback, or None."""
    if not nominals.fallback:
        return None
    shown = ", ".join(nominals.fallback[:8]) + (", ..." if len(nominals.fallback) > 8 else "")
    why = nominals.reason or "no step of an input from rest reaches them in the linearisation at rest"
    return (f"state nominals: {shown} got the smallest nominal of the states of their unit, else {FALLBACK:g} ({why}); "
            f"an importer's absolute tolerance is its relative tolerance times the nominal: give "
            f"--nominal NAME=VALUE with each state's typical magnitude")


def _state_units(system: SymbolicSystem) -> list[str | None]:
    from ehspcs_sym.check import variable_units

    try:
        units = variable_units(system).units
    except EhspcsError:
        return [None] * len(system.states)
    return [units.get(s.name, (None, None))[0] for s in system.states]


def _input_scales(system: SymbolicSystem) -> np.ndarray:
    """1 in the unit each input is written in, in SI (1 where it has none or it does not parse)."""
    from ehspcs_sym.units import parse_unit_text

    units = {item.name: item.unit for item in system.graph.inputs}
    scales = []
    for name in system.inputs:
        try:
            scale = float(parse_unit_text(units[name]).scale) if units.get(name) else 1.0
        except (EhspcsError, KeyError, TypeError, ValueError):
            scale = 1.0
        scales.append(scale if math.isfinite(scale) and scale > 0 else 1.0)
    return np.array(scales, dtype=float)


def _response_peaks(system: SymbolicSystem, stop_time: float):
    """``(peaks, magnitudes, horizon, reason)``: the largest ``|x_i|`` over the responses (None with a reason
    where the linearisation at rest has no finite value)."""
    import scipy.sparse

    from ehspcs_sym.drive_limits import LIMIT_OUTPUTS, declared_limits
    from ehspcs_sym.simulate.affine import constant_terms
    from ehspcs_sym.statespace import linearise

    n, m = len(system.states), len(system.inputs)
    scales = _input_scales(system)
    magnitudes = dict(zip(system.inputs, scales.tolist()))
    values = system.graph.parameter_values
    with np.errstate(all="ignore"):
        try:
            numeric = linearise(system).numeric_sparse(values)
            rates = constant_terms(system).at(system, values).rates
        except (ArithmeticError, ValueError, EhspcsError) as exc:
            return None, magnitudes, 0.0, f"the linearisation at rest has no value: {str(exc)[:80]}"
    a = scipy.sparse.csc_matrix(numeric.A, dtype=float)
    drives = numeric.B.toarray() * scales[None, :] if m else np.zeros((n, 0))
    constant = np.asarray(rates, dtype=float).reshape(n, 1)
    if np.any(constant != 0):
        drives = np.hstack([drives, constant])
    if not (np.all(np.isfinite(a.data)) and np.all(np.isfinite(drives))):
        return None, magnitudes, 0.0, "the linearisation at rest is not finite"
    if not drives.shape[1] or not np.any(drives):
        return None, magnitudes, 0.0, "the model has no input or constant source"
    horizon = float(stop_time)
    limits = [(values[name], system.output_names.index(LIMIT_OUTPUTS[name])) for name in declared_limits(system)
              if LIMIT_OUTPUTS[name] in system.output_names]
    rows = [k for _, k in limits]
    c = scipy.sparse.csr_matrix(numeric.C, dtype=float)[rows] if rows else None
    d = numeric.D.toarray()[rows] * scales[None, :] if rows and m else None
    peaks_x, peaks_y, horizon = _march(a, drives, horizon, c, d, m)
    if not np.all(np.isfinite(peaks_x)):
        return None, magnitudes, horizon, "the response at rest is not finite (an unstable linearisation?)"
    factors = np.ones(drives.shape[1])
    allowed = [limit / peaks_y[r, j] for r, (limit, _) in enumerate(limits) for j in range(m) if peaks_y[r, j] > 0]
    if allowed and math.isfinite(min(allowed)) and min(allowed) > 0:
        factors[:m] = min(allowed)  # one factor for every input: none alone drives a limited output past its limit
        magnitudes = {name: float(scale * factors[0]) for name, scale in zip(system.inputs, scales)}
    return (peaks_x * factors[None, :]).max(axis=1), magnitudes, horizon, None


def _march(a, drives: np.ndarray, horizon: float, c, d, m: int):
    """Backward Euler from rest under each column of ``drives`` on the geometric grid: the peak ``|x|`` per state
    and column, the peak ``|y|`` of the rows of ``c``/``d`` per row and input column, and the horizon reached."""
    import scipy.sparse
    import scipy.sparse.linalg

    n, columns = drives.shape
    identity = scipy.sparse.identity(n, format="csc")
    x = np.zeros((n, columns))
    peak_x = np.zeros((n, columns))
    peak_r = np.zeros((n, columns))
    peak_y = np.zeros((0 if c is None else c.shape[0], m))
    history, first, moved = [], None, False
    t, time = 0.0, horizon * 2.0 ** -OCTAVES
    steps_per_octave = round(math.log(2.0) / math.log(RATIO))
    with np.errstate(all="ignore"):
        while True:
            h = time - t
            try:
                lu = scipy.sparse.linalg.splu((identity - h * a).tocsc())
                x = lu.solve(x + h * drives)
            except (RuntimeError, ValueError):
                x = np.full_like(x, np.nan)
            if not np.all(np.isfinite(x)):
                return np.full(n, np.nan)[:, None] * np.ones((1, columns)), peak_y, time
            rates = a @ x + drives
            np.maximum(peak_x, np.abs(x), out=peak_x)
            np.maximum(peak_r, np.abs(rates), out=peak_r)
            if c is not None and m:
                np.maximum(peak_y, np.abs(c @ x[:, :m] + d), out=peak_y)
            history.append(rates)
            first = rates if first is None else first
            moved = moved or bool(np.any(np.abs(rates - first) > SETTLED * peak_r))
            t = time
            if t >= horizon or (moved and _settled(history, peak_r, steps_per_octave)):
                return peak_x, peak_y, t
            history = history[-2 * steps_per_octave:]
            time = min(time * RATIO, horizon)
            if horizon - time < 1e-9 * horizon:
                time = horizon


def _settled(history: list[np.ndarray], peak_r: np.ndarray, octave: int) -> bool:
    """Whether every rate moved by at most :data:`SETTLED` of its peak over each of the last two octaves."""
    if len(history) <= 2 * octave:
        return False
    now, one, two = history[-1], history[-1 - octave], history[-1 - 2 * octave]
    bound = SETTLED * peak_r
    return bool(np.all(np.abs(now - one) <= bound) and np.all(np.abs(one - two) <= bound))
