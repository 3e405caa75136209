"""What the energy, simulate and report outputs name, say and rewrite (a tester's five findings).

- Column names: a stage ``loss_<component>`` was the column ``P_loss_<component>`` of ``energy --csv``
  (one column lost, the stage's curve carrying the component's loss); a state ``t`` or an output ``x_ref``
  was a second ``t``/``x_ref`` column of ``simulate --csv``.  Refused at load, in one line.  Oracle for the
  numbers: the CSV's columns integrated by the trapezoidal rule against the run's JSON energies.
- The note under the stage table: a stage at rounding-level energy (the power into an inertia over a run
  from rest to rest) was said to be driven back by a load the model did not have.  Oracle: the stage's
  exact energy is the change of the inertia's stored energy ``h^2/(2J)`` between the run's ends.
- A model the controller cannot be designed for: said in its own terms, with the open loop, not as a
  simulation that failed.  Oracle: ``v/U = s/(m s^2 + c s + k)`` has no ``s^2`` term in ``1/G``, so 1/b is 0.
- ``energy --plot`` without stages: no matplotlib warning.
- ``report --out`` over an edited report.md: the rewrite is said, naming the file.
"""

from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.model.builtin import default_model_path

DC_MOTOR = """\
format = "ehspcs-bondgraph/1"
name = "dcmR"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> RL", "jm -> SF"]
[parameters]
R_a = { value = 2.0, unit = "ohm" }
L_a = { value = 5.0, unit = "mH" }
K_t = { value = 0.1, unit = "N*m/A" }
J = { value = 2e-4, unit = "kg*m^2" }
b = { value = 0.05, unit = "N*m*s/rad" }
[inputs]
U = { unit = "V" }
F = { unit = "N*m" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R_a" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_t" }
jm = { kind = "1" }
Jm = { kind = "I", value = "J", state = "h" }
RL = { kind = "R", value = "b" }
SF = { kind = "Se", input = "F" }
[integrators]
x = "f(jm)"
[outputs]
x = "x"
v = "f(jm)"
i = "f(je)"
[stages]
electric = "e(SU)*f(SU)"
shaft = "K_t*f(je)*f(jm)"
load_resistor = "e(RL)*f(RL)"
load = "e(SF)*f(SF)"
"""

MASS_SPRING_DAMPER = """\
format = "ehspcs-bondgraph/1"
name = "msd"
bonds = ["Fs -> j", "j -> mass", "j -> spring", "j -> damper", "j -> SF"]
[parameters]
m = { value = 2.0, unit = "kg" }
k = { value = 500.0, unit = "N/m" }
c = { value = 30.0, unit = "N*s/m" }
[inputs]
U = { unit = "N" }
F = { unit = "N" }
[elements]
Fs = { kind = "Se", input = "U" }
j = { kind = "1" }
mass = { kind = "I", value = "m", state = "p" }
spring = { kind = "C", value = "1/k", state = "x" }
damper = { kind = "R", value = "c" }
SF = { kind = "Se", input = "F" }
[outputs]
x = "x"
v = "f(j)"
[stages]
drive = "e(Fs)*f(Fs)"
damping = "e(damper)*f(damper)"
"""


def _model(tmp_path, text: str, name: str = "m.toml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _one_line_error(capsys) -> str:
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("ehspcs-gen: error: "), err
    return err


# -- 1. column names -----------------------------------------------------------------------------------------------

def test_a_stage_named_like_a_loss_column_is_refused(tmp_path, capsys):
    """The tester's model: the built-in model with a stage loss_pump, whose P_loss_pump column was the pump's
    loss (0.50714 J) in place of the stage's own 0.00067385 J; now refused before anything runs."""
    text = default_model_path().read_text().replace(
        'cylinder_output = "e(Se2)*f(Se2)"', 'cylinder_output = "e(Se2)*f(Se2)"\nloss_pump = "e(pump_outlet)*f(line_hp_flow)"')
    assert "loss_pump" in text
    assert main(["energy", _model(tmp_path, text), "--json"]) == 2
    err = _one_line_error(capsys)
    assert "stage 'loss_pump'" in err and "P_loss_pump" in err and "'pump_loss'" in err


def test_a_stage_named_like_the_loss_of_no_component_is_refused(tmp_path, capsys):
    """The resistors of no component are the column P_loss_other: a stage loss_other was that column."""
    path = _model(tmp_path, DC_MOTOR.replace('load = "e(SF)*f(SF)"', 'load = "e(SF)*f(SF)"\nloss_other = "e(Ra)*f(Ra)"'))
    assert main(["energy", path, "--t-end", "0.01"]) == 2
    assert "stage 'loss_other'" in _one_line_error(capsys)


def test_the_energy_columns_are_distinct_and_each_is_its_own_energy(tmp_path, capsys):
    """Renamed as the refusal suggests, the stage has its own column: every header name once, and each column
    integrated by the trapezoidal rule is the JSON's energy of that stage or component (the held input makes
    the powers smooth between samples, so 1e-3 is ample; the copper loss is 91 % of the loss, the rest the
    friction's)."""
    path = _model(tmp_path, DC_MOTOR.replace('load = "e(SF)*f(SF)"', 'load = "e(SF)*f(SF)"\nother_loss = "e(Ra)*f(Ra)"'))
    csv = tmp_path / "p.csv"
    assert main(["energy", path, "--csv", str(csv), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    header = csv.read_text().splitlines()[0].split(",")
    assert len(header) == len(set(header)), header
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    column = dict(zip(header, table.T))
    integral = {name: float(np.sum(np.diff(column["t"]) * (values[1:] + values[:-1]) / 2)) for name, values in column.items()}
    stages = {s["name"]: s["energy_J"] for s in report["stages"]}
    assert integral["P_other_loss"] == pytest.approx(stages["other_loss"], rel=1e-3)
    assert integral["P_loss_other"] == pytest.approx(report["losses"]["other"], rel=1e-3)
    # the two columns are not one: what the copper loss leaves of all the loss is the friction's, the stage load_resistor
    assert integral["P_loss_other"] - integral["P_other_loss"] == pytest.approx(stages["load_resistor"], rel=1e-2)


@pytest.mark.parametrize("change, named", [
    (('state = "lam"', 'state = "t"'), "state of element 'La' 't'"),
    (('v = "f(jm)"', 'v = "f(jm)"\nx_ref = "f(je)"'), "output 'x_ref'"),
    (('x = "f(jm)"\n[outputs]\nx = "x"', 't = "f(jm)"\n[outputs]\nx = "t"'), "integrator 't'"),
])
def test_a_name_of_a_simulate_column_is_refused(tmp_path, capsys, change, named):
    """simulate --csv wrote 't,t,h,...' for a state t and '...,x_ref,i,x_ref' for an output x_ref."""
    text = DC_MOTOR.replace(*change)
    assert text != DC_MOTOR
    assert main(["simulate", _model(tmp_path, text), "--t-end", "0.01"]) == 2
    err = _one_line_error(capsys)
    assert named in err and "simulate --csv" in err


def test_a_parameter_may_be_named_t(tmp_path, capsys):
    """A parameter is no column of any CSV: t stays a parameter name (the tonne is a unit, not a name)."""
    path = _model(tmp_path, DC_MOTOR.replace("R_a", "t"))
    csv = tmp_path / "s.csv"
    assert main(["simulate", path, "--t-end", "0.01", "--csv", str(csv)]) == 0
    header = csv.read_text().splitlines()[0].split(",")
    assert header == ["t", "lam", "h", "x", "U", "F", "v", "i", "x_ref"]


# -- 2. the note under the stage table -------------------------------------------------------------------------------

def test_a_stage_at_rounding_is_zero_below_the_run_resolution(tmp_path, capsys):
    """The power into the rotor's inertia over a run from rest to rest: its exact energy is the change of
    h^2/(2J) between the ends (the oracle, from simulate's states), far below the balance's resolution; it
    integrated to -2.1e-21 J and was said to be a load driving the machine (the run has load 0)."""
    path = _model(tmp_path, DC_MOTOR.replace('load = "e(SF)*f(SF)"', 'load = "e(SF)*f(SF)"\nkin = "e(Jm)*f(Jm)"'))
    csv = tmp_path / "s.csv"
    assert main(["simulate", path, "--csv", str(csv)]) == 0
    capsys.readouterr()
    rows = np.loadtxt(csv, delimiter=",", skiprows=1)
    h = rows[:, 2]
    exact = (h[-1] ** 2 - h[0] ** 2) / (2 * 2e-4)
    assert main(["energy", path, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    kin = next(s for s in report["stages"] if s["name"] == "kin")
    supplied = report["energy_supplied_J"]
    assert abs(exact) < 1e-18 * supplied and abs(kin["energy_J"]) < 2.0**-52 * supplied  # rounding, as the oracle says
    assert main(["energy", path]) == 0
    out = capsys.readouterr().out
    assert "Negative energy" not in out and "load drove" not in out
    assert re.search(r"\| kin \| 0 \(< [0-9.e+-]+\) \| 0 \(< [0-9.e+-]+\) \| 0 % \|", out), out


def test_a_frictionless_shaft_at_rounding_is_not_negative(tmp_path, capsys):
    """b = 0: the shaft's power goes into the inertia alone, so its energy is that of the run from rest to rest,
    0; it printed -5.7e-23 J and the load note."""
    path = _model(tmp_path, DC_MOTOR)
    assert main(["energy", path, "--set", "b=0"]) == 0
    out = capsys.readouterr().out
    assert "Negative energy" not in out
    assert re.search(r"\| shaft \| 0 \(< ", out), out


def test_a_negative_stage_without_a_load_names_no_load(tmp_path, capsys):
    """A stage written with the other sign (the electric power into the source) is negative far beyond the
    resolution; with load 0 the note says no load drove anything, and one stage takes 'its share'."""
    path = _model(tmp_path, DC_MOTOR.replace('load = "e(SF)*f(SF)"', 'load = "e(SF)*f(SF)"\nback = "-e(SU)*f(SU)"'))
    assert main(["energy", path]) == 0
    out = capsys.readouterr().out
    assert ("Negative energy at back: its power was negative on balance over the run, so its share is not an "
            "efficiency.") in out
    assert "load drove" not in out


def test_a_negative_stage_under_an_opposing_load_does_not_say_the_load_drove_the_machine(tmp_path, capsys):
    """The tester's case: a stage written with the other sign under a load the machine works against (the load's
    source absorbed energy: its role in the JSON is 'absorbed'); the note said "the load drove the machine"
    because the load was not 0."""
    path = _model(tmp_path, DC_MOTOR.replace('load = "e(SF)*f(SF)"', 'load = "e(SF)*f(SF)"\nback = "-e(SU)*f(SU)"'))
    assert main(["energy", path, "--json", "--load", "0.005"]) == 0
    report = json.loads(capsys.readouterr().out)
    load = next(s for s in report["sources"] if s["name"] == "SF")
    assert load["role"] == "absorbed" and load["energy_J"] < 0
    assert next(s for s in report["stages"] if s["name"] == "back")["energy_J"] < 0
    assert main(["energy", path, "--load", "0.005"]) == 0
    out = capsys.readouterr().out
    assert ("Negative energy at back: its power was negative on balance over the run, so its share is not an "
            "efficiency.") in out
    assert "load drove" not in out


def test_a_negative_stage_under_a_load_names_the_load(tmp_path, capsys):
    """A load torque that turns the motor backwards: the electric stage takes energy, the load stage gives it
    (its bond points into the source, so its power is negative): the load drove the machine."""
    path = _model(tmp_path, DC_MOTOR)
    assert main(["energy", path, "--scenario", "hold", "--load", "0.05", "--t-end", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "(the load drove the machine), so its share is not an efficiency." in out or \
        "(the load drove the machine), so their shares are not efficiencies." in out, out


# -- 3. a model the controller cannot be designed for -----------------------------------------------------------------

def test_a_force_driven_mass_is_refused_in_its_own_terms(tmp_path, capsys):
    """A mass-spring-damper driven by a force U [N]: 1/G = m s + c + k/s has no s^2 term, so the controller's
    third-order model has 1/b = 0 (the fit's -3.81e-15); said so, with the open loop, not as a failed run."""
    path = _model(tmp_path, MASS_SPRING_DAMPER)
    assert main(["energy", path]) == 2
    err = _one_line_error(capsys)
    assert "simulation failed" not in err and "voltage" not in err
    assert "closed-loop position controller cannot be designed for this model" in err
    assert "the input U [N]" in err and "--input 'U=step(0, 1)'" in err and "1 N" in err
    one_over_b = float(re.search(r"1/b = ([-+0-9.e]+)", err)[1])
    assert abs(one_over_b) < 1e-9 * 2.0  # the exact 1/b is 0 against the mass's m = 2 kg of the s term
    assert main(["simulate", path, "--input", "U=step(0, 1)", "--t-end", "0.1"]) == 0  # the path it points to runs


# -- 4. no library warning -------------------------------------------------------------------------------------------

def test_an_energy_plot_without_stages_warns_nothing(tmp_path, capsys):
    """matplotlib's 'No artists with labels found to put in legend' reached stderr for a model without stages."""
    text = re.sub(r"\[stages\]\n(.*\n)*", "", DC_MOTOR)
    assert "[stages]" not in text
    plot = tmp_path / "e.png"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the run
        assert main(["energy", _model(tmp_path, text), "--plot", str(plot), "--t-end", "0.1"]) == 0
    out, err = capsys.readouterr()
    assert err == "" and plot.read_bytes()[:4] == b"\x89PNG"


# -- 5. an edited report file ---------------------------------------------------------------------------------------

def test_a_rewritten_edited_report_is_said(tmp_path, capsys, monkeypatch):
    """From the cache the report said 'nothing changed' and silently put its report.md back over the user's edit."""
    from ehspcs_sym.report import result_cache

    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv("EHSPCS_CACHE", str(folder))
    files = {"report.md": "# a report\n", "step_energy.png": bytes(range(256))}
    monkeypatch.setattr(result_cache, "_compute", lambda: dict(files))
    out = tmp_path / "rep"
    assert main(["report", "--out", str(out)]) == 0
    assert capsys.readouterr().err == ""
    assert main(["report", "--out", str(out)]) == 0  # from the cache, nothing edited: nothing to say
    said, err = capsys.readouterr()
    assert "(from the result cache: nothing changed)" in said and err == ""
    (out / "report.md").write_text("# my edit\n")
    assert main(["report", "--out", str(out)]) == 0
    said, err = capsys.readouterr()
    assert "nothing changed" not in said
    assert err.count("\n") == 1 and err.startswith(f"ehspcs-gen: warning: rewrote {out / 'report.md'}: changed since")
    assert (out / "report.md").read_text() == "# a report\n"
