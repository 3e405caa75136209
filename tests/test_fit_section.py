"""The report's section on the fitted set: its two hold tables against oracles written by hand (the still hold,
and the steady push-back at the drive's 380 V), and the arithmetic that links them."""

from __future__ import annotations

import re

import pytest

from ehspcs_sym.analysis.fit import fit_table2
from ehspcs_sym.paper_data import TABLE2
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report.fit_section import fitted_section
from ehspcs_sym.report.report import HOLD_LOADS, Run, _Runs, _steady_powers
from ehspcs_sym.simulate.scenarios import SCENARIOS
from tests.test_fit_steady import still_hold


def pushed_back(p: dict, load: float, volts: float) -> dict[str, float]:
    """The steady state at a constant voltage with the piston moving at constant speed (no friction): the
    pressure stays F/A (10), the flow through both lines is Q = A v + dp_c/R_c (9), the pump inlet (6) gives
    D_p w = Q + dp/R_p with dp = dp_c + Q (R_g1 + R_g2), and (2) U = R_w D_p dp/K_t + K_t w: linear in Q."""
    dp_c, lines, k, d = load / p["A"], p["R_g1"] + p["R_g2"], p["m"], p["D_p"]
    flow = (d / k * (volts - p["R_w"] * d * dp_c / k) - dp_c / p["R_p"]) / (1 + lines / p["R_p"] + d**2 * p["R_w"] * lines / k**2)
    dp = dp_c + flow * lines
    current = d * dp / k
    speed = (volts - p["R_w"] * current) / k
    return {"electric_input": volts * current, "pmsm_output": d * dp * speed, "pump_output": dp * flow,
            "cylinder_output": load * (flow - dp_c / p["R_c"]) / p["A"], "v": (flow - dp_c / p["R_c"]) / p["A"]}


@pytest.fixture(scope="module")
def section():
    system = compile_model()
    fit = fit_table2(system, TABLE2)
    runs = _Runs()
    fitted = runs.system(fit.values)
    scenarios = [SCENARIOS["hold"].with_options(load=load) for load in HOLD_LOADS]
    refit = [Run(f"fitted_hold_{s.load:g}", *runs.run(fitted, s)) for s in scenarios]
    means = [_steady_powers(runs, fitted, s) for s in scenarios]
    values = {**system.graph.parameter_values, **fit.values}
    pushed = [runs.pushed_back(fitted, load, 380.0) for load in HOLD_LOADS]
    return values, fitted_section(system, fit, TABLE2, refit, means, pushed=pushed), refit, means


def test_the_still_hold_table_is_the_hand_solution(section):
    values, lines, _, _ = section
    for load in HOLD_LOADS:
        hand = still_hold(values, load)
        row = (f"| {load / 1e3:.0f} kN | {hand['U']:.4g} V | {hand['electric_input'] / hand['U']:.4g} A | "
               f"{hand['electric_input']:.4g} W | {hand['pmsm_output']:.4g} W | {hand['pump_output']:.4g} W | 0 W |")
        assert row in lines


def test_the_closed_loop_holds_are_near_the_steady_push_back_at_380_V(section):
    """The runs cannot hold (the still hold needs 1254 V at 70 kN): over 1-2 s they are within 3 % of the steady
    push-back, and the piston's speed, averaged over a period of its oscillation, within 1 % of it at 2 s and
    still approaching it; the steady push-back printed is the hand one."""
    from ehspcs_sym.analysis.ripple import ripple

    values, lines, refit, means = section
    text = "\n".join(lines)
    for load, run, mean in zip(HOLD_LOADS, refit, means):
        steady = pushed_back(values, load, run.trajectory.design.u_max)
        for stage in ("electric_input", "pmsm_output", "pump_output", "cylinder_output"):
            assert mean[stage] == pytest.approx(steady[stage], rel=0.03), (load, stage)
        wave = ripple(run.trajectory.t, run.trajectory.output("v"), 1.0)
        assert wave.trend_end == pytest.approx(steady["v"], rel=0.01)
        assert abs(wave.trend_end - steady["v"]) < abs(wave.trend_start - steady["v"])
        assert f"| {load / 1e3:.0f} kN | {mean['electric_input']:.4g} W |" in text
        assert f"| {load / 1e3:.0f} kN | {steady['v']:.5g} m/s | {steady['electric_input']:.4g} W |" in text
    assert "is one sample of that oscillation, not the steady" in text and "speeding up towards" not in text


def test_the_arithmetic_that_links_the_tables(section):
    values, lines, _, _ = section
    text = " ".join(lines)
    hand = still_hold(values, 70e3)
    current = hand["electric_input"] / hand["U"]
    assert f"380 V x {current:.0f} A = {380 * current:.4g} W instead of {hand['U']:.0f} V x {current:.0f} A" in text
    assert f"380 V holds a load F of at most 70 kN x 380 / {hand['U']:.0f} = {70 * 380 / hand['U']:.3g} kN" in text
    ratios = re.search(r"smaller by the voltage ratio \(([^)]*)\)", text).group(1)
    assert ratios == ", ".join(f"{still_hold(values, f)['U'] / 380:.2f} at {f / 1e3:.0f} kN" for f in HOLD_LOADS)
    assert "at most 21.2 kN" in text  # the closed loop's own capability check says the same
