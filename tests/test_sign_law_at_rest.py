"""A Coulomb law ``F_c*sign(f(X))`` at rest, or locking a relative velocity, is a stick, said as one.

Model Exchange froze the mode of a law whose indicator starts at exactly 0 to ``sign(0) = 0`` (no friction at all)
wherever the load was 0 at that instant: ``two_mass_friction`` under F = 5 N, G = 0 from rest, whose mass 2 is
stuck until it breaks away at 0.0663211 s, ran with mass 2 free (p2 = 0.030537 at 0.05 s, where it is 0; 1.2099
at 0.5 s, the reference's 0.4385), CVode seeing no crossing.  Now the mode 0 is kept only where nothing moves
under it (the model at rest, the load staying 0); else the start is a stick, refused at t = 0 as any stick is.
``simulate`` and Co-Simulation said that start as "diverged" or "the Newton iteration did not converge" only.

``clutch_friction`` (the law on the relative velocity of two masses, a 0-junction) locks at 0.6481918642 s:
the sample holding it did not fail but was halved down to 2.4e-8 s steps chattering at the switch (simulate:
2.3 s CPU a sample of 1e-4 s, killed after 120 s to 1 s, its output Ffr = 3 N where the locked friction is
0.1245 N; Co-Simulation 2.3-2.8 s CPU a step).  Now a sample that fails where the law sticks is not halved: the
stick is refused at once.

Oracles: scipy's Radau at rtol 1e-10 on the equations written below, each mode held between the events it
locates (slip to stick where the relative velocity crosses 0 with the locked friction within F_c).
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main

MODELS = Path(__file__).resolve().parent / "data" / "models"
TWO_MASS = MODELS / "two_mass_friction.toml"
CLUTCH = MODELS / "clutch_friction.toml"
M1, M2, K, C1, C2, FC1, FC2 = 1.0, 2.0, 400.0, 0.5, 1.0, 1.0, 3.0
"""two_mass_friction.toml's values."""
CM1, CM2, CK, CC, CFC = 1.0, 1.0, 100.0, 0.2, 3.0
"""clutch_friction.toml's values."""


def two_mass_stuck_phase(force: float = 5.0) -> tuple[float, np.ndarray]:
    """From rest under F, G = 0: mass 2 stuck (its net k x within F_c2), mass 1 sliding forward
    (m_1 v_1' = F - F_c1 - c_1 v_1 - k x, x' = v_1); the breakaway time (k x = F_c2) and (p1, x) at 0.05 s."""
    def rate(t, y):
        v1 = y[0] / M1
        return [force - FC1 - C1 * v1 - K * y[1], v1]

    def breakaway(t, y):
        return K * y[1] - FC2
    breakaway.terminal = True
    run = solve_ivp(rate, (0.0, 1.0), [0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-14, events=breakaway,
                    dense_output=True)
    assert np.all(run.y[0] > 0.0) or run.t[-1] == run.t_events[0][0]
    return float(run.t_events[0][0]), run.sol(0.05)


def clutch_lock() -> tuple[float, float]:
    """F = 10 N to 0.2 s, then 0: the clutch slides forward (u = v1 - v2 > 0; p1' = F - F_c, p2' = F_c - k x2 - c v2,
    x2' = v2) to u = 0; the lock's time and the friction that holds it there,
    (F/m1 + (k x2 + c v2)/m2)/(1/m1 + 1/m2)."""
    def rate(force):
        return lambda t, y: [force - CFC, CFC - CK * y[2] - CC * y[1] / CM2, y[1] / CM2]

    def locked(t, y):
        return y[0] / CM1 - y[1] / CM2
    locked.terminal, locked.direction = True, -1
    first = solve_ivp(rate(10.0), (0.0, 0.2), [0.0, 0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-14)
    second = solve_ivp(rate(0.0), (0.2, 1.0), first.y[:, -1], method="Radau", rtol=1e-10, atol=1e-14, events=locked)
    at, (p1, p2, x2) = float(second.t_events[0][0]), second.y_events[0][0]
    return at, (0.0 / CM1 + (CK * x2 + CC * p2 / CM2) / CM2) / (1.0 / CM1 + 1.0 / CM2)


def test_the_oracles_stick_where_the_brief_says():
    """Mass 2 is stuck from t = 0 (its net force 0 within F_c2 = 3 N, mass 1's 5 N beyond F_c1) to 0.0663211 s
    (p1 = 0.166208, x = 0.0045596 at 0.05 s); the clutch locks at 0.6481918642 s under 0.1245 N."""
    breakaway, (p1, x) = two_mass_stuck_phase()
    assert breakaway == pytest.approx(0.0663211, abs=1e-7)
    assert p1 == pytest.approx(0.166208, abs=1e-6) and x == pytest.approx(0.0045596, abs=1e-7)
    at, friction = clutch_lock()
    assert at == pytest.approx(0.6481918642, abs=1e-9) and friction == pytest.approx(0.1245, abs=1e-4)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    directory = tmp_path_factory.mktemp("fmu")
    made = {}
    for name, model in (("two_mass", TWO_MASS), ("clutch", CLUTCH)):
        made[name] = directory / f"{name}.fmu"
        assert main(["fmu", str(model), "--out", str(made[name])]) == 0
    return made


def _two_mass_inputs(t_end: float) -> np.ndarray:
    return np.array([(0.0, 5.0, 0.0), (t_end, 5.0, 0.0)], dtype=[("time", float), ("F", float), ("G", float)])


@pytest.mark.parametrize("interval", [0.05, 0.5, 1e-3])
def test_model_exchange_says_a_stick_from_rest_at_t_0(fmus, capfd, interval):
    """F = 5 N, G = 0 from rest: mass 2 is stuck from the start, so the initial event says the stick of fr2 at
    t = 0 (before: fmi2OK with mass 2 free, p2 = 0.030537 at 0.05 s where the reference holds it at 0, 1.2099 at
    0.5 s; at an output interval of 1e-3 a stick at 0.0010000914 s)."""
    with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
        simulate_fmu(str(fmus["two_mass"]), fmi_type="ModelExchange", relative_tolerance=1e-8, output_interval=interval,
                     stop_time=max(interval, 0.05), input=_two_mass_inputs(0.5), output=["p1", "x", "p2"])
    log = capfd.readouterr()
    text = log.out + log.err
    assert "fmi2NewDiscreteStates: the run sticks on a step law at t = 0: fr2's law F_c2*sign(f(fr2))" in text, text


def test_model_exchange_slips_from_rest_in_the_direction_of_the_net_force(fmus):
    """F = 5 N, G = 4 N from rest: both nets beyond their bounds (5 > 1, 4 > 3 N), so both modes start at +1 and
    both masses slide forward to 0.5 s (the reference's v1, v2 > 0 throughout): (p1, x, p2) as the reference's
    (0.7109205, 0.00096256, 1.5010717) within 1e-6 (measured 1.2e-7)."""
    def rate(t, y):
        v1, v2 = y[0] / M1, y[2] / M2
        return [5.0 - FC1 - C1 * v1 - K * y[1], v1 - v2, 4.0 + K * y[1] - FC2 - C2 * v2]
    reference = solve_ivp(rate, (0.0, 0.5), [0.0, 0.0, 0.0], method="Radau", rtol=1e-10, atol=1e-14)
    assert np.all(reference.y[0, 1:] > 0.0) and np.all(reference.y[2, 1:] > 0.0)
    forces = np.array([(0.0, 5.0, 4.0), (0.5, 5.0, 4.0)], dtype=[("time", float), ("F", float), ("G", float)])
    result = simulate_fmu(str(fmus["two_mass"]), fmi_type="ModelExchange", relative_tolerance=1e-8, output_interval=0.05,
                          stop_time=0.5, input=forces, output=["p1", "x", "p2"])
    for column, name in enumerate(("p1", "x", "p2")):
        assert result[name][-1] == pytest.approx(reference.y[column, -1], abs=1e-6), name


def test_simulate_says_a_stick_from_rest_at_t_0(capsys):
    """The same start in simulate: refused as the stick of fr2 at t = 0, not "simulation diverged"."""
    code = main(["simulate", str(TWO_MASS), "--input", "F=step(0,5)", "--input", "G=0", "--t-end", "1"])
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1, err
    assert "the run sticks on a step law at t = 0 s: fr2's law F_c2*sign(f(fr2))" in err and "diverged" not in err, err


def test_the_stick_named_is_the_law_that_holds_a_load(capsys):
    """F = 0, G = 1 N from rest: mass 2 is held by fr2 (1 N within its 3 N), mass 1 feels nothing (the spring at
    0). The first law at its switch, fr1 with no load at all, was named once the rule took a law exactly at 0."""
    code = main(["simulate", str(TWO_MASS), "--input", "F=0", "--input", "G=step(0,1)", "--t-end", "1"])
    err = capsys.readouterr().err
    assert code == 2 and "the run sticks on a step law at t = 0 s: fr2's law F_c2*sign(f(fr2))" in err, err
    assert "fr1" not in err


def test_co_simulation_says_a_stick_from_rest_at_t_0(fmus, capfd):
    """And in Co-Simulation: fmi2DoStep's failure at t = 0 names the stick of fr2 (before: "the Newton iteration
    did not converge" only)."""
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate_fmu(str(fmus["two_mass"]), fmi_type="CoSimulation", output_interval=1e-4, stop_time=0.01,
                     input=_two_mass_inputs(0.01), output=["p1", "x", "p2"])
    log = capfd.readouterr()
    text = log.out + log.err
    assert re.search(r"fmi2DoStep: the (step failed|run sticks on a step law) at t = 0:", text), text
    assert "sticks on a step law" in text and "fr2's law F_c2*sign(f(fr2))" in text, text


def _within_the_sample(said: str, h: float) -> None:
    at, _ = clutch_lock()
    assert float(said) - 1e-8 <= at < float(said) + h, (said, at)


def test_simulate_refuses_the_clutch_lock_at_once(tmp_path, capsys):
    """F = 10 N to 0.2 s, then 0: refused at the sample holding the lock (0.6481918642 s) in about 1 s CPU
    (before: 4.7 s CPU to 0.6483 s, no refusal, Ffr = 3 N after the lock; to 1 s killed after 120 s)."""
    table = tmp_path / "Fcl.csv"
    table.write_text("t,value\n0,10\n0.2,0\n")
    start = time.process_time()
    code = main(["simulate", str(CLUTCH), "--input", f"F=table({table}, held)", "--t-end", "0.6483",
                 "--csv", str(tmp_path / "out.csv")])
    spent = time.process_time() - start
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1, err
    said = re.search(r"the run sticks on a step law at t = ([0-9.]+) s: fr's law F_c\*sign\(f\(fr\)\)", err)
    assert said, err
    _within_the_sample(said.group(1), 1e-4)
    assert spent < 4.0


def test_co_simulation_refuses_the_clutch_lock_at_once(fmus, capfd):
    """fmi2DoStep of 1e-4 s fails at the step holding the lock, naming it, in bounded time (before: 2.3-2.8 s CPU
    a step after 0.6482 s, Ffr flipping +-3 N)."""
    forces = np.array([(0.0, 10.0), (0.2, 10.0), (0.2, 0.0), (0.6484, 0.0)], dtype=[("time", float), ("F", float)])
    start = time.process_time()
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate_fmu(str(fmus["clutch"]), fmi_type="CoSimulation", output_interval=1e-4, stop_time=0.6484, input=forces,
                     output=["v1", "v2", "Ffr"])
    spent = time.process_time() - start
    log = capfd.readouterr()
    text = log.out + log.err
    said = re.search(r"fmi2DoStep: the (?:step failed|run sticks on a step law) at t = ([0-9.]+)", text)
    assert said and "sticks on a step law" in text and "fr's law F_c*sign(f(fr))" in text, text
    _within_the_sample(said.group(1), 1e-4)
    assert spent < 2.0


def test_model_exchange_says_the_clutch_lock_at_its_time(fmus, capfd):
    """Model Exchange located the lock before and still does (0.648191897 s at rtol 1e-8)."""
    forces = np.array([(0.0, 10.0), (0.2, 10.0), (0.2, 0.0), (1.0, 0.0)], dtype=[("time", float), ("F", float)])
    with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
        simulate_fmu(str(fmus["clutch"]), fmi_type="ModelExchange", relative_tolerance=1e-8, output_interval=1e-3,
                     stop_time=1.0, input=forces, output=["v1", "v2", "Ffr"])
    log = capfd.readouterr()
    text = log.out + log.err
    said = re.search(r"sticks on a step law at t = ([0-9.]+): fr's law", text)
    assert said, text
    at, _ = clutch_lock()
    assert float(said.group(1)) == pytest.approx(at, abs=1e-6)
