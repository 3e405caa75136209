"""The generic report's stage energies of a nonlinear model: by the Radau step's own quadrature, not the samples' trapezoid.

The open-loop unit step of a nonlinear model runs on the error-controlled Radau
step of its C library; ``<prefix>_advance_energy`` integrates every power of the
energy balance (the stages among them) on the stages of the steps it keeps, in
the same run.  The samples' trapezoid (what the report printed before) missed
what happens inside a sample: on the rig, 0.18 % of the electric input at 4000
samples (18.5898 J against 18.6242 J), and the pump stage's sign (+0.0200930 J
against -0.0284088 J: the chambers fill from the charge line in 0.3 ms of a
0.11 s sample).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.report.model_report import model_report_sections
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_signal

DUFFING_STAGES = '[stages]\nsupplied = "e(SF)*f(SF)"\ndamper = "e(d)*f(d)"\nquadratic = "e(d2)*f(d2)"\n'


def _printed(text: str, input_name: str) -> tuple[float, dict[str, str]]:
    """The run's duration and each stage's printed energy (as printed) from the report's stage table."""
    t_end = float(re.search(rf"`{input_name}` stepped from 0 to 1 at t = 0[^(]* \(([0-9.e+-]+) s", text).group(1))
    rows = dict(re.findall(r"^\| (\w+) \| \$.*\$ \| ([0-9.e+-]+) \| ", text, flags=re.M))
    return t_end, rows


def _step_seconds(point) -> float:
    from ehspcs_sym.analysis.linear import AnalysisOptions, analyse_linear
    from ehspcs_sym.report.plots import step_times

    return float(step_times(analyse_linear(point.numeric, AnalysisOptions(), point.exact))[-1])


def test_a_duffing_oscillators_stage_energies_are_those_of_scipys_radau(tmp_path):
    """A mass on a hardening spring with a linear and a smoothed quadratic damper, stepped by F = 1 N for 16.4 s:
    each stage's energy is the integral of its power, integrated by scipy's Radau (rtol 1e-10) as one more state
    beside the state equations (sympy.lambdify of the derived f and of the stage powers); the printed digits agree.
    The samples' trapezoid gave 0.0050028 J supplied (the oracle: 0.00500562 J)."""
    import sympy
    from scipy.integrate import solve_ivp

    from ehspcs_sym.graph import make_symbol

    model = tmp_path / "duffing_stages.toml"
    model.write_text(_duffing_text() + DUFFING_STAGES, encoding="utf-8")
    point = linearise_at(model)
    text = model_report_sections(point).markdown
    _, printed = _printed(text, "F")
    system = point.system
    values = {make_symbol(n): v for n, v in point.parameters.items()}
    arguments = [*system.state_symbols, *system.input_symbols]
    rates = sympy.lambdify(arguments, [e.xreplace(values) for e in (*system.rhs, *system.stage_powers)])
    n = len(system.states)
    u = [1.0 if name == "F" else 0.0 for name in system.inputs]
    reference = solve_ivp(lambda t, z: rates(*z[:n], *u), (0.0, _step_seconds(point)), np.zeros(n + len(system.stage_powers)),
                          method="Radau", rtol=1e-10, atol=1e-15).y[n:, -1]
    assert printed == {name: f"{value:.6g}" for name, value in zip(system.stage_names, reference)}
    assert printed["supplied"] != "0.0050028"
    assert "radau plant; by the quadrature of the error-controlled Radau IIA steps" in text and "trapezoid" not in text


def _duffing_text() -> str:
    from pathlib import Path

    return (Path(__file__).parent / "data" / "models" / "duffing.toml").read_text(encoding="utf-8")


def test_the_rigs_stage_energies_are_the_radau_quadratures_and_refine_to_the_digits_printed():
    """The rig's open-loop step of U over 442 s in 4000 samples: every printed stage energy equals the same run
    at 40,000 samples (ten times finer) to the digits printed, and is not the trapezoid's (18.5898 J of electric
    input, +0.0200930 J at the pump).  The rig rings at 131 kHz in its shaft (damping ratio 1.4e-8), so an oracle
    that resolves it (scipy, cvodes) takes 6e7 cycles; the refinement is the check here, and the trapezoid on
    400,000 samples approaches it too (18.62417 J of electric input against 18.62421 J)."""
    point = linearise_at("ehspcs_rig")
    text = model_report_sections(point).markdown
    t_end, printed = _printed(text, "U")
    system = point.system
    fine = simulate_open_loop(system, {"U": parse_signal("step(0, 1)")}, point.parameters,
                              OpenLoopOptions(_step_seconds(point), _step_seconds(point) / 40000))
    assert fine.t[-1] == pytest.approx(t_end, rel=1e-3)
    first = 2 + len(system.resistors)
    refined = fine.interval_energies[:, first:first + len(system.stage_powers)].sum(axis=0)
    # to one unit of the last digit printed: pump_output's -0.0284087589 J (4000 samples) lies 9e-12 J
    # from the rounding boundary -0.02840875, and the finer runs move by about that (40,000 samples -0.0284087447 J,
    # and -0.0284087573 J before the samples' energies were under the error control; 160,000: -0.0284087022 J)
    for name, value in zip(system.stage_names, refined):
        half_digit = 0.5 * 10.0 ** (np.floor(np.log10(abs(value))) - 5)
        assert abs(float(printed[name]) - value) <= 2.0 * half_digit, (name, printed[name], value)  # one unit of the last digit
    assert printed["electric_input"] != "18.5898" and printed["pump_output"] != "0.020093"


def test_the_open_loops_interval_energies_are_the_replayed_quadrature_and_close_the_balance():
    """On the rig's first 50 ms (the chambers filling from the charge line, the current rising): the logged
    interval energies of the open loop, summed, are the balance's powers integrated by sympy.lambdify on the
    stages of the replayed steps (the energy analysis' independent second way), and close the power identity
    E_in - E_out - E_R = H(t_end) - H(0) to 1e-6 of the input."""
    from types import SimpleNamespace

    from ehspcs_sym.analysis.energy_states import radau_energies
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.power_balance import balance_powers

    system = compile_model("ehspcs_rig")
    run = simulate_open_loop(system, {"U": parse_signal("step(0, 1)")}, system.graph.parameter_values,
                             OpenLoopOptions(0.05, 1e-4))
    sources = sum(1 for e in system.graph.elements if e.kind.is_source)  # then each source's own power
    assert run.interval_energies.shape == (len(run.t) - 1, 2 + len(system.resistors) + len(system.stage_powers) + sources)
    logged = run.interval_energies.sum(axis=0)
    replayed = radau_energies(system, SimpleNamespace(states=run.states, inputs=run.inputs, scenario=SimpleNamespace(h=1e-4)),
                              balance_powers(system))
    assert np.allclose(logged, replayed, rtol=1e-9, atol=1e-12 * abs(logged[0]))
    from ehspcs_sym.codegen.build import build_library

    library = build_library(system)
    stored = library.stored_energy(run.states[-1]) - library.stored_energy(run.states[0])
    supplied, absorbed, *rest = logged
    assert abs(supplied - absorbed - sum(rest[: len(system.resistors)]) - stored) < 1e-6 * supplied
