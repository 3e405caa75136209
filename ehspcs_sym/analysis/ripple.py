"""A signal's trend and its oscillation over a window of a run: what a single sample of it does and does not say.

A closed loop pushed back at its voltage limit carries an oscillation on its
speed (about 61 Hz, +-0.2 m/s, on the fitted set's holds), so the speed at
one instant is the trend plus wherever the oscillation happens to be.  The
oscillation's frequency is the largest peak of the spectrum of the signal
less a cubic fit over the window; the trend at a time is the mean over the
whole period that ends (or starts) there, which removes the oscillation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Ripple:
    """The oscillation and trend of a signal over ``[start, end]`` of its samples."""

    frequency_Hz: float  # 0 where the signal has no oscillation to speak of
    amplitude: float  # half the peak-to-peak of the signal less its cubic trend, over the last period
    trend_start: float  # the mean over the first period of the window
    trend_end: float  # the mean over the last period
    last: float  # the last sample


def ripple(t: np.ndarray, signal: np.ndarray, start: float) -> Ripple:
    """The :class:`Ripple` of ``signal`` sampled at ``t`` from ``start`` to the last sample.

    >>> t = np.arange(0.0, 2.0, 1e-4)
    >>> r = ripple(t, -10 + 0.2 * np.sin(2 * np.pi * 61 * t) - np.exp(-t), 1.0)
    >>> round(r.frequency_Hz), round(r.amplitude, 2), round(r.trend_end, 2)
    (61, 0.2, -10.14)
    """
    window = t >= start
    times, values = t[window], signal[window]
    step = float(times[1] - times[0])
    residue = values - np.polyval(np.polyfit(times - times[0], values, 3), times - times[0])
    spectrum = np.abs(np.fft.rfft(residue))
    frequencies = np.fft.rfftfreq(residue.size, step)
    peak = int(np.argmax(spectrum[1:])) + 1
    frequency = float(frequencies[peak])
    period = max(int(round(1.0 / (frequency * step))), 1) if frequency > 0 else 1
    if np.ptp(residue) <= 1e-9 * max(np.abs(values).max(), 1e-300):  # no oscillation: the samples are the trend
        frequency, period = 0.0, 1
    return Ripple(frequency, float(np.ptp(residue[-period:]) / 2), float(values[:period].mean()),
                  float(values[-period:].mean()), float(values[-1]))
