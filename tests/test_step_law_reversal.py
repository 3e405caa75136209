"""A step law of a resistor's own flow that reverses is no stick: ``stop_friction_mass`` (Coulomb friction
``F_c sign(v)`` and a stiff end stop) under a constant 12 N bounces on its stop and reverses many times before it
really sticks, in the stop, at 0.69904 s (oracle: scipy's Radau at rtol 1e-12 with the reversals and the stop's
contact located as events, written below from the model's equations).

Before, ``simulate`` refused it at its first reversal off the stop (0.24945 s, a net force of 8.6 N against
``F_c = 0.5`` N) as a stick: at 0.2494 s at ``h = 1e-4``, 0.45485 s at ``5e-5``, 0.584 s at ``1e-3``, wherever a
step of ``h/4096`` ended just past a reversal (no Newton solution there), and the FMU's Co-Simulation said only
"the Newton iteration did not converge" at the real stick.  Now the failing sample is taken again in halves
(``<prefix>_advance_halved``) and refused only where the generated rule ``<prefix>_step_law_sticks`` says the law
sticks (the rest of the model pushes the flow back to 0 from both sides), in simulate and in the FMU alike.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main

MODELS = Path(__file__).resolve().parent / "data" / "models"
MODEL = MODELS / "stop_friction_mass.toml"
FORCE = 12.0
m, c, k, ks, xs, Fc = 1.0, 4.0, 1000.0, 1e8, 5e-3, 0.5
"""The parameters of stop_friction_mass.toml: m v' = F - c v - F_c sign(v) - k x - k_s max(x - x_s, 0), x' = v."""


def reference(F: float, T: float, y0=(0.0, 0.0)) -> list[tuple]:
    """The segments of the motion to ``T``: ("move", start, end, dense output) between events (the velocity's
    zero, the stop's contact), ("stick", start, T, state) once the velocity is 0 with the net force within
    ``F_c``; at a zero of the velocity with the net force beyond ``F_c`` the motion goes on the other way."""
    t = 0.0
    y = np.array(y0, float)
    segs = []

    def spring(x):
        return k * x + ks * max(x - xs, 0.0)

    def f(t, y, s, cont):
        p, x = y
        v = p / m
        return [F - Fc * s - c * v - k * x - (ks * (x - xs) if cont else 0.0), v]

    while t < T - 1e-15:
        p, x = y
        cont = x > xs if abs(x - xs) > 1e-15 else (p > 0)
        if p == 0.0:
            net = F - spring(x)
            if abs(net) <= Fc:
                segs.append(("stick", t, T, y.copy()))
                break
            s = np.sign(net)
        else:
            s = np.sign(p)

        def ev_v(t, y, *a):
            return y[0]

        def ev_c(t, y, *a):
            return y[1] - xs

        ev_v.terminal, ev_v.direction, ev_c.terminal = True, -s, True
        sol = solve_ivp(f, (t, T), y, method="Radau", rtol=1e-12, atol=[1e-14, 1e-16], args=(s, cont),
                        events=[ev_v, ev_c], dense_output=True, first_step=1e-9)
        segs.append(("move", t, sol.t[-1], sol.sol))
        t = sol.t[-1]
        y = sol.y[:, -1].copy()
        if sol.status == 1:
            if len(sol.t_events[0]) and abs(sol.t_events[0][-1] - t) < 1e-14:
                y[0] = 0.0
            if len(sol.t_events[1]) and abs(sol.t_events[1][-1] - t) < 1e-14:
                y[1] = xs + (1e-15 if y[0] > 0 else -1e-15)
    return segs


def at(segs: list[tuple], ts: np.ndarray) -> np.ndarray:
    """Rows (p, x) of the reference at the times ``ts``."""
    out = []
    for tq in ts:
        for kind, a, b, o in segs:
            if a - 1e-15 <= tq <= b + 1e-15:
                out.append(o if kind == "stick" else o(tq))
                break
    return np.array(out)


@pytest.fixture(scope="module")
def motion() -> list[tuple]:
    return reference(FORCE, 0.8)


def stick_time(segs: list[tuple]) -> float:
    return next(a for kind, a, _, _ in segs if kind == "stick")


def test_the_reference_reverses_off_the_stop_before_it_sticks(motion):
    """The oracle's own events: a reversal at 0.24945 s with the net force 8.6 N (beyond F_c = 0.5 N), the real
    stick at 0.69904 s in the stop."""
    ends = [(b, o(b)) for kind, _, b, o in motion if kind == "move"]
    reversal = next((t, y) for t, y in ends if 0.2494 < t < 0.2495)
    assert reversal[0] == pytest.approx(0.24945, abs=1e-5)
    assert FORCE - k * reversal[1][1] == pytest.approx(8.617, abs=1e-3)
    assert stick_time(motion) == pytest.approx(0.69904, abs=1e-5)
    assert abs(FORCE - k * xs - ks * (motion[-1][3][1] - xs)) <= Fc


@pytest.mark.parametrize("h, x_bound, p_bound", [(1e-4, 1e-6, 3e-5), (5e-5, 1e-6, 3e-5), (1e-3, 2e-6, 3e-4)])
def test_a_reversal_of_a_step_friction_runs_on_as_the_reference(motion, tmp_path, capsys, h, x_bound, p_bound):
    """To 0.6 s (past 100 reversals): x within 1e-6 of its peak off the reference (measured 4.4e-8 at h = 1e-4,
    2.2e-8 at 5e-5, 9.9e-7 at 1e-3), p within 3e-5 (7.8e-6, 3.8e-6; 1.1e-4 at 1e-3, its impacts resolved to
    h/4096).  It was refused at 0.2494, 0.45485 and 0.584 s."""
    table = tmp_path / "run.csv"
    code = main(["simulate", str(MODEL), "--input", f"F={FORCE:g}", "--t-end", "0.6", "--h", str(h), "--csv", str(table)])
    assert code == 0, capsys.readouterr().err
    run = np.genfromtxt(table, delimiter=",", names=True)
    assert run["t"][-1] == pytest.approx(0.6)
    expected = at(motion, run["t"])
    for column, name, bound in ((1, "x", x_bound), (0, "p", p_bound)):
        peak = np.abs(expected[:, column]).max()
        np.testing.assert_allclose(run[name], expected[:, column], rtol=0, atol=bound * peak, err_msg=name)


STICK_ERROR = {1e-4: 1e-8, 5e-5: 1e-8, 1e-3: 5e-8}
"""Measured: the stick said 2.9e-9 s, -2.2e-9 s and -2.6e-8 s off the reference's (0.6990439869 s), the run's own
error through its 233 reversals; before, 0.6990 s, 0.69904 s and 0.699 s (the samples' starts, 4.4e-5 s early at
h = 1e-3)."""


@pytest.mark.parametrize("h", [1e-4, 5e-5, 1e-3])
def test_the_real_stick_is_refused_at_its_time_at_every_h(motion, capsys, h):
    """To 0.8 s: refused in one line at the reference's stick (0.699043987 s), located inside its sample (before,
    the sample's start was said, up to h early), at every h."""
    code = main(["simulate", str(MODEL), "--input", f"F={FORCE:g}", "--t-end", "0.8", "--h", str(h)])
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    said = re.match(r"ehspcs-gen: error: the run sticks on a step law at t = ([0-9.e-]+) s: fr's law F_c\*sign\(f\(fr\)\) ",
                    err)
    assert said, err
    assert "within the law's bound" in err and "regularise it, e.g. F_c*tanh(f(fr)/v_s)" in err
    t_said = float(said.group(1))
    assert t_said == pytest.approx(stick_time(motion), abs=STICK_ERROR[h])


def test_the_rule_tells_a_stick_from_a_reversal():
    """``<prefix>_step_law_sticks`` at rest (p = 0): at the reversal's position under 12 N (net 8.6 N) no stick,
    in the stop under its net 0.14 N a stick (1: fr); off the stop under 2 N, F_c + 0.01 N net none, F_c - 0.01 N
    net a stick, also at p = 1e-9 (just before it comes to rest, within a sample of 1e-4 s), and at x = 0 under
    0.4 N but not 0.6 N.  Away from the switch it never sticks: at p = 0.5 under the same load (before, 1: the
    state was moved to the switch from wherever the flow was), nor at p = 1e-5 moving 0.01 m/s^2 to 0 (1e-3 s
    away, 10 samples); at p = -1e-9, moving 0.99 m/s^2 up to 0, it does."""
    from ehspcs_sym.analysis.operating_point import as_system
    from ehspcs_sym.codegen.build import build_library

    library = build_library(as_system(str(MODEL), {}))
    h = 1e-4
    assert library.step_law_sticks([0.0, 3.38274792e-3], [FORCE], h) == 0
    assert library.step_law_sticks([0.0, 5.00006857e-3], [FORCE], h) == 1
    assert library.step_law_sticks([0.0, (2.0 - Fc - 0.01) / k], [2.0], h) == 0
    assert library.step_law_sticks([0.0, (2.0 - Fc + 0.01) / k], [2.0], h) == 1
    assert library.step_law_sticks([1e-9, (2.0 - Fc + 0.01) / k], [2.0], h) == 1
    assert library.step_law_sticks([0.0, 0.0], [0.4], h) == 1 and library.step_law_sticks([0.0, 0.0], [0.6], h) == 0
    assert library.step_law_sticks([0.5, (2.0 - Fc + 0.01) / k], [2.0], h) == 0
    assert library.step_law_sticks([1e-5, (2.0 - Fc + 0.01) / k], [2.0], h) == 0
    assert library.step_law_sticks([-1e-9, (2.0 - Fc + 0.01) / k], [2.0], h) == 1


def _co_simulate(fmu: Path, directory: Path, force: float, step: float, t_end: float) -> tuple[np.ndarray, float]:
    """Rows (p, x) at the communication points reached, and the time of the first failed fmi2DoStep (inf: none)."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(directory)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="stick")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    names = [n for n in ("p", "x") if n in vr]
    rows, failed = [slave.getReal([vr[n] for n in names])], float("inf")
    for j in range(round(t_end / step)):
        slave.setReal([vr["F"]], [force])
        try:
            slave.doStep(currentCommunicationPoint=j * step, communicationStepSize=step)
        except FMICallException:
            failed = j * step
            break
        rows.append(slave.getReal([vr[n] for n in names]))
    slave.freeInstance()
    return np.array(rows), failed


def test_the_fmu_runs_through_the_reversals_and_says_why_it_stops(motion, tmp_path, capsys):
    """Co-Simulation at a communication step of 1e-4 s: on as the reference to its stick (x within 1e-6 of its
    peak, measured 4.4e-8), where fmi2DoStep fails at 0.699 s and its log names the stick at its time inside the
    sub-step (before: the sub-step's start, "the step failed at t = 0.699"; before that "the Newton iteration did not
    converge" only), the law and its tanh form."""
    fmu = tmp_path / "stop.fmu"
    assert main(["fmu", str(MODEL), "--out", str(fmu)]) == 0
    rows, failed = _co_simulate(fmu, tmp_path / "unzipped", FORCE, 1e-4, 0.8)
    out = capsys.readouterr().out
    assert failed <= stick_time(motion) < failed + 1e-4
    said = re.search(r"fmi2DoStep: the run sticks on a step law at t = (0\.69[0-9]*): fr's law F_c\*sign\(f\(fr\)\) "
                     r".*within the law's bound.*F_c\*tanh\(f\(fr\)/v_s\)", out)
    assert said, out
    assert float(said.group(1)) == pytest.approx(stick_time(motion), abs=1e-8)
    expected = at(motion, np.arange(len(rows)) * 1e-4)
    for column, bound in ((1, 1e-6), (0, 3e-5)):
        peak = np.abs(expected[:, column]).max()
        np.testing.assert_allclose(rows[:, column], expected[:, column], rtol=0, atol=bound * peak)


def test_the_fmu_says_why_a_coulomb_damper_that_would_hold_fails(tmp_path, capsys):
    """coulomb_damper (c f + sign(f)) under 0.5 N, within its bound of 1 N, at rest from the start."""
    fmu = tmp_path / "damper.fmu"
    assert main(["fmu", str(MODELS / "coulomb_damper.toml"), "--out", str(fmu)]) == 0
    _, failed = _co_simulate(fmu, tmp_path / "unzipped", 0.5, 1e-4, 1e-3)
    out = capsys.readouterr().out
    assert failed == 0.0
    assert ("fmi2DoStep: the run sticks on a step law at t = 0: "
            "d's law c*f(d) + sign(f(d)) is a step in its own flow") in out, out
    assert "tanh(f(d)/v_s)" in out
