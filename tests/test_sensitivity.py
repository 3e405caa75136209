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
    assert set(data) == {"parameters", "modes", "dc_gain", "operating_point"} and data["parameters"] == {"R": 10.0, "C": 1e-3}
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["sensitivity", str(TEXTBOOK / "rlc.toml"), "--wrt", "Rr"]) == 2
    assert "did you mean 'R'" in capsys.readouterr().err
    assert main(["sensitivity", str(TEXTBOOK / "rlc.toml"), "--wrt", "R", "--of", "mode"]) == 2
    assert "did you mean 'modes'" in capsys.readouterr().err
    with pytest.raises(AnalysisError, match="energy"):
        sensitivities(TEXTBOOK / "rlc.toml", ["R"], of=["energy"])
