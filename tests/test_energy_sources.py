"""What each source supplied or absorbed: a weight lifted is work done on its source, not a negative supply.

A tester's screw drive lifting 50 kg by 3 mm, the weight an effort source ``W = -M g`` whose bond points out of
it, printed "Balance: E_in 1.48757163 J", the electric input (2.95907 J) minus the lifting work, as "the energy
supplied". The oracles are hand numbers: the weight's work is ``M g`` times the height lifted (490.5 N x 3 mm =
1.4715 J; the run ends within 2e-9 m of the command), a constant load's work is ``F`` times the distance, and the
only supplying source of the lift is the motor, whose energy is the ``electric`` stage ``e(SU) f(SU)``
(integrated as a stage, not as a source).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from ehspcs_sym.analysis.energy import analyse, markdown
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.run import simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise
from tests.conftest import compile_text

LIFT = """\
format = "ehspcs-bondgraph/1"
name = "msw"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> Bm", "jm -> S", "S -> jx",
         "jx -> M", "jx -> c", "jx -> SF", "jx -> fr", "W -> jx"]
[parameters]
R_a = { value = 1.0, unit = "ohm" }
L_a = { value = 1.0, unit = "mH" }
K_t = { value = 0.5, unit = "N*m/A" }
J = { value = 10.0, unit = "kg*cm^2" }
B_m = { value = 1e-4, unit = "N*m*s/rad" }
lead = { value = 5.0, unit = "mm/rev" }
M = { value = 50.0, unit = "kg" }
c = { value = 2000.0, unit = "N*s/m" }
Fc = 20.0
vc = 0.001
[inputs]
U = { unit = "V" }
F = { unit = "N" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R_a" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_t" }
jm = { kind = "1" }
Jm = { kind = "I", value = "J", state = "h" }
Bm = { kind = "R", value = "B_m" }
S = { kind = "TF", value = "lead" }
jx = { kind = "1" }
M = { kind = "I", value = "M", state = "pM" }
c = { kind = "R", value = "c" }
SF = { kind = "Se", input = "F" }
W = { kind = "Se", value = "-M*9.81" }
fr = { kind = "R", effort = "Fc*tanh(f(fr)/vc)" }
[outputs]
x = "x"
v = "f(jx)"
i = "f(je)"
[stages]
electric = "e(SU)*f(SU)"
friction = "e(Bm)*f(Bm)"
load = "e(SF)*f(SF)"
[integrators]
x = "f(jx)"
"""
WEIGHT_N = 50.0 * 9.81  # 490.5 N
LIFTED_M = 3e-3  # the step's command, reached to 2e-9 m
LIFT_J = WEIGHT_N * LIFTED_M  # 1.4715 J by hand


def _energy(tmp_path, capsys, *options) -> tuple[dict, str]:
    model = tmp_path / "msw.toml"
    model.write_text(LIFT)
    assert main(["energy", str(model), "--json", *options]) == 0
    data = json.loads(capsys.readouterr().out)
    assert main(["energy", str(model), *options]) == 0
    return data, capsys.readouterr().out


def _by_name(data: dict) -> dict:
    return {s["name"]: s for s in data["sources"]}


def test_a_weight_lifted_is_absorbed_not_a_negative_supply(tmp_path, capsys):
    data, text = _energy(tmp_path, capsys)
    electric = next(s["energy_J"] for s in data["stages"] if s["name"] == "electric")
    assert electric == pytest.approx(2.95907, rel=1e-5)  # the tester's electric stage
    sources = _by_name(data)
    assert sources["W"]["energy_J"] == pytest.approx(-LIFT_J, rel=1e-5) and sources["W"]["role"] == "absorbed"
    assert sources["W"]["bond"] == "out of it"
    assert sources["SU"]["energy_J"] == pytest.approx(electric, rel=1e-12) and sources["SU"]["role"] == "supplied"
    assert sources["SF"]["energy_J"] == 0.0  # no load
    assert data["energy_supplied_J"] == pytest.approx(electric, rel=1e-12)  # the electric input, all of it
    assert data["energy_absorbed_by_sources_J"] == pytest.approx(LIFT_J, rel=1e-5)
    # the old keys keep their meaning: the net of the sources whose bonds point out of them, the motor less the lift
    assert data["energy_in_J"] == pytest.approx(electric - LIFT_J, rel=1e-5) and data["energy_out_J"] == 0.0
    closing = (data["energy_supplied_J"] - data["energy_absorbed_by_sources_J"] - data["energy_dissipated_J"]
               - data["stored_change_J"])
    assert abs(closing) <= 1e-10 * electric and abs(data["balance_residual_of_supplied"]) <= 1e-10
    line = next(row for row in text.splitlines() if row.startswith("Balance: "))
    supplied = re.search(r"E_in (\S+) J supplied \(SU (\S+) J\)", line)
    assert supplied and float(supplied[1]) == pytest.approx(electric, rel=1e-8) == float(supplied[2])
    absorbed = re.search(r"- E_absorbed (\S+) J absorbed by sources \(SF 0 J, W (\S+) J\)", line)
    assert absorbed and float(absorbed[1]) == pytest.approx(LIFT_J, rel=1e-5) == float(absorbed[2])
    assert "E_in 1.48757" not in text  # the old line's "E_in", half the electric input
    assert ("E_absorbed is the energy the system delivered to W (an effort source of constant value -981*M/100 = "
            "-490.5), work done on it") in text  # said as what it is, not as what it may stand for
    assert "net 1.48757" in text and "(JSON energy_in_J)" in text  # the old key's value, said to be what it is


@pytest.mark.parametrize("load, sf_role", [(100.0, "absorbed"), (-600.0, "supplied")])
def test_two_sources_each_by_its_own_work(tmp_path, capsys, load, sf_role):
    """A load F of 100 N against the lift takes F x 3 mm = 0.3 J (its bond points into it); one of -600 N, heavier
    than the weight, pushes the screw up and supplies 1.8 J through that same bond, while the weight still takes
    1.4715 J and the motor brakes (it absorbs)."""
    data, text = _energy(tmp_path, capsys, "--load", str(load))
    sources = _by_name(data)
    assert sources["SF"]["bond"] == "into it" and sources["SF"]["role"] == sf_role
    assert sources["SF"]["energy_J"] == pytest.approx(-load * LIFTED_M, rel=1e-5)
    assert sources["W"]["energy_J"] == pytest.approx(-LIFT_J, rel=1e-5)
    supplied = sum(s["energy_J"] for s in data["sources"] if s["energy_J"] > 0)
    absorbed = -sum(s["energy_J"] for s in data["sources"] if s["energy_J"] < 0)
    assert data["energy_supplied_J"] == pytest.approx(supplied, rel=1e-15)
    assert data["energy_absorbed_by_sources_J"] == pytest.approx(absorbed, rel=1e-15)
    if load > 0:
        assert sources["SU"]["role"] == "supplied"
        assert absorbed == pytest.approx(LIFT_J + load * LIFTED_M, rel=1e-5)  # 1.7715 J
    else:
        assert sources["SU"]["role"] == "absorbed" and sources["SU"]["energy_J"] < 0
        assert data["energy_supplied_J"] == pytest.approx(-load * LIFTED_M, rel=1e-5)  # 1.8 J, the load's alone
        assert "SF gave or took energy against the direction of its bond" not in text  # three of them did
        assert "SU, SF, W gave or took energy against the direction of their bonds" in text
    assert abs(data["balance_residual_of_supplied"]) <= 1e-10


def test_the_paper_model_sources_in_their_bonds_direction_change_no_number():
    """The built-in step: Se1 supplies, the load Se2 (0 N) takes nothing; the new sums are the old keys', bit for bit.
    Under a 70 kN hold the load pushes the piston back and supplies F times that distance (by hand from x)."""
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    step = simulate(system, SCENARIOS["step"])
    report = analyse(system, step, numeric)
    assert report.energy_supplied_J == report.energy_in_J and report.energy_absorbed_by_sources_J == report.energy_out_J
    assert report.residual_of_supplied == pytest.approx(report.balance_residual, rel=1e-12)
    assert [(s.name, s.supplied) for s in report.sources] == [("Se1", True), ("Se2", False)]
    text = markdown(report, step)
    assert f"Balance: E_in {report.energy_in_J:.9g} J supplied (Se1 {report.energy_in_J:.9g} J) - E_absorbed 0 J " \
           "absorbed by sources (Se2 0 J)" in text
    assert "-0 J" not in text and "JSON energy_in_J" not in text  # no note: nothing ran against its bond
    hold = simulate(system, SCENARIOS["hold"].with_options(load=70e3, t_end=0.05))
    report = analyse(system, hold, numeric)
    pushed = float(hold.output("x")[0] - hold.output("x")[-1])
    assert pushed > 0
    load = next(s for s in report.sources if s.name == "Se2")
    assert load.supplied and load.energy_J == pytest.approx(70e3 * pushed, rel=1e-8)
    assert report.energy_supplied_J == pytest.approx(report.energy_in_J + 70e3 * pushed, rel=1e-8)
    assert report.energy_absorbed_by_sources_J == 0.0 and report.energy_out_J == pytest.approx(-70e3 * pushed, rel=1e-8)


def test_a_sweep_row_carries_the_supplied_and_absorbed_energies():
    """The sweep's new columns are the energy analysis' terms: the lift's weight takes 1.4715 J by hand."""
    from ehspcs_sym.sweep.evaluate import RunSettings, evaluate_point, metric_columns, prepare

    prepared = prepare(compile_text(LIFT))
    row = evaluate_point(prepared, {"c": 2000.0}, RunSettings(SCENARIOS["step"]))
    assert row["status"] == "ok", row["message"]
    assert {"energy_supplied_J", "energy_absorbed_by_sources_J"} <= set(metric_columns(prepared.stage_names))
    assert row["energy_absorbed_by_sources_J"] == pytest.approx(LIFT_J, rel=1e-5)
    assert row["energy_supplied_J"] == pytest.approx(row["energy_in_J"] + LIFT_J, rel=1e-5)


def test_the_energy_header_says_the_load_and_the_stages_as_they_are(tmp_path, capsys):
    """The header said "load 0 N" for a model without a load input, and the stage table's last column "share of the
    electric input" whatever the first stage is (each share is of the first stage); a model without [stages] got
    an empty table under that header."""
    no_load = (LIFT.replace(', "jx -> SF"', "").replace('F = { unit = "N" }\n', "")
               .replace('SF = { kind = "Se", input = "F" }\n', "").replace('load = "e(SF)*f(SF)"\n', ""))
    model = tmp_path / "lift_no_load.toml"
    model.write_text(no_load)
    assert main(["energy", str(model)]) == 0
    text = capsys.readouterr().out
    assert ", no load input F, smc control," in text and "load 0 N" not in text
    assert "| stage | mean power [W] | energy [J] | share of the first stage (electric) |" in text
    lifted = tmp_path / "msw.toml"
    lifted.write_text(LIFT)
    assert main(["energy", str(lifted), "--load", "100"]) == 0
    assert ", load F 100 N, smc control," in capsys.readouterr().out
    plain = Path(__file__).parent / "data" / "models" / "pump_cylinder_limits.toml"  # declares no [stages]
    assert main(["energy", str(plain)]) == 0
    text = capsys.readouterr().out
    assert "The model declares no [stages]: no stage energies." in text and "| stage |" not in text
