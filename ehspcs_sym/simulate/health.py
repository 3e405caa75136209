"""Is the closed loop healthy?  Saturation, limit cycles and instability, read from a trajectory.

* **Saturation fraction**: the share of samples whose voltage is held at a
  limit: the supply ``+-u_max``, or the current window that keeps
  ``|i| <= i_max`` (recomputed from the logged current and speed with the
  design's current model).
* **Oscillation**: over the last third of the run after the last command
  change, the position error *oscillates* when it turns back at least 4 times
  (:func:`turning_points`: a reversal by more than the larger of
  :data:`OSCILLATION_FLOOR_M` and :data:`TURN_FRACTION` of its range) and half
  its range exceeds :data:`OSCILLATION_FLOOR_M`, whatever the level it swings
  about: a loop cycling about an offset (short of its command, under friction
  or an end stop) never changes the sign of its error.  The window is split
  into two halves: a **limit cycle** when the second half's swing (its range)
  is at least half the first's (the oscillation does not decay), **unstable**
  when it is more than 1.5 times it (the oscillation grows).  A window whose
  error turns back only 1 to 3 times holds fewer than two periods: it is
  **undetermined** when its second half's swing is at least half the first's
  (too short to tell a limit cycle from a slow decay: a longer run decides),
  and **none** when the swing shrinks (a settling overshoot).  The period is
  the mean spacing of the turning points of one kind (peaks, or troughs: a
  cycle whose rise and fall differ is not read off its half-swings); the
  amplitude half the second half's range, the centre its middle.
* **Rail to rail**: the drive reaches both opposite limits (``+-u_max``, or
  ``+-i_max``, within :data:`LIMIT_BAND`) within the window, however short it
  is: flagged (``window_rail_to_rail``, and warned) even when the window holds
  too few reversals for :func:`chattering`.
* **Final error**: the position error at the end of the run; a run that ends
  more than :data:`SETTLE_TOLERANCE_M` from its command has not settled, and
  says so even when nothing oscillates (a drive that saturates and lets the
  load push the piston away, a controller that stalls short of the command).
* **Settling** (``settling``, for the sweep's status): the error at the end
  against the settle band (:func:`settle_band`: :data:`SETTLE_FRACTION` of the
  command's step, or :data:`SETTLE_BAND_NO_STEP_M` without a step, the band of
  the sweep's ``settle_time_s``), read over the same window: **settled** when
  the error at the end is within the band; **diverging** when it is outside,
  ``|error|`` grows over the window by more than the band without turning back
  (:func:`turning_points`) while the drive swings between its opposite limits
  (``side`` below: both within the window) and is at one in at least
  :data:`DIVERGING_LIMITED_FRACTION` of its samples (the loop has lost the
  piston: the drive slams from rail to rail and the error keeps growing; a
  drive held on one rail while the error grows is doing all it can, a load
  outrunning it until the pressure builds, or one it cannot hold at all: the
  window cannot tell, so that is unsettled); **unsettled** when it is outside
  and still changing, by more than the band over the window's second half;
  **steady** when it is outside but holds still (an
  offset: friction or a stop short of the command).
* **Speed-limited fraction**: the share of samples whose motor speed is inside
  the band below ``+-omega_max`` where the current window closes
  (``SPEED_TAPER`` of the limit).
* **Chattering** (a limit cycle of the drive, seen in the control signal even
  when the position error keeps its sign): each sample is given the *side* the
  drive is pushed to, ``+1`` or ``-1``, when its voltage is within
  :data:`LIMIT_BAND` of ``+-u_max``, or else its current within
  :data:`LIMIT_BAND` of ``+-i_max``; ``0`` otherwise.  A *reversal* is a sample
  at one side whose previous limited sample was at the other.  At least
  :data:`CHATTER_REVERSALS` reversals, each less than :data:`CHATTER_GAP_FRACTION`
  of the run after the previous one, form an episode, reported from its first
  to its last reversal with the limits it switched between.  A clean step
  (full drive, full braking, release) has one or two reversals and is not one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ehspcs_sym.simulate.controllers import SPEED_TAPER

OSCILLATION_FLOOR_M = 1e-7
"""Half the range of the position error [m] below which a swinging error is rounding and settling, not an oscillation."""
TURN_FRACTION = 0.05
"""A turn back of the error by less than this fraction of its range over the window is a ripple, not a turning point."""
TURNING_POINTS = 4
"""Fewest turning points (two periods' worth of half-swings) that make an oscillation."""
SETTLE_TOLERANCE_M = 1e-6
"""Position error [m] at the end of a run above which the loop has not settled (issue 12: a step settles to 1 um)."""
SETTLE_FRACTION = 0.02
"""Settled: within this fraction of the commanded step (the band of the sweep's ``settle_time_s``)."""
SETTLE_BAND_NO_STEP_M = 1e-5
"""... or within this distance [m] of the command when it has no step."""
DIVERGING_LIMITED_FRACTION = 0.5
"""Fewest share of the window's samples at a drive limit (swinging between both) for a growing error to be diverging."""
SETTLING = ("settled", "steady", "unsettled", "diverging")
"""The values of :class:`LoopHealth` ``settling`` (see the module's definitions)."""
LIMIT_BAND = 0.02
"""A voltage or current within this fraction of its limit counts as at the limit for :func:`chattering`."""
CHATTER_REVERSALS = 4
"""Fewest reversals between opposite limits (two periods) that make a chattering episode."""
CHATTER_GAP_FRACTION = 0.1
"""Reversals further apart than this fraction of the run belong to separate episodes."""


@dataclass(frozen=True)
class Chattering:
    """One episode of the drive switching between opposite limits (see the module's definitions)."""

    start_s: float
    end_s: float
    reversals: int
    mean_spacing_s: float
    limits: tuple[str, ...]  # e.g. ("+380 V voltage", "-100 A current")
    error_sign_changes: int  # of the position error within the episode (0: the error keeps its sign)
    speed_limited_fraction: float  # share of the episode's samples in the speed limit's band

    def describe(self) -> str:
        """``"chattering between the +380 V voltage limit and the -100 A current limit from 1.33 to 1.57 s ..."``."""
        def side(sign: str) -> str:
            names = [name for name in self.limits if name.startswith(sign)]
            return f"the {names[0]} limit" if len(names) == 1 else f"the {' and '.join(names)} limits"

        text = (f"chattering between {side('+')} and {side('-')} from {self.start_s:.3f} to {self.end_s:.3f} s: the drive reverses "
                f"{self.reversals} times, every {1e3 * self.mean_spacing_s:.3g} ms on average (a limit cycle of the control signal")
        text += ", while the position error keeps its sign)" if self.error_sign_changes == 0 else \
            f"; the position error changes sign {self.error_sign_changes} times)"
        if self.speed_limited_fraction > 0:
            text += (f"; the speed limit narrowed the current window (the sampled speed in the last "
                     f"{100 * SPEED_TAPER:g} % below its limit, or beyond it) in {100 * self.speed_limited_fraction:.0f}% of the episode")
        return text


@dataclass(frozen=True)
class Exceedance:
    """The run's own samples of a limited quantity (``i`` or ``omega``) beyond its limit.

    The current window bounds the current the design's model *predicts* for the next sample with the speed
    frozen over the sample (docs/controller.md, Drive limits); the samples themselves can pass the limit when
    the speed changes within a sample, by more the coarser ``h``.
    """

    limit: float
    peak: float  # the largest |value| sampled
    first_s: float  # the first sample beyond the limit
    fraction: float  # the share of the samples beyond it

    @property
    def over_percent(self) -> float:
        return 100 * (self.peak / self.limit - 1)


EXCEEDANCE_TOLERANCE = 1e-9
"""Relative margin above a limit within which a sample is at the limit (rounding), not beyond it."""


def exceedance(t: np.ndarray, values: np.ndarray, limit: float) -> Exceedance | None:
    """The samples of ``values`` beyond ``+-limit`` (by more than :data:`EXCEEDANCE_TOLERANCE`), or None."""
    magnitude = np.abs(np.asarray(values, dtype=float))
    over = magnitude > limit * (1 + EXCEEDANCE_TOLERANCE)
    if not np.isfinite(limit) or not over.any():
        return None
    return Exceedance(limit=float(limit), peak=float(magnitude.max()), first_s=float(t[int(np.argmax(over))]),
                      fraction=float(over.mean()))


@dataclass(frozen=True)
class LoopHealth:
    """``simulate --json``'s ``health``: what limits held the voltage and whether the error settles."""

    voltage_limited_fraction: float
    current_limited_fraction: float
    saturation_fraction: float
    speed_limited_fraction: float
    chattering: tuple[Chattering, ...]
    oscillation: str  # "none", "decaying", "limit cycle", "unstable", "undetermined" (the window is too short to tell)
    oscillation_period_s: float | None
    oscillation_amplitude_m: float | None
    oscillation_centre_m: float | None  # the error it swings about (the middle of the second half's range)
    window_s: tuple[float, float]
    final_error_m: float  # x_ref - x at the end of the run
    over_current: Exceedance | None = None  # the run's own samples of i beyond i_max (None: never, or no limit)
    over_speed: Exceedance | None = None  # the run's own samples of omega beyond omega_max
    window_rail_to_rail: bool = False  # the drive reaches both its opposite limits within the window
    settling: str = "settled"  # "settled", "steady", "unsettled", "diverging" (SETTLING; the module's definitions)
    settle_band_m: float = SETTLE_BAND_NO_STEP_M  # the band the error at the end is held to for settling
    window_start_error_m: float | None = None  # x_ref - x at the window's first sample
    window_limited_fraction: float = 0.0  # share of the window's samples with the drive at a limit (LIMIT_BAND)

    def as_json(self) -> dict:
        return asdict(self)


def limited_samples(trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks of the samples held at the voltage limit and at the current window."""
    d = trajectory.design
    voltage = trajectory.inputs[:, d.input_u]
    at_voltage = np.abs(voltage) >= d.u_max * (1 - 1e-12)
    at_current = np.zeros_like(at_voltage)
    if d.output_i >= 0 and np.isfinite(d.i_max):
        current, speed = trajectory.outputs[:, d.output_i], trajectory.outputs[:, d.output_omega]
        emf = d.current_emf * speed
        high = (d.i_max - d.current_alpha * current) / d.current_gain + emf
        low = (-d.i_max - d.current_alpha * current) / d.current_gain + emf
        tolerance = 1e-9 * np.maximum(np.abs(voltage), 1.0)
        at_current = ((np.abs(voltage - high) <= tolerance) | (np.abs(voltage - low) <= tolerance)) & ~at_voltage
    return at_voltage, at_current


def limit_sides(trajectory) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample: the side (+1, -1, 0) the drive is held to, its limit's name, and whether the speed is in its band."""
    d = trajectory.design
    voltage = trajectory.inputs[:, d.input_u]
    side = np.where(np.abs(voltage) >= (1 - LIMIT_BAND) * d.u_max, np.sign(voltage), 0.0)
    names = np.where(side > 0, f"+{d.u_max:g} V voltage", np.where(side < 0, f"-{d.u_max:g} V voltage", ""))
    in_speed_band = np.zeros(len(voltage), dtype=bool)
    if d.output_i >= 0 and np.isfinite(d.i_max):
        current = trajectory.outputs[:, d.output_i]
        by_current = (side == 0) & (np.abs(current) >= (1 - LIMIT_BAND) * d.i_max)
        side = np.where(by_current, np.sign(current), side)
        names = np.where(by_current & (current > 0), f"+{d.i_max:g} A current",
                         np.where(by_current & (current < 0), f"-{d.i_max:g} A current", names))
    if d.output_omega >= 0 and np.isfinite(d.omega_max):
        in_speed_band = np.abs(trajectory.outputs[:, d.output_omega]) >= d.omega_max - d.speed_band
    return side, names, in_speed_band


def chattering(t: np.ndarray, side: np.ndarray, names: np.ndarray | None = None, error: np.ndarray | None = None,
               in_speed_band: np.ndarray | None = None) -> tuple[Chattering, ...]:
    """The episodes of a drive switching between opposite limits, from the per-sample ``side`` (+1, -1, 0).

    ``names`` label each limited sample's limit (default ``"+"``/``"-"``); ``error`` is the position error
    (its sign changes are counted per episode) and ``in_speed_band`` marks the samples near the speed limit.
    """
    t, side = np.asarray(t, dtype=float), np.asarray(side, dtype=float)
    names = np.where(side > 0, "+", "-") if names is None else np.asarray(names)
    limited = np.flatnonzero(side != 0)
    if len(limited) < 2 or len(t) < 2:
        return ()
    reversals = limited[1:][np.diff(side[limited]) != 0]
    if len(reversals) < CHATTER_REVERSALS:
        return ()
    gap = CHATTER_GAP_FRACTION * (t[-1] - t[0])
    breaks = np.flatnonzero(np.diff(t[reversals]) > gap) + 1
    episodes = []
    for group in np.split(reversals, breaks):
        if len(group) < CHATTER_REVERSALS:
            continue
        window = slice(int(group[0]), int(group[-1]) + 1)
        seen = [n for n in dict.fromkeys(names[window][side[window] != 0].tolist())]
        order = sorted(seen, key=lambda n: (not n.startswith("+"), n))
        error_changes = 0
        if error is not None:
            e = np.asarray(error, dtype=float)[window]
            signs = np.sign(e[np.abs(e) > 1e-3 * OSCILLATION_FLOOR_M])
            error_changes = int(np.count_nonzero(np.diff(signs)))
        speed = float(np.asarray(in_speed_band)[window].mean()) if in_speed_band is not None else 0.0
        episodes.append(Chattering(
            start_s=float(t[group[0]]), end_s=float(t[group[-1]]), reversals=len(group),
            mean_spacing_s=float(np.diff(t[group]).mean()), limits=tuple(order),
            error_sign_changes=error_changes, speed_limited_fraction=speed,
        ))
    return tuple(episodes)


def turning_points(values: np.ndarray, threshold: float) -> np.ndarray:
    """Indices of the extremes of ``values`` after which it turns back by at least ``threshold`` (a zigzag with
    hysteresis: ripples smaller than that are passed over); the ends of the series are not turning points."""
    values = np.asarray(values, dtype=float)
    steps = np.diff(values)
    moving = np.flatnonzero(steps != 0)
    direction = np.sign(steps[moving])
    candidates = np.concatenate([[0], moving[1:][direction[1:] != direction[:-1]], [len(values) - 1]]) if len(values) else []
    found, heading, low, high = [], 0, 0, 0  # heading 0: no move by threshold yet between the running low and high
    for i in (int(c) for c in candidates):
        v = values[i]
        if heading == 0:
            high, low = (i if v > values[high] else high), (i if v < values[low] else low)
            if values[high] - values[low] >= threshold:  # the first move: from the earlier extreme to the later
                heading = 1 if low < high else -1
        elif heading > 0:
            if v > values[high]:
                high = i
            elif values[high] - v >= threshold:  # turned down from the high
                found.append(high)
                heading, low = -1, i
        elif v < values[low]:
            low = i
        elif v - values[low] >= threshold:  # turned up from the low
            found.append(low)
            heading, high = 1, i
    return np.array(found, dtype=int)


def oscillation(t: np.ndarray, error: np.ndarray) -> tuple[str, float | None, float | None, float | None]:
    """``(kind, period, amplitude, centre)`` of an error over a window (see the module's definitions)."""
    error = np.asarray(error, dtype=float)
    span = float(np.ptp(error)) if len(error) else 0.0
    if span / 2 < OSCILLATION_FLOOR_M:
        return "none", None, None, None
    turns = turning_points(error, max(OSCILLATION_FLOOR_M, TURN_FRACTION * span))
    if len(turns) == 0:
        return "none", None, None, None
    half = len(error) // 2
    first, second = np.ptp(error[:half]), np.ptp(error[half:])
    centre = (error[half:].max() + error[half:].min()) / 2
    if len(turns) < TURNING_POINTS:  # fewer than two periods: a swing that does not shrink cannot be told apart
        if second >= 0.5 * first:
            return "undetermined", None, float(second / 2), float(centre)
        return "none", None, None, None
    halves = len(turns) - 1  # between the first turning point of the last one's kind and the last: whole periods
    period = float((t[turns[-1]] - t[turns[halves % 2]]) / (halves // 2))
    kind = "unstable" if second > 1.5 * first else ("limit cycle" if second >= 0.5 * first else "decaying")
    return kind, period, float(second / 2), float(centre)


def settle_band(scenario) -> float:
    """The settle band [m] of a scenario's command: :data:`SETTLE_FRACTION` of its step, or
    :data:`SETTLE_BAND_NO_STEP_M` for a command without a step."""
    step = abs(scenario.x_step - scenario.x_start)
    return SETTLE_FRACTION * step if step > 0 and scenario.t_step > 0 else SETTLE_BAND_NO_STEP_M


def settling(error: np.ndarray, side: np.ndarray, band: float) -> str:
    """``settling`` of the position error over a window, with the per-sample drive ``side`` (+1, -1, 0) and the
    settle ``band`` (see the module's definitions)."""
    error, side = np.asarray(error, dtype=float), np.asarray(side, dtype=float)
    if not len(error) or abs(error[-1]) <= band:
        return "settled"
    if len(error) < 3:  # one or two samples (a command that changes to the end): nothing to read a trend from
        return "steady"
    magnitude = np.abs(error)
    threshold = max(OSCILLATION_FLOOR_M, TURN_FRACTION * float(np.ptp(magnitude)))
    grows = magnitude[-1] - magnitude[0] > band and len(turning_points(magnitude, threshold)) == 0
    rail_to_rail = (side > 0).any() and (side < 0).any()
    if grows and rail_to_rail and (side != 0).mean() >= DIVERGING_LIMITED_FRACTION:
        return "diverging"
    return "unsettled" if np.ptp(error[len(error) // 2:]) > band else "steady"


def loop_health(trajectory) -> LoopHealth:
    """The saturation fractions and the oscillation of the position error of a closed-loop run."""
    at_voltage, at_current = limited_samples(trajectory)
    t, x_ref = trajectory.t, trajectory.x_ref
    changes = np.flatnonzero(np.diff(x_ref) != 0)
    start_time = t[changes[-1] + 1] if len(changes) else t[0]
    begin = int(np.searchsorted(t, start_time + 2 * (t[-1] - start_time) / 3))
    begin = min(begin, len(t) - 1)
    error = x_ref[begin:] - trajectory.output("x")[begin:]
    kind, period, amplitude, centre = oscillation(t[begin:], error)
    side, names, in_speed_band = limit_sides(trajectory)
    episodes = chattering(t, side, names, x_ref - trajectory.output("x"), in_speed_band)
    rail_to_rail = bool((side[begin:] > 0).any() and (side[begin:] < 0).any())
    band = settle_band(trajectory.scenario)
    d = trajectory.design
    over_current = exceedance(t, trajectory.outputs[:, d.output_i], d.i_max) if d.output_i >= 0 else None
    over_speed = exceedance(t, trajectory.outputs[:, d.output_omega], d.omega_max) if d.output_omega >= 0 else None
    return LoopHealth(
        voltage_limited_fraction=float(at_voltage.mean()), current_limited_fraction=float(at_current.mean()),
        saturation_fraction=float((at_voltage | at_current).mean()), speed_limited_fraction=float(in_speed_band.mean()),
        chattering=episodes,
        oscillation=kind, oscillation_period_s=period, oscillation_amplitude_m=amplitude, oscillation_centre_m=centre,
        window_s=(float(t[begin]), float(t[-1])),
        final_error_m=float(x_ref[-1] - trajectory.output("x")[-1]),
        over_current=over_current, over_speed=over_speed, window_rail_to_rail=rail_to_rail,
        settling=settling(error, side[begin:], band), settle_band_m=float(band),
        window_start_error_m=float(error[0]), window_limited_fraction=float((side[begin:] != 0).mean()),
    )


_WHY_PASSED = {
    "current": "the current window bounds the current it predicts for the next sample with the speed frozen over the "
               "sample, and the speed's change within a sample{step} carries the sampled current past it",
    "speed": "the speed limit narrows the current window by the speed sampled at the start of each sample, and the "
             "speed's rise within a sample{step} carries it past the limit",
}


def over_limit_text(what: str, symbol: str, unit: str, over: Exceedance, h: float | None = None) -> str:
    """``"the sampled current passes its +/-20 A limit: |i| reaches 22.31 A (11.6 % over), first at t = ..."``
    (``what``: ``"current"`` or ``"speed"``; ``h``: the sample time the advice names)."""
    why = _WHY_PASSED[what].format(step=f" (--h {h:g} s)" if h else "")
    return (f"the sampled {what} passes its +/-{over.limit:.5g} {unit} limit: |{symbol}| reaches {over.peak:.4g} {unit} "
            f"({over.over_percent:.3g} % over), first beyond it at t = {over.first_s:.4g} s, in "
            f"{100 * over.fraction:.2g}% of the samples; {why}: a smaller --h keeps the window's prediction near "
            f"the samples")


def health_warnings(health: LoopHealth, u_max: float, i_max: float, position_unit: str = "m",
                    h: float | None = None) -> list[str]:
    """Plain statements of saturation above 5 % of the samples, of samples beyond the current or speed limit, of
    chattering and of an error that does not settle (``position_unit``: the model's position's, ``rad`` for an
    angle; the tolerance is the same number, :data:`SETTLE_TOLERANCE_M`, in that unit; ``h``: the run's sample
    time, named in the advice on a limit passed)."""
    unit = position_unit
    notes = []
    if health.voltage_limited_fraction > 0.05:
        notes.append(f"the voltage is at its +/-{u_max:g} V limit in {100 * health.voltage_limited_fraction:.0f}% of the samples")
    if health.current_limited_fraction > 0.05:
        notes.append(f"the voltage was cut back by the current window in {100 * health.current_limited_fraction:.0f}% of "
                     f"the samples (the window keeps the current predicted for the next sample, with the speed frozen "
                     f"over the sample, within +/-{i_max:g} A)")
    if health.speed_limited_fraction > 0.05:
        notes.append(f"the speed limit narrowed the current window in {100 * health.speed_limited_fraction:.0f}% of the "
                     f"samples (the sampled speed in the last {100 * SPEED_TAPER:g} % below its limit, or beyond it)")
    for what, symbol, units, over in (("current", "i", "A", health.over_current),
                                      ("speed", "omega", "rad/s", health.over_speed)):
        if over is not None:
            notes.append(over_limit_text(what, symbol, units, over, h))
    notes.extend(episode.describe() for episode in health.chattering)
    window = f"{health.window_s[0]:.3g}-{health.window_s[1]:.3g} s"
    if health.window_rail_to_rail and not health.chattering:
        notes.append(f"the drive swings between its opposite limits over {window} (the last third of the run after "
                     f"the last command change; too few reversals there to count as chattering)")
    if health.oscillation == "undetermined":
        notes.append(f"oscillation undetermined: the position error swings without shrinking over {window} "
                     f"(amplitude {health.oscillation_amplitude_m:.3g} {unit}, about an error of "
                     f"{health.oscillation_centre_m:.3g} {unit}), a window of fewer than two periods: too short to "
                     f"tell a limit cycle from a slow decay (a longer --t-end decides)")
    elif health.oscillation in ("limit cycle", "unstable"):
        what = "a limit cycle: the position error oscillates without decaying" if health.oscillation == "limit cycle" \
            else "unstable: the position error oscillates and grows"
        about = "" if abs(health.oscillation_centre_m) <= health.oscillation_amplitude_m else \
            f" about an error of {health.oscillation_centre_m:.3g} {unit}"
        notes.append(f"{what} (period {health.oscillation_period_s:.3g} s, amplitude {health.oscillation_amplitude_m:.3g} {unit}{about} "
                     f"over {health.window_s[0]:.3g}-{health.window_s[1]:.3g} s; saturated "
                     f"{100 * health.saturation_fraction:.0f}% of the samples)")
    else:
        said = []
        if not abs(health.final_error_m) <= SETTLE_TOLERANCE_M:
            tolerance = f"{SETTLE_TOLERANCE_M * 1e6:g} um" if unit == "m" else f"{SETTLE_TOLERANCE_M:g} {unit}"
            said.append(f"not settled: the position error at the end is {health.final_error_m:.3g} {unit} "
                        f"(more than {tolerance})")
        said += filter(None, [settling_text(health, unit)])
        notes += ["; ".join(said)] * bool(said)
    return notes


def settling_text(health: LoopHealth, unit: str = "m") -> str | None:
    """What a ``diverging`` or ``unsettled`` :attr:`LoopHealth.settling` means for this run (None otherwise)."""
    band = f"{health.settle_band_m * 1e6:.3g} um" if unit == "m" else f"{health.settle_band_m:.3g} {unit}"
    window = f"{health.window_s[0]:.3g}-{health.window_s[1]:.3g} s"
    moved = f"from {health.window_start_error_m:.3g} to {health.final_error_m:.3g} {unit} over {window}"
    if health.settling == "diverging":
        return (f"diverging: the position error grows away from the command without turning back ({moved}) with "
                f"the drive swinging between its opposite limits, at one in {100 * health.window_limited_fraction:.0f}% "
                f"of those samples")
    if health.settling == "unsettled":
        return (f"unsettled: the position error is outside its {band} settle band at the end and still changing "
                f"({moved}; a longer --t-end shows where it goes)")
    return None
