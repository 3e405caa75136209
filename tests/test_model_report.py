"""ehspcs-gen report MODEL: the generic sections for any model."""

from __future__ import annotations

import math
import re
from pathlib import Path

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.report.model_report import model_report_files

TEXTBOOK = Path(__file__).parent / "data" / "textbook"


def test_report_of_a_model_with_stages(tmp_path, capsys):
    """RLC with stages, through the CLI: the energy supplied by a unit step E from rest up to t is
    E q(t) = E C u_C(t) (u_C from the analytic response), against the report's trapezoidal integral of E i."""
    from ehspcs_sym.cli import main

    model = tmp_path / "rlc_stages.toml"
    model.write_text((TEXTBOOK / "rlc.toml").read_text() + '[stages]\nsupplied = "e(E)*f(E)"\nresistor = "e(R1)*f(R1)"\n')
    out = tmp_path / "report"
    assert main(["report", str(model), "--out", str(out)]) == 0
    files = {p.name: p.read_bytes() for p in out.iterdir()}
    assert set(files) >= {"report.md", "bond_graph.svg", "linear.png", "step_response.csv"}
    files = {name: data if name.endswith(".png") else data.decode() for name, data in files.items()}
    text = files["report.md"]
    for heading in ("## Bond graph", "## Matrices", "## Modes", "## Bode and step response", "## Energy stages"):
        assert heading in text
    assert files["bond_graph.svg"].count('id="bond-') == 4 and files["linear.png"][:4] == b"\x89PNG"
    t_end = float(re.search(r"`E` stepped from 0 to 1 at t = 0[^(]* \(([0-9.e+-]+) s", text).group(1))
    R, L, C = 10.0, 0.5, 1e-3
    a, w = R / (2 * L), math.sqrt(1 / (L * C) - (R / (2 * L)) ** 2)
    u_c = 1 - math.exp(-a * t_end) * (math.cos(w * t_end) + a / w * math.sin(w * t_end))
    supplied = float(re.search(r"\| supplied \| .* \| ([0-9.e+-]+) \| 100 % \|", text).group(1))
    assert math.isclose(supplied, C * u_c, rel_tol=1e-5)
    # the resistor's heat is what was supplied less what is stored, C u_C^2/2 + L i^2/2, i = e^(-a t) sin(w t)/(w L)
    current = math.exp(-a * t_end) * math.sin(w * t_end) / (w * L)
    heat = float(re.search(r"\| resistor \| .* \| ([0-9.e+-]+) \| [0-9.]+ % \|", text).group(1))
    assert math.isclose(heat, C * u_c - C * u_c**2 / 2 - L * current**2 / 2, rel_tol=1e-5)
    assert "integrated exactly on the zero-order hold" in text and "trapezoid" not in text


def test_the_paper_models_stage_energies_are_exact_not_the_trapezoid_of_its_samples():
    """The built-in model's unit step of U over 448 s in 4000 samples (0.11 s apart) hides a 1.7 ms current
    transient: the samples' trapezoid gave 1.87171 J of electric input, 1.8 % short. Oracle: scipy's Radau on
    the state equations with the electric power integrated as one more state (rtol 1e-9)."""
    import numpy as np
    import sympy
    from scipy.integrate import solve_ivp

    from ehspcs_sym.report.model_report import model_report_sections

    point = linearise_at(None)
    text = model_report_sections(point).markdown
    t_end = float(re.search(r"`U` stepped from 0 to 1 at t = 0[^(]* \(([0-9.e+-]+) s", text).group(1))
    electric = float(re.search(r"\| electric_input \| .* \| ([0-9.e+-]+) \| 100 % \|", text).group(1))
    system, numeric = point.system, point.numeric
    values = {sympy.Symbol(k, real=True): v for k, v in point.parameters.items()}
    power = sympy.lambdify([*system.state_symbols, *system.input_symbols], system.stage_powers[0].xreplace(values))
    u = np.zeros(len(system.inputs))
    u[system.inputs.index("U")] = 1.0
    n = len(system.states)
    jacobian = np.zeros((n + 1, n + 1))
    jacobian[:n, :n] = numeric.A

    def rates(t, z):
        return np.concatenate([numeric.A @ z[:n] + numeric.B @ u, [power(*z[:n], *u)]])

    reference = solve_ivp(rates, (0.0, t_end), np.zeros(n + 1), method="Radau", rtol=1e-9, atol=1e-16,
                          jac=lambda t, z: jacobian).y[-1, -1]
    assert math.isclose(electric, reference, rel_tol=2e-5)
    assert abs(electric - 1.87171) > 0.03  # not the trapezoid's


def test_report_sections_without_stages():
    files = model_report_files(linearise_at(TEXTBOOK / "msd.toml"))
    assert "## Modes" in files["report.md"] and "Energy stages" not in files["report.md"]
    assert "step_response.csv" not in files


def test_report_refuses_model_options_without_a_model(capsys):
    from ehspcs_sym.cli import main

    assert main(["report", "--set", "R_w=2"]) == 2
    assert "apply to the report of a MODEL" in capsys.readouterr().err
