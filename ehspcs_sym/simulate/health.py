"""Is the closed loop healthy?  Saturation, limit cycles and instability, read from a trajectory.

* **Saturation fraction**: the share of samples whose voltage is held at a
  limit: the supply ``+-u_max``, or the current window that keeps
  ``|i| <= i_max`` (recomputed from the logged current and speed with the
  design's current model).
* **Oscillation**: over the last third of the run after the last command
  change, the position error is split into two halves; it *oscillates* when
  it changes sign at least 4 times (two periods) with a peak above
  :data:`OSCILLATION_FLOOR_M`.  It is a **limit cycle** when the second half's
  peak is at least half the first's (the oscillation does not decay), and
  **unstable** when it is more than 1.5 times it (the oscillation grows).
  The period is twice the mean spacing of the sign changes.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

OSCILLATION_FLOOR_M = 1e-7
"""Peak position error [m] below which a sign-changing error is rounding and settling, not an oscillation."""


@dataclass(frozen=True)
class LoopHealth:
    """``simulate --json``'s ``health``: what limits held the voltage and whether the error settles."""

    voltage_limited_fraction: float
    current_limited_fraction: float
    saturation_fraction: float
    oscillation: str  # "none", "decaying", "limit cycle", "unstable"
    oscillation_period_s: float | None
    oscillation_amplitude_m: float | None
    window_s: tuple[float, float]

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


def oscillation(t: np.ndarray, error: np.ndarray) -> tuple[str, float | None, float | None]:
    """``(kind, period, amplitude)`` of an error over a window (see the module's definitions)."""
    signs = np.sign(error[np.abs(error) > 1e-3 * OSCILLATION_FLOOR_M])
    changes = np.flatnonzero(np.diff(signs) != 0)
    peak = float(np.abs(error).max()) if len(error) else 0.0
    if len(changes) < 4 or peak < OSCILLATION_FLOOR_M:
        return "none", None, None
    times = t[np.abs(error) > 1e-3 * OSCILLATION_FLOOR_M][changes]
    period = float(2 * np.diff(times).mean())
    half = len(error) // 2
    first, second = np.abs(error[:half]).max(), np.abs(error[half:]).max()
    kind = "unstable" if second > 1.5 * first else ("limit cycle" if second >= 0.5 * first else "decaying")
    return kind, period, float(second)


def loop_health(trajectory) -> LoopHealth:
    """The saturation fractions and the oscillation of the position error of a closed-loop run."""
    at_voltage, at_current = limited_samples(trajectory)
    t, x_ref = trajectory.t, trajectory.x_ref
    changes = np.flatnonzero(np.diff(x_ref) != 0)
    start_time = t[changes[-1] + 1] if len(changes) else t[0]
    begin = int(np.searchsorted(t, start_time + 2 * (t[-1] - start_time) / 3))
    begin = min(begin, len(t) - 1)
    error = x_ref[begin:] - trajectory.output("x")[begin:]
    kind, period, amplitude = oscillation(t[begin:], error)
    return LoopHealth(
        voltage_limited_fraction=float(at_voltage.mean()), current_limited_fraction=float(at_current.mean()),
        saturation_fraction=float((at_voltage | at_current).mean()),
        oscillation=kind, oscillation_period_s=period, oscillation_amplitude_m=amplitude,
        window_s=(float(t[begin]), float(t[-1])),
    )


def health_warnings(health: LoopHealth, u_max: float, i_max: float) -> list[str]:
    """Plain statements of saturation above 5 % of the samples and of an error that does not settle."""
    notes = []
    if health.voltage_limited_fraction > 0.05:
        notes.append(f"the voltage is at its +/-{u_max:g} V limit in {100 * health.voltage_limited_fraction:.0f}% of the samples")
    if health.current_limited_fraction > 0.05:
        notes.append(f"the current is at its +/-{i_max:g} A limit in {100 * health.current_limited_fraction:.0f}% of the samples")
    if health.oscillation in ("limit cycle", "unstable"):
        what = "a limit cycle: the position error oscillates without decaying" if health.oscillation == "limit cycle" \
            else "unstable: the position error oscillates and grows"
        notes.append(f"{what} (period {health.oscillation_period_s:.3g} s, amplitude {health.oscillation_amplitude_m:.3g} m "
                     f"over {health.window_s[0]:.3g}-{health.window_s[1]:.3g} s; saturated "
                     f"{100 * health.saturation_fraction:.0f}% of the samples)")
    return notes
