"""The FMU: valid for FMPy and fmutool, and its simulations match the project's own."""

from __future__ import annotations

import subprocess
import sys
from xml.etree import ElementTree
from pathlib import Path

import numpy as np
import pytest
import sympy
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.laws import law_problems
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.statespace import linearise
from tests.test_textbook import QUARTER_CAR

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def ehspcs_fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp("fmu") / "ehspcs.fmu"
    assert main(["fmu", "--out", str(path)]) == 0
    return path


def own_simulation(system, u, h, steps):
    compiled = build_library(system)
    x = np.zeros(len(system.states))
    trajectory = [x]
    for _ in range(steps):
        x = compiled.step(x, u, h)
        trajectory.append(x)
    return np.array(trajectory)


def test_fmu_passes_fmpy_validation_with_the_model_states(ehspcs_fmu):
    assert validate_fmu(str(ehspcs_fmu)) == []
    description = read_model_description(str(ehspcs_fmu))
    assert len(description.derivatives) == 10
    assert [d.variable.derivative.name for d in description.derivatives] == ["P1", "P2", "V1", "P3", "V2", "V3", "P4", "V4", "V5", "x"]
    names = {v.name: v for v in description.modelVariables}
    assert names["U"].causality == "input" and names["F"].causality == "input"
    assert names["v"].causality == "output" and names["x"].causality == "output"
    assert names["R_w"].causality == "parameter" and names["R_w"].variability == "tunable"
    assert description.coSimulation.modelIdentifier == "ehspcs" and description.modelExchange is not None


def test_fmu_passes_fmutool_check(ehspcs_fmu):
    # the distribution's own console-script entry, run by this interpreter: its script may be neither on PATH nor
    # beside the interpreter (a venv that sees a system installation of the toolbox has no script of its own)
    from importlib.metadata import entry_points

    (point,) = [e for e in entry_points(group="console_scripts") if e.name == "fmutool"]
    command = f"import sys; from {point.module} import {point.attr}; sys.argv[0] = 'fmutool'; sys.exit({point.attr}())"
    result = subprocess.run([sys.executable, "-c", command, "-input", str(ehspcs_fmu), "-check"], capture_output=True,
                            text=True)
    report = result.stdout + result.stderr
    assert result.returncode == 0, report
    assert "compliant with FMI-2.0" in report and "No semantic error" in report
    assert "ERROR" not in report


def _inputs(**values):
    names = list(values)
    rows = [(0.0, *values.values()), (10.0, *values.values())]
    return np.array(rows, dtype=[("time", float)] + [(n, float) for n in names])


def test_co_simulation_matches_the_generated_step(ehspcs_fmu):
    system = compile_model()
    h, steps = 1e-4, 1000
    own = own_simulation(system, np.array([380.0, 0.0]), h, steps)
    result = simulate_fmu(str(ehspcs_fmu), fmi_type="CoSimulation", stop_time=steps * h, output_interval=h,
                          input=_inputs(U=380.0, F=0.0), output=["P1", "P4", "x"])
    np.testing.assert_allclose(result["P1"], own[: len(result), 0], rtol=1e-6, atol=1e-12)
    np.testing.assert_allclose(result["x"], own[: len(result), 9], rtol=1e-6, atol=1e-15)


def test_model_exchange_with_fmpy_cvode_matches_the_generated_step(tmp_path):
    """FMPy integrates the exported right-hand side with its own solver (CVode)."""
    path = tmp_path / "quarter_car.fmu"
    model = tmp_path / "quarter_car.toml"
    model.write_text(QUARTER_CAR)
    assert main(["fmu", str(model), "--out", str(path)]) == 0
    assert validate_fmu(str(path)) == []
    system = compile_graph(parse_model(QUARTER_CAR, "quarter_car.toml"))
    h, steps = 1e-3, 500
    own = own_simulation(system, np.array([0.1]), h, steps)
    result = simulate_fmu(str(path), fmi_type="ModelExchange", stop_time=steps * h, output_interval=h * 10,
                          input=_inputs(v_r=0.1), output=["p_s", "x_t"], relative_tolerance=1e-10)
    times = np.round(result["time"] / h).astype(int)
    np.testing.assert_allclose(result["p_s"], own[times, 3], rtol=1e-6, atol=1e-9 * np.abs(own[:, 3]).max())


def test_parameters_are_tunable_through_the_fmu(ehspcs_fmu):
    base = simulate_fmu(str(ehspcs_fmu), fmi_type="CoSimulation", stop_time=0.01, output_interval=1e-3,
                        input=_inputs(U=100.0, F=0.0), output=["P1"])
    doubled = simulate_fmu(str(ehspcs_fmu), fmi_type="CoSimulation", stop_time=0.01, output_interval=1e-3,
                           input=_inputs(U=100.0, F=0.0), output=["P1"], start_values={"R_w": 3.0})
    assert doubled["P1"][-1] < base["P1"][-1]  # more winding resistance, less current


def test_bad_prefix_for_an_fmu_exits_2_and_writes_nothing(tmp_path, capsys):
    target = tmp_path / "x.fmu"
    assert main(["fmu", "--out", str(target), "--prefix", "for"]) == 2
    assert not target.exists()
    assert "prefix 'for'" in capsys.readouterr().err


def test_embedding_example_builds_and_runs_from_generated_files(tmp_path):
    """examples/embed_c uses only generated/ehspcs: a PD loop toward a 3 mm step."""
    result = subprocess.run(["make", "-s", "-C", str(REPO / "examples" / "embed_c"), f"BUILD={tmp_path}", "run"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    rows = np.array([[float(v) for v in line.split()] for line in result.stdout.splitlines()])
    assert rows.shape == (201, 4) and np.isfinite(rows).all()
    assert rows[0, 1] == 0.0 and rows[-1, 0] == pytest.approx(2.0)
    assert 1e-3 < rows[-1, 1] < 4e-3  # moving to the 3 mm command
    assert np.abs(rows[:, 3]).max() <= 380.0


def _slave(fmu, directory):
    """The FMU's Co-Simulation instance, initialised, and its value references by name."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(str(fmu))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(directory)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="test")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


@pytest.mark.parametrize("size", [float("nan"), float("inf"), -float("inf"), -1e-3, 0.0, 1e300, 1e5])
def test_do_step_refuses_unusable_communication_steps(ehspcs_fmu, tmp_path, capsys, size):
    """NaN, infinite, negative, zero and oversized steps (1e5 s would be 1e9 sub-steps): fmi2Error, state untouched."""
    from fmpy.fmi1 import FMICallException

    slave, vr = _slave(ehspcs_fmu, tmp_path)
    slave.setReal([vr["U"]], [380.0])
    with pytest.raises(FMICallException):
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=size)
    assert "fmi2DoStep: communication step" in capsys.readouterr().out
    assert slave.getReal([vr["P1"], vr["x"]]) == [0.0, 0.0]
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=2.5e-4)  # a usable step still works
    assert slave.getReal([vr["P1"]])[0] > 0.0
    slave.terminate()
    slave.freeInstance()


def test_set_real_refuses_unusable_parameters_and_keeps_the_old_value(ehspcs_fmu, tmp_path, capsys):
    from fmpy.fmi1 import FMICallException

    slave, vr = _slave(ehspcs_fmu, tmp_path)
    before = slave.getReal([vr["C_c1"], vr["R_p"]])
    for name, value in (("C_c1", 0.0), ("C_c1", -1e-12), ("R_p", 0.0), ("C_c1", float("nan")), ("R_w", float("inf")),
                        ("C_k", 1e-320), ("I_w", 4e-309), ("R_p", -1.0)):  # subnormals, an active leakage: were taken
        with pytest.raises(FMICallException):
            slave.setReal([vr[name]], [value])
        message = capsys.readouterr().out
        assert f"parameter {name} = " in message and "is not usable" in message, message  # by name, NaN and inf too
    assert slave.getReal([vr["C_c1"], vr["R_p"]]) == before
    slave.setReal([vr["R_w"]], [3.0])  # a usable value is taken
    assert slave.getReal([vr["R_w"]]) == [3.0]
    slave.terminate()
    slave.freeInstance()


def test_do_step_reports_a_step_whose_result_is_not_finite(ehspcs_fmu, tmp_path, capsys):
    from fmpy.fmi1 import FMICallException

    slave, vr = _slave(ehspcs_fmu, tmp_path)
    slave.setReal([vr["U"]], [1e308])  # finite, but the flux it drives overflows in one step
    with pytest.raises(FMICallException):
        slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.0)
    assert "not finite" in capsys.readouterr().out
    slave.freeInstance()


def test_co_simulation_matches_the_exact_linear_solution(ehspcs_fmu):
    """An independent integrator: the exact zero-order-hold solution of the linear model (scipy's expm)."""
    from scipy.linalg import expm

    from ehspcs_sym.statespace import linearise

    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    n, h, steps = len(system.states), 1e-4, 1000
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = numeric.A, numeric.B @ np.array([380.0, 0.0])
    transition = expm(augmented * h)
    reference = [np.zeros(n)]
    for _ in range(steps):
        reference.append(transition[:n, :n] @ reference[-1] + transition[:n, n])
    reference = np.array(reference)
    result = simulate_fmu(str(ehspcs_fmu), fmi_type="CoSimulation", stop_time=steps * h, output_interval=h,
                          input=_inputs(U=380.0, F=0.0), output=["P1", "x"])
    np.testing.assert_allclose(result["P1"], reference[: len(result), 0], rtol=1e-7, atol=1e-9 * np.abs(reference[:, 0]).max())
    np.testing.assert_allclose(result["x"], reference[: len(result), 9], rtol=1e-6, atol=1e-9 * np.abs(reference[:, 9]).max())


def _lambdified_rhs(system):
    values = {make_symbol(k): v for k, v in system.graph.parameter_values.items()}
    function = sympy.lambdify([system.state_symbols, system.input_symbols], [r.xreplace(values) for r in system.rhs], "numpy")
    return lambda x, u: np.asarray(function(x, u), dtype=float)


def test_fmu_co_simulation_matches_an_independent_radau_with_start_values(ehspcs_fmu):
    """The FMU with R_w and I_c set as start values, against scipy's solve_ivp Radau (adaptive, its own
    Newton and error control) on the sympy-lambdified f(x, u): not the generated C step."""
    fmu = ehspcs_fmu
    starts = {"R_w": 3.0, "I_c": 40.0}
    system = compile_model(parameters=starts)
    rhs, u = _lambdified_rhs(system), np.array([100.0, 2e3])
    numeric = linearise(system).numeric(system.graph.parameter_values)
    t_end, interval = 3e-3, 5e-4
    times = np.linspace(0.0, t_end, round(t_end / interval) + 1)
    reference = solve_ivp(lambda t, x: rhs(x, u), (0.0, t_end), np.zeros(len(system.states)), method="Radau",
                          t_eval=times, rtol=1e-7, atol=1e-12, jac=numeric.A)
    assert reference.status == 0
    signals = dict(zip((s.name for s in system.states), reference.y))
    rows = np.array([(0.0, *u), (1.0, *u)], dtype=[("time", float), ("U", float), ("F", float)])
    outputs = ["P1", "P2", "P4", "V5", "x"]
    result = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=t_end, output_interval=interval,
                          input=rows, output=outputs, start_values=starts)
    default = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=t_end, output_interval=interval,
                           input=rows, output=outputs)
    assert np.allclose(result["time"][: len(times)], times, rtol=0, atol=1e-12)
    for name in outputs:
        expected, size = signals[name], np.abs(signals[name]).max()
        assert size > 0, name
        np.testing.assert_allclose(result[name][: len(times)], expected, rtol=0, atol=1e-5 * size, err_msg=name)
    moved = max(np.abs(default[n][: len(times)] - signals[n]).max() / np.abs(signals[n]).max() for n in outputs)
    assert moved > 1e-2  # the start values matter: the default FMU is far from the reference


def test_guid_changes_with_start_values_and_default_experiment():
    """FMI 2.0: the GUID fingerprints modelDescription.xml, so ``--set`` and the experiment change it."""
    from ehspcs_sym.codegen.fmu import FmuOptions, render_fmu_sources

    def guid(parameters=None, **options):
        files = render_fmu_sources(compile_model(None, parameters), FmuOptions("ehspcs", **options))
        root = ElementTree.fromstring(files["modelDescription.xml"])
        assert files[f"ehspcs_fmu.c"].count(root.get("guid")) == 1  # the binary checks the same GUID
        return root.get("guid")

    base = guid()
    assert guid() == base
    assert guid({"m": 2000.0}) != base
    assert guid(stop_time=3.0) != base
    assert len({base, guid({"m": 2000.0}), guid({"m": 3000.0})}) == 3


@pytest.fixture(scope="module")
def friction_fmu(tmp_path_factory):
    """A tester's mass-spring with a tanh friction ``b f + Fc tanh(f/vs)`` (b = 0.5, Fc = 2, vs = 0.01)."""
    from tests.test_passivity_widths import DUFFING, STEPS

    directory = tmp_path_factory.mktemp("friction")
    model = directory / "duff.toml"
    model.write_text(DUFFING.replace("STEP", STEPS["tanh"]))
    path = directory / "duff.fmu"
    assert main(["fmu", str(model), "--out", str(path)]) == 0
    return path, compile_model(model)


def _uninitialised(fmu, directory):
    """The FMU's Co-Simulation instance in initialisation mode, and its value references by name."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Slave

    description = read_model_description(str(fmu))
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(directory)),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="test")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    return slave, {v.name: v.valueReference for v in description.modelVariables}


def test_set_real_names_the_parameter_set_and_the_rule_that_fails(friction_fmu, tmp_path, capsys):
    """vs = 0 divides the law: the log named b (whose slope rule came first and is not finite at vs = 0) with
    vs's value; it names vs, its value and the divisor rule.  Fc = -2 makes the slope at rest b + Fc/vs negative."""
    from fmpy.fmi1 import FMICallException

    fmu, _ = friction_fmu
    slave, vr = _slave(fmu, tmp_path)
    for name, value, rule in (("vs", 0.0, "vs must be non-zero (a divisor)"),
                              ("Fc", -2.0, "Fc/vs + b must be not negative")):
        with pytest.raises(FMICallException):
            slave.setReal([vr[name]], [value])
        message = capsys.readouterr().out
        assert f"parameter {name} = {value:g} is not usable" in message and rule in message, message
        assert "parameter b" not in message
    assert slave.getReal([vr["vs"], vr["Fc"]]) == [0.01, 2.0]
    slave.terminate()
    slave.freeInstance()


def test_set_real_takes_a_call_whole_or_not_at_all(friction_fmu, tmp_path, capsys):
    """Fc = -1 alone is an active law (slope at rest 0.5 - 100), with b = 200 a passive one (200 - 100): the
    law check of --set says so (the oracle).  One call setting both is taken (it was refused at Fc); a call with
    an active combination is refused whole: neither its state nor its parameter values are taken."""
    from fmpy.fmi1 import FMICallException

    fmu, system = friction_fmu
    values = system.graph.parameter_values
    assert law_problems(system, {**values, "Fc": -1.0}) and not law_problems(system, {**values, "Fc": -1.0, "b": 200.0})
    slave, vr = _slave(fmu, tmp_path)
    slave.setReal([vr["Fc"], vr["b"]], [-1.0, 200.0])
    assert slave.getReal([vr["Fc"], vr["b"]]) == [-1.0, 200.0]
    with pytest.raises(FMICallException):
        slave.setReal([vr["xs"], vr["b"], vr["vs"]], [0.5, 0.5, 1e-50])
    message = capsys.readouterr().out
    assert "parameters b = 0.5, vs = 1e-50 are not usable together" in message, message
    assert slave.getReal([vr["xs"], vr["b"], vr["vs"]]) == [0.0, 200.0, 0.01]
    slave.terminate()
    slave.freeInstance()


def test_parameters_set_before_initialisation_ends_are_checked_together_there(friction_fmu, tmp_path, capsys):
    """FMI 2.0 lets an importer set parameters in any order before fmi2ExitInitializationMode: Fc = -1, then
    b = 200 in another call, is taken; vs = 0 left there is refused at it, naming vs, and the defaults kept."""
    from fmpy.fmi1 import FMICallException

    fmu, system = friction_fmu
    slave, vr = _uninitialised(fmu, tmp_path)
    slave.setReal([vr["Fc"]], [-1.0])
    slave.setReal([vr["b"]], [200.0])
    slave.exitInitializationMode()
    assert slave.getReal([vr["Fc"], vr["b"]]) == [-1.0, 200.0]
    slave.setReal([vr["F"]], [5.0])
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    compiled = build_library(system)
    compiled.set_parameters(Fc=-1.0, b=200.0)
    expected = compiled.step(np.zeros(2), np.array([5.0]), 1e-3)
    # the binding's one step of 1e-3 against the FMU's sub-steps: 7e-6 apart; with the defaults p is 0.00455, 4 % off
    assert slave.getReal([vr["p"], vr["xs"]]) == pytest.approx(list(expected), rel=1e-4)
    slave.terminate()
    slave.freeInstance()

    slave, vr = _uninitialised(fmu, tmp_path / "again")
    slave.setReal([vr["vs"]], [0.0])
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    message = capsys.readouterr().out
    assert "fmi2ExitInitializationMode" in message and "parameter vs = 0 is not usable" in message, message
    assert "vs must be non-zero (a divisor)" in message
    assert slave.getReal([vr["vs"]]) == [0.01]
    slave.freeInstance()


def test_a_state_taken_during_initialisation_keeps_its_values_unchecked(friction_fmu, tmp_path, capsys):
    """A state taken while vs = 0 (a divisor) waits for fmi2ExitInitializationMode's check: restored after the exit
    it is refused, naming vs, and the instance keeps its own state (vs, p) and steps on; restored before the exit,
    vs = 0 is unchecked again and the exit refuses it.  A state whose waiting values pass (b = 200) is restored."""
    from fmpy.fmi1 import FMICallException

    fmu, _ = friction_fmu
    slave, vr = _uninitialised(fmu, tmp_path)
    slave.setReal([vr["vs"]], [0.0])
    bad = slave.getFMUstate()
    slave.setReal([vr["vs"], vr["b"]], [0.01, 200.0])
    good = slave.getFMUstate()
    slave.setReal([vr["b"]], [0.5])
    slave.exitInitializationMode()
    slave.setReal([vr["p"]], [0.25])
    with pytest.raises(FMICallException):
        slave.setFMUstate(bad)
    message = capsys.readouterr().out
    assert "fmi2SetFMUstate" in message and "parameter vs = 0 is not usable" in message, message
    assert "vs must be non-zero (a divisor)" in message
    assert slave.getReal([vr["vs"], vr["b"], vr["p"]]) == [0.01, 0.5, 0.25]
    slave.setReal([vr["Fc"]], [3.0])  # a valid set is still taken: nothing unusable was installed
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    slave.setFMUstate(good)
    assert slave.getReal([vr["vs"], vr["b"], vr["Fc"], vr["p"]]) == [0.01, 200.0, 2.0, 0.0]
    slave.freeFMUstate(bad)
    slave.freeFMUstate(good)
    slave.freeInstance()

    slave, vr = _uninitialised(fmu, tmp_path / "again")
    slave.setReal([vr["vs"]], [0.0])
    bad = slave.getFMUstate()
    slave.setReal([vr["vs"]], [0.01])
    slave.setFMUstate(bad)
    assert slave.getReal([vr["vs"]]) == [0.0]
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    assert "parameter vs = 0 is not usable" in capsys.readouterr().out
    assert slave.getReal([vr["vs"]]) == [0.01]
    slave.freeFMUstate(bad)
    slave.freeInstance()
