"""A mass held by Coulomb friction regularised as F_c tanh(v / v_s), pushed by less than F_c: it creeps at the
steady v = v_s atanh(F / F_c), reached within the first step.  At v = 0 the law's slope is F_c / v_s and at
that speed (1 - (F / F_c)^2) of it, so the Radau step's simplified Newton iteration (J frozen at the step's
start) contracted only by (F / F_c)^2 an iteration at any step size: "simulation diverged at t = 0 s (the
generated Radau step did not converge, also in steps of 2.44141e-08 s)" for v_s = 1e-9.  Oracles: the closed
forms of sticking and of sliding, (F - F_c) t / m."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_signal

FRICTION = (Path(__file__).parent / "data" / "models" / "friction_mass.toml").read_text()

T_END = 0.1


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    path = tmp_path_factory.mktemp("friction") / "coulomb.toml"
    path.write_text(FRICTION)
    return compile_model(path)


def _run(system, force: float, v_s: float):
    values = {**system.graph.parameter_values, "v_s": v_s}
    run = simulate_open_loop(system, {"F": parse_signal(f"step(0,{force})")}, values,
                             OpenLoopOptions(t_end=T_END, h=1e-4))
    return float(run.output("v")[-1]), float(run.output("x")[-1])


@pytest.mark.parametrize("v_s", [1e-9, 1e-12])
@pytest.mark.parametrize("force", [50.0, 90.0])
def test_a_stuck_friction_creeps_at_its_regularised_speed(system, force, v_s):
    """v = v_s atanh(F / F_c) (5.49306e-10 m/s for F = F_c / 2, v_s = 1e-9) and x = v t."""
    v, x = _run(system, force, v_s)
    creep = v_s * math.atanh(force / 100.0)
    assert v == pytest.approx(creep, rel=1e-6)
    assert x == pytest.approx(creep * T_END, rel=1e-3)


def test_a_friction_pushed_past_its_force_slides(system):
    """F = 1.5 F_c: the friction is F_c once sliding, v = (F - F_c) t / m = 5 m/s at 0.1 s, x = 0.25 m."""
    v, x = _run(system, 150.0, 1e-9)
    assert v == pytest.approx(50.0 * T_END, rel=1e-6) and x == pytest.approx(25.0 * T_END**2, rel=1e-4)
