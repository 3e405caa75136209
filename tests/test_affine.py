"""Affine models (constant sources, output offsets): never the exact hold of A, B, C, D, which drops the constants.

The oracles: closed forms (a capacitor charged through a resistor by a constant
source), scipy's Radau at rtol 1e-10 on hand-written equations, and the exact
affine zero-order hold ``x+ = Phi x + Gamma u + c_d`` with ``c_d`` from the
block exponential of ``[[A, B, c], [0, 0, 0]]`` (the constant held as an input
at 1), written here in numpy.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from ehspcs_sym.analysis.energy import analyse
from ehspcs_sym.cli import main
from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.affine import AffineModelError, constant_terms, plant_integrator
from ehspcs_sym.simulate.controllers import python_closed_loop
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.run import SimulateOptions, simulate
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.simulate.signals import parse_signal
from ehspcs_sym.statespace import linearise
from tests.conftest import compile_text

DATA = Path(__file__).parent / "data" / "affine"
TEXTBOOK = Path(__file__).parent / "data" / "textbook"


def _affine_hold(numeric, constant: np.ndarray, h: float):
    """``(Phi, Gamma, c_d)`` of the exact hold with the constant rate ``c`` as an input held at 1."""
    n, m = numeric.B.shape
    block = np.zeros((n + m + 1, n + m + 1))
    block[:n, :n], block[:n, n:n + m], block[:n, -1] = numeric.A, numeric.B, constant
    transition = expm(block * h)
    return transition[:n, :n], transition[:n, n:n + m], transition[:n, -1]


def _offsets_only() -> str:
    """The RLC of ``rlc_e0.toml`` without its constant source: only the outputs have constant terms."""
    text = (DATA / "rlc_e0.toml").read_text()
    return text.replace('"E0 -> j", ', "").replace('E0 = { kind = "Se", value = "V0" }\n', "").replace("V0 = 2.0\n", "")


def test_constant_terms_name_the_sources_and_offsets():
    """f(0, 0) and g(0, 0) symbolically: the RLC's constant source and output offsets, the gravity component on the
    paper's model; none in the paper's model or the textbook RLC, which keep the exact hold."""
    terms = constant_terms(compile_model(DATA / "rlc_e0.toml"))
    assert terms.affine and [(n, str(v)) for n, v in terms.rates] == [("p_L", "V0")]
    assert terms.describe() == "source E0 (V0), output voff (3/2), output vpar (R)"
    offsets = constant_terms(compile_text(_offsets_only()))
    assert not offsets.rates and offsets.describe() == "output voff (3/2), output vpar (R)"
    vertical = compile_model(DATA / "vert.toml")
    weight = constant_terms(vertical)
    assert weight.describe() == "source load_weight (load_M*load_g)" and [n for n, _ in weight.rates] == ["P4"]
    assert plant_integrator("auto", linearise(vertical).linear, lambda: weight) == "radau"
    with pytest.raises(AffineModelError, match=r"load_weight .*use --integrator radau"):
        plant_integrator("zoh", True, lambda: weight)
    for plain in (compile_model(), compile_model(TEXTBOOK / "rlc.toml")):
        assert not constant_terms(plain).affine
        assert plant_integrator("auto", True, lambda: constant_terms(plain)) == "zoh"


def test_constant_source_charges_the_capacitor():
    """RLC with E = 0 and a constant 2 V source: auto takes Radau and agrees with scipy Radau (rtol 1e-10) on the
    hand equations dp/dt = V0 - R p/L - q/C, dq/dt = p/L; the capacitor charges to 2 V (the exact hold gave 0)."""
    system = compile_model(DATA / "rlc_e0.toml")
    values = system.graph.parameter_values
    run = simulate_open_loop(system, {"E": parse_signal("0")}, values, OpenLoopOptions(1.0, 1e-3))
    assert run.integrator == "radau"
    R, L, C, V0 = (values[k] for k in ("R", "L", "C", "V0"))
    oracle = solve_ivp(lambda t, x: [V0 - R * x[0] / L - x[1] / C, x[0] / L], (0, 1), [0.0, 0.0], method="Radau",
                       t_eval=run.t, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(run.output("vc"), oracle.y[1] / C, rtol=0, atol=1e-7 * V0)
    np.testing.assert_allclose(run.output("i"), oracle.y[0] / L, rtol=0, atol=1e-7 * V0 / R)
    assert abs(run.output("vc")[-1] - V0) < 1e-3 * V0
    with pytest.raises(AffineModelError, match=r"source E0 \(V0\).*use --integrator radau"):
        simulate_open_loop(system, {"E": parse_signal("0")}, values, OpenLoopOptions(1.0, 1e-3, "zoh"))


def test_constant_flow_source_closed_form():
    """Two capacitors on a node with a constant flow Q0 and a resistor: p = Q0 R (1 - exp(-t/(R (C0 + C1))))."""
    system = compile_model(DATA / "twoC_q0.toml")
    run = simulate_open_loop(system, {}, system.graph.parameter_values, OpenLoopOptions(20.0, 0.05))
    assert run.integrator == "radau"
    expected = 2.0 * (1 - np.exp(-run.t / 8.0))
    np.testing.assert_allclose(run.output("p"), expected, rtol=0, atol=1e-8)
    assert run.output("p")[-1] == pytest.approx(1.83583, abs=1e-5)


def test_output_offsets_are_kept(capsys):
    """voff = e(C1) + 1.5 and vpar = e(C1) + R keep their constants at every sample; zoh is refused in one line."""
    system = compile_model(DATA / "rlc_e0.toml")
    values = system.graph.parameter_values
    run = simulate_open_loop(system, {"E": parse_signal("step(0, 1)")}, values, OpenLoopOptions(0.05, 1e-3))
    assert run.integrator == "radau"
    np.testing.assert_allclose(run.output("voff") - run.output("vc"), 1.5, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.output("vpar") - run.output("vc"), values["R"], rtol=0, atol=1e-12)
    assert main(["simulate", str(DATA / "rlc_e0.toml"), "--input", "E=1", "--t-end", "0.01", "--h", "1e-3", "--integrator", "zoh"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert "(source E0 (V0), output voff (3/2), output vpar (R)); use --integrator radau" in err


@pytest.fixture(scope="module")
def weighted_screw():
    return compile_model(DATA / "motor_g.toml")


def test_closed_loop_carries_the_weight(weighted_screw):
    """The screw drive holding a 50 N weight in closed loop (hold, no load): it starts held still, the current
    whose torque carries the weight through the lead (K_t i = Fg lead, lead in m/rad) and the states at rest
    (the compiled f is 0 there); the C loop (auto: Radau) follows the Python controller on the exact affine hold
    to 1e-6 of the largest state over a step of the command too; an explicit zoh is refused."""
    system = weighted_screw
    values = system.graph.parameter_values
    library = build_library(system)
    hold = simulate(system, scenario("hold").with_options(load=0.0, t_end=0.3), SimulateOptions())
    assert hold.integrator == "radau"
    held_current = values["Fg"] * values["lead"] / values["K_t"]
    assert hold.output("i")[0] == pytest.approx(held_current, rel=1e-9) and hold.output("i")[-1] == pytest.approx(held_current, rel=1e-9)
    assert np.abs(library.rhs(hold.states[0], hold.inputs[0])).max() < 1e-9 * np.abs(library.rhs(hold.states[0], 0 * hold.inputs[0])).max()
    chosen = scenario("step").with_options(t_end=0.9)
    trajectory = simulate(system, chosen, SimulateOptions())
    numeric = linearise(system).numeric(values)
    constant = library.rhs(np.zeros(len(system.states)), np.zeros(len(system.inputs)))
    phi, gamma, c_d = _affine_hold(numeric, constant, chosen.h)
    oracle = python_closed_loop(system, numeric, trajectory.design, chosen, lambda x, u: phi @ x + gamma @ u + c_d,
                                start=trajectory.states[0])
    scale = np.abs(oracle).max(axis=0)
    assert np.all(np.abs(trajectory.states - oracle) <= 1e-6 * scale)
    with pytest.raises(AffineModelError, match=r"source Wg \(Fg\)"):
        simulate(system, chosen, SimulateOptions(integrator="zoh"))


def test_energy_of_a_held_weight(weighted_screw):
    """energy of the hold with load 0 (2 s): holding the weight still costs the copper loss R_a i^2 t with
    K_t i = Fg lead, about 0.0127 J (the exact hold gave 0 J); nothing else dissipates, nothing is stored;
    the balance closes."""
    system = weighted_screw
    values = system.graph.parameter_values
    chosen = scenario("hold").with_options(load=0.0)
    trajectory = simulate(system, chosen, SimulateOptions())
    report = analyse(system, trajectory, linearise(system).numeric(values))
    assert report.integration == "radau" and abs(report.balance_residual) < 1e-9
    copper = values["R_a"] * (values["Fg"] * values["lead"] / values["K_t"]) ** 2 * chosen.t_end
    assert report.energy_dissipated_J == pytest.approx(copper, rel=1e-9) and copper == pytest.approx(0.0127, rel=3e-3)
    assert report.energy_in_J == pytest.approx(copper, rel=1e-9) and abs(report.stored_change_J) < 1e-12 * copper


def test_scenario_sensitivity_refuses_an_affine_model(weighted_screw):
    """The differentiated closed loop is the exact hold of A, B: refused for a model with a constant source."""
    from ehspcs_sym.analysis.linear import AnalysisError
    from ehspcs_sym.analysis.scenario_sensitivity import run_scenario_sensitivities

    system = weighted_screw
    with pytest.raises(AnalysisError, match=r"source Wg \(Fg\)"):
        run_scenario_sensitivities(system, linearise(system), dict(system.graph.parameter_values), ["R_a"], "step", t_end=0.01)


def test_a_stage_that_is_not_quadratic_leaves_the_balance_exact():
    """The screw drive with three more stages, abs(U i), f(jm)^3 and f(jm): the balance keeps its exact integral (the
    numbers of the same model without them, to the last bit: it moved 2.8e-4 when the whole report fell back to the
    trapezoid); abs(U i) equals the exact U i where U i keeps its sign; the integral of f(jm) is the screw position
    over the lead (the spring's state x); f(jm)^3 agrees with the Radau plant's own quadrature to 1e-10."""
    staged = compile_model(DATA / "motor_stages.toml")
    plain = compile_text((DATA / "motor_stages.toml").read_text().split("absel = ")[0])
    chosen = scenario("step").with_options(t_end=1.0)
    trajectory = simulate(staged, chosen, SimulateOptions())  # the extra stages change nothing of the run
    assert trajectory.integrator == "zoh"
    base, report = (analyse(system, trajectory, linearise(system).numeric(system.graph.parameter_values)) for system in (plain, staged))
    assert report.integration == "exact" and abs(report.balance_residual) < 1e-11
    for key in ("energy_in_J", "energy_out_J", "energy_dissipated_J", "stored_change_J", "balance_residual"):
        assert getattr(report, key) == getattr(base, key)
    stages = {s.name: s for s in report.stages}
    assert [stages[n].integration for n in ("electric", "absel", "cube", "lin")] == ["exact", *["gauss-legendre"] * 3]
    assert stages["absel"].energy_J == pytest.approx(stages["electric"].energy_J, rel=1e-12)
    values = staged.graph.parameter_values
    assert stages["lin"].energy_J == pytest.approx(trajectory.output("x")[-1] / values["lead"], rel=1e-11)
    radau = simulate(staged, chosen, SimulateOptions(integrator="radau"))
    by_radau = {s.name: s for s in analyse(staged, radau, linearise(staged).numeric(values)).stages}
    assert by_radau["cube"].integration == "radau"
    assert stages["cube"].energy_J == pytest.approx(by_radau["cube"].energy_J, rel=1e-10)  # 5e-15 measured
