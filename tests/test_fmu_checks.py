"""The checks of ``ehspcs-gen fmu`` and of the FMU it builds: made before the file is written, by the FMU's own
rule, said again by the FMU when an importer changes the values they were made for."""

from __future__ import annotations

from pathlib import Path

import mpmath
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.fmu import model_variables
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.simulate.fast_modes import radau_factor

REPO = Path(__file__).resolve().parents[1]
DUFFING = REPO / "tests" / "data" / "models" / "duffing.toml"

OSCILLATOR = """\
format = "ehspcs-bondgraph/1"
name = "osc"
doc = "a mass of 1 kg on a spring of 1e6 N/m, hardly damped (0.01 N*s/m), forced by F"
bonds = ["SF -> j", "j -> M", "j -> Dm", "j -> K"]
[parameters]
m = { value = 1, unit = "kg" }
c = { value = 0.01, unit = "N*s/m" }
k = { value = 1e6, unit = "N/m" }
[inputs]
F = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
j = { kind = "1" }
M = { kind = "I", value = "m", state = "p" }
Dm = { kind = "R", value = "c" }
K = { kind = "C", value = "1/k", state = "x" }
[outputs]
v = "f(j)"
pos = "x"
"""


@pytest.fixture(scope="module")
def oscillator(tmp_path_factory):
    directory = tmp_path_factory.mktemp("osc")
    model = directory / "osc.toml"
    model.write_text(OSCILLATOR)
    return model


@pytest.fixture(scope="module")
def oscillator_fmu(oscillator):
    path = oscillator.with_name("osc.fmu")
    assert main(["fmu", str(oscillator), "--out", str(path)]) == 0
    return path


@pytest.fixture(scope="module")
def duffing_fmu(tmp_path_factory):
    path = tmp_path_factory.mktemp("duffing") / "duffing.fmu"
    assert main(["fmu", str(DUFFING), "--out", str(path)]) == 0
    return path


def _instance(fmu, directory, kind=FMU2Slave, logging=True):
    """An instance of ``fmu`` in initialisation mode (debug logging on), and its value references by name."""
    description = read_model_description(str(fmu))
    identifier = (description.coSimulation if kind is FMU2Slave else description.modelExchange).modelIdentifier
    instance = kind(guid=description.guid, unzipDirectory=extract(str(fmu), str(directory)), modelIdentifier=identifier,
                    instanceName="test")
    instance.instantiate(loggingOn=logging)
    instance.setupExperiment(startTime=0.0)
    instance.enterInitializationMode()
    return instance, {v.name: v.valueReference for v in description.modelVariables}


@pytest.mark.parametrize("z", [0.5j, 1j, 1.0001j, -2 + 3j, 82j, 1e5j, 1e103j, 1e104j, 1e220j, -1e-3 + 1e300j])
def test_radau_factor_matches_the_stability_function_in_high_precision(z):
    """``z**3`` overflowed (OverflowError) above |z| = 1e103; beyond |z| = 1 the factor is taken in 1/z, and
    tends to -3/z (3e-220j at z = 1e220j)."""
    with mpmath.workdps(60):
        w = mpmath.mpc(z)
        exact = complex((1 + 2 * w / 5 + w * w / 20) / (1 - 3 * w / 5 + 3 * w * w / 20 - w ** 3 / 60))
    assert abs(radau_factor(z) - exact) <= 1e-15 * abs(exact)


def test_a_huge_stiffness_is_warned_of_without_a_traceback(oscillator, tmp_path, capsys):
    """k = 1e220 N/m gives |lambda| h = 1e106: fmu and simulate --integrator radau ended in an OverflowError (exit 1)."""
    target = tmp_path / "stiff.fmu"
    assert main(["fmu", str(oscillator), "--set", "k=1e220", "--out", str(target)]) == 0
    assert target.is_file()
    err = capsys.readouterr().err
    assert "|lambda| h = 1e+106" in err and "Traceback" not in err
    assert main(["fmu", str(DUFFING), "--set", "k1=1e300", "--out", str(tmp_path / "d.fmu")]) == 0
    assert "hardly damped" in capsys.readouterr().err
    assert main(["simulate", str(oscillator), "--set", "k=1e220", "--input", "F=1", "--t-end", "0.01",
                 "--integrator", "radau"]) == 0
    assert "hardly damped" in capsys.readouterr().err


def test_fmu_refuses_values_its_own_rule_refuses_and_writes_nothing(tmp_path, capsys):
    """M = 1e-300 g: 1/M**2 overflows; the FMU was written (exit 0) and every instance failed at initialisation."""
    target = tmp_path / "dm.fmu"
    assert main(["fmu", str(DUFFING), "--set", "M=1e-300", "--out", str(target)]) == 2
    assert not target.exists()
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1, err
    assert "the start value of parameter M = 1e-300 is not usable" in err, err
    assert "a coefficient derived from M (M**(-2)) must be finite" in err and "no FMU written" in err, err
    assert "derived_" not in err and "params_update" not in err


def test_the_fmu_log_names_a_derived_coefficient_by_its_parameters(duffing_fmu, tmp_path, capsys):
    slave, vr = _instance(duffing_fmu, tmp_path)
    slave.setReal([vr["M"]], [1e-300])
    with pytest.raises(FMICallException):
        slave.exitInitializationMode()
    out = capsys.readouterr().out
    assert "fmi2ExitInitializationMode: parameter M = 1e-300 is not usable" in out, out
    assert "a coefficient derived from M (M**(-2)) must be finite; charged to M" in out, out
    assert "derived_" not in out and "t2" not in out and "the values set before it" not in out
    slave.freeInstance()


def test_a_changed_parameter_is_warned_of_at_initialisation_and_after(oscillator_fmu, tmp_path, capsys):
    """k = 1e13 as a start value: the FMU's x peaks near F/k where the exact solution swings to 2 F/k (its 503 kHz
    mode, |lambda| h = 316, is damped out by the samples) and the log was empty."""
    slave, vr = _instance(oscillator_fmu, tmp_path)
    slave.setReal([vr["k"]], [1e13])
    slave.exitInitializationMode()
    lines = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[WARNING]")]
    assert len(lines) == 1, lines
    assert "fmi2ExitInitializationMode: parameter k = 10000000000000 (built with 1000000) differs" in lines[0]
    assert "were done for the built values only" in lines[0] and "ehspcs-gen fmu MODEL --set k=10000000000000" in lines[0]
    slave.setReal([vr["F"]], [1.0])
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    assert "[WARNING]" not in capsys.readouterr().out  # said once
    slave.setReal([vr["c"], vr["k"]], [0.02, 1e12])
    (line,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("[WARNING]")]
    assert "fmi2SetReal: parameters c = 0.02 (built with 0.01), k = 1000000000000 (built with 1000000) differ" in line
    assert "--set c=0.02 --set k=1000000000000" in line
    slave.freeInstance()

    slave, vr = _instance(oscillator_fmu, tmp_path / "built")  # the built values: nothing to say
    slave.setReal([vr["k"]], [1e6])
    slave.exitInitializationMode()
    assert "[WARNING]" not in capsys.readouterr().out
    slave.freeInstance()

    slave, vr = _instance(oscillator_fmu, tmp_path / "quiet", logging=False)  # logging off: no warning
    slave.setReal([vr["k"]], [1e13])
    slave.exitInitializationMode()
    assert capsys.readouterr().out == ""
    slave.setDebugLogging(True, ["logStatusError"])  # a category that is not the warnings'
    slave.setReal([vr["k"]], [2e13])
    assert "[WARNING]" not in capsys.readouterr().out
    slave.setDebugLogging(True, ["logStatusWarning"])
    slave.setReal([vr["k"]], [3e13])
    assert "[WARNING] fmi2SetReal: parameter k = 30000000000000" in capsys.readouterr().out
    with pytest.raises(FMICallException):
        slave.setDebugLogging(True, ["logEverything"])
    assert "unknown log category logEverything" in capsys.readouterr().out
    slave.freeInstance()


def test_the_model_description_declares_its_log_categories(oscillator_fmu):
    description = read_model_description(str(oscillator_fmu))
    assert [c.name for c in description.logCategories] == ["logStatusWarning", "logStatusError", "logAll"]
    assert validate_fmu(str(oscillator_fmu)) == []


def test_the_rig_fmu_leaves_out_the_drive_limits_and_cuts_no_description():
    """i_max and omega_max act only in simulate's controller: as FMU parameters they changed nothing (i = 247.6 A
    with i_max = 1).  Descriptions were cut at 200 characters mid-word ("the 3 mm step nee")."""
    system = compile_model("ehspcs_rig")
    variables, _, _ = model_variables(system)
    names = {v["name"]: v for v in variables}
    assert "i_max" not in names and "omega_max" not in names
    parameters = [v for v in variables if v["causality"] == "parameter"]
    assert len(parameters) == len(system.parameters) - 2
    assert [v["vr"] for v in parameters] == list(range(parameters[0]["vr"], parameters[0]["vr"] + len(parameters)))
    long = ("the spring's stiffness, " * 12).strip()  # 299 characters: a description was cut at 200, mid-word
    model = OSCILLATOR.replace('k = { value = 1e6, unit = "N/m" }', f'k = {{ value = 1e6, unit = "N/m", doc = "{long}" }}')
    (spring,) = [v for v in model_variables(compile_graph(parse_model(model, "osc.toml")))[0] if v["name"] == "k"]
    assert spring["description"] == long.replace("'", "&apos;") or spring["description"] == long


def test_the_rig_fmu_runs_with_its_parameters_where_they_are(tmp_path):
    """The parameters after the left-out limits keep their value references: the FMU is valid and C_k set through it
    is C_k (its start value read back, and a doubled one taken)."""
    target = tmp_path / "rig.fmu"
    assert main(["fmu", "ehspcs_rig", "--out", str(target)]) == 0
    assert validate_fmu(str(target)) == []
    system = compile_model("ehspcs_rig")
    slave, vr = _instance(target, tmp_path / "rig", logging=False)
    values = system.graph.parameter_values
    for name in ("C_k", "relief_12_G_leak", "seal_f_v"):
        assert slave.getReal([vr[name]]) == [values[name]]
    slave.setReal([vr["seal_f_v"]], [2 * values["seal_f_v"]])
    slave.exitInitializationMode()
    assert slave.getReal([vr["seal_f_v"]]) == [2 * values["seal_f_v"]]
    slave.freeInstance()


def test_model_exchange_refuses_derivatives_that_are_not_finite(duffing_fmu, tmp_path, capsys):
    """At x = 1e120 the spring force k3 x^3 overflows: fmi2GetDerivatives returned fmi2OK with -inf."""
    model, vr = _instance(duffing_fmu, tmp_path, kind=FMU2Model)
    model.exitInitializationMode()
    model.enterContinuousTimeMode()
    model.setContinuousStates(np.array([0.0, 1e120]).ctypes.data_as(__import__("ctypes").POINTER(__import__("ctypes").c_double)), 2)
    derivatives = np.zeros(2)
    with pytest.raises(FMICallException):
        model.getDerivatives(derivatives.ctypes.data_as(__import__("ctypes").POINTER(__import__("ctypes").c_double)), 2)
    out = capsys.readouterr().out
    assert "fmi2GetDerivatives: the derivative der(p) = -inf is not finite" in out, out
    model.freeInstance()


def test_do_step_refuses_a_communication_point_that_is_not_the_instance_time(duffing_fmu, tmp_path, capsys):
    slave, vr = _instance(duffing_fmu, tmp_path)
    slave.exitInitializationMode()
    with pytest.raises(FMICallException):
        slave.doStep(currentCommunicationPoint=0.5, communicationStepSize=1e-3)
    assert "fmi2DoStep: the communication point 0.5 is not the instance's time 0" in capsys.readouterr().out
    slave.doStep(currentCommunicationPoint=0.0, communicationStepSize=1e-3)
    slave.doStep(currentCommunicationPoint=1e-3, communicationStepSize=1e-3)
    slave.freeInstance()


def test_a_value_that_is_not_finite_is_named(tmp_path, capsys):
    target = tmp_path / "ehspcs.fmu"
    assert main(["fmu", "--out", str(target)]) == 0
    slave, vr = _instance(target, tmp_path / "x")
    for name in ("U", "P1"):
        with pytest.raises(FMICallException):
            slave.setReal([vr[name]], [float("nan")])
        assert f"fmi2SetReal: the value nan for {name} (value reference {vr[name]}) is not finite" in capsys.readouterr().out
    slave.freeInstance()


def test_a_negative_resistance_that_may_be_zero_is_told_so(tmp_path, capsys):
    """R_w sets its effort, so 0 is allowed (the FMU's rule says "must be not negative"); -1 was "must be positive"."""
    assert main(["fmu", "--set", "R_w=-1", "--out", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err
    assert "resistance must be not negative (0 allowed: it sets its effort, e = R*f), got -1" in err, err
    assert not (tmp_path / "x.fmu").exists()


TANK = """\
format = "ehspcs-bondgraph/1"
name = "tank"
bonds = ["Q -> j", "j -> Cv", "j -> Rl"]
[parameters]
C_h = { value = 1e-12, unit = "m^3/Pa" }
R_l = { value = 1e11, unit = "Pa*s/m^3" }
[inputs]
Q_in = { unit = "m^3/s" }
[elements]
Q = { kind = "Sf", input = "Q_in" }
j = { kind = "0" }
Cv = { kind = "C", value = "C_h", state = "V" }
Rl = { kind = "R", value = "R_l" }
[outputs]
p = "e(j)"
"""


def _described(text: str, name: str):
    import xml.etree.ElementTree as ET

    from ehspcs_sym.codegen.fmu import FmuOptions, render_fmu_sources

    root = ET.fromstring(render_fmu_sources(compile_graph(parse_model(text, f"{name}.toml")), FmuOptions(name))["modelDescription.xml"])
    return ({u.get("name"): u for u in root.iter("Unit")},
            {v.get("name"): v.find("Real") for v in root.iter("ScalarVariable")})


def test_units_are_named_as_an_fmu_user_expects():
    """A pressure output was kg*m^-1*s^-2 with no bar; a shaft's angle and speed 1 and s^-1 (SI has no angle)."""
    units, real = _described(TANK, "tank")
    assert real["p"].get("unit") == "Pa" and real["p"].get("displayUnit") == "bar"
    assert units["Pa"].find("BaseUnit").attrib == {"kg": "1", "m": "-1", "s": "-2"}
    assert {d.get("name"): float(d.get("factor")) for d in units["Pa"].iter("DisplayUnit")} == {"bar": 1e-5}
    assert real["V"].get("unit") == "m^3" and real["der(V)"].get("unit") == "m^3/s"
    units, real = _described((REPO / "tests" / "data" / "rotary" / "dc_motor_rotary.toml").read_text(), "dc")
    assert real["x"].get("unit") == "rad" and real["der(x)"].get("unit") == "rad/s" and real["v"].get("unit") == "rad/s"
    assert units["rad"].find("BaseUnit").attrib == {"rad": "1"}
    assert units["rad/s"].find("BaseUnit").attrib == {"s": "-1", "rad": "1"}
    assert real["lam"].get("unit") == "Wb" and real["der(lam)"].get("unit") == "V" and real["h"].get("unit") == "N*m*s"
    assert real["B_m"].get("unit") == "N*m*s/rad" and units["N*m*s/rad"].find("BaseUnit").attrib["rad"] == "-1"
