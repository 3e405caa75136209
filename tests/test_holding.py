"""Whether the drive holds a constant load: the sign of the steady creep speed, decided beyond rounding.

Oracles by hand.  A DC motor (R_a, K_t, B_m) driving a mass through a ball
screw of lead ``l`` (rad -> m) against a damper ``c``: at steady state
``omega = (K_t U / R_a - l F) / (B_m + K_t^2 / R_a + l^2 c)`` and ``v = l omega``,
so at 380 V it holds at most ``F = K_t 380 / (R_a l)`` and the creep speed
beyond it is that formula.  With a spring to ground on the mass, every
constant input ends at rest (``dx/dt = v`` is a state equation), so the DC
gains ``U -> v`` and ``F -> v`` are exactly 0 and no load is "pushed back".
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.holding import HoldQuestion, pushed_back_speed
from ehspcs_sym.simulate.reduced import modal_moments
from ehspcs_sym.simulate.run import simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise

MODELS = Path(__file__).parent / "data" / "models"
SPRING, FREE, TANH = (str(MODELS / f"motor_screw_{name}.toml") for name in ("spring", "free", "tanh"))
K_T, R_A, B_M, C, LEAD = 0.5, 1.0, 1e-4, 2000.0, 5e-3 / (2 * math.pi)
HAND_HOLD = K_T * 380.0 / (R_A * LEAD)


def _hand_creep(load: float) -> float:
    return LEAD * (K_T * 380.0 / R_A - LEAD * load) / (B_M + K_T**2 / R_A + LEAD**2 * C)


def _pair(system):
    return (system.inputs.index("U"), system.inputs.index("F")), system.output_names.index("v")


@pytest.mark.parametrize("c", [1000.0, 2000.0, 3000.0, 4000.0])
@pytest.mark.parametrize("load", [100.0, -100.0, 5e4])
def test_a_spring_to_ground_creeps_at_exactly_zero(c, load):
    """The doubles give gains of 1e-18 of either sign; the exact matrices decide 0, so no creep."""
    system = compile_model(SPRING, {"c": c})
    space = linearise(system)
    numeric = space.numeric(system.graph.parameter_values)
    columns, output = _pair(system)
    from ehspcs_sym.analysis.operating_point import Linearisation

    exact = Linearisation(system, space, numeric, system.graph.parameter_values)
    assert pushed_back_speed(numeric, HoldQuestion(columns, output, 380.0, load), lambda: exact.exact) == 0.0


def test_the_spring_sweep_holds_100_N_at_every_damping():
    """The tester's sweep point by point: c = 2000 was 'infeasible' from a creep of 4.9e-16 m/s of rounding."""
    from ehspcs_sym.sweep.evaluate import RunSettings, evaluate_point, prepare

    prepared = prepare(compile_model(SPRING))
    settings = RunSettings(SCENARIOS["hold"].with_options(load=100.0, t_end=0.05))
    rows = [evaluate_point(prepared, {"c": c}, settings) for c in (1000.0, 2000.0, 3000.0)]
    assert [row["status"] for row in rows] == ["ok", "ok", "ok"], [row["message"] for row in rows]
    assert all(abs(row["final_error_m"]) < 1e-5 for row in rows)  # held: nothing pushes it back


@pytest.mark.parametrize("c", [1000.0, 4000.0])
def test_a_nonlinear_spring_model_holds_without_a_warning(c):
    """tanh friction: entries that are not rational, the gains decided at 60 and 90 digits (c = 4000 warned)."""
    trajectory = simulate(compile_model(TANH, {"c": c}), SCENARIOS["hold"].with_options(load=100.0, t_end=0.01))
    assert not any("cannot hold" in w for w in trajectory.warnings)


@pytest.mark.parametrize("factor", [0.99, 1.01])
def test_the_free_screw_creeps_at_the_hand_speed(factor):
    """Without the spring the pushed-back speed is a number decided in doubles, equal to the hand balance."""
    system = compile_model(FREE)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    columns, output = _pair(system)
    load = factor * HAND_HOLD

    def no_exact():
        raise AssertionError("decided in doubles")

    pushed = pushed_back_speed(numeric, HoldQuestion(columns, output, 380.0, load), no_exact)
    assert pushed == pytest.approx(max(-_hand_creep(load), 0.0), rel=1e-9)  # held below the hand limit
    assert (pushed > 0) == (factor > 1)
    # a rest voltage shifts the balance: linearised where +100 V holds no load, the limit is 280 V away
    shifted = pushed_back_speed(numeric, HoldQuestion(columns, output, 380.0, load, u_rest=100.0), no_exact)
    assert shifted == pytest.approx(max(-_hand_creep(load) + LEAD * K_T * 100.0 / R_A / (B_M + K_T**2 / R_A + LEAD**2 * C), 0), rel=1e-9)
    gain_u, gain_f = (modal_moments(numeric, column, output, 1)[0] for column in columns)
    assert gain_u == pytest.approx(LEAD * K_T / R_A / (B_M + K_T**2 / R_A + LEAD**2 * C), rel=1e-9)


def test_the_warning_names_no_cause_the_values_do_not_show():
    """The speed the load pushes the piston back at is stated with no cause: the paper model's hold at Table 1's
    values is lost to the leakage, the fit to Table 2's (R_p, R_c of order 1e15) to the holding current's copper
    loss; the warning once blamed the pump's leakage for every model that has the library's pump."""
    trajectory = simulate(compile_model(FREE), SCENARIOS["hold"].with_options(load=1.01 * HAND_HOLD, t_end=0.01))
    (said,) = [w for w in trajectory.warnings if "pushes the piston back" in w]
    assert f"{abs(_hand_creep(1.01 * HAND_HOLD)):.3g} m/s" in said
    tight = compile_model(parameters={"R_p": 8.1e15, "R_c": 1.06e15})
    trajectory = simulate(tight, SCENARIOS["hold"].with_options(load=70e3, t_end=0.01))
    (said,) = [w for w in trajectory.warnings if "pushes the piston back" in w]
    assert "because" not in said and "leakage" not in said
    assert "its steady speed at full voltage under this load" in said


def test_capability_has_no_steady_speed_against_a_spring_to_ground():
    """The tester's 0.6015 m/s 'free speed' of the spring model was the free screw's, with x pinned at 0."""
    from ehspcs_sym.analysis.capability import capability
    from ehspcs_sym.analysis.zero_modes import ExactMatrices

    spring = compile_model(SPRING)
    space = linearise(spring)
    (iu, _), output = _pair(spring)
    assert ExactMatrices.of(space, spring.graph.parameter_values).dc_gain(iu, output) == 0.0  # the reason, exactly
    result = capability(spring)
    assert result.free_speed_m_s == 0.0 and result.envelope == (result.hold,)
    assert result.hold.speed_m_s == 0.0  # the hold's target, not its rounding (-3.1e-31 m/s was printed)
    assert "position x" in result.steady_motion and "spring to ground" in result.steady_motion
    assert result.max_hold_force_N == pytest.approx(HAND_HOLD, rel=1e-9)  # held still at x = 0: the motor takes it all
    free = capability(compile_model(FREE))
    assert free.steady_motion is None and free.free_speed_m_s == pytest.approx(_hand_creep(0.0), rel=1e-9)
    assert capability(compile_model(SPRING, {"k": 1e-300})).steady_motion is not None  # any stiffness at all


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_a_weight_on_a_vertical_drive_counts(factor):
    """The paper's drive lifting 100 kg (a constant source): the capability's steady Newton solve of the
    full equations, gravity included, holds at most 347.5 N of load; the run is linearised at its rest
    state (the voltage that holds the weight), so the balance is taken from there (it was taken from 0 V)."""
    from ehspcs_sym.analysis.capability import SteadyEquations, capability, rest_state

    system = compile_model(str(MODELS / "ehspcs_vertical.toml"))
    limit = capability(system).hold.load_N
    assert 300 < limit < 400  # 1.33 kN of the level drive less the 981 N weight
    rest = rest_state(system, 0.0, SteadyEquations(system))  # as the runs solve it (the values not substituted)
    numeric = linearise(system, at=rest).numeric(system.graph.parameter_values)
    columns, output = _pair(system)
    question = HoldQuestion(columns, output, 380.0, factor * limit, u_rest=rest["U"])
    pushed = pushed_back_speed(numeric, question, lambda: None)
    assert (pushed > 0) == (factor > 1)
    assert pushed_back_speed(numeric, HoldQuestion(columns, output, 380.0, factor * limit), lambda: None) == 0.0  # from 0 V


def test_an_upward_load_on_a_weight_is_not_judged_by_the_downward_limit():
    """The capability's 347.5 N is the limit against +380 V; pulled the other way the weight helps
    (|-1400 + 981| N is far inside the 1.33 kN of the level drive), so neither warning may claim it."""
    system = compile_model(str(MODELS / "ehspcs_vertical.toml"))
    trajectory = simulate(system, SCENARIOS["hold"].with_options(load=-1400.0, t_end=0.005))
    assert trajectory.design.u_rest != 0
    assert not any("cannot hold" in w for w in trajectory.warnings), trajectory.warnings
    pushed = simulate(system, SCENARIOS["hold"].with_options(load=500.0, t_end=0.005)).warnings
    # the load F held at most, and the rod force it is with the weight: 347.5 + 981 N = 1.33 kN
    assert any("cannot hold 500 N; at 380 V it holds a load F of at most 348 N (rod force 1.33 kN)" in w for w in pushed), pushed
    assert any("cannot hold 500 N: even at 380 V the load pushes the piston back" in w for w in pushed), pushed
