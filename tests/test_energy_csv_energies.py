"""``energy --csv``: the per-sample energies ``E_<stage>`` and ``E_loss_<component>`` sum to the report's totals.

A tester integrated the CSV's power columns by the trapezoidal rule: on the built-in step the electric input
came to 759.727 J and the motor's loss to 760.224 J, so the PMSM's output read -0.5 J, where the report says
E_in 760.7126 J, motor loss 760.2041 J and PMSM output +0.5085 J.  Row ``k``'s powers are at ``t_k`` with the
input held from ``t_k`` (the right limit at every jump of the held voltage), so their trapezoid is not the
run's integral.  The oracle here is the run's own JSON (``stages[].energy_J``, ``losses``): the new columns
hold each sample's share of those very integrals (exact hold: the interval's part of the Van Loan gramian;
Radau: the loop's log), so their sums equal the totals to rounding, 1e-12 of the energy supplied.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main

MODELS = Path(__file__).parent / "data" / "models"

OLD_COLUMNS = ["t", "P_electric_input", "P_pmsm_output", "P_pump_output", "P_cylinder_output", "P_loss_motor",
               "P_loss_pump", "P_loss_line_hp", "P_loss_line_lp", "P_loss_cylinder", "H"]


def _run(tmp_path, capsys, *arguments) -> tuple[list[str], dict[str, np.ndarray], dict]:
    out = tmp_path / "e.csv"
    assert main(["energy", *arguments, "--json", "--csv", str(out)]) == 0
    report = json.loads(capsys.readouterr().out)
    with out.open() as handle:
        header = next(csv.reader(handle))
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    return header, dict(zip(header, table.T)), report


def _assert_sums_are_the_totals(header, column, report):
    scale = 1e-12 * report["energy_supplied_J"]
    stages = {s["name"]: s["energy_J"] for s in report["stages"]}
    assert [f"E_{n}" for n in stages] + [f"E_loss_{n}" for n in report["losses"]] == [
        n for n in header if n.startswith("E_")]
    for name, total in stages.items():
        assert float(np.sum(column[f"E_{name}"])) == pytest.approx(total, rel=1e-12, abs=scale), name
    for name, total in report["losses"].items():
        assert float(np.sum(column[f"E_loss_{name}"])) == pytest.approx(total, rel=1e-12, abs=scale), name
    assert all(column[n][-1] == 0.0 for n in header if n.startswith("E_"))  # t_end begins no sample


@pytest.mark.parametrize("arguments", [(), ("--scenario", "hold", "--load", "70000")], ids=["step", "hold"])
def test_builtin_energy_columns_sum_to_the_reports_totals(tmp_path, capsys, arguments):
    """The built-in model on the exact hold: the old columns first, unchanged in name and order, then the
    energies; each sums to its JSON total (the tester's numbers on the step)."""
    header, column, report = _run(tmp_path, capsys, *arguments)
    assert header[: len(OLD_COLUMNS)] == OLD_COLUMNS
    assert report["integration"] == "exact"
    _assert_sums_are_the_totals(header, column, report)
    if not arguments:
        assert float(np.sum(column["E_electric_input"])) == pytest.approx(760.7126, abs=1e-4)
        assert float(np.sum(column["E_loss_motor"])) == pytest.approx(760.2041, abs=1e-4)
        assert float(np.sum(column["E_pmsm_output"])) == pytest.approx(0.5085, abs=1e-4)
        # the powers' trapezoid is what the tester found, which is why the energies are there
        trapezoid = float(np.trapezoid(column["P_electric_input"], column["t"]))
        assert trapezoid == pytest.approx(759.727, abs=1e-3)


def test_a_user_models_radau_energies_sum_to_the_reports_totals(tmp_path, capsys):
    """A nonlinear user model (an end stop) on the Radau path: the columns are the loop's own log."""
    header, column, report = _run(tmp_path, capsys, str(MODELS / "motor_screw_stop.toml"))
    assert report["integration"] == "radau"
    _assert_sums_are_the_totals(header, column, report)


def test_an_affine_models_gauss_legendre_stages_sum_to_the_reports_totals(tmp_path, capsys):
    """The screw drive's affine exact hold with stages that are not quadratic forms (``abs(U i)``, ``f(jm)^3``):
    those columns come from the same Gauss-Legendre nodes as their totals, the others from the gramian."""
    header, column, report = _run(tmp_path, capsys, str(MODELS.parent / "affine" / "motor_stages.toml"))
    assert {s["integration"] for s in report["stages"]} == {"exact", "gauss-legendre"}
    _assert_sums_are_the_totals(header, column, report)


def test_the_replays_per_sample_energies_are_the_loops_log():
    """Without the loop's log (a trajectory run under other values) the Radau replay gives the per-sample
    energies; they equal the log sample by sample and sum to the replay's totals."""
    from ehspcs_sym.analysis import energy_states
    from ehspcs_sym.analysis.energy import energy_terms
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
    from ehspcs_sym.simulate.scenarios import scenario

    system = compile_model(MODELS / "motor_screw_stop.toml")
    plant, terms = prepare_plant(system), energy_terms(system)
    trajectory = simulate(system, scenario("step").with_options(t_end=0.05), SimulateOptions(), plant)
    logged = energy_states.logged_interval_energies(system, trajectory, len(terms.powers))
    replayed = energy_states.radau_energies(system, trajectory, terms.power_functions, plant.library, per_sample=True)
    totals = energy_states.radau_energies(system, trajectory, terms.power_functions, plant.library)
    assert replayed.shape == logged.shape == (len(trajectory.t) - 1, len(terms.powers))
    scale = np.abs(logged).sum(axis=0) + 1e-300
    assert np.all(np.abs(replayed - logged).sum(axis=0) <= 1e-9 * scale)
    assert np.allclose(replayed.sum(axis=0), totals, rtol=1e-12, atol=1e-14 * float(np.abs(totals).max()))


def test_the_csv_help_states_the_powers_convention(capsys):
    """The --csv help says when the powers are taken and what the energies are."""
    with pytest.raises(SystemExit):
        main(["energy", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "input held from t_k" in text and "E_loss_<component>" in text and "[t_k, t_k+1)" in text
