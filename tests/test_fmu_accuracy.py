"""The FMU's Co-Simulation is as accurate as the tool's own samples: each sub-step of ``fmi2DoStep`` is one
error-controlled ``<prefix>_advance``, as a sample of ``ehspcs-gen simulate`` is.

Before, ``fmi2DoStep`` took one Radau IIA step per sub-step of at most 1e-4 s, with no error control, and
returned fmi2OK: on the stiff stick-slip mass below it was 8.5e-5 (communication step 1e-3 s) and 6.8e-5 (1e-2 s)
of the peak momentum off an independent Radau (now 7e-14 and 4e-12), and on the end stop and Coulomb friction of
``stop_friction_mass`` 6.2e-3 of the peak momentum off the tool's own samples (now 2e-16).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main

MODELS = Path(__file__).resolve().parent / "data" / "models"
AMPLITUDE, FREQUENCY = 20.0, 5.0
"""The force driving both masses: F(t) = 20 cos(2 pi 5 t) N, held over each communication step."""


def drive(t: float) -> float:
    return AMPLITUDE * np.cos(2.0 * np.pi * FREQUENCY * t)


def co_simulate(fmu: Path, directory: Path, step: float, t_end: float) -> np.ndarray:
    """Rows (p, x) at every communication point of a Co-Simulation whose input F is drive(t_k) over [t_k, t_k+1)."""
    description = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(directory)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="accuracy")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    rows = [slave.getReal([vr["p"], vr["x"]])]
    for k in range(round(t_end / step)):
        slave.setReal([vr["F"]], [drive(k * step)])
        slave.doStep(currentCommunicationPoint=k * step, communicationStepSize=step)
        rows.append(slave.getReal([vr["p"], vr["x"]]))
    slave.terminate()
    slave.freeInstance()
    return np.array(rows)


@pytest.fixture(scope="module")
def stick_slip_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fmu") / "stick_slip_mass.fmu"
    assert main(["fmu", str(MODELS / "stick_slip_mass.toml"), "--out", str(path)]) == 0
    return path


def stick_slip_reference(step: float, t_end: float) -> np.ndarray:
    """scipy's Radau (its own Newton and error control, rtol 1e-11) on the equations of stick_slip_mass.toml written
    by hand, m v' = F - c v - F_c tanh(v / v_s) - k x - k_3 x^3, x' = v, the force held over each step."""
    m, c, k, k_3, f_c, v_s = 1.0, 4.0, 1000.0, 1e7, 2.0, 1e-4
    state, rows = np.zeros(2), [np.zeros(2)]
    for j in range(round(t_end / step)):
        force = drive(j * step)

        def rhs(t, y):
            v = y[0] / m
            return [force - c * v - f_c * np.tanh(v / v_s) - k * y[1] - k_3 * y[1] ** 3, v]

        def jacobian(t, y):
            slope = f_c / (m * v_s) / np.cosh(min(abs(y[0] / (m * v_s)), 300.0)) ** 2
            return [[-c / m - slope, -k - 3.0 * k_3 * y[1] ** 2], [1.0 / m, 0.0]]

        solution = solve_ivp(rhs, (j * step, (j + 1) * step), state, method="Radau", rtol=1e-11, atol=[1e-14, 1e-16],
                             jac=jacobian)
        assert solution.success, solution.message
        state = solution.y[:, -1]
        rows.append(state)
    return np.array(rows)


@pytest.mark.parametrize("step", [1e-3, 1e-2])
def test_co_simulation_of_a_stiff_model_matches_an_independent_radau(stick_slip_fmu, tmp_path, step):
    """The friction F_c tanh(v / v_s) makes the mass stiff while it sticks (F_c / (m v_s) = 2e4 1/s) and the
    hardening spring while it is far out: 0.2 s of the 5 Hz drive, two stick-slip reversals."""
    t_end = 0.2
    reference = stick_slip_reference(step, t_end)
    got = co_simulate(stick_slip_fmu, tmp_path, step, t_end)
    peak = np.abs(reference).max(axis=0)
    assert np.all(peak > 0)
    error = np.abs(got - reference).max(axis=0) / peak
    assert error.max() < 1e-8, error  # was 8.5e-5 and 6.8e-5 (p) with one Radau step per 1e-4 s; now 7e-14 and 4e-12


def test_co_simulation_steps_as_the_tools_own_samples_on_a_switching_model(tmp_path):
    """stop_friction_mass (an end stop k_s max(x - x_s, 0) of 1e8 N/m and Coulomb friction F_c sign(v)) at a
    communication step of 1e-4 s, one sub-step: the same numbers as ``ehspcs-gen simulate --h 1e-4`` of the same
    held input (now 2e-16 of the peak momentum apart; before, one Radau step a sample: 6.2e-3)."""
    model, fmu, table = MODELS / "stop_friction_mass.toml", tmp_path / "stop.fmu", tmp_path / "own.csv"
    t_end, step = 0.05, 1e-4
    assert main(["fmu", str(model), "--out", str(fmu)]) == 0
    assert main(["simulate", str(model), "--input", "F=sine(20,5,90)", "--t-end", str(t_end), "--h", str(step),
                 "--csv", str(table)]) == 0
    own = np.genfromtxt(table, delimiter=",", names=True)
    got = co_simulate(fmu, tmp_path / "unzipped", step, t_end)
    assert len(own) == len(got)
    assert own["x"].max() > 5e-3  # it reaches the stop
    for column, name in enumerate(("p", "x")):
        peak = np.abs(own[name]).max()
        np.testing.assert_allclose(got[:, column], own[name], rtol=0, atol=1e-9 * peak, err_msg=name)


def test_a_sub_step_whose_finest_count_fails_is_taken_in_halves(tmp_path):
    """At a communication step of 1e-2 s the sub-step from t = 0.3019 s of stop_friction_mass has a count of 4096
    steps whose Newton iteration fails at the velocity's reversal (a coarser count converged), so its
    ``<prefix>_advance`` fails: the sub-step is taken again in halves, and the run goes on (it was fmi2Error)."""
    model, fmu = MODELS / "stop_friction_mass.toml", tmp_path / "stop.fmu"
    assert main(["fmu", str(model), "--out", str(fmu)]) == 0
    got = co_simulate(fmu, tmp_path / "unzipped", 1e-2, 0.32)
    assert np.isfinite(got).all()
    assert got[-1, 0] < 0.0 < got[-3, 0]  # the reversal at 0.30 s is behind it
