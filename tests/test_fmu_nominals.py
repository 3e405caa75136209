"""The FMU's state nominals: each state's typical magnitude (ehspcs_sym/codegen/nominals.py), in
modelDescription.xml and from fmi2GetNominalsOfContinuousStates.

Before, every nominal was 1.0 and none was in modelDescription.xml. FMPy's CVode sets each state's
absolute tolerance to rtol * nominal, as large as the built-in model's volumes (1e-10 m^3) and shaft twist:
against the exact hold at U = 10 V over 0.05 s, P3 was 1e-5 of its peak off at rtol 1e-10 and P1 1e-5 at
rtol 1e-8, the shaft twist V1 0.36 at rtol 1e-10 (a tighter tolerance gave a worse answer).  With the
nominals every state but V1 is within 2.1e-8 (rtol 1e-8) and 4.9e-9 (rtol 1e-10) of its peak, V1 (the
131 kHz mode of damping ratio 1.4e-8, hard for any integrator) 7.9e-4 and 1.9e-4.
"""

from __future__ import annotations

import ctypes
import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.cli import main
from ehspcs_sym.codegen.nominals import fallback_warning, state_nominals
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_signal

DATA = Path(__file__).resolve().parent / "data"
STATES = ("P1", "P2", "V1", "P3", "V2", "V3", "P4", "V4", "V5", "x")
FOLLOWED = tuple(name for name in STATES if name != "V1")
"""The states CVode follows to about its tolerance; V1 is the 131 kHz shaft mode, hardly damped."""


@pytest.fixture(scope="module")
def ehspcs_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("nominal") / "ehspcs.fmu"
    assert main(["fmu", "--out", str(path)]) == 0
    return path


def description_nominals(fmu: Path) -> dict[str, float | None]:
    description = read_model_description(str(fmu))
    states = [d.variable.derivative.name for d in description.derivatives]
    variables = {v.name: v for v in description.modelVariables}
    return {name: (float(variables[name].nominal) if variables[name].nominal is not None else None) for name in states}


def reported_nominals(fmu: Path, directory: Path) -> list[float]:
    """fmi2GetNominalsOfContinuousStates of a Model Exchange instance after initialisation."""
    description = read_model_description(str(fmu))
    model = FMU2Model(guid=description.guid, unzipDirectory=extract(str(fmu), str(directory)),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="nominals")
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.enterInitializationMode()
    model.exitInitializationMode()
    nx = len(description.derivatives)
    buffer = (ctypes.c_double * nx)()
    assert model.getNominalsOfContinuousStates(buffer, nx) == 0
    values = list(buffer)
    model.terminate()
    model.freeInstance()
    return values


def test_description_and_get_nominals_give_each_state_its_typical_magnitude(ehspcs_fmu, tmp_path):
    described = description_nominals(ehspcs_fmu)
    assert list(described) == list(STATES)
    assert all(value is not None and math.isfinite(value) and value > 0 for value in described.values())
    assert reported_nominals(ehspcs_fmu, tmp_path) == list(described.values())  # the same doubles
    assert described["V1"] < 1e-9 and described["V2"] < 1e-9  # a shaft twist and fluid volumes, not 1
    assert len(set(described.values())) > 5


def test_nominals_are_the_peaks_of_the_exact_hold_at_one_volt_and_one_newton():
    """The rule's backward Euler on a geometric grid against the exact zero-order hold of the same steps (U = 1 V,
    F = 1 N, each alone, over the default stop time 2 s): within 5 % (the two significant digits) and on the
    small side of a factor 2."""
    system = compile_model()
    nominals = state_nominals(system, 2.0)
    assert nominals.horizon == 2.0 and nominals.magnitudes == {"U": 1.0, "F": 1.0} and not nominals.fallback
    peaks = np.zeros(len(STATES))
    for signals in ({"U": "step(0, 1)"}, {"F": "step(0, 1)"}):
        run = simulate_open_loop(system, {k: parse_signal(v) for k, v in signals.items()}, system.graph.parameter_values,
                                 OpenLoopOptions(2.0, 1e-4))
        assert run.integrator == "zoh"
        peaks = np.maximum(peaks, np.abs(run.states).max(axis=0))
    ratios = np.array(nominals.values) / peaks
    assert np.all(ratios > 0.93) and np.all(ratios < 1.06), dict(zip(STATES, ratios.round(3)))


def exact_hold(tmp_path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """``ehspcs-gen simulate --input 'U=step(0,10)' --t-end 0.05``: the exact zero-order hold of the linear model."""
    target = tmp_path / "zoh.csv"
    assert main(["simulate", "--input", "U=step(0,10)", "--t-end", "0.05", "--csv", str(target)]) == 0
    table = np.genfromtxt(target, delimiter=",", names=True)
    return table["t"], {name: table[name] for name in STATES}


@pytest.mark.parametrize("rtol, followed, shaft", [(1e-8, 1e-7, 2e-3), (1e-10, 2e-8, 1e-3)])
def test_cvode_follows_the_exact_hold_to_its_tolerance(ehspcs_fmu, tmp_path, rtol, followed, shaft):
    """FMPy's CVode (Model Exchange, absolute tolerance rtol * nominal) against the exact hold: every state but V1
    within ``followed`` of its peak (measured 2.1e-8 and 4.9e-9; before 1e-5 and 1e-5), V1 within ``shaft``
    (7.9e-4 and 1.9e-4; before 7.5e-4 and 0.36)."""
    t, reference = exact_hold(tmp_path)
    result = simulate_fmu(str(ehspcs_fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol,
                          stop_time=0.05, output_interval=1e-5, start_values={"U": 10.0}, output=list(STATES))
    errors = {name: np.abs(np.interp(t, result["time"], result[name]) - reference[name]).max()
              / np.abs(reference[name]).max() for name in STATES}
    assert max(errors[name] for name in FOLLOWED) < followed, errors
    assert errors["V1"] < shaft, errors


def test_nominal_option_replaces_the_rule_in_the_description_and_the_fmu(ehspcs_fmu, tmp_path):
    path = tmp_path / "given.fmu"
    assert main(["fmu", "--out", str(path), "--nominal", "V1=2e-9", "--nominal", "x=0.25"]) == 0
    given, rule = description_nominals(path), description_nominals(ehspcs_fmu)
    assert given["V1"] == 2e-9 and given["x"] == 0.25
    assert {k: v for k, v in given.items() if k not in ("V1", "x")} == {k: v for k, v in rule.items() if k not in ("V1", "x")}
    assert reported_nominals(path, tmp_path / "x") == list(given.values())
    assert read_model_description(str(path)).guid != read_model_description(str(ehspcs_fmu)).guid


@pytest.mark.parametrize("assignment, words", [
    ("Q=1e-9", "--nominal Q: not a state"),
    ("v=1", "--nominal v: not a state"),
    ("U1=10", "--nominal U1: not a state or input"),
    ("V1=0", "must be a positive finite number"),
    ("V1=-1e-9", "must be a positive finite number"),
    ("V1=inf", "--nominal"),
    ("V1=nan", "--nominal"),
    ("V1", "expected NAME=VALUE"),
])
def test_bad_nominals_are_refused_in_one_line_and_nothing_is_written(tmp_path, capsys, assignment, words):
    path = tmp_path / "refused.fmu"
    assert main(["fmu", "--out", str(path), "--nominal", assignment]) == 2
    error = capsys.readouterr().err
    assert words in error and error.count("\n") == 1, error
    assert not path.exists()


def test_a_repeated_nominal_is_refused(tmp_path, capsys):
    assert main(["fmu", "--out", str(tmp_path / "twice.fmu"), "--nominal", "V1=1e-9", "--nominal", "V1=2e-9"]) == 2
    assert "given twice" in capsys.readouterr().err


def test_drive_limits_scale_the_inputs_of_the_rig():
    """The rig declares i_max = 100 A: one factor for both inputs, the largest step of either alone that keeps
    the current within it (U about 150 V: the stall current of U / R_w = 1.5 ohm)."""
    nominals = state_nominals(compile_model(DATA.parent.parent / "ehspcs_sym" / "data" / "ehspcs_rig.toml"), 2.0)
    assert 120.0 < nominals.magnitudes["U"] < 160.0 and nominals.magnitudes["F"] == nominals.magnitudes["U"]
    assert all(math.isfinite(v) and v > 0 for v in nominals.values) and not nominals.fallback


@pytest.mark.parametrize("model", [
    DATA / "rotary" / "dc_motor_rotary.toml",          # a rotary drive with a free angle
    DATA / "models" / "stick_slip_mass.toml",          # tanh friction and a cubic spring: linearised at rest
    DATA / "models" / "motor_screw_free.toml",         # a free load: the position integrates the speed
    DATA / "models" / "abs_damper.toml",               # no damping at rest: a constant rate, no time scale
])
def test_nominals_of_nonlinear_rotary_and_free_models_are_positive_and_finite(model):
    nominals = state_nominals(compile_model(model), 2.0)
    assert all(math.isfinite(v) and v > 0 for v in nominals.values), nominals
    assert not nominals.fallback and nominals.horizon > 1e-6


def test_a_state_no_input_reaches_falls_back_with_a_warning():
    """end_stop_sign's stop state z is not reached from rest by a step of F in the linearisation at rest."""
    nominals = state_nominals(compile_model(DATA / "models" / "end_stop_sign.toml"), 2.0)
    assert nominals.fallback == ("z",)
    assert all(math.isfinite(v) and v > 0 for v in nominals.values)
    warning = fallback_warning(nominals)
    assert warning.startswith("state nominals: z ") and "--nominal" in warning and "\n" not in warning


def test_a_large_line_gets_its_nominals_without_dense_matrices(monkeypatch):
    """120 states (above the dense limit of 100): sparse LU steps only; numpy's dense solvers are not called."""
    system = compile_graph(parse_model(lumped_line_model(60), "line_60.toml"))

    def refuse(*args, **kwargs):
        raise AssertionError("a dense NX x NX solve")

    for name in ("solve", "inv", "eig", "eigvals"):
        monkeypatch.setattr(np.linalg, name, refuse)
    nominals = state_nominals(system, 2.0)
    assert len(nominals.values) == 120 and all(math.isfinite(v) and v > 0 for v in nominals.values)
    volumes = [v for s, v in zip(system.states, nominals.values) if s.name.startswith("V")]
    assert max(volumes) / min(volumes) < 10.0  # one flow fills every lump alike


def test_cvode_on_the_rig_follows_the_chamber_pressures(tmp_path):
    """The rig (nonlinear: end stops, pole spring; i_max declared) at U = 50 V, F = -2 kN over 0.05 s, FMPy's CVode at
    rtol 1e-8 against the tool's own error-controlled Radau samples (``simulate``): the chamber pressures within
    1e-6 of their peak (measured 2e-8; with every nominal 1, as before, 2.3e-3: 1.1 kPa of 0.5 MPa)."""
    rig = DATA.parent.parent / "ehspcs_sym" / "data" / "ehspcs_rig.toml"
    fmu, table = tmp_path / "rig.fmu", tmp_path / "rig.csv"
    assert main(["fmu", str(rig), "--out", str(fmu)]) == 0
    assert main(["simulate", str(rig), "--input", "U=step(0,50)", "--input", "F=step(0,-2000)", "--t-end", "0.05",
                 "--csv", str(table)]) == 0
    reference = np.genfromtxt(table, delimiter=",", names=True)
    result = simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, stop_time=0.05,
                          output_interval=1e-4, start_values={"U": 50.0, "F": -2000.0}, output=["p1", "p2"])
    for name in ("p1", "p2"):
        error = np.abs(np.interp(reference["t"], result["time"], result[name]) - reference[name]).max()
        assert error < 1e-6 * np.abs(reference[name]).max(), (name, error)
