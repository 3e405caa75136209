"""The nominal of each continuous state of an FMU: the typical magnitude of the state in operation.

An importer scales its absolute tolerance by the nominal (FMPy's CVode: ``atol_i = rtol * nominal_i``,
FMI 2.0 section 2.2.7); the FMI default of 1 is as large as the built-in model's volume states
(1e-10..1e-7 m^3) and shaft twist (1e-8 rad) are small, so CVode held them to no digits at all.  A
nominal too large loosens the importer's tolerance (wrong numbers), one too small only costs it steps,
so the rule below errs small where it must guess.

The rule (:func:`state_nominals`), derived from the model at build time:

* the linearisation at rest (``x = 0, u = 0``; the model's constant sources included as the
  response they drive) is stepped from rest, each input on its own to its reference magnitude;
* the reference magnitude of an input is, first, the one given (``--nominal INPUT=VALUE``, in the input's
  SI unit, which is the unit the model writes it in: the model format refuses a scaled input unit; the
  FMU's ``nominal`` attribute of that input is that value); else 1 in the unit the model writes it in
  (1 V, 1 N; 1 in SI for an input without a unit), where the model declares drive limits (``i_max``,
  ``omega_max`` of :mod:`ehspcs_sym.drive_limits`) scaled by one factor for every input not given, the
  largest that keeps each limited output (``i``, ``omega``) within its limit under each of those inputs
  stepped alone (one factor, not one per input: a load that a spring carries hardly moves the drive's
  current, and its own factor would be a step of meganewtons).  The model format holds no other scale of
  an input (no start value, no parameter of a source: a source element takes the input itself);
* the states' nominals are proportional to the inputs' reference magnitudes (the responses are linear), so
  an input that runs at 1e-4 of its reference (a flow source of 6 L/min stepped to 1 m^3/s) makes every
  nominal it drives 1e4 too large, and the importer's tolerance as loose: an input left at 1 of its unit
  with no drive limit, whose unit is one of :data:`SUSPECT_UNITS` (a flow, a volume, a speed, a length, a
  pressure, a torque, a mass flow: 1 SI unit of those is seldom a typical magnitude) or that has no unit,
  is named by :func:`input_warning` (one line on stderr from ``ehspcs-gen fmu``, naming ``--nominal``),
  unless every state's nominal is given;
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
``ehspcs-gen fmu --nominal NAME=VALUE`` replaces any state's nominal (in the state's SI unit) or sets any
input's reference magnitude (in the input's SI unit); a state's given nominal is kept as given, the other
states' follow the inputs' given magnitudes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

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
SUSPECT_UNITS = {
    "m^3/s": "1 m^3/s is 60 000 L/min",
    "m^3": "1 m^3 is 1000 L",
    "m/s": "1 m/s is a fast piston",
    "m": "1 m is a long stroke",
    "Pa": "1 Pa is 1e-5 bar",
    "N*m": "1 N*m is a large torque for a small motor, a small one for a large motor",
    "kg/s": "1 kg/s is about 70 L/min of oil",
}
"""Units (compared by dimension) of which 1 is seldom the typical magnitude of an input, with why: an input in
one of them that nothing scales is named by :func:`input_warning`."""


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
    given
        The inputs whose reference magnitude was given (``--nominal INPUT=VALUE``): input -> value (SI), the
        ``nominal`` attribute of the input in the FMU.
    suspect
        The inputs stepped to 1 of a unit that nothing scaled and whose 1 is suspect (:data:`SUSPECT_UNITS`, or
        no unit): ``(input, why)``, in input order.
    """

    values: tuple[float, ...]
    magnitudes: Mapping[str, float]
    horizon: float
    fallback: tuple[str, ...] = ()
    reason: str | None = None
    given: Mapping[str, float] = field(default_factory=dict)
    suspect: tuple[tuple[str, str], ...] = ()


def check_overrides(system: SymbolicSystem, overrides: Mapping[str, float]) -> None:
    """Refuse a ``--nominal NAME=VALUE`` whose name is neither a state nor an input or whose value is not positive
    and finite.

    Raises
    ------
    EhspcsError
        In one line naming the assignment.
    """
    names = [s.name for s in system.states]
    known = [*names, *system.inputs]
    for name, value in overrides.items():
        if name not in known:
            inputs = f"; inputs: {', '.join(system.inputs[:12])}{', ...' if len(system.inputs) > 12 else ''}" if system.inputs else ""
            raise EhspcsError(f"--nominal {name}: not a state or input{did_you_mean(name, known)} "
                              f"(states: {', '.join(names[:12])}{', ...' if len(names) > 12 else ''}{inputs})")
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
        State name -> nominal (SI), input name -> reference magnitude (SI), given by the user.
    """
    overrides = dict(overrides or {})
    check_overrides(system, overrides)
    given = {name: float(value) for name, value in overrides.items() if name in system.inputs}
    overrides = {name: value for name, value in overrides.items() if name not in given}
    names = [s.name for s in system.states]
    peaks, magnitudes, horizon, reason, limited = _response_peaks(system, stop_time, given)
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
    suspect = () if limited or set(names) <= set(overrides) else _suspect_inputs(system, given)  # every state given: no input matters
    return StateNominals(tuple(values), magnitudes, horizon, tuple(names[i] for i in fallback), reason, given, suspect)


def fallback_warning(nominals: StateNominals) -> str | None:
    """The one-line warning of ``ehspcs-gen fmu`` for states whose nominal is a fallback, or None."""
    if not nominals.fallback:
        return None
    shown = ", ".join(nominals.fallback[:8]) + (", ..." if len(nominals.fallback) > 8 else "")
    why = nominals.reason or "no step of an input from rest reaches them in the linearisation at rest"
    return (f"state nominals: {shown} got the smallest nominal of the states of their unit, else {FALLBACK:g} ({why}); "
            f"an importer's absolute tolerance is its relative tolerance times the nominal: give "
            f"--nominal NAME=VALUE with each state's typical magnitude")


def input_warning(nominals: StateNominals) -> str | None:
    """The one-line warning of ``ehspcs-gen fmu`` for inputs stepped to a suspect 1 of their unit, or None."""
    if not nominals.suspect:
        return None
    shown = "; ".join(f"{name} ({why})" for name, why in nominals.suspect[:4]) + ("; ..." if len(nominals.suspect) > 4 else "")
    one = len(nominals.suspect) == 1
    inputs, were, whose = ("input", "was", "its") if one else ("inputs", "were", "each one's")
    options = " ".join(f"--nominal {name}=VALUE" for name, _ in nominals.suspect[:4]) + (" ..." if len(nominals.suspect) > 4 else "")
    return (f"state nominals: the {inputs} {shown} {were} stepped to 1 in SI, which nothing in the model scales; the "
            f"states' nominals, and an importer's absolute tolerance (its relative tolerance times the nominal), grow "
            f"with that step: give {options} with {whose} typical magnitude in SI")


def _suspect_inputs(system: SymbolicSystem, given: Mapping[str, float]) -> tuple[tuple[str, str], ...]:
    """The inputs not in ``given`` whose unit is one of :data:`SUSPECT_UNITS` (by dimension) or that have none."""
    from ehspcs_sym.units import parse_unit

    suspects = {parse_unit(unit): (unit, why) for unit, why in SUSPECT_UNITS.items()}
    units = {item.name: item.unit for item in system.graph.inputs}
    result = []
    for name in system.inputs:
        if name in given:
            continue
        unit = units.get(name)
        if unit is None:
            result.append((name, "no unit"))
            continue
        try:
            dimension = parse_unit(unit)
        except EhspcsError:
            continue
        if dimension in suspects:
            result.append((name, f"{unit}: {suspects[dimension][1]}"))
    return tuple(result)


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


def _response_peaks(system: SymbolicSystem, stop_time: float, given: Mapping[str, float]):
    """``(peaks, magnitudes, horizon, reason, limited)``: the largest ``|x_i|`` over the responses (None with a
    reason where the linearisation at rest has no finite value), the inputs' given magnitudes (SI) kept, and
    whether drive limits scaled the others."""
    import scipy.sparse

    from ehspcs_sym.drive_limits import LIMIT_OUTPUTS, declared_limits
    from ehspcs_sym.simulate.affine import constant_terms
    from ehspcs_sym.statespace import linearise

    n, m = len(system.states), len(system.inputs)
    scales = _input_scales(system)
    free = np.array([name not in given for name in system.inputs], dtype=bool)
    for j, name in enumerate(system.inputs):
        if name in given:
            scales[j] = given[name]
    magnitudes = dict(zip(system.inputs, scales.tolist()))
    values = system.graph.parameter_values
    with np.errstate(all="ignore"):
        try:
            numeric = linearise(system).numeric_sparse(values)
            rates = constant_terms(system).at(system, values).rates
        except (ArithmeticError, ValueError, EhspcsError) as exc:
            return None, magnitudes, 0.0, f"the linearisation at rest has no value: {str(exc)[:80]}", False
    a = scipy.sparse.csc_matrix(numeric.A, dtype=float)
    drives = numeric.B.toarray() * scales[None, :] if m else np.zeros((n, 0))
    constant = np.asarray(rates, dtype=float).reshape(n, 1)
    if np.any(constant != 0):
        drives = np.hstack([drives, constant])
    if not (np.all(np.isfinite(a.data)) and np.all(np.isfinite(drives))):
        return None, magnitudes, 0.0, "the linearisation at rest is not finite", False
    if not drives.shape[1] or not np.any(drives):
        return None, magnitudes, 0.0, "the model has no input or constant source", False
    horizon = float(stop_time)
    limits = [(values[name], system.output_names.index(LIMIT_OUTPUTS[name])) for name in declared_limits(system)
              if LIMIT_OUTPUTS[name] in system.output_names]
    rows = [k for _, k in limits]
    c = scipy.sparse.csr_matrix(numeric.C, dtype=float)[rows] if rows else None
    d = numeric.D.toarray()[rows] * scales[None, :] if rows and m else None
    peaks_x, peaks_y, horizon = _march(a, drives, horizon, c, d, m)
    if not np.all(np.isfinite(peaks_x)):
        return None, magnitudes, horizon, "the response at rest is not finite (an unstable linearisation?)", False
    factors = np.ones(drives.shape[1])
    allowed = [limit / peaks_y[r, j] for r, (limit, _) in enumerate(limits) for j in range(m) if free[j] and peaks_y[r, j] > 0]
    limited = bool(allowed and math.isfinite(min(allowed)) and min(allowed) > 0)
    if limited:
        factors[:m][free] = min(allowed)  # one factor for every input not given: none alone drives a limited output past its limit
        magnitudes = {name: float(scale * factors[j]) for j, (name, scale) in enumerate(zip(system.inputs, scales))}
    return (peaks_x * factors[None, :]).max(axis=1), magnitudes, horizon, None, limited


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
