"""Energy: the symbolic power identity, exact interval integrals, and the balance of the step scenario."""

from __future__ import annotations

import numpy as np
import pytest
import sympy
from scipy.integrate import simpson
from scipy.linalg import expm

from ehspcs_sym.analysis.energy import analyse, energy_identity, interval_weights
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.simulate.run import simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise
from tests import test_textbook as textbook


@pytest.mark.parametrize("name", ["ehspcs", "rlc", "quarter_car", "dc_motor", "rc_loop", "geared", "orifice"])
def test_power_identity_holds_symbolically(name):
    """dH/dt = P_supplied - P_absorbed - P_R, identically in the states, inputs and parameters."""
    texts = {"rlc": textbook.RLC, "quarter_car": textbook.QUARTER_CAR, "dc_motor": textbook.DC_MOTOR,
             "rc_loop": textbook.RC_LOOP, "geared": textbook.GEARED_INERTIAS, "orifice": textbook.ORIFICE}
    system = compile_model() if name == "ehspcs" else compile_graph(parse_model(texts[name], f"{name}.toml"))
    assert sympy.simplify(energy_identity(system)) == 0


def test_interval_weights_equal_a_fine_quadrature():
    """W = integral of exp(M^T t) Q exp(M t) over one step, for a stiff 2-state system with a held input."""
    generator = np.array([[-2.0e4, 3.0e3, 1.0], [-3.0e3, -1.0, 0.5], [0.0, 0.0, 0.0]])
    q = np.array([[1.0, 0.2, 0.0], [0.2, 3.0, 0.1], [0.0, 0.1, 0.5]])
    h = 1e-3
    (w,) = interval_weights(generator, [q], h)
    steps = 20000
    grid = np.linspace(0.0, h, steps + 1)
    values = np.array([expm(generator.T * t) @ q @ expm(generator * t) for t in grid])
    reference = simpson(values, x=grid, axis=0)
    np.testing.assert_allclose(w, reference, rtol=1e-7, atol=1e-12)


@pytest.mark.parametrize("load", [70e3, 140e3, 210e3])
def test_holding_scenarios_energy_balance_closes(load):
    """Under the paper's loads the load does most of the work (it pushes the piston back): still rounding only."""
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    report = analyse(system, simulate(system, SCENARIOS["hold"].with_options(load=load)), numeric)
    assert abs(report.balance_residual) <= 1e-6
    assert report.energy_out_J < 0  # energy flows in from the load


def test_step_scenario_energy_balance_closes():
    """E_in - E_out - E_R - (H(end) - H(0)) is rounding only, relative to E_in, on the exact ZOH trajectory."""
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    report = analyse(system, simulate(system, SCENARIOS["step"]), numeric)
    assert report.integration == "exact"
    assert abs(report.balance_residual) <= 1e-6
    assert report.energy_in_J > 0 and report.energy_dissipated_J > 0
    assert [s.name for s in report.stages] == ["electric_input", "pmsm_output", "pump_output", "cylinder_output"]
    assert report.stages[0].efficiency == 1.0
    assert sum(report.losses.values()) == pytest.approx(report.energy_dissipated_J, rel=1e-12)
    assert set(report.losses) == {"motor", "pump", "line_hp", "line_lp", "cylinder"}


def test_energy_cli_json_contract(capsys, tmp_path):
    import json

    from ehspcs_sym.cli import main

    table, figure = tmp_path / "p.csv", tmp_path / "p.png"
    assert main(["energy", "--json", "--t-end", "1.0", "--csv", str(table), "--plot", str(figure)]) == 0
    data = json.loads(capsys.readouterr().out)
    for key in ("energy_in_J", "energy_out_J", "energy_dissipated_J", "stored_change_J", "balance_residual", "stages", "losses"):
        assert key in data
    assert [set(s) for s in data["stages"]] == [{"name", "mean_power_W", "energy_J", "efficiency", "integration"}] * 4
    assert abs(data["balance_residual"]) <= 1e-6
    header = table.read_text().splitlines()[0].split(",")
    # the powers and H first, as they always were; the per-sample energies appended after H, in the same order
    powers = ["P_electric_input", "P_pmsm_output", "P_pump_output", "P_cylinder_output",
              *(f"P_loss_{c}" for c in ("motor", "pump", "line_hp", "line_lp", "cylinder"))]
    assert header == ["t", *powers, "H", *(f"E_{p[2:]}" for p in powers)]
    assert figure.read_bytes()[:4] == b"\x89PNG"


def test_energy_of_a_model_without_a_driven_source_is_refused(tmp_path, capsys):
    """The RC network has no source at all: nothing to simulate or analyse, one line and exit 2."""
    from ehspcs_sym.cli import main

    model = tmp_path / "free.toml"
    model.write_text(textbook.RC_LOOP.replace('node = "e(m)"', 'node = "e(m)"\nx = "q1"\nv = "q2"'))
    assert main(["energy", str(model)]) == 2
    assert "needs an input U" in capsys.readouterr().err


def test_inspect_energy_prints_the_identity(capsys):
    from ehspcs_sym.cli import main

    assert main(["inspect", "--energy"]) == 0
    assert "simplifies to 0" in capsys.readouterr().out


def test_report_compares_with_the_paper(tmp_path, capsys):
    """The README's main job: both working conditions, the paper's figures, the mismatch, the labelled fit."""
    from ehspcs_sym.cli import main

    assert main(["report", "--out", str(tmp_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    for needed in ("paper, Fig. 10", "87.4 %", "(paper 6.51 W)", "Why Table 1 and Table 2 do not fit together",
                   "1.05 MW", "A fitted parameter set (not the default model)", "fitted set"):
        assert needed in text, needed
    for section in ("### Bond graph", "### Matrices", "### Modes", "### Bode and step response", "### Energy stages"):
        assert section in text, section  # the generic sections of every model's report follow the study
    from ehspcs_sym.pipeline import compile_model

    assert (tmp_path / "bond_graph.svg").read_text().count('<g id="bond-') == len(compile_model().graph.bonds)
    for needed in ("| the rig (ehspcs_rig) |", "| moving piston, loads in N | 70 N |", "75.27 %", "## The rig: the step against the pole piece"):
        assert needed in text, needed  # the rig and the readings beside the paper, Table 2 with its efficiency column
    for image in ("step_fig8.png", "step_energy.png", "hold_70kN_energy.png", "fitted_hold_210kN_energy.png", "linear.png",
                  "rig_step_fig8.png", "rig_step_energy.png"):
        assert (tmp_path / image).read_bytes()[:4] == b"\x89PNG"
    residuals, lines = [], text.splitlines()
    for k, line in enumerate(lines):  # the last column of every table headed "... | balance residual |"
        if line.startswith("| ") and line.endswith("| balance residual |"):
            rows = [row for row in lines[k + 2:] if row.startswith("| ")][:3]
            residuals += [float(row.rsplit("|", 2)[-2]) for row in rows]
    assert len(residuals) == 6 and max(abs(r) for r in residuals) <= 1e-6  # the three holds and the fitted set's three


def test_shares_that_are_not_efficiencies_are_said_to_be_so(capsys):
    """The paper model cannot hold 70 kN: the load drives the machine, and in 0.4 s the pump and cylinder stages
    deliver negative energy (-807 % and -3450 % of the input were printed as shares without a word); before the
    step's 0.75 s nothing enters at all (the shares were 'nan %')."""
    from ehspcs_sym.cli import main

    assert main(["energy", "--scenario", "hold", "--load", "70e3", "--t-end", "0.4"]) == 0
    out = capsys.readouterr().out
    assert "Negative energy at pump_output, cylinder_output: power flowed back through those stages" in out
    assert main(["energy", "--t-end", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "| electric_input | 0 | 0 | - |" in out and "nan" not in out
    assert "The first stage (electric_input) took 0 J: the shares are not efficiencies" in out
    assert main(["energy", "--t-end", "1"]) == 0  # the step: every share a fraction of the input, no note
    out = capsys.readouterr().out
    assert "not efficiencies" not in out
