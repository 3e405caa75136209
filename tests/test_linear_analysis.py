"""Linear analysis of textbook models against hand derivations (modes, responses, zeros, DC gain, reduction)."""

from __future__ import annotations

import cmath
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.analysis.linear import AnalysisError, AnalysisOptions, analyse_linear, reduce_model
from ehspcs_sym.analysis.operating_point import linearise_at

TEXTBOOK = Path(__file__).parent / "data" / "textbook"
FREQUENCIES = (0.3, 7.1, 55.0, 1234.5)


def _analysis(model: str, parameters=None, **options):
    return analyse_linear(linearise_at(TEXTBOOK / model, parameters).numeric, AnalysisOptions(**options))


def _close(a: complex, b: complex, tol: float = 1e-9) -> bool:
    return abs(a - b) <= tol * max(abs(b), 1e-300)


def _quadratic_roots(a2: float, a1: float, a0: float) -> list[complex]:
    """Roots of a2 s^2 + a1 s + a0, by the quadratic formula (the hand derivation's oracle)."""
    root = cmath.sqrt(a1 * a1 - 4 * a2 * a0)
    return sorted([(-a1 - root) / (2 * a2), (-a1 + root) / (2 * a2)], key=lambda z: (abs(z), z.imag))


def _check_modes(analysis, roots):
    assert len(analysis.modes) == len(roots)
    for mode, root in zip(analysis.modes, roots):
        assert _close(mode.eigenvalue, root)
        assert math.isclose(mode.natural_frequency_Hz, abs(root) / (2 * math.pi), rel_tol=1e-9)
        assert math.isclose(mode.damping_ratio, -root.real / abs(root), rel_tol=1e-9)
        assert math.isclose(mode.time_constant_s, 1 / abs(root.real), rel_tol=1e-9)


def _check_response(analysis, transfer):
    response = analysis.frequency_response
    for f, value in zip(response.frequency_Hz, response.response):
        expected = transfer(2j * math.pi * f)
        assert _close(value, expected), (f, value, expected)
    np.testing.assert_allclose(response.magnitude, [abs(transfer(2j * math.pi * f)) for f in FREQUENCIES], rtol=1e-9)


def test_series_rlc_modes_and_response():
    """L di/dt = E - R i - q/C: s^2 LC + s RC + 1 = 0; wn = 1/sqrt(LC), zeta = (R/2) sqrt(C/L);
    u_C/E = 1/(LC s^2 + RC s + 1) (DC gain 1, no zeros); i/E = C s/(...) (a zero at 0, DC gain 0)."""
    R, L, C = 10.0, 0.5, 1e-3
    analysis = _analysis("rlc.toml", frequencies_Hz=FREQUENCIES, output="u_C")
    _check_modes(analysis, _quadratic_roots(L * C, R * C, 1.0))
    mode = analysis.modes[0]
    assert math.isclose(mode.natural_frequency_Hz, 1 / math.sqrt(L * C) / (2 * math.pi), rel_tol=1e-9)
    assert math.isclose(mode.damping_ratio, R / 2 * math.sqrt(C / L), rel_tol=1e-9)
    _check_response(analysis, lambda s: 1 / (L * C * s * s + R * C * s + 1))
    assert math.isclose(analysis.dc_gain, 1.0, rel_tol=1e-9)
    assert len(analysis.zeros) == 0
    current = _analysis("rlc.toml", frequencies_Hz=FREQUENCIES, output="i")
    _check_response(current, lambda s: C * s / (L * C * s * s + R * C * s + 1))
    assert abs(current.dc_gain) < 1e-12
    assert len(current.zeros) == 1 and abs(current.zeros[0]) < 1e-9


def test_series_rlc_other_parameter_values():
    """The same hand derivation at run-time parameter values (nothing baked in)."""
    R, L, C = 250.0, 0.02, 4e-6
    analysis = _analysis("rlc.toml", {"R": R, "L": L, "C": C}, frequencies_Hz=FREQUENCIES)
    _check_modes(analysis, _quadratic_roots(L * C, R * C, 1.0))
    _check_response(analysis, lambda s: 1 / (L * C * s * s + R * C * s + 1))


def test_mass_spring_damper():
    """m x'' + b x' + k x = F: wn = sqrt(k/m), zeta = b / (2 sqrt(k m)), x/F = 1/(m s^2 + b s + k)."""
    m, k, b = 2.0, 800.0, 6.0
    analysis = _analysis("msd.toml", frequencies_Hz=FREQUENCIES, output="position")
    _check_modes(analysis, _quadratic_roots(m, b, k))
    assert math.isclose(analysis.modes[0].natural_frequency_Hz, math.sqrt(k / m) / (2 * math.pi), rel_tol=1e-9)
    assert math.isclose(analysis.modes[0].damping_ratio, b / (2 * math.sqrt(k * m)), rel_tol=1e-9)
    _check_response(analysis, lambda s: 1 / (m * s * s + b * s + k))
    assert math.isclose(analysis.dc_gain, 1 / k, rel_tol=1e-9)
    velocity = _analysis("msd.toml", frequencies_Hz=FREQUENCIES, output="velocity")
    _check_response(velocity, lambda s: s / (m * s * s + b * s + k))


MOTOR = dict(R=1.2, L=2e-3, K=0.05, J=4e-5, b=1e-5)


def _motor_transfer(s, R, L, K, J, b):
    """omega/V = K / ((L s + R)(J s + b) + K^2)."""
    return K / ((L * s + R) * (J * s + b) + K * K)


def test_dc_motor_modes_participation_and_response():
    """(L s + R)(J s + b) + K^2 = 0; for a 2x2 A the participation of state 1 in mode i is
    p = d lambda_i / d a11 = (lambda_i - a22) / (lambda_i - lambda_other), of state 2 it is 1 - p;
    reported as |p| / (|p| + |1 - p|)."""
    R, L, K, J, b = MOTOR.values()
    analysis = _analysis("dc_motor.toml", frequencies_Hz=FREQUENCIES)
    roots = _quadratic_roots(L * J, L * b + R * J, R * b + K * K)
    _check_modes(analysis, roots)
    _check_response(analysis, lambda s: _motor_transfer(s, R, L, K, J, b))
    assert math.isclose(analysis.dc_gain, K / (R * b + K * K), rel_tol=1e-9)
    a22 = -b / J  # d(momentum)/dt = K i - b omega: the momentum row of A
    for i, mode in enumerate(analysis.modes):
        other = roots[1 - i].real
        share = (roots[i].real - a22) / (roots[i].real - other)
        assert math.isclose(mode.participation["flux"], abs(share) / (abs(share) + abs(1 - share)), rel_tol=1e-9)
        assert math.isclose(sum(mode.participation.values()), 1.0, rel_tol=1e-12)


def test_reduction_of_the_dc_motor_residualises_the_fast_mode():
    """In modal coordinates G(s) = r1/(s - l1) + r2/(s - l2) with r_i = K / (L J (l_i - l_other));
    residualising the fast mode (dz2/dt = 0) leaves G_r(s) = r1/(s - l1) - r2/l2, whose DC gain
    is G(0) exactly."""
    R, L, K, J, b = MOTOR.values()
    slow, fast = (z.real for z in _quadratic_roots(L * J, L * b + R * J, R * b + K * K))
    r_slow, r_fast = K / (L * J * (slow - fast)), K / (L * J * (fast - slow))
    reduced_transfer = lambda s: r_slow / (s - slow) - r_fast / fast  # noqa: E731
    point = linearise_at(TEXTBOOK / "dc_motor.toml")
    reduced = reduce_model(point.numeric, 1)
    assert reduced.A.shape == (1, 1) and math.isclose(reduced.A[0, 0], slow, rel_tol=1e-9)
    for f in (0.0, *FREQUENCIES):
        s = 2j * math.pi * f
        got = reduced.C[0] @ np.linalg.solve(s * np.eye(1) - reduced.A, reduced.B[:, 0]) + reduced.D[0, 0]
        assert _close(got, reduced_transfer(s))
    analysis = analyse_linear(point.numeric, AnalysisOptions(frequencies_Hz=FREQUENCIES, reduce=1))
    error = [abs(_motor_transfer(2j * math.pi * f, R, L, K, J, b) - reduced_transfer(2j * math.pi * f)) for f in FREQUENCIES]
    assert math.isclose(analysis.reduction.max_abs_error, max(error), rel_tol=1e-6)


def test_paper_model_reduction_keeps_its_dc_gain_and_slow_response():
    """The EHSPCS (two zero eigenvalues, a 131 kHz shaft mode): keeping the six slowest modes
    changes the U -> v response below 1e-6 relative up to 100 Hz; the grid is explicit."""
    point = linearise_at(None)
    grid = tuple(np.geomspace(0.01, 100, 30))
    analysis = analyse_linear(point.numeric, AnalysisOptions(frequencies_Hz=grid, reduce=6))
    assert analysis.reduction.max_rel_error < 1e-6
    zero_modes = [m for m in analysis.modes if m.eigenvalue == 0]
    assert len(zero_modes) == 2  # the piston position and the conserved total oil volume
    assert zero_modes[0].participation["x"] == pytest.approx(1.0)
    shaft = [m for m in analysis.modes if m.eigenvalue.imag > 0][0]
    assert shaft.natural_frequency_Hz == pytest.approx(1.308e5, rel=1e-3)


def test_python_control_export_has_the_model_names_and_matrices():
    import control

    import ehspcs_sym

    plant = ehspcs_sym.to_control(str(TEXTBOOK / "dc_motor.toml"), parameters={"R_a": 2.0})
    numeric = linearise_at(TEXTBOOK / "dc_motor.toml", {"R_a": 2.0}).numeric
    assert isinstance(plant, control.StateSpace)
    assert plant.state_labels == ["flux", "momentum"] and plant.input_labels == ["V"]
    assert plant.output_labels == ["omega", "current"] and plant.name == "dc_motor"
    for name in "ABCD":
        np.testing.assert_array_equal(getattr(plant, name), getattr(numeric, name))
    ours = _analysis("dc_motor.toml", {"R_a": 2.0}, frequencies_Hz=FREQUENCIES).frequency_response.response
    theirs = control.frequency_response(plant[0, 0], 2 * np.pi * np.array(FREQUENCIES)).complex
    np.testing.assert_allclose(ours, np.squeeze(theirs), rtol=1e-9)
    assert ehspcs_sym.compile_model is not None and ehspcs_sym.linearise is not None


def _cli(*args: str) -> subprocess.CompletedProcess:
    """Run ``ehspcs-gen`` in this process (stdout and stderr captured)."""
    import contextlib
    import io

    from ehspcs_sym.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code
    return subprocess.CompletedProcess(args, code, out.getvalue(), err.getvalue())


def test_analyse_runs_as_a_fresh_process():
    result = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "analyse", str(TEXTBOOK / "rlc.toml"), "--json",
                             "--freq", "7.1"], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["frequency_response"]["frequency_Hz"] == [7.1]


def test_analyse_json_has_exactly_the_contract_keys():
    result = _cli("analyse", str(TEXTBOOK / "msd.toml"), "--json", "--freq", "1,2", "--output", "velocity")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data) == {"modes", "frequency_response", "poles", "zeros", "dc_gain", "operating_point"}
    assert set(data["modes"][0]) == {"eigenvalue_re", "eigenvalue_im", "natural_frequency_Hz", "damping_ratio",
                                     "time_constant_s", "participation"}
    assert set(data["frequency_response"]) == {"input", "output", "frequency_Hz", "magnitude", "phase_deg"}
    assert data["frequency_response"]["output"] == "velocity" and data["frequency_response"]["frequency_Hz"] == [1.0, 2.0]


@pytest.mark.parametrize("args, message", [
    (("--output", "positon"), "did you mean 'position'?"),
    (("--input", "G"), "unknown input 'G'"),
    (("--freq", "1,-3"), "finite and > 0"),
    (("--freq", "1,abc"), "comma-separated"),
    (("--fmin", "0"), "0 < fmin < fmax"),
    (("--reduce", "2"), "no smaller order"),  # msd: one complex pair
])
def test_analyse_bad_input_is_one_line_exit_2(args, message):
    result = _cli("analyse", str(TEXTBOOK / "msd.toml"), *args)
    assert result.returncode == 2 and message in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and result.stdout == ""


def test_analyse_refuses_a_model_without_states(tmp_path):
    model = tmp_path / "static.toml"
    model.write_text('format = "ehspcs-bondgraph/1"\nname = "resistor_only"\nbonds = ["E -> R1"]\n[parameters]\nR = 2.0\n'
                     '[inputs]\nE = {}\n[elements]\nE = { kind = "Se", input = "E" }\nR1 = { kind = "R", value = "R" }\n'
                     '[outputs]\ni = "f(R1)"\n')
    result = _cli("analyse", str(model))
    assert result.returncode == 2 and "no states" in result.stderr


def test_analyse_plot_is_written(tmp_path):
    target = tmp_path / "bode.png"
    result = _cli("analyse", str(TEXTBOOK / "rlc.toml"), "--plot", str(target), "--points", "50")
    assert result.returncode == 0, result.stderr
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["bode.png"]


def test_nonlinear_model_at_an_operating_point(tmp_path):
    """Tank with a saturating orifice, dV/dt = Q_in - k p / sqrt(1 + p^2), p = V/C: at V0 the
    linearisation is A = -(k/C) (1 + p0^2)^(-3/2), B = 1, C_y = 1/C, so p/Q_in = (1/C) / (s - A)."""
    model = tmp_path / "tank.toml"
    model.write_text('format = "ehspcs-bondgraph/1"\nname = "tank_orifice"\nbonds = ["Q -> tank", "tank -> C1", "tank -> orifice"]\n'
                     '[parameters]\nC = 2e-3\nk = 40.0\n[inputs]\nQ_in = {}\n[elements]\nQ = { kind = "Sf", input = "Q_in" }\n'
                     'tank = { kind = "0" }\nC1 = { kind = "C", value = "C", state = "V" }\n'
                     'orifice = { kind = "R", flow = "k*e(orifice)/sqrt(1 + e(orifice)**2)" }\n[outputs]\np = "e(C1)"\n')
    C, k, V0 = 2e-3, 40.0, 3e-3
    p0 = V0 / C
    pole = -(k / C) * (1 + p0 * p0) ** -1.5
    analysis = analyse_linear(linearise_at(model, at={"V": V0}).numeric, AnalysisOptions(frequencies_Hz=FREQUENCIES))
    assert _close(analysis.modes[0].eigenvalue, pole)
    _check_response(analysis, lambda s: (1 / C) / (s - pole))
    assert math.isclose(analysis.dc_gain, -1 / (C * pole), rel_tol=1e-9)
