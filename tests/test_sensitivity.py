"""Sensitivities of eigenvalues and DC gains against central finite differences of the analysis."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.analysis.linear import AnalysisError, AnalysisOptions, analyse_linear
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.analysis.sensitivity import sensitivities

TEXTBOOK = Path(__file__).parent / "data" / "textbook"


def _central(model, parameter: str, quantity, relative: float = 1e-5):
    """(q(theta + h) - q(theta - h)) / 2h with h = relative * theta, q from the whole analysis."""
    values = linearise_at(model).parameters
    theta = values[parameter]
    step = relative * abs(theta)
    plus = quantity(analyse_linear(linearise_at(model, {parameter: theta + step}).numeric, AnalysisOptions(frequencies_Hz=(1.0,))))
    minus = quantity(analyse_linear(linearise_at(model, {parameter: theta - step}).numeric, AnalysisOptions(frequencies_Hz=(1.0,))))
    return (np.asarray(plus) - np.asarray(minus)) / (2 * step)


@pytest.mark.parametrize("model, parameters", [
    (TEXTBOOK / "dc_motor.toml", ["R_a", "L_a", "K_m", "J_r", "b_r"]),
    (TEXTBOOK / "rlc.toml", ["R", "L", "C"]),
    (TEXTBOOK / "msd.toml", ["m", "k", "b"]),
])
def test_eigenvalue_and_dc_gain_derivatives_match_central_differences(model, parameters):
    result = sensitivities(model, parameters)
    eigenvalues = np.array([m.eigenvalue for m in result.modes])
    for name in parameters:
        symbolic = np.array([m.derivatives[name] for m in result.modes])
        numeric = _central(model, name, lambda a: [m.eigenvalue for m in a.modes])
        scale = np.abs(eigenvalues).max() / result.values[name]
        assert np.abs(symbolic - numeric).max() <= 1e-6 * scale, name


@pytest.mark.parametrize("model, output, parameter", [
    (TEXTBOOK / "dc_motor.toml", "omega", "K_m"),
    (TEXTBOOK / "dc_motor.toml", "current", "R_a"),
    (TEXTBOOK / "msd.toml", "position", "k"),
    (None, "v", "R_w"),
])
def test_dc_gain_derivative_matches_central_differences(model, output, parameter):
    """Including the paper model, whose A is singular (Drazin inverse)."""
    result = sensitivities(model, [parameter])
    gain = next(g for g in result.dc_gain if g.output == output and g.input == linearise_at(model).numeric.inputs[0])
    values = linearise_at(model).parameters
    theta, step = values[parameter], 1e-5 * abs(values[parameter])

    def dc(value):
        numeric = linearise_at(model, {parameter: value}).numeric
        return analyse_linear(numeric, AnalysisOptions(frequencies_Hz=(1.0,), output=output)).dc_gain

    numeric = (dc(theta + step) - dc(theta - step)) / (2 * step)
    assert gain.derivatives[parameter] == pytest.approx(numeric, rel=1e-6, abs=1e-12 * abs(gain.dc_gain) / abs(theta))
    assert gain.normalised[parameter] == pytest.approx(theta * numeric / gain.dc_gain, rel=1e-6)


def test_paper_model_eigenvalue_sensitivities_match_central_differences():
    """The stiff EHSPCS: simple eigenvalues from -1.97 to -2.9e6 and the shaft pair, w.r.t. the shaft compliance."""
    name = next(p for p in linearise_at(None).system.parameters if p in ("C_k", "shaft_C_k"))
    result = sensitivities(None, [name], of=["modes"])
    numeric = _central(None, name, lambda a: [m.eigenvalue for m in a.modes])
    for mode, fd in zip(result.modes, numeric):
        if mode.eigenvalue != 0:
            assert abs(mode.derivatives[name] - fd) <= 1e-5 * abs(mode.eigenvalue) / result.values[name] + 1e-9 * abs(fd)


def test_cli_sensitivity_json_and_bad_names(capsys, tmp_path):
    from ehspcs_sym.cli import main

    assert main(["sensitivity", str(TEXTBOOK / "rlc.toml"), "--wrt", "R,C", "--json", "--plot", str(tmp_path / "t.png")]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"parameters", "modes", "dc_gain"} and data["parameters"] == {"R": 10.0, "C": 1e-3}
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sensitivity", str(TEXTBOOK / "rlc.toml"), "--wrt", "Rr"]) == 2
    assert "did you mean 'R'" in capsys.readouterr().err
    assert main(["sensitivity", str(TEXTBOOK / "rlc.toml"), "--wrt", "R", "--of", "mode"]) == 2
    assert "did you mean 'modes'" in capsys.readouterr().err
    with pytest.raises(AnalysisError, match="energy"):
        sensitivities(TEXTBOOK / "rlc.toml", ["R"], of=["energy"])


def _numpy_stage_energies(system, space, values, inputs, h):
    """The same quantity computed independently: scipy's exact ZOH transition stepped in numpy and
    the trapezoidal rule on sympy-lambdified stage powers, the input held over each sample."""
    import sympy

    from ehspcs_sym.graph import make_symbol
    from ehspcs_sym.simulate.integrators import zero_order_hold

    phi, gamma = zero_order_hold(space.numeric(values), h)
    states = np.zeros((len(inputs), len(system.states)))
    for k in range(len(inputs) - 1):
        states[k + 1] = phi @ states[k] + gamma @ inputs[k]
    numbers = {make_symbol(n): v for n, v in values.items()}
    power = sympy.lambdify([*system.state_symbols, *system.input_symbols],
                           [p.xreplace(numbers) for p in system.stage_powers], "numpy")
    left = np.array(np.broadcast_arrays(*power(*states[:-1].T, *inputs[:-1].T)))
    right = np.array(np.broadcast_arrays(*power(*states[1:].T, *inputs[:-1].T)))
    return h / 2 * (left + right).sum(axis=1)


def test_scenario_energy_sensitivities_by_casadi_ad_match_central_differences():
    """Hold at 1 kN for 0.03 s under the closed loop, inputs then frozen: CasADi AD of the stage
    energies against central differences of the independent numpy computation."""
    from ehspcs_sym.analysis.scenario_sensitivity import scenario_sensitivities
    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import scenario

    point = linearise_at(None)
    chosen = scenario("hold").with_options(t_end=0.03, load=1000.0)
    inputs = simulate(point.system, chosen).inputs
    wrt = ["R_w", "R_p"]
    values = dict(point.parameters)
    stages = scenario_sensitivities(point.system, point.space, values, wrt, inputs, chosen.h)
    nominal = _numpy_stage_energies(point.system, point.space, values, inputs, chosen.h)
    for stage, expected in zip(stages, nominal):
        assert stage.energy_J == pytest.approx(expected, rel=1e-9, abs=1e-12 * abs(nominal[0]))
    for name in wrt:
        step = 1e-5 * values[name]
        plus = _numpy_stage_energies(point.system, point.space, {**values, name: values[name] + step}, inputs, chosen.h)
        minus = _numpy_stage_energies(point.system, point.space, {**values, name: values[name] - step}, inputs, chosen.h)
        central = (plus - minus) / (2 * step)
        for stage, fd in zip(stages, central):
            scale = abs(nominal[0]) / values[name]
            assert stage.d_energy[name] == pytest.approx(fd, rel=1e-6, abs=1e-8 * scale), (stage.name, name)
        ratio = (plus / plus[0] - minus / minus[0]) / (2 * step)
        for stage, fd in zip(stages, ratio):
            assert stage.d_efficiency[name] == pytest.approx(fd, rel=1e-4, abs=1e-9 / values[name])  # FD of a ratio: cancellation
