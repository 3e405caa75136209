"""Every command uses the model it is given: run on two models, the outputs differ where the models do.

Model A is the built-in paper model; model B is the rigid EHSPCS (rigid
shaft, incompressible oil: other states, equations, components' values)
with a position integrator so that it can be simulated.  Each command runs
on both; where the models differ its output must differ, and where they
agree (both are dimensionally consistent) it must agree.  The oracle for
``inspect --two-ports`` is the model's own PMSM values, read from the file.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.model.format import default_model_path

DATA = Path(__file__).parent / "data" / "models"


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    folder = tmp_path_factory.mktemp("models")
    a = folder / "paper.toml"
    a.write_text(default_model_path().read_text(encoding="utf-8"), encoding="utf-8")
    rigid = (DATA / "rigid_ehspcs.toml").read_text(encoding="utf-8")
    b = folder / "rigid.toml"
    b.write_text(rigid.replace("[outputs]", '[integrators]\nx = "f(cylinder_mass)"\n\n[outputs]\nx = "x"'), encoding="utf-8")
    return a, b


def run(capsys, *argv: str) -> str:
    code = main(list(argv))
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return captured.out


@pytest.mark.parametrize(
    "command",
    [["inspect", "--json"], ["inspect", "--two-ports"], ["inspect", "--energy"], ["energy", "--json", "--scenario", "hold", "--load", "500", "--t-end", "0.02"]],
    ids=["inspect", "two-ports", "energy-identity", "energy"],
)
def test_printed_outputs_differ_with_the_model(models, capsys, command):
    a, b = models
    out_a, out_b = (run(capsys, command[0], str(model), *command[1:]) for model in (a, b))
    assert out_a != out_b


def test_inspect_describes_each_models_own_states(models, capsys):
    a, b = models
    states = [[s["name"] for s in json.loads(run(capsys, "inspect", str(m), "--json"))["states"]] for m in (a, b)]
    assert states[0] == ["P1", "P2", "V1", "P3", "V2", "V3", "P4", "V4", "V5", "x"]
    assert states[1] == ["motor_flux", "motor_momentum", "cylinder_momentum", "x"]


def test_two_ports_are_the_models_own_components(models, capsys, tmp_path):
    a, b = models
    text_b = run(capsys, "inspect", "--two-ports", str(b))
    # the rigid model's PMSM: R_s = 1.5, L_q = 0.0025, K_t = 0.2, so the current row of eq. (12) is [1/K_t, -(L_q s + R_s)/K_t]
    assert "[5.00000, -0.0125*s - 7.5]" in text_b and "motor (pmsm)" in text_b
    assert "[1/K_t, -(L_q*s + R_s)/K_t]" in text_b
    text_a = run(capsys, "inspect", "--two-ports", str(a))
    assert "[1/m, -(I_w*s + R_w)/m]" in text_a  # the paper model binds R_s = R_w, L_q = I_w, K_t = m
    assert "cylinder (hydraulic_cylinder)" in text_a and "cylinder (hydraulic_cylinder)" in text_b
    plain = run(capsys, "inspect", "--two-ports", str(DATA / "ehspcs_eq15_plain.toml"))
    assert "no component has a two-port form" in plain


def test_check_agrees_where_the_models_agree(models, capsys):
    a, b = models
    assert run(capsys, "check", str(a)) == run(capsys, "check", str(b)) == "no dimensional problems\n"


def test_written_outputs_differ_with_the_model(models, capsys, tmp_path):
    a, b = models
    for name, model in (("a", a), ("b", b)):
        run(capsys, "generate", str(model), "--out", str(tmp_path / f"gen_{name}"), "--prefix", "plant")
        run(capsys, "fmu", str(model), "--out", str(tmp_path / f"{name}.fmu"), "--prefix", "plant")
        run(capsys, "simulate", str(model), "--scenario", "hold", "--load", "500", "--t-end", "0.02", "--csv", str(tmp_path / f"{name}.csv"))
    assert (tmp_path / "gen_a" / "plant.c").read_text() != (tmp_path / "gen_b" / "plant.c").read_text()
    xml = [zipfile.ZipFile(tmp_path / f"{n}.fmu").read("modelDescription.xml") for n in "ab"]
    assert xml[0] != xml[1] and b"motor_flux" in xml[1] and b"motor_flux" not in xml[0]
    tables = [(tmp_path / f"{n}.csv").read_text().splitlines() for n in "ab"]
    assert tables[0][0] != tables[1][0] and tables[0][-1] != tables[1][-1]
