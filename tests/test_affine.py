"""Affine models (constant sources, output offsets) on the exact zero-order hold with their constants.

``dx/dt = A x + B u + c``, ``y = C x + D u + d``: the hold takes ``c`` as one more
input held at 1 (``x+ = Phi x + Gamma u + c_h``) and adds ``d`` to the outputs.
The oracles: closed forms (a capacitor charged through a resistor by a constant
2 V source, a mass on a spring and damper under gravity, a held weight's copper
loss), scipy's Radau at rtol 1e-10 on hand-written equations, the generated
Radau step, and the exact affine hold written here in numpy from an unbalanced
``expm([[A, B, c], [0, 0, 0]] h)``.  The hold of ``A, B, C, D`` alone (the code
before the constants were carried) gives 0 V, 0 m and 0 J on these models.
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
from ehspcs_sym.errors import EhspcsError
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

WEIGHTED_CUBIC_DAMPER = """
format = "ehspcs-bondgraph/1"
name = "cubic_weight"
bonds = ["S -> j", "W -> j", "j -> m", "j -> d"]
[parameters]
m = 2.0
c = 3.0
W0 = 5.0
[inputs]
F = {}
[elements]
S = { kind = "Se", input = "F" }
W = { kind = "Se", value = "W0" }
j = { kind = "1" }
m = { kind = "I", value = "m", state = "p" }
d = { kind = "R", effort = "c*f(d) + f(d)**3" }
[outputs]
v = "f(j)"
"""


def _affine_hold(numeric, constant: np.ndarray, h: float):
    """``(Phi, Gamma, c_h)`` of the exact hold with the constant rate ``c`` as an input held at 1 (plain expm)."""
    n, m = numeric.B.shape
    block = np.zeros((n + m + 1, n + m + 1))
    block[:n, :n], block[:n, n:n + m], block[:n, -1] = numeric.A, numeric.B, constant
    transition = expm(block * h)
    return transition[:n, :n], transition[:n, n:n + m], transition[:n, -1]


def test_constant_terms_are_found_symbolically_and_evaluated():
    """f(0, 0) and g(0, 0) symbolically (the RLC's source and output offsets, the gravity component), evaluated at
    other values than the defaults; auto keeps the exact hold for a linear affine model and takes Radau for a
    nonlinear one with a constant source; a constant that is not finite at the values is refused in one line."""
    rlc = compile_model(DATA / "rlc_e0.toml")
    terms = constant_terms(rlc)
    assert terms.describe() == "source E0 (V0), output voff (3/2), output vpar (R)"
    vectors = terms.at(rlc, {**rlc.graph.parameter_values, "V0": 7.0, "R": 3.0})
    assert vectors.rates.tolist() == [7.0, 0.0, 0.0] and vectors.outputs.tolist() == [0.0, 0.0, 1.5, 3.0]
    vertical = compile_model(DATA / "vert.toml")
    weight = constant_terms(vertical)
    assert weight.describe() == "source load_weight (load_M*load_g)" and [n for n, _ in weight.rates] == ["P4"]
    assert plant_integrator("auto", linearise(vertical).linear) == "zoh"
    nonlinear = compile_text(WEIGHTED_CUBIC_DAMPER)
    assert constant_terms(nonlinear).affine and plant_integrator("auto", linearise(nonlinear).linear) == "radau"
    with pytest.raises(EhspcsError, match="needs a linear model"):
        simulate_open_loop(nonlinear, {}, nonlinear.graph.parameter_values, OpenLoopOptions(0.5, 1e-2, "zoh"))
    for plain in (compile_model(), compile_model(TEXTBOOK / "rlc.toml")):
        assert not constant_terms(plain).affine
    divided = compile_text((DATA / "rlc_e0.toml").read_text().replace('value = "V0"', 'value = "1/V0"'))
    with pytest.raises(AffineModelError, match="not a finite real number"):
        constant_terms(divided).at(divided, {**divided.graph.parameter_values, "V0": 0.0})


def test_generated_functions_carry_the_constants():
    """The generated C (rhs, outputs, the Radau <prefix>_step the FMU takes) and the CasADi functions hold c and d
    themselves, at values given at run time: f(0, 0) and g(0, 0) equal ConstantTerms.at, and one Radau sample from
    the zero state equals the exact hold's c_h to the step's tolerance (1e-8)."""
    from ehspcs_sym.codegen.casadi_functions import casadi_functions
    from ehspcs_sym.simulate.integrators import affine_hold

    system = compile_model(DATA / "rlc_e0.toml")
    values = {**system.graph.parameter_values, "V0": 7.0, "R": 3.0}
    vectors = constant_terms(system).at(system, values)
    zero_x, zero_u = np.zeros(len(system.states)), np.zeros(len(system.inputs))
    functions = {f.name(): f for f in casadi_functions(system, "rlc")}
    p = [values[n] for n in system.parameters]
    assert np.array(functions["rlc_casadi_rhs"](zero_x, zero_u, p)).ravel().tolist() == vectors.rates.tolist()
    assert np.array(functions["rlc_casadi_outputs"](zero_x, zero_u, p)).ravel().tolist() == vectors.outputs.tolist()
    library = build_library(system)
    library.set_parameters(**values)
    assert library.rhs(zero_x, zero_u).tolist() == vectors.rates.tolist() == [7.0, 0.0, 0.0]
    assert library.outputs(zero_x, zero_u).tolist() == vectors.outputs.tolist() == [0.0, 0.0, 1.5, 3.0]
    _, _, c_h = affine_hold(linearise(system).numeric(values), vectors.rates, 1e-3)
    np.testing.assert_allclose(library.sample(zero_x, zero_u, 1e-3)[0], c_h, rtol=1e-8, atol=0)  # 1.0e-9 measured


def test_the_fmu_carries_the_constant_source(tmp_path):
    """The FMU (co-simulation on the generated Radau step) of the RC charged by a constant source, its V0 set to 5 V
    through the FMU: v = V0 (1 - exp(-t/(R C))) at its output samples, to the step's tolerance."""
    from fmpy import simulate_fmu
    from fmpy.validation import validate_fmu

    path = tmp_path / "rc_v0.fmu"
    assert main(["fmu", str(DATA / "rc_v0.toml"), "--out", str(path)]) == 0
    assert validate_fmu(str(path)) == []
    values = compile_model(DATA / "rc_v0.toml").graph.parameter_values
    result = simulate_fmu(str(path), fmi_type="CoSimulation", stop_time=1.0, output_interval=1e-2,
                          start_values={"V0": 5.0}, output=["v"])
    expected = 5.0 * (1 - np.exp(-result["time"] / (values["R"] * values["C"])))
    np.testing.assert_allclose(result["v"], expected, rtol=0, atol=1e-9 * 5.0)  # 8.9e-15 V measured
    assert result["v"][-1] == pytest.approx(5.0 * (1 - np.exp(-5.0)), rel=1e-6)


def test_capacitor_charged_by_a_constant_source_closed_form():
    """RC with a constant source: v = V0 (1 - exp(-t/(R C))), i = V0/R exp(-t/(R C)) at every sample to rounding,
    at the default 2 V and at 5 V given at run time."""
    system = compile_model(DATA / "rc_v0.toml")
    values = system.graph.parameter_values
    tau = values["R"] * values["C"]
    for volts in (2.0, 5.0):
        run = simulate_open_loop(system, {}, {**values, "V0": volts}, OpenLoopOptions(1.0, 1e-3))
        assert run.integrator == "zoh"
        np.testing.assert_allclose(run.output("v"), volts * (1 - np.exp(-run.t / tau)), rtol=0, atol=1e-13 * volts)
        np.testing.assert_allclose(run.output("i"), volts / values["R"] * np.exp(-run.t / tau), rtol=0, atol=1e-16 * volts)


def test_mass_on_a_spring_under_gravity():
    """m x'' = -m g - b x' - k x from rest: the damped response x = x_inf (1 - exp(-z w t) (cos(w_d t) +
    z w / w_d sin(w_d t))) settling at x_inf = -m g / k, at every sample to rounding; scipy Radau agrees."""
    system = compile_model(DATA / "spring_g.toml")
    values = system.graph.parameter_values
    m, b, k, g = (values[n] for n in ("m", "b", "k", "g"))
    run = simulate_open_loop(system, {"F": parse_signal("0")}, values, OpenLoopOptions(20.0, 1e-2, "zoh"))
    natural, damping = np.sqrt(k / m), b / (2 * np.sqrt(k * m))
    damped, settled = natural * np.sqrt(1 - damping**2), -m * g / k
    t = run.t
    expected = settled * (1 - np.exp(-damping * natural * t) * (np.cos(damped * t) + damping * natural / damped * np.sin(damped * t)))
    np.testing.assert_allclose(run.output("x"), expected, rtol=0, atol=1e-14)
    assert run.output("x")[-1] == pytest.approx(settled, rel=1e-8) and settled == pytest.approx(-0.0981)
    oracle = solve_ivp(lambda _, z: [-m * g - b * z[0] / m - k * z[1], z[0] / m], (0, 2), [0.0, 0.0], method="Radau",
                       t_eval=t[:201], rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(run.output("v")[:201], oracle.y[0] / m, rtol=0, atol=1e-8)


def test_rlc_with_offsets_against_scipy_radau(capsys):
    """RLC with E = 0, a constant 2 V source and outputs with constant terms: auto takes the exact hold and agrees
    with scipy Radau (rtol 1e-10) on dp/dt = V0 - R p/L - q/C, dq/dt = p/L; voff = e(C1) + 1.5 and
    vpar = e(C1) + R keep their constants at every sample, also as simulate --integrator zoh prints them."""
    system = compile_model(DATA / "rlc_e0.toml")
    values = system.graph.parameter_values
    run = simulate_open_loop(system, {"E": parse_signal("0")}, values, OpenLoopOptions(1.0, 1e-3))
    assert run.integrator == "zoh"
    R, L, C, V0 = (values[k] for k in ("R", "L", "C", "V0"))
    oracle = solve_ivp(lambda t, x: [V0 - R * x[0] / L - x[1] / C, x[0] / L], (0, 1), [0.0, 0.0], method="Radau",
                       t_eval=run.t, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(run.output("vc"), oracle.y[1] / C, rtol=0, atol=1e-8 * V0)
    np.testing.assert_allclose(run.output("i"), oracle.y[0] / L, rtol=0, atol=1e-8 * V0 / R)
    np.testing.assert_allclose(run.output("voff") - run.output("vc"), 1.5, rtol=0, atol=1e-12)
    np.testing.assert_allclose(run.output("vpar") - run.output("vc"), R, rtol=0, atol=1e-12)
    assert main(["simulate", str(DATA / "rlc_e0.toml"), "--input", "E=0", "--t-end", "1", "--h", "1e-3", "--integrator", "zoh"]) == 0
    out, err = capsys.readouterr()
    assert "zoh plant" in out and f"voff = {run.output('voff')[-1]:.6g}" in out and "voff = 3.4" in out


def test_paper_model_with_gravity_open_loop():
    """The built-in model with the library's gravity load (100 kg) and no voltage: the piston sinks to
    x = -7.87 mm at 0.05 s (as measured on the Radau step), the exact hold equal to the generated Radau to 1e-9."""
    system = compile_model(DATA / "vert.toml")
    values = system.graph.parameter_values
    zoh, radau = (simulate_open_loop(system, {"U": parse_signal("0")}, values, OpenLoopOptions(0.05, 1e-4, i))
                  for i in ("zoh", "radau"))
    assert (zoh.integrator, radau.integrator) == ("zoh", "radau")
    assert zoh.output("x")[-1] == pytest.approx(radau.output("x")[-1], rel=1e-9)
    assert zoh.output("v")[-1] == pytest.approx(radau.output("v")[-1], rel=1e-9)
    assert zoh.output("x")[-1] == pytest.approx(-7.872e-3, abs=1e-6)


@pytest.fixture(scope="module")
def weighted_screw():
    return compile_model(DATA / "motor_g.toml")


def test_closed_loop_carries_the_weight(weighted_screw):
    """The screw drive holding a 50 N weight in closed loop: auto takes the exact hold with its constant; held
    still from the start by the current whose torque carries the weight (K_t i = Fg lead); over a step of the
    command the C loop equals the Python controller on the numpy affine hold to 1e-9 and the Radau loop to 1e-7
    of each state's range."""
    system = weighted_screw
    values = system.graph.parameter_values
    hold = simulate(system, scenario("hold").with_options(load=0.0, t_end=0.3), SimulateOptions())
    assert hold.integrator == "zoh"
    held_current = values["Fg"] * values["lead"] / values["K_t"]
    assert hold.output("i")[0] == pytest.approx(held_current, rel=1e-9) and hold.output("i")[-1] == pytest.approx(held_current, rel=1e-9)
    assert np.abs(hold.output("x")).max() < 1e-12
    chosen = scenario("step").with_options(t_end=0.9)
    trajectory = simulate(system, chosen, SimulateOptions(integrator="zoh"))
    numeric = linearise(system).numeric(values)
    constant = build_library(system).rhs(np.zeros(len(system.states)), np.zeros(len(system.inputs)))
    phi, gamma, c_h = _affine_hold(numeric, constant, chosen.h)
    oracle = python_closed_loop(system, numeric, trajectory.design, chosen, lambda x, u: phi @ x + gamma @ u + c_h,
                                start=trajectory.states[0])
    scale = np.abs(oracle).max(axis=0)
    assert np.all(np.abs(trajectory.states - oracle) <= 1e-9 * scale)
    radau = simulate(system, chosen, SimulateOptions(integrator="radau"))
    assert np.all(np.abs(trajectory.states - radau.states) <= 1e-7 * scale)


def test_the_loops_of_the_generated_c_add_the_offset(weighted_screw, tmp_path):
    """The register loop (simulate's) and the general loop (rendered without it) take c_h from the loop settings
    and give the same bits; without it (the transition of A, B alone) the piston moves."""
    from ehspcs_sym.codegen import loop_context
    from ehspcs_sym.codegen.build import CompiledModel, compile_shared
    from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library

    system = weighted_screw
    chosen = scenario("hold").with_options(load=0.0, t_end=0.05)
    trajectory = simulate(system, chosen, SimulateOptions())
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(loop_context, "REGISTER_LIMIT", 0)
        sources = render_library(system, CLibraryOptions(system.graph.name, "test"))
    assert "_register_loop(" not in sources[f"{system.graph.name}_loop.c"]
    general = CompiledModel(system, compile_shared(sources, tmp_path / f"lib{system.graph.name}.so"), system.graph.name)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    transition = _affine_hold(numeric, trajectory.constants.rates, chosen.h)
    x_index = system.output_names.index("x")
    runs = []
    for model in (build_library(system), general):
        for kept in (transition, transition[:2]):
            loop = model.closed_loop(trajectory.design, kept)
            x = trajectory.states[0].copy()
            runs.append((*loop.run(x, chosen.command(), chosen.loads()), x, bytes(loop.state)))
    for a, b in zip(runs[0], runs[2]):
        assert (a.tobytes() if isinstance(a, np.ndarray) else a) == (b.tobytes() if isinstance(b, np.ndarray) else b)
    assert np.abs(trajectory.states - runs[0][0]).max() <= 1e-15 * np.abs(trajectory.states).max()  # simulate's c_h
    assert np.abs(runs[0][2][:, x_index]).max() < 1e-12
    assert abs(runs[1][2][-1, x_index]) > 1e-5 and abs(runs[3][2][-1, x_index]) > 1e-5  # held for a weight not there


def test_energy_of_a_held_weight(weighted_screw):
    """energy of the hold with load 0 (2 s) on the exact hold: holding the weight still costs the copper loss
    R_a i^2 t with K_t i = Fg lead, about 0.0127 J (0 J without the constant); nothing else, the balance closes to
    rounding; the step's energies equal the Radau loop's own quadrature to 1e-9."""
    system = weighted_screw
    values = system.graph.parameter_values
    numeric = linearise(system).numeric(values)
    report = analyse(system, simulate(system, scenario("hold").with_options(load=0.0), SimulateOptions()), numeric)
    assert report.integration == "exact" and abs(report.balance_residual) < 1e-12
    copper = values["R_a"] * (values["Fg"] * values["lead"] / values["K_t"]) ** 2 * 2.0
    assert report.energy_dissipated_J == pytest.approx(copper, rel=1e-9) and copper == pytest.approx(0.0127, rel=3e-3)
    assert report.energy_in_J == pytest.approx(copper, rel=1e-9) and abs(report.stored_change_J) < 1e-12 * copper
    chosen = scenario("step").with_options(t_end=1.0)
    exact, radau = (analyse(system, simulate(system, chosen, SimulateOptions(integrator=i)), numeric) for i in ("zoh", "radau"))
    assert exact.integration == "exact" and abs(exact.balance_residual) < 1e-12
    for key in ("energy_in_J", "energy_out_J", "energy_dissipated_J", "stored_change_J"):
        assert getattr(exact, key) == pytest.approx(getattr(radau, key), rel=1e-9)


def test_energy_of_the_paper_model_with_gravity():
    """The built-in model with the gravity load, stepping +3 mm (1 s): the exact energies close the balance to 1e-8
    (the constant source's power a cross term with the held 1) and equal the Radau loop's to 1e-8."""
    system = compile_model(DATA / "vert.toml")
    numeric = linearise(system).numeric(system.graph.parameter_values)
    chosen = scenario("step").with_options(t_end=1.0)
    exact, radau = (analyse(system, simulate(system, chosen, SimulateOptions(integrator=i)), numeric) for i in ("auto", "radau"))
    assert exact.integration == "exact" and abs(exact.balance_residual) < 1e-8
    for key in ("energy_in_J", "energy_dissipated_J", "stored_change_J"):
        assert getattr(exact, key) == pytest.approx(getattr(radau, key), rel=1e-8)


def test_scenario_sensitivities_of_an_affine_model(weighted_screw):
    """The closed loop differentiated in CasADi with the constant held at 1 and the run started at the rest state:
    the CasADi loop is the C loop to 1e-12 of each state's range (both the C loop's own (Phi, Gamma, c_h) and
    CasADi's exponential), and the stage energies' derivatives w.r.t. R_a (copper) and Fg (the weight: through
    the constant, the rest state and its voltage) equal central differences of the energy --set code path to 1e-5."""
    from ehspcs_sym.analysis.casadi_loop import DesignVector, closed_loop_graph
    from ehspcs_sym.analysis.scenario_sensitivity import LoopSettings, closed_loop_sensitivities, start_state
    from ehspcs_sym.pipeline import with_parameter_values
    from ehspcs_sym.simulate.integrators import affine_hold
    from ehspcs_sym.simulate.run import prepare_plant
    from ehspcs_sym.simulate.scenarios import Scenario

    system = weighted_screw
    space, plant = linearise(system), prepare_plant(system)
    short = Scenario("short step", "3 mm at 10 ms", t_end=0.06, x_step=3e-3, t_step=0.01)
    values = dict(system.graph.parameter_values)

    def energy_run(at):
        valued = with_parameter_values(system, at)
        trajectory = simulate(valued, short, SimulateOptions(), plant)
        return trajectory, np.array([s.energy_J for s in analyse(valued, trajectory, space.numeric(at)).stages])

    trajectory, energies = energy_run(values)
    assert trajectory.integrator == "zoh"
    start = start_state(system, values, ["R_a"], LoopSettings(short))  # the rest state the C loop starts from
    assert start.x0[0] > 0 and np.abs(start.x0 - trajectory.states[0]).max() <= 1e-12 * np.abs(start.x0).max()
    n, scale = len(system.states), np.abs(trajectory.states).max(axis=0) + 1e-300
    for fixed in (affine_hold(space.numeric(values), trajectory.constants.rates, short.h), None):
        graph = closed_loop_graph(system, space, values, ["R_a"], trajectory.design, short, transition=fixed, start=start)
        z = np.array(graph.function()([values["R_a"]], DesignVector.of(trajectory.design).values)[0])
        assert np.abs(z[:n].T - trajectory.states).max(axis=0) / scale == pytest.approx(0, abs=1e-12)
    wrt = ["R_a", "Fg"]
    stages = closed_loop_sensitivities(system, space, values, wrt, LoopSettings(short))
    assert [s.energy_J for s in stages] == pytest.approx(energies, rel=1e-9, abs=1e-15)
    for name in wrt:
        step = 1e-3 * abs(values[name])
        plus, minus = (energy_run({**values, name: values[name] + sign * step})[1] for sign in (1, -1))
        for stage, central in zip(stages, (plus - minus) / (2 * step)):
            assert stage.d_energy[name] == pytest.approx(central, rel=1e-5, abs=1e-9 * abs(stages[0].d_energy[name])), (stage.name, name)
    assert stages[0].d_energy["Fg"] > 0  # a heavier weight costs more copper to hold and lift


def test_sensitivities_of_holding_a_weight_closed_form(capsys):
    """sensitivity --scenario hold --load 0 on the screw drive: the electric energy is the copper loss
    R_a (Fg lead / K_t)^2 t, so its normalised derivatives are 1 (R_a), 2 (Fg) and -2 (K_t) and its derivative
    w.r.t. R_a is (Fg lead / K_t)^2 t."""
    import json

    assert main(["sensitivity", str(DATA / "motor_g.toml"), "--wrt", "R_a,Fg,K_t", "--of", "energy", "--scenario", "hold",
                 "--load", "0", "--t-end", "0.2", "--json"]) == 0
    electric = json.loads(capsys.readouterr().out)["energy"]["stages"][0]
    values = compile_model(DATA / "motor_g.toml").graph.parameter_values
    current = values["Fg"] * values["lead"] / values["K_t"]
    assert electric["name"] == "electric" and electric["energy_J"] == pytest.approx(values["R_a"] * current**2 * 0.2, rel=1e-12)
    assert electric["normalised"] == pytest.approx({"R_a": 1.0, "Fg": 2.0, "K_t": -2.0}, rel=1e-10)
    assert electric["d_energy"]["R_a"] == pytest.approx(current**2 * 0.2, rel=1e-10)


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
