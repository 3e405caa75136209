"""The chattering detector of ``simulate``'s loop health, on synthetic drive signals with known answers."""

import numpy as np
import pytest

from ehspcs_sym.simulate.health import LIMIT_BAND, chattering, oscillation

T = np.arange(0.0, 1.0, 1e-4)
LIMIT = 380.0


def sides(command: np.ndarray) -> np.ndarray:
    """+1 / -1 where the command is within the band of +-LIMIT, else 0 (what :func:`limit_sides` does for the voltage)."""
    return np.where(np.abs(command) >= (1 - LIMIT_BAND) * LIMIT, np.sign(command), 0.0)


def test_chattering_at_a_limit_is_found_with_its_window_and_reversals():
    """Bang-bang at 50 Hz between the limits from 0.3 to 0.5 s, a calm command elsewhere; the error keeps its sign."""
    command = np.full_like(T, 100.0)
    burst = (T >= 0.3) & (T < 0.5)
    command[burst] = LIMIT * np.sign(np.sin(2 * np.pi * 50 * (T[burst] - 0.3) + 1e-9))
    (episode,) = chattering(T, sides(command), error=np.full_like(T, 1e-3))
    assert episode.start_s == pytest.approx(0.31, abs=2e-4) and episode.end_s == pytest.approx(0.49, abs=2e-4)
    assert episode.reversals == 19  # one every 10 ms from 0.31 to 0.49 s
    assert episode.mean_spacing_s == pytest.approx(0.01, rel=1e-3)
    assert episode.limits == ("+", "-") and episode.error_sign_changes == 0
    assert "keeps its sign" in episode.describe() and "from 0.310 to 0.490 s" in episode.describe()


def test_a_clean_saturation_then_release_is_not_chattering():
    """Full drive, full braking, then a linear release to a calm value: one reversal, no episode."""
    command = np.where(T < 0.2, LIMIT, np.where(T < 0.3, -LIMIT, -LIMIT + (T - 0.3) * 2000.0))
    command = np.where(T >= 0.3, np.minimum(command, 50.0), command)
    assert chattering(T, sides(command)) == ()
    assert np.count_nonzero(sides(command)) > 0.25 * len(T)  # it did saturate, on both sides


def test_a_decaying_oscillation_that_leaves_the_limits_is_not_chattering():
    """1.5 x the limit decaying at 3/s: at the limits for only the first ~1.3 periods (fewer than 4 reversals)."""
    command = 1.5 * LIMIT * np.exp(-3 * T) * np.sin(2 * np.pi * 10 * T)
    assert chattering(T, sides(command)) == ()
    assert oscillation(T, 1e-5 * command / LIMIT)[0] == "decaying"


def test_a_sustained_oscillation_through_the_limits_is_chattering_and_one_inside_them_is_not():
    saturating = 1.5 * LIMIT * np.sin(2 * np.pi * 10 * T)
    (episode,) = chattering(T, sides(saturating))
    assert episode.reversals == 19 and episode.mean_spacing_s == pytest.approx(0.05, rel=1e-2)
    assert chattering(T, sides(0.5 * saturating)) == ()  # never at a limit: the error detector's business


def test_separate_bursts_are_separate_episodes_and_a_lone_burst_needs_four_reversals():
    command = np.full_like(T, 10.0)
    for start in (0.1, 0.7):
        burst = (T >= start) & (T < start + 0.1)
        command[burst] = LIMIT * np.sign(np.sin(2 * np.pi * 50 * (T[burst] - start) + 1e-9))
    first, second = chattering(T, sides(command))
    assert first.end_s < 0.2 < 0.7 < second.start_s
    short = np.where((T >= 0.5) & (T < 0.535), LIMIT * np.sign(np.sin(2 * np.pi * 50 * (T - 0.5) + 1e-9)), 10.0)
    assert chattering(T, sides(short)) == ()  # 3 reversals: a clean step's bang-bang can have that many


def test_the_warning_names_the_limits_and_the_window():
    command = 1.5 * LIMIT * np.sin(2 * np.pi * 10 * T)
    names = np.where(command > 0, "+380 V voltage", "-100 A current")
    (episode,) = chattering(T, sides(command), names, error=np.sin(2 * np.pi * 10 * T))
    assert episode.limits == ("+380 V voltage", "-100 A current") and episode.error_sign_changes > 10
    text = episode.describe()
    assert text.startswith("chattering between the +380 V voltage limit and the -100 A current limit from 0.0")
    assert "changes sign" in text


def test_the_warning_groups_the_limits_by_side():
    command = 1.5 * LIMIT * np.sin(2 * np.pi * 10 * T)
    names = np.where(command > 0, np.where(T < 0.5, "+380 V voltage", "+60 A current"), "-60 A current")
    (episode,) = chattering(T, sides(command), names)
    assert episode.describe().startswith(
        "chattering between the +380 V voltage and +60 A current limits and the -60 A current limit from")


def test_a_run_that_ends_away_from_its_command_says_it_has_not_settled():
    """Holding 1 kN on the paper model: the drive saturates and the piston drifts 0.28 m while nothing oscillates;
    the run says so, and a clean step (4.8e-12 m at the end) does not."""
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, simulate
    from ehspcs_sym.simulate.scenarios import scenario

    system = compile_model(None)
    hold = simulate(system, scenario("hold").with_options(load=1e3), SimulateOptions())
    assert abs(hold.health.final_error_m) > 0.1
    assert hold.health.final_error_m == pytest.approx(hold.x_ref[-1] - hold.output("x")[-1])
    assert any(w.startswith("not settled: the position error at the end is") for w in hold.warnings)
    step = simulate(system, scenario("step"), SimulateOptions())
    assert abs(step.health.final_error_m) < 1e-9 and step.warnings == ()
