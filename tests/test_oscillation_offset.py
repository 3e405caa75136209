"""A loop that cycles about an offset is named a limit cycle (or unstable), with its period and amplitude.

``motor_screw_stop.toml`` has an end stop at 2 mm, 1 mm short of the 3 mm command: its SMC loop swings between
1.5 and 2.1 mm at h = 1e-4 (the position error never changes sign) and swings ever wider at h = 5e-5.  The
period and amplitude the health gives are checked against the logged trajectory by peak picking
(``scipy.signal.find_peaks``) and by the FFT's strongest line.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import find_peaks

from ehspcs_sym.cli import main
from ehspcs_sym.simulate.health import oscillation

MODEL = Path(__file__).parent / "data" / "models" / "motor_screw_stop.toml"
T = np.arange(0.0, 1.0, 1e-4)


def test_an_oscillation_about_an_offset_is_read_as_one_about_zero():
    """The same sine of 10 Hz about 0 and about 1 mm: the same verdict, period and amplitude, the centre found."""
    for offset in (0.0, 1e-3, -5e-3):
        kind, period, amplitude, centre = oscillation(T, offset + 1e-5 * np.sin(2 * np.pi * 10 * T))
        assert (kind, period, amplitude) == ("limit cycle", pytest.approx(0.1, rel=1e-3), pytest.approx(1e-5, rel=1e-3))
        assert centre == pytest.approx(offset, abs=1e-8)
        assert oscillation(T, offset + 1e-5 * np.exp(3 * T) * np.sin(2 * np.pi * 10 * T))[0] == "unstable"
        assert oscillation(T, offset + 1e-5 * np.exp(-3 * T) * np.sin(2 * np.pi * 10 * T))[0] == "decaying"
        assert oscillation(T, offset + 1e-5 * np.exp(-5 * T))[0] == "none"  # a settling approach does not turn back
        assert oscillation(T, offset + 1e-9 * np.sin(2 * np.pi * 10 * T))[0] == "none"  # below the floor


def test_a_cycle_whose_rise_and_fall_differ_has_its_own_period():
    """A sawtooth-like cycle (rising 80 % of the period, falling 20 %): the period is peak to peak, not twice the
    mean half-swing, which an odd count of half-swings would bias."""
    phase = (T * 7.0) % 1.0
    wave = 1e-4 * np.where(phase < 0.8, phase / 0.8, (1 - phase) / 0.2) + 2e-3
    kind, period, amplitude, _ = oscillation(T[: 6000], wave[: 6000])
    assert kind == "limit cycle" and period == pytest.approx(1 / 7.0, rel=2e-3) and amplitude == pytest.approx(5e-5, rel=1e-2)


def _run(tmp_path: Path, capsys, h: str) -> tuple[dict, np.ndarray, np.ndarray, list[str]]:
    csv = tmp_path / f"run_{h}.csv"
    assert main(["simulate", str(MODEL), "--h", h, "--json", "--csv", str(csv)]) == 0
    summary = json.loads(capsys.readouterr().out)
    table = np.genfromtxt(csv, delimiter=",", names=True)
    return summary, table["t"], table["x_ref"] - table["x"], summary["warnings"]


def _extremes(t: np.ndarray, error: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    prominence = 0.1 * np.ptp(error)
    return find_peaks(error, prominence=prominence)[0], find_peaks(-error, prominence=prominence)[0]


def test_the_stop_loop_cycling_short_of_its_command_is_a_limit_cycle(tmp_path, capsys):
    """h = 1e-4: a limit cycle about an error of about 1.2 mm; the period within 1 % of the peaks' spacing and
    3 % of the FFT's line, the amplitude within 1 % of half the peak-to-trough swing of the window's second half."""
    summary, t, error, warnings = _run(tmp_path, capsys, "1e-4")
    health = summary["health"]
    start, _ = health["window_s"]
    inside = t >= start
    tw, ew = t[inside], error[inside]
    assert np.all(ew > 0)  # the error never changes sign: what the old detector counted
    peaks, troughs = _extremes(tw, ew)
    assert len(peaks) >= 3 and len(troughs) >= 3
    by_peaks = np.mean([np.diff(tw[peaks]).mean(), np.diff(tw[troughs]).mean()])
    y = (ew - ew.mean()) * np.hanning(len(ew))
    frequencies = np.fft.rfftfreq(8 * len(y), tw[1] - tw[0])
    by_fft = 1 / frequencies[1:][np.argmax(np.abs(np.fft.rfft(y, 8 * len(y)))[1:])]
    later = tw >= start + (tw[-1] - start) / 2
    swing = (ew[later].max() - ew[later].min()) / 2
    assert health["oscillation"] == "limit cycle"
    assert health["oscillation_period_s"] == pytest.approx(by_peaks, rel=1e-2)
    assert health["oscillation_period_s"] == pytest.approx(by_fft, rel=3e-2)
    assert health["oscillation_amplitude_m"] == pytest.approx(swing, rel=1e-2)
    assert health["oscillation_centre_m"] == pytest.approx((ew[later].max() + ew[later].min()) / 2, rel=1e-2)
    (note,) = [w for w in warnings if "limit cycle" in w]
    assert f"period {health['oscillation_period_s']:.3g} s" in note and "about an error of" in note


def test_the_stop_loop_at_the_finer_sample_grows_and_is_named_unstable(tmp_path, capsys):
    """h = 5e-5: the swing grows (the last peak-to-trough swing more than 1.5 times the first by peak picking),
    so the loop is named unstable, with the peaks' period."""
    summary, t, error, warnings = _run(tmp_path, capsys, "5e-5")
    health = summary["health"]
    start, _ = health["window_s"]
    inside = t >= start
    tw, ew = t[inside], error[inside]
    peaks, troughs = _extremes(tw, ew)
    turns = np.sort(np.concatenate([peaks, troughs]))
    swings = np.abs(np.diff(ew[turns]))
    assert len(swings) >= 2 and swings[-1] > 1.5 * swings[0]
    assert health["oscillation"] == "unstable"
    assert health["oscillation_period_s"] == pytest.approx(2 * np.diff(tw[turns]).mean(), rel=5e-2)
    assert any(w.startswith("unstable: the position error oscillates and grows") for w in warnings)


def test_a_hold_run_in_a_limit_cycle_did_not_hold():
    """The health names a cycling run "a limit cycle" in place of "not settled": the report's hold row says it
    did not hold, never that it held."""
    from ehspcs_sym.report.hold_text import hold_outcome

    note = ("a limit cycle: the position error oscillates without decaying (period 0.105 s, amplitude 0.000328 m "
            "about an error of 0.00118 m over 1.58-2 s; saturated 0% of the samples)")
    assert hold_outcome((note,), 1.48e-3) == "in a limit cycle, 1.48 mm from the command"
    assert hold_outcome(("unstable: the position error oscillates and grows (period 0.198 s)",), 6.2e-3).startswith("unstable")
