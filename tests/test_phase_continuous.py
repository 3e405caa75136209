"""The phase of a frequency response is continuous in frequency from its low-frequency asymptote, whatever the grid.

It was the angle wrapped to (-180, 180] and unwrapped along the asked grid only: the pure lag U -> v of
``hyd.toml`` (four poles off 0, no finite zero off 0) showed +34.04 deg at 50 Hz asked alone and -325.96 deg
on a grid from 1 Hz, +0.0012 deg at 1 MHz (continuously -359.999 deg); a free mass 1/(m s^2) +180 deg; the
paper model's U -> v jumped +180 deg across its 131 kHz shaft mode (damping 1.4e-8) on the default grid.
The oracles: closed-form phases, and a plain solve unwrapped along dense grids
built here.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg

from ehspcs_sym.analysis.linear import AnalysisOptions, analyse_linear
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.statespace import NumericStateSpace

DATA = Path(__file__).parent / "data" / "tester_a"


def _phase(numeric, frequencies, **options) -> np.ndarray:
    analysis = analyse_linear(numeric, AnalysisOptions(frequencies_Hz=tuple(frequencies), **options))
    return analysis.frequency_response.phase_deg


def _unwrapped_oracle(numeric, j, k, asked_Hz, dense_Hz, start: float) -> np.ndarray:
    """``G`` by a plain solve of ``(j w I - A) x = b`` (scipy's balancing, numpy's solve) on ``dense_Hz`` with the
    asked frequencies inserted, its angle unwrapped from the lowest (which must lie far below every mode: its
    phase is then the asymptote's; the tests check that value)."""
    _, (scaling, _) = scipy.linalg.matrix_balance(numeric.A, permute=False, separate=True)
    A = numeric.A * scaling[None, :] / scaling[:, None]
    b, c = numeric.B[:, j] / scaling, numeric.C[k, :] * scaling
    grid = np.union1d(dense_Hz, asked_Hz)
    identity = np.eye(len(b))
    values = np.array([c @ np.linalg.solve(2j * math.pi * f * identity - A, b) for f in grid]) + numeric.D[k, j]
    phase = np.degrees(np.unwrap(np.angle(values)))
    assert phase[0] == pytest.approx(start, abs=0.5)  # the lowest point is on the low-frequency asymptote
    return phase[np.searchsorted(grid, asked_Hz)]


def test_a_pure_lag_has_the_same_phase_on_any_grid():
    numeric = linearise_at(DATA / "hyd.toml").numeric
    asked = (1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 40.0, 50.0)
    on_grid = _phase(numeric, asked, input="U", output="v")
    alone = _phase(numeric, (50.0,), input="U", output="v")
    dense = np.geomspace(1e-4, 1e7, 200_001)
    expected = _unwrapped_oracle(numeric, 0, 0, np.array([*asked, 1e6]), dense, start=0.0)
    assert expected[0] == pytest.approx(-1.5, abs=0.1) and expected[-1] == pytest.approx(-360.0, abs=0.01)
    np.testing.assert_allclose(on_grid, expected[:-1], atol=1e-6)
    assert alone[0] == pytest.approx(expected[-2], abs=1e-6)  # was +34.04 deg
    assert _phase(numeric, (1e6,), input="U", output="v")[0] == pytest.approx(expected[-1], abs=1e-6)  # was +0.0012
    # every point alone agrees with the grid
    for f, phase in zip(asked, on_grid):
        assert _phase(numeric, (f,), input="U", output="v")[0] == pytest.approx(phase, abs=1e-9)


def test_where_the_magnitude_underflows_the_phase_continues():
    """1e300 Hz: |G| underflows to 0; the phase is the leading high-frequency term's, on the continuous branch."""
    numeric = linearise_at(DATA / "hyd.toml").numeric
    assert _phase(numeric, (1e300,), input="U", output="v")[0] == pytest.approx(-360.0, abs=1e-6)
    assert _phase(numeric, (1.0, 1e300), input="U", output="v")[1] == pytest.approx(-360.0, abs=1e-6)


@pytest.mark.parametrize("frequencies", [(0.1,), (1e6,), (0.01, 1.0, 1e3)])
def test_a_free_mass_is_minus_180(frequencies):
    """F -> x of a free mass: 1/(m s^2), -180 deg at every frequency (it was +180)."""
    numeric = linearise_at(DATA / "free.toml", {"b": 0.0}).numeric
    phase = _phase(numeric, frequencies, input="F", output="x")
    np.testing.assert_allclose(phase, -180.0, atol=1e-9)


def test_a_free_mass_with_damping_against_scipy():
    """F -> x with b: 1/(s (m s + b)): -90 deg at low frequency, to -180 above b/m."""
    numeric = linearise_at(DATA / "free.toml").numeric
    j, k = numeric.inputs.index("F"), numeric.outputs.index("x")
    asked = np.array([1e-3, 0.05, 3.0, 1e4])
    expected = -90.0 - np.degrees(np.arctan(2 * math.pi * asked * 2.0 / 0.5))  # m = 2, b = 0.5
    np.testing.assert_allclose(_phase(numeric, asked[[2]], input="F", output="x"), expected[[2]], atol=1e-9)
    np.testing.assert_allclose(_phase(numeric, asked, input="F", output="x"), expected, atol=1e-9)
    np.testing.assert_allclose(_unwrapped_oracle(numeric, j, k, asked, np.geomspace(1e-6, 1e5, 20001), start=-90.0), expected, atol=1e-6)


def _resonances(zetas, omegas, gain=1.0, zero=None) -> NumericStateSpace:
    """A cascade of ``omega^2 / (s^2 + 2 zeta omega s + omega^2)`` sections (one input, one output), times
    ``gain`` and, with ``zero``, the factor ``(s - zero) / (-zero)``."""
    n = 2 * len(omegas)
    A, B = np.zeros((n, n)), np.zeros((n, 1))
    B[1, 0] = gain
    for i, (zeta, omega) in enumerate(zip(zetas, omegas)):
        A[2 * i, 2 * i + 1] = 1.0
        A[2 * i + 1, 2 * i] = -omega**2
        A[2 * i + 1, 2 * i + 1] = -2 * zeta * omega
        if i:
            A[2 * i + 1, 2 * i - 2] = omegas[i - 1] ** 2  # the previous section's output drives this one
    C = np.zeros((1, n))
    C[0, n - 2] = omegas[-1] ** 2
    D = np.zeros((1, 1))
    if zero is not None:  # y = (x' - zero x) / (-zero) of the last section's output
        C = np.zeros((1, n))
        C[0, n - 2], C[0, n - 1] = -zero * omegas[-1] ** 2 / -zero, omegas[-1] ** 2 / -zero
    return NumericStateSpace(A, B, C, D, tuple(f"x{i}" for i in range(n)), ("u",), ("y",))


def _resonance_phase(zetas, omegas, w) -> np.ndarray:
    """The closed form: each section's phase -atan2(2 zeta omega w, omega^2 - w^2), continuous in (-180, 0)."""
    return sum(-np.degrees(np.arctan2(2 * z * o * w, o**2 - w**2)) for z, o in zip(zetas, omegas))


@pytest.mark.parametrize("zeta", [1e-3, 1e-6, 5e-9])
def test_the_worst_case_lightly_damped_modes(zeta):
    """Two resonances of damping ``zeta`` at 1 and 1e3 rad/s (down to 5e-9: |Re| = 5e-9 1/s of the slow one is
    just above what doubles resolve beside these |A| entries, 9.1e-10, below which the analysis refuses the
    mode): the phase falls by 180 deg within ``zeta omega`` of each; asked at single frequencies just around
    them (0.5, 3 and 100 ``zeta omega`` away), and far above, it is the closed form's."""
    omegas = (1.0, 1e3)
    numeric = _resonances((zeta, zeta), omegas)
    band = [o * (1 + s * d * zeta) for o in omegas for s in (-1, 1) for d in (0.5, 3.0, 100.0)]
    asked_w = np.array(sorted(band + [0.3, 30.0, 3e4, 1e7]))
    expected = _resonance_phase((zeta, zeta), omegas, asked_w)
    for w, value in zip(asked_w, expected):
        assert _phase(numeric, (w / (2 * math.pi),))[0] == pytest.approx(value, abs=1e-4), (w, value)
    np.testing.assert_allclose(_phase(numeric, asked_w / (2 * math.pi)), expected, atol=1e-4)


def test_a_negative_gain_starts_at_minus_180_and_a_right_half_plane_zero_lags():
    """-(s - 2)/2 * 1/(s^2 + 0.2 s + 1): the gain is -1 at DC... (s - 2)/(-2) is +1 at DC and lags to -90 deg:
    with gain -1 the phase starts at -180 and ends at -180 - 90 - 180 = -450 deg."""
    numeric = _resonances((0.1,), (1.0,), gain=-1.0, zero=2.0)
    w = np.array([1e-3, 0.9, 1.1, 5.0, 1e4])
    expected = -180.0 + _resonance_phase((0.1,), (1.0,), w) - np.degrees(np.arctan(w / 2.0))
    for value, wi in zip(expected, w):
        assert _phase(numeric, (wi / (2 * math.pi),))[0] == pytest.approx(value, abs=1e-6)


def test_an_undamped_pole_on_the_axis_adds_minus_180():
    """1/(1 + s^2) (lossless): 0 deg below 1 rad/s, infinite at it, -180 deg above (the limit of a damped pole);
    it was +180."""
    numeric = _resonances((0.0,), (1.0,))
    f0 = 1 / (2 * math.pi)
    phase = _phase(numeric, (0.5 * f0, f0, 2 * f0))
    assert phase[0] == pytest.approx(0.0, abs=1e-12) and np.isnan(phase[1]) and phase[2] == pytest.approx(-180.0, abs=1e-12)
    assert _phase(numeric, (2 * f0,))[0] == pytest.approx(-180.0, abs=1e-12)


def test_the_paper_model_across_its_shaft_mode():
    """U -> v of the paper model: the 131 kHz shaft mode (damping 1.4e-8) is a pole pair the pair sees with no zero
    beside it, so the phase falls by 180 deg across it; the default grid jumped +180 deg there (-192 deg at
    133 kHz instead of -552). Oracle: a plain solve unwrapped along a grid 1e-3 rad/s apart around the mode."""
    numeric = linearise_at(None).numeric
    j, k = numeric.inputs.index("U"), numeric.outputs.index("v")
    analysis = analyse_linear(numeric, AnalysisOptions(input="U", output="v"))
    grid = analysis.frequency_response.frequency_Hz
    phase = analysis.frequency_response.phase_deg
    shaft = next(m.eigenvalue for m in analysis.modes if m.eigenvalue.imag > 1e5)
    around = shaft.imag + np.arange(-2000, 2001) * 1e-3
    dense_w = np.union1d(2 * math.pi * np.geomspace(1e-7, 3e7, 100_001), around)
    asked = np.array([grid[300], grid[323], grid[325], grid[-1]])
    expected = _unwrapped_oracle(numeric, j, k, asked, dense_w / (2 * math.pi), start=0.0)
    for f, value in zip(asked, expected):
        assert phase[np.searchsorted(grid, f)] == pytest.approx(value, abs=1e-6)
        assert _phase(numeric, (f,), input="U", output="v")[0] == pytest.approx(value, abs=1e-6)
    assert expected[2] - expected[1] < -170  # across the shaft mode


@pytest.mark.parametrize("seed", range(5))
def test_the_walk_never_steps_more_than_45_degrees_of_pole_and_zero_phase(seed):
    """The bound the walk rests on: between two successive points (the internal cuts it keeps, the asked
    frequencies) the summed angle variation V of the poles and zeros off the axis grows by at most pi/4, for
    dampings down to 1e-12 and whatever grid is asked; the points number at most 4 (poles + zeros) + 2."""
    from ehspcs_sym.analysis.phase import PhaseGuide

    generator = np.random.default_rng(seed)
    moduli = 10.0 ** generator.uniform(-3, 6, 12)
    dampings = 10.0 ** generator.uniform(-12, 0, 12)
    upper = -dampings * moduli + 1j * moduli * np.sqrt(1 - dampings**2)
    poles = np.concatenate([upper, upper.conj(), [-1.0, -1e4]])
    zeros = np.array([-3e2 + 5e2j, -3e2 - 5e2j, 40.0, -7e5])
    guide = PhaseGuide(poles, zeros, 1e-20, 30)
    asked = 10.0 ** np.sort(generator.uniform(-5, 8, generator.integers(1, 50)))
    internal = guide.grid(float(asked.min()))
    assert (len(internal) - 2) // 2 <= 4 * (len(poles) + len(zeros))  # the cuts, each bracketed by two neighbours
    kept = guide.needed(internal, asked)
    chain = np.sort(np.concatenate([kept, asked]))
    steps = np.diff(guide.variation(chain))
    assert steps.max() <= math.pi / 4 * (1 + 1e-9) and steps.min() >= -1e-12
    assert guide.variation(np.array([chain[0]]))[0] < 1e-2  # the walk starts on the low-frequency asymptote
