"""The capability of a screw drive whose position enters the force balance through a nonlinear law, and of one
whose load bond points into the piston's junction.

Oracles by hand and by the open loop.  A DC motor (R_a, K_t, B_m) drives a mass M through a ball screw of
lead ``l`` (rad -> m) against a damper ``c``, its weight ``M g`` and a spring to ground.  Held still at the
position ``x`` with the voltage ``U`` the screw delivers ``l^-1 K_t U / R_a`` and the load held is that less
``M g`` and the spring's force there.  Moving steadily at ``v`` with the spring's force tending to ``F_s`` far
along the motion, ``v = l (K_t U / R_a - l (F + M g + F_s)) / (B_m + K_t^2 / R_a + l^2 c)``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.run import simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.simulate.signals import parse_signal

MODELS = Path(__file__).parent / "data" / "models"
HARD, SATURATING, AIDS, LINEAR = (str(MODELS / f"screw_{name}.toml") for name in
                                  ("hardening_spring", "saturating_spring", "spring_load_aids", "linear_spring"))
R_A, K_T, B_M, LEAD, M, G = 1.5, 0.3, 2e-4, 4e-3 / (2 * math.pi), 20.0, 9.81


def _screw_force(u: float) -> float:
    """The force the screw delivers held still at the voltage ``u``."""
    return K_T * u / (R_A * LEAD)


def _steady_speed(load: float, spring: float, c: float = 800.0, u: float = 380.0) -> float:
    return LEAD * (K_T * u / R_A - LEAD * (load + M * G + spring)) / (B_M + K_T**2 / R_A + LEAD**2 * c)


def _open_loop_end(model: str, parameters: dict, t_end: float) -> tuple[float, float, float]:
    """Position, speed and current at the end of 380 V applied from rest."""
    system = compile_model(model, parameters)
    run = simulate_open_loop(system, {"U": parse_signal("step(0,380)")}, system.graph.parameter_values,
                             OpenLoopOptions(t_end=t_end, h=1e-4))
    return float(run.output("x")[-1]), float(run.output("v")[-1]), float(run.output("i")[-1])


def test_a_hardening_spring_leaves_no_free_speed():
    """k x + k x^3/xs^2 grows without bound: 380 V stalls the screw where it balances the drive (x = 21.1 mm),
    so there is no steady motion; 0.798 m/s (the free screw's, the spring taken at x = 0) was printed."""
    result = capability(compile_model(HARD))
    assert result.free_speed_m_s is None and result.envelope == (result.hold,)
    assert "position x" in result.steady_motion and "k*x**3/xs**2 + k*x" in result.steady_motion
    assert "no finite limit" in result.steady_motion
    # the hold is at x = 0, where the spring carries nothing: the screw's force less the weight
    assert result.hold_position_m == 0.0 and result.hold.load_N == pytest.approx(_screw_force(380) - M * G, rel=1e-9)
    k, xs = 5e4, 2e-3
    stall = np.roots([k / xs**2, 0.0, k, -(_screw_force(380) - M * G)])
    stall = float(stall[np.isreal(stall)].real[0])
    x, v, _ = _open_loop_end(HARD, {}, 0.5)
    assert x == pytest.approx(stall, rel=1e-4) and abs(v) < 1e-6 and 0.021 < stall < 0.0212


def test_a_hardening_spring_is_held_at_the_run_s_position():
    """At 3 mm the spring already carries k x (1 + x^2/xs^2) = 487.5 N of what the screw delivers."""
    x, k, xs = 3e-3, 5e4, 2e-3
    result = capability(compile_model(HARD), position=x)
    assert result.hold_position_m == x
    assert result.hold.load_N == pytest.approx(_screw_force(380) - M * G - k * x * (1 + x**2 / xs**2), rel=1e-9)
    assert result.reverse_hold.load_N == pytest.approx(-_screw_force(380) - M * G - k * x * (1 + x**2 / xs**2), rel=1e-9)


def test_a_saturating_spring_is_met_at_its_limit_force():
    """k xs tanh(x/xs) tends to k xs = 10 kN: the steady motion is 0.7311 m/s at 23.64 A, which the open loop
    settles to; 0.798 m/s at 2.61 A (the spring taken at x = 0) was printed."""
    values = {"xs": 0.1, "k": 1e5}
    result = capability(compile_model(SATURATING, values))
    hand = _steady_speed(0.0, 1e4)
    assert result.steady_motion is None and "+inf" in result.motion and "tends to 10000" in result.motion
    assert result.free_speed_m_s == pytest.approx(hand, rel=1e-9) and hand == pytest.approx(0.7311, abs=1e-4)
    free = result.envelope[0]
    assert free.current_A == pytest.approx(23.64, abs=5e-3)
    stall = result.envelope[-1]  # the load at which the far force leaves no speed: the screw's force less 10 kN
    assert stall.speed_m_s == 0.0 and stall.load_N == pytest.approx(_screw_force(380) - M * G - 1e4, rel=1e-9)
    for point in result.envelope:
        assert point.speed_m_s == pytest.approx(_steady_speed(point.load_N, 1e4), rel=1e-9, abs=1e-12)
    x, v, i = _open_loop_end(SATURATING, values, 2.0)
    assert x > 1.0 and v == pytest.approx(hand, rel=1e-4) and i == pytest.approx(free.current_A, rel=1e-4)
    assert result.hold.load_N == pytest.approx(_screw_force(380) - M * G, rel=1e-9)  # held at x = 0: no spring force


def test_a_spring_stronger_than_the_drive_leaves_no_steady_motion():
    """k xs = 200 kN is beyond the screw's 119 kN: the drive stops against it either way."""
    result = capability(compile_model(SATURATING, {"xs": 0.1, "k": 2e6}))
    assert result.free_speed_m_s is None and "moves the other way" in result.steady_motion


def test_the_cli_warns_when_it_gives_no_free_speed(capsys):
    assert main(["capability", HARD, "--json"]) == 0
    captured = capsys.readouterr()
    import json

    data = json.loads(captured.out)
    assert data["free_speed_m_s"] is None and "position x" in data["steady_motion"]
    assert "warning: no free speed or force-speed curve" in captured.err and "k*x**3/xs**2 + k*x" in captured.err


def test_a_load_bond_into_the_junction_holds_either_way():
    """SF -> jx: a positive F pushes the piston forward, so +380 V holds F = -119184 N and -380 V holds
    F = +119577 N (the weight helps); max_hold_force_N is the size of the rod force, the screw's 119381 N either way
    (the load and the weight on the rod), signed as the load in rod_force_N; the load was reported, 196 N off."""
    result = capability(compile_model(AIDS))
    assert result.max_hold_force_N == pytest.approx(_screw_force(380), rel=1e-9)
    assert result.max_hold_force_reverse_N == pytest.approx(_screw_force(380), rel=1e-9)
    assert result.hold.rod_force_N == pytest.approx(-_screw_force(380), rel=1e-9)
    assert result.reverse_hold.rod_force_N == pytest.approx(_screw_force(380), rel=1e-9)
    assert result.hold.load_N == pytest.approx(-(_screw_force(380) - M * G), rel=1e-9)
    assert result.reverse_hold.load_N == pytest.approx(_screw_force(380) + M * G, rel=1e-9)
    assert result.load_limit(1000.0) is None and result.load_limit(-1000.0) is None
    assert result.load_limit(2e5)[0] == pytest.approx(_screw_force(380) + M * G, rel=1e-9)
    assert result.load_limit(-2e5)[0] == pytest.approx(-(_screw_force(380) - M * G), rel=1e-9)


@pytest.mark.parametrize("c", [800.0, 801.0, 900.0])
def test_a_held_aiding_load_is_not_said_to_be_beyond_the_drive(c):
    """The run holds 1 kN (final error 8.6e-9 m at 0.5 s, |U| < 3 V); the warning came at c = 800, 850, 1000, 2000 and not at
    801, 900, where the hold's v = 0 was refused for a rotor momentum of 8e-17 (rounding) and no capability was
    compared at all."""
    trajectory = simulate(compile_model(AIDS, {"c": c}), SCENARIOS["hold"].with_options(load=1000.0, t_end=0.5))
    error = trajectory.x_ref[-1] - trajectory.output("x")[-1]
    assert abs(error) < 1e-7 and np.abs(trajectory.inputs[:, 0]).max() < 3.0  # 8.6e-9 m at 0.5 s, still settling
    assert not any("cannot hold" in w for w in trajectory.warnings), trajectory.warnings


@pytest.mark.parametrize("c", [800.0, 801.0])
def test_a_load_beyond_the_drive_is_said_at_every_damping(c):
    """200 kN on the linear spring screw is beyond its 119 kN: c = 801 gave no warning (the hold refused)."""
    from ehspcs_sym.analysis.capability import SteadyEquations

    system = compile_model(LINEAR, {"c": c})
    shared = capability(system, equations=SteadyEquations(system))  # as a run's Plant solves it
    assert shared.hold.load_N == pytest.approx(_screw_force(380) - M * G, rel=1e-9)
    trajectory = simulate(system, SCENARIOS["hold"].with_options(load=2e5, t_end=0.05))
    assert any("cannot hold 200 kN; at 380 V it holds a load F of at most 119 kN" in w for w in trajectory.warnings), trajectory.warnings


def test_the_aiding_sweep_is_feasible_at_both_dampings():
    """sweep --scenario hold --load 1000 --grid c=800,900 marked one row infeasible."""
    from ehspcs_sym.sweep.evaluate import RunSettings, evaluate_point, prepare

    prepared = prepare(compile_model(AIDS))
    settings = RunSettings(SCENARIOS["hold"].with_options(load=1000.0, t_end=0.05))
    rows = [evaluate_point(prepared, {"c": c}, settings) for c in (800.0, 900.0)]
    assert [row["status"] for row in rows] == ["ok", "ok"], [row["message"] for row in rows]


def test_the_loads_held_lie_between_the_two_holds():
    """A weight heavier than the drive: +380 V holds F = -80 kN (a load lifting it), -380 V F = -319 kN; a load
    of -50 kN is not held (|-50| < |-319| was enough for a comparison by size), nor is +1 kN, nor -400 kN."""
    from dataclasses import replace

    result = capability(compile_model(AIDS))
    heavy = replace(result, hold=replace(result.hold, load_N=-80e3), reverse_hold=replace(result.reverse_hold, load_N=-319e3))
    assert heavy.load_limit(-50e3)[0] == -80e3 and heavy.load_limit(1e3)[0] == -80e3
    assert heavy.load_limit(-400e3)[0] == -319e3 and heavy.load_limit(-100e3) is None
    one_sided = replace(result, reverse_hold=None)  # no hold found at -380 V: the other side is not judged
    assert one_sided.load_limit(2e5) is None and one_sided.load_limit(-2e5)[0] == result.hold.load_N


def test_a_cannot_hold_warning_never_reads_as_holding_more_than_the_load(capsys):
    """14890 N against a limit of 14883.4 N printed "cannot hold 14.89 kN; it holds at most 14.9 kN": the limit
    gets the digits that show it below the load."""
    from ehspcs_sym.cli import main

    model = Path(__file__).parent / "data" / "models" / "screw_hardening_spring.toml"
    assert main(["simulate", str(model), "--scenario", "hold", "--load", "14890", "--u-max", "48", "--t-end", "0.05"]) == 0
    assert "the drive cannot hold 14.89 kN; at 48 V it holds a load F of at most 14.88 kN" in capsys.readouterr().err
