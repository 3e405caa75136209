"""An input's reference magnitude for the FMU's state nominals (ehspcs_sym/codegen/nominals.py): ``fmu --nominal
INPUT=VALUE`` (SI) and the warning for an input stepped to a suspect 1 of its unit.

The state nominals are the peaks of the responses to a step of each input to its reference magnitude, 1 in
the input's unit unless drive limits scale it.  tests/data/models/flow_source_line.toml is a pump's flow
Q_in [m^3/s] into a hose, a line and a chamber with an orifice to tank; it runs at 1e-4 m^3/s (6 L/min), so
1 m^3/s made every nominal 1e4 too large (V1 7.1e-3 m^3 where the hose holds 7.1e-7), and FMPy's CVode
(atol = rtol * nominal) silently lost its digits.  Against scipy's Radau (rtol 1e-11) on the hand equations
over 0.05 s at Q_in = 1e-4 m^3/s, the largest error of a state over the run / its peak:

======  ===================  =====================================
rtol    default (1 m^3/s)    ``--nominal Q_in=1e-4``
======  ===================  =====================================
1e-8    V1 1e-3, G 7.6e-3    V1 4.6e-7, G 3.6e-6, V2 3.7e-7
1e-10   V1 1.3e-5, G 9.9e-5  V1 9.5e-9, G 7.4e-8, V2 7.6e-9
======  ===================  =====================================

With the reference the error is CVode's own (the line's 195 Hz mode, damping ratio 0.05, rings through the
run): ``--nominal Q_in=1e-8`` only halves it.  Before, ``--nominal Q_in=...`` was refused (not a state).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.nominals import input_warning, state_nominals
from ehspcs_sym.pipeline import compile_model

DATA = Path(__file__).resolve().parent / "data"
LINE = DATA / "models" / "flow_source_line.toml"
RIG = DATA.parent.parent / "ehspcs_sym" / "data" / "ehspcs_rig.toml"
STATES = ("V1", "G", "V2")
Q = 1e-4
"""The pump's flow [m^3/s]: 6 L/min."""
STOP = 0.05


def line_rates(t: float, x: np.ndarray) -> list[float]:
    """The model's equations by hand: p1 = V1/C_1, q = G/I_l, p2 = V2/C_2 at Q_in = :data:`Q`."""
    c_1, i_l, r_l, c_2, r_t = 7e-14, 1.7e7, 2e9, 9e-14, 1e11
    v1, g, v2 = x
    q = g / i_l
    return [Q - q, v1 / c_1 - r_l * q - v2 / c_2, q - v2 / (c_2 * r_t)]


@pytest.fixture(scope="module")
def oracle():
    """Radau at rtol 1e-11 with absolute tolerances 1e-13 of the states' magnitudes: its dense output."""
    scale = np.array([1e-6, 1e3, 1e-6])
    solution = solve_ivp(line_rates, (0.0, STOP), [0.0, 0.0, 0.0], method="Radau", rtol=1e-11, atol=1e-13 * scale,
                         dense_output=True)
    assert solution.status == 0
    return solution.sol


@pytest.fixture(scope="module")
def referenced_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("input_nominal") / "line.fmu"
    assert main(["fmu", str(LINE), "--out", str(path), "--nominal", f"Q_in={Q!r}"]) == 0
    return path


def description_nominals(fmu: Path) -> dict[str, float]:
    return {v.name: float(v.nominal) for v in read_model_description(str(fmu)).modelVariables if v.nominal is not None}


def cvode_errors(fmu: Path, oracle, rtol: float) -> dict[str, float]:
    """FMPy's CVode (Model Exchange) at Q_in = :data:`Q` against the oracle: largest error / peak, per state."""
    result = simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol, stop_time=STOP,
                          output_interval=1e-5, start_values={"Q_in": Q}, output=list(STATES))
    reference = oracle(result["time"])
    return {name: float(np.abs(result[name] - reference[k]).max() / np.abs(reference[k]).max())
            for k, name in enumerate(STATES)}


@pytest.mark.parametrize("rtol, bound", [(1e-8, 1e-5), (1e-10, 3e-7)])
def test_cvode_with_the_flow_as_reference_follows_radau_on_the_hand_equations(referenced_fmu, oracle, rtol, bound):
    """Measured 3.6e-6 (rtol 1e-8) and 7.4e-8 (rtol 1e-10) at most; with the default reference 7.6e-3 and 9.9e-5."""
    errors = cvode_errors(referenced_fmu, oracle, rtol)
    assert max(errors.values()) < bound, errors


def test_the_given_reference_is_the_inputs_nominal_and_scales_the_states(referenced_fmu, tmp_path, capsys):
    default = tmp_path / "default.fmu"
    assert main(["fmu", str(LINE), "--out", str(default)]) == 0
    warned = capsys.readouterr().err
    given, rule = description_nominals(referenced_fmu), description_nominals(default)
    assert given["Q_in"] == Q and "Q_in" not in rule  # the input's own FMI nominal, only where it is given
    for name in STATES:  # the responses are linear: the nominals follow the reference, to their two digits
        assert math.isclose(given[name], rule[name] * Q, rel_tol=1e-9), (name, given[name], rule[name])
    assert 5e-7 < given["V1"] < 1e-6  # the hose's volume at its steady 10 MPa: 7.1e-7 m^3
    assert read_model_description(str(referenced_fmu)).guid != read_model_description(str(default)).guid
    line = [text for text in warned.splitlines() if "Q_in" in text]
    assert len(line) == 1 and "--nominal Q_in=VALUE" in line[0] and "m^3/s" in line[0], warned


def test_no_warning_once_the_flow_is_given(tmp_path, capsys):
    assert main(["fmu", str(LINE), "--out", str(tmp_path / "line.fmu"), "--nominal", "Q_in=1e-4"]) == 0
    assert "Q_in" not in capsys.readouterr().err


def test_no_warning_once_every_state_is_given():
    system = compile_model(LINE)
    assert state_nominals(system, 2.0, {"V1": 7e-7, "G": 1700.0}).suspect == (("Q_in", "m^3/s: 1 m^3/s is 60 000 L/min"),)
    assert state_nominals(system, 2.0, {"V1": 7e-7, "G": 1700.0, "V2": 9e-7}).suspect == ()


def test_the_built_in_models_inputs_are_not_suspect_and_keep_their_reference():
    nominals = state_nominals(compile_model(), 2.0)
    assert nominals.magnitudes == {"U": 1.0, "F": 1.0} and not nominals.suspect and input_warning(nominals) is None


def test_a_given_input_of_the_built_in_model_scales_the_states_it_drives():
    """U = 10 V instead of 1 V: the voltage's responses dominate every state's peak, so each nominal is ten times."""
    rule, given = state_nominals(compile_model(), 2.0), state_nominals(compile_model(), 2.0, {"U": 10.0})
    assert given.magnitudes == {"U": 10.0, "F": 1.0} and given.given == {"U": 10.0}
    ratios = np.array(given.values) / np.array(rule.values)
    assert np.all((ratios > 9.0) & (ratios < 11.0)), ratios


def test_a_given_input_is_left_out_of_the_drive_limit_factor():
    """The rig's i_max scales U and F by one factor (about 150); a given F is kept and U keeps its factor."""
    rule = state_nominals(compile_model(RIG), 2.0)
    given = state_nominals(compile_model(RIG), 2.0, {"F": 2000.0})
    assert given.magnitudes["F"] == 2000.0 and given.magnitudes["U"] == rule.magnitudes["U"]
    assert not given.suspect and not rule.suspect


def test_an_input_without_a_unit_is_named():
    """tank_orifice's flow source Q_in has no unit: 1 of it is no known magnitude."""
    nominals = state_nominals(compile_model(DATA / "models" / "tank_orifice.toml"), 2.0)
    assert nominals.suspect == (("Q_in", "no unit"),)
    warning = input_warning(nominals)
    assert "Q_in (no unit)" in warning and "--nominal Q_in=VALUE" in warning and "\n" not in warning


@pytest.mark.parametrize("assignment", ["Q_in=0", "Q_in=-1e-4", "Q_in=inf"])
def test_a_bad_input_reference_is_refused_in_one_line(tmp_path, capsys, assignment):
    path = tmp_path / "refused.fmu"
    assert main(["fmu", str(LINE), "--out", str(path), "--nominal", assignment]) == 2
    error = capsys.readouterr().err
    assert "--nominal" in error and error.count("\n") == 1, error
    assert not path.exists()
