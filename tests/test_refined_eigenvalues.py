"""Ill-conditioned eigenvalues are printed with right digits, and the precision guard refuses only what doubles
cannot resolve.

The oracle: the tool's symbolic A, each entry evaluated at the values (every double an exact rational) to 70
digits by sympy, and its eigenvalues by mpmath at 60 digits, independent of LAPACK and of the tool's own
refinement (which works on the balanced matrix at 60 and 90 digits).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import mpmath
import pytest
import sympy

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.graph import make_symbol

ORIFICE = Path(__file__).parent / "data" / "models" / "orifice_accumulator.toml"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *args], capture_output=True, text=True, timeout=240)


def _oracle(model, setting: dict[str, float], at: dict[str, float] | None = None) -> list[complex]:
    point = linearise_at(model, setting, at)
    n = len(point.space.states)
    values = {make_symbol(k): sympy.Rational(v) for k, v in point.parameters.items()}
    values.update({make_symbol(k): sympy.Rational(v) for k, v in point.space.operating_point.items()})
    with mpmath.workdps(60):
        matrix = mpmath.zeros(n, n)
        for (r, c), entry in point.space.entries["A"].items():
            matrix[r, c] = mpmath.mpmathify(sympy.N(entry.xreplace(values), 70))
        return sorted((complex(e) for e in mpmath.eig(matrix, left=False, right=False)), key=lambda z: (abs(z), z.imag))


def _json_modes(run) -> list[complex]:
    assert run.returncode == 0, run.stderr
    return sorted((complex(m["eigenvalue_re"], m["eigenvalue_im"]) for m in json.loads(run.stdout)["modes"]),
                  key=lambda z: (abs(z), z.imag))


def _assert_parts_agree(found: list[complex], exact: list[complex], relative: float) -> None:
    assert len(found) == len(exact)
    for got, want in zip(found, exact):
        if abs(want) < 1e-40 * max(abs(e) for e in exact):
            assert got == 0, (got, want)
            continue
        for g, w in ((got.real, want.real), (got.imag, want.imag)):
            assert abs(g - w) <= relative * abs(w) + 1e-30 * abs(want), (got, want)


@pytest.mark.parametrize("k_ep, shown", [(3e-18, "-9.42211e-06"), (1e-17, "-3.1407e-05")])
def test_the_slow_mode_beside_fast_ones_is_given_to_its_last_digit(k_ep, shown):
    # doubles gave -9.42198e-06 (true -9.42211e-06) and -3.140675686715841e-05 (true -3.140704e-05)
    exact = _oracle(None, {"k_ep": k_ep})
    _assert_parts_agree(_json_modes(_cli("analyse", "--set", f"k_ep={k_ep}", "--json")), exact, 1e-12)
    text = _cli("analyse", "--set", f"k_ep={k_ep}").stdout
    assert f"| 2 | {shown} |" in text, text[:600]


def test_the_sensitivity_table_gives_the_same_digits():
    run = _cli("sensitivity", "--set", "k_ep=3e-18", "--wrt", "R_w", "--json")
    assert run.returncode == 0, run.stderr
    found = sorted((complex(m["eigenvalue_re"], m["eigenvalue_im"]) for m in json.loads(run.stdout)["modes"]),
                   key=lambda z: (abs(z), z.imag))
    _assert_parts_agree(found, _oracle(None, {"k_ep": 3e-18}), 1e-12)


def test_a_near_zero_mode_the_doubles_resolve_is_analysed_not_refused():
    # was refused: "1 eigenvalue of the balanced A falls within 1.61e-10 1/s of 0 ..."; exactly -1.2393836e-14
    exact = _oracle(str(ORIFICE), {}, {"Va": -1.0})
    assert -1.3e-14 < exact[0].real < -1.2e-14
    _assert_parts_agree(_json_modes(_cli("analyse", str(ORIFICE), "--at", "Va=-1", "--json")), exact, 1e-9)
    run = _cli("sensitivity", str(ORIFICE), "--at", "Va=-1", "--wrt", "Cap")
    assert run.returncode == 0 and "-1.23938e-14" in run.stdout, run.stderr


def test_a_refusal_names_the_values_given():
    from ehspcs_sym.analysis.zero_modes import _where_to_look

    run = _cli("analyse", "--set", "k_ep=1e-18")
    assert run.returncode == 2 and len(run.stderr.splitlines()) == 1, run.stderr
    assert "more than double precision resolves" in run.stderr and "(--set k_ep=1e-18)" in run.stderr, run.stderr
    assert "--at Va=-1" in _where_to_look({"--at": {"Va": -1.0}, "--set": {}})
    assert _where_to_look(None) == "look for a parameter with an extreme value"


def test_without_matrices_to_refine_on_the_unresolved_digits_are_said_and_bounded():
    from ehspcs_sym.analysis.linear import analyse_linear

    point = linearise_at(None, {"k_ep": 3e-18})
    bare = analyse_linear(point.numeric, exact=None)  # as above 30 states: the doubles stand
    slow = bare.modes[1]
    exact = _oracle(None, {"k_ep": 3e-18})[1]
    assert abs(slow.eigenvalue - exact) > 1e-6 * abs(exact)  # (-9.42198e-06: two printed digits wrong)
    assert abs(slow.eigenvalue - exact) <= slow.error_bound  # the bound holds
    assert bare.precision_note.startswith("modes 2") and "-9.42198e-06 is resolved" in bare.precision_note
    assert bare.as_json()["eigenvalue_error_bounds"][1] == slow.error_bound
    refined = analyse_linear(point.numeric, exact=point.exact)
    assert refined.precision_note is None and "eigenvalue_error_bounds" not in refined.as_json()


def test_a_polytropic_exponent_at_a_far_operating_point_is_evaluated_in_time():
    """``analyse orifice_accumulator.toml --at Va=-1e4`` ran for minutes: the exact evaluation of the accumulator's
    law raised a rational base to n = 1.3 as the rational 5854679515581645/2^52, and sympy looked for an exact
    root of that order.  The power is now evaluated at 60 digits; the slow mode is mpmath's of the model's own A."""
    model = str(Path(__file__).resolve().parent / "data" / "models" / "orifice_accumulator.toml")
    run = [sys.executable, "-m", "ehspcs_sym.cli"]
    done = subprocess.run([*run, "analyse", model, "--at", "Va=-1e4", "--json"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    inspected = subprocess.run([*run, "inspect", model, "--at", "Va=-1e4", "--json"], capture_output=True, text=True, timeout=120)
    with mpmath.workdps(50):
        matrix = mpmath.matrix([[mpmath.mpf(repr(v)) for v in row] for row in json.loads(inspected.stdout)["A"]])
        slow = min(mpmath.eig(matrix)[0], key=abs)
    modes = json.loads(done.stdout)["modes"]
    smallest = min(modes, key=lambda m: abs(complex(m["eigenvalue_re"], m.get("eigenvalue_im", 0.0))))
    assert smallest["eigenvalue_re"] == pytest.approx(float(slow), rel=1e-9)
