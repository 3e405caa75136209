"""Where the solve in doubles loses the frequency response, the exact transfer function of the rational matrices
decides: a double zero at 0 (the force on a damped mass on a spring, m s^2 / (m s^2 + b s + k), whose solve
cancels to rounding far below the mode), a chain of integrators (1 / (m s^n), whose j w I - A is singular to
working precision at 1e-9 Hz though its poles are exactly at 0), and frequencies whose 2 pi f is not a double.
Every value is checked against the closed form."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from ehspcs_sym.analysis.analyse import analyse
from ehspcs_sym.analysis.linear import AnalysisError, AnalysisOptions
from ehspcs_sym.cli import main

SPRING_MASS_DAMPER = """
format = "ehspcs-bondgraph/1"
name = "msd"
bonds = ["Fs -> j", "j -> m1", "j -> b1", "j -> k1"]
[parameters]
m = 1.0
b = 1.0
k = 1.0
[inputs]
F = { unit = "N" }
[elements]
Fs = { kind = "Se", input = "F" }
j = { kind = "1" }
m1 = { kind = "I", value = "m", state = "p" }
b1 = { kind = "R", value = "b" }
k1 = { kind = "C", value = "1/k", state = "q" }
[outputs]
Fm = "e(m1)"
acceleration = "e(m1)/m"
"""

MASS = 2.0


def chain(integrators: int) -> str:
    """A force on a mass (momentum p) and ``integrators - 1`` integrators after its velocity: G = 1 / (m s^n)."""
    extra = ['x = "f(m1)"', 'y = "x"'][:integrators - 1]
    return f"""
format = "ehspcs-bondgraph/1"
name = "chain"
bonds = ["Fs -> j", "j -> m1"]
[parameters]
m = {MASS}
[inputs]
F = {{ unit = "N" }}
[elements]
Fs = {{ kind = "Se", input = "F" }}
j = {{ kind = "1" }}
m1 = {{ kind = "I", value = "m", state = "p" }}
[integrators]
{chr(10).join(extra)}
[outputs]
out = "{['x', 'y'][integrators - 2]}"
"""


@pytest.fixture
def msd(tmp_path):
    path = tmp_path / "msd.toml"
    path.write_text(SPRING_MASS_DAMPER)
    return path


def _closed_form_msd(m: float, b: float, k: float, f: float, output: str) -> complex:
    s = 2j * math.pi * f
    force = m * s * s / (m * s * s + b * s + k)
    return force / m if output == "acceleration" else force


@pytest.mark.parametrize("values", [{"m": 1.0, "b": 1.0, "k": 1.0}, {"m": 1e-3, "b": 10.0, "k": 1e6},
                                    {"m": 2.0, "b": 3.0, "k": 5.0}])
@pytest.mark.parametrize("output", ["Fm", "acceleration"])
def test_a_double_zero_at_the_origin_starts_at_plus_180(msd, values, output):
    """s^2 at low frequency: phase +180 deg and |G| = m w^2 / k, to 1e-12 from 1e-30 Hz up past the mode (the solve
    gave -180 deg for m = b = k = 1 and 1.017e-26 with -270 deg for 3.948e-20 at 1e-6 Hz with m = 1e-3, k = 1e6);
    the pair's two zeros are exactly 0 (they were +-2.27e-8)."""
    frequencies = (1e-30, 1e-12, 1e-9, 1e-6, 1e-3, 0.1, 1.0, 30.0, 1e4)
    _, result, _ = analyse(msd, values, options=AnalysisOptions(output=output, frequencies_Hz=frequencies))
    response = result.frequency_response
    expected = np.array([_closed_form_msd(values["m"], values["b"], values["k"], f, output) for f in frequencies])
    assert np.all(np.abs(response.response - expected) <= 1e-12 * np.abs(expected))
    phases = np.degrees(np.angle(expected))
    phases[phases < -90] += 360  # the continuous branch: +180 at 0+, falling to 0 above the mode
    assert response.phase_deg == pytest.approx(phases, abs=1e-9)
    assert response.phase_deg[0] == pytest.approx(180.0, abs=1e-12)
    assert result.zeros.tolist() == [0, 0]


def test_a_double_zero_where_the_response_underflows_keeps_its_phase(msd, capsys):
    """At 1e-200 Hz |G| = (2 pi 1e-200)^2 underflows to 0: the phase is still the exact +180 deg, not nan."""
    assert main(["analyse", str(msd), "--freq", "1e-200,1", "--json"]) == 0
    response = json.loads(capsys.readouterr().out)["frequency_response"]
    assert response["magnitude"][0] == 0.0 and response["phase_deg"][0] == pytest.approx(180.0, abs=1e-12)


@pytest.mark.parametrize("integrators", [2, 3])
def test_a_chain_of_integrators_is_finite_at_every_positive_frequency(tmp_path, integrators):
    """1 / (m s^n) at 1e-100 to 1 Hz to 1e-12: the reciprocal-condition rule had called it infinite at 1e-9 Hz
    (two integrators) and 1e-7 Hz (three), where it is 1.267e16 and 2.016e18."""
    path = tmp_path / "chain.toml"
    path.write_text(chain(integrators))
    frequencies = (1e-100, 1e-12, 1e-9, 1e-7, 1e-6, 1e-3, 1.0)
    _, result, _ = analyse(path, options=AnalysisOptions(frequencies_Hz=frequencies))
    response = result.frequency_response
    expected = np.array([1 / (MASS * (2j * math.pi * f) ** integrators) for f in frequencies])
    assert not response.at_pole.any()
    assert np.all(np.abs(response.response - expected) <= 1e-12 * np.abs(expected))
    assert response.phase_deg == pytest.approx([-90.0 * integrators] * len(frequencies), abs=1e-9)


def test_a_finite_response_beyond_the_double_range_is_refused_naming_the_frequency(tmp_path, capsys):
    """1 / (m s^2) at 1e-300 Hz is about 1e598: one line naming the frequency and the size, exit 2."""
    path = tmp_path / "chain.toml"
    path.write_text(chain(2))
    with pytest.raises(AnalysisError, match=r"^frequency 1e-300 Hz: the response there is finite but beyond the double "
                                            r"range \(\|G\| about 1e598\)"):
        analyse(path, options=AnalysisOptions(frequencies_Hz=(1e-300,)))
    assert main(["analyse", str(path), "--freq", "1e-300"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and "1e-300 Hz" in err


@pytest.mark.parametrize("option, text, words", [
    ("--freq", "1e308", "frequency 1e+308 Hz: above the highest frequency the analysis takes, 7.153e+306 Hz"),
    ("--fmax", "1e308", "frequency 1e+308 Hz: above the highest frequency the analysis takes, 7.153e+306 Hz"),
    ("--freq", "1e-320", "--freq: '1e-320' underflows the double range"),
    ("--freq", "1,1e400", "--freq: '1e400' overflows the double range"),
])
def test_a_frequency_outside_the_double_range_is_named(msd, capsys, option, text, words):
    """--freq 1e308 blamed "a parameter with an extreme value" (2 pi f overflowed) and 1e-320 said only "expected
    comma-separated frequencies": now one line naming the frequency and why, exit 2."""
    assert main(["analyse", str(msd), option, text]) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.splitlines()) == 1 and words in err and "parameter" not in err, err


def test_the_highest_frequency_taken_is_computed(msd, tmp_path):
    """At 7e306 Hz the force on the mass is its input (G -> 1) and 1 / (m s^2) underflows to 0 at -180 deg."""
    _, result, _ = analyse(msd, options=AnalysisOptions(frequencies_Hz=(7e306,)))
    assert result.frequency_response.response[0] == pytest.approx(1.0, rel=1e-15)
    path = tmp_path / "chain.toml"
    path.write_text(chain(2))
    _, result, _ = analyse(path, options=AnalysisOptions(frequencies_Hz=(7e306,)))
    assert abs(result.frequency_response.response[0]) == 0 and result.frequency_response.phase_deg[0] == -180.0


def _with_ladder(text: str, lumps: int) -> str:
    """``text`` with an RC ladder of ``lumps`` lumps that no input drives (2 lumps' states each: above the size of
    the exact transfer function), which leaves the pair's response as it is."""
    bonds, elements = [], []
    for i in range(lumps):
        bonds += [f'"r{i} -> R{i}"', f'"r{i} -> c{i}"', f'"c{i} -> C{i}"', f'"c{i} -> L{i}"']
        elements += [f'r{i} = {{ kind = "1" }}', f'R{i} = {{ kind = "R", value = "1.0" }}', f'c{i} = {{ kind = "0" }}',
                     f'C{i} = {{ kind = "C", value = "1.0", state = "q_{i}" }}', f'L{i} = {{ kind = "I", value = "1.0", state = "l_{i}" }}']
    text = text.replace('bonds = ["Fs -> j", "j -> m1", "j -> b1", "j -> k1"]',
                        'bonds = ["Fs -> j", "j -> m1", "j -> b1", "j -> k1", ' + ", ".join(bonds) + "]")
    return text.replace("[outputs]", "\n".join(elements) + "\n[outputs]")


def test_a_cancelled_value_without_the_exact_transfer_function_is_refused(tmp_path):
    """With 102 states (above the 100 of the exact N / D) the double zero's response at 1e-9 Hz is the solve's
    rounding: refused in one line naming the frequency, never printed (the same pair at 10 Hz stands)."""
    path = tmp_path / "msd_ladder.toml"
    path.write_text(_with_ladder(SPRING_MASS_DAMPER, 50))
    with pytest.raises(AnalysisError, match=r"^frequency 1e-09 Hz: the response cancels there below what double "
                                            r"precision resolves \(\|G\| = .* with a rounding of .*\), and the exact "
                                            r"transfer function needs rational matrices of at most 100 states"):
        analyse(path, options=AnalysisOptions(output="Fm", frequencies_Hz=(10.0, 1e-9)))
    _, result, _ = analyse(path, options=AnalysisOptions(output="Fm", frequencies_Hz=(10.0,)))
    assert result.frequency_response.response[0] == pytest.approx(_closed_form_msd(1.0, 1.0, 1.0, 10.0, "Fm"), rel=1e-12)
