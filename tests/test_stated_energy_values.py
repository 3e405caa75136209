"""A stated stored energy is checked against its law at --set's values too, not only at the file's.

The tester's saturating spring: its energy is the law's integral for a positive limit x0; with x0 < 0 it is not
(by hand, at small x > 0: d energy/dx = kk x0 = -5 N against the law's kk max(-x0, min(x, x0)) = +5 N), and every
stored energy, balance and stage of a run would then be wrong. The reader checked it only at the file's values.
"""

import subprocess
import sys
from pathlib import Path

import pytest

from ehspcs_sym.errors import ModelError
from ehspcs_sym.pipeline import compile_model, with_parameter_values

SPRING = (Path(__file__).parent / "data" / "sat_spring.toml").read_text()


@pytest.fixture
def spring(tmp_path):
    path = tmp_path / "sat_spring.toml"
    path.write_text(SPRING)
    return path


def _inspect(path, *args):
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(path), *args],
                          capture_output=True, text=True, timeout=120)


def test_a_negative_limit_is_refused_naming_the_element_and_the_two_sides(spring):
    result = _inspect(spring, "--set", "x0=-0.05")
    assert result.returncode == 2 and "Traceback" not in result.stderr
    (line,) = result.stderr.strip().splitlines()
    assert "element 'k'" in line and "energy" in line
    assert "-5 differs from the law 5" in line  # kk x0 against kk (-x0), by hand


def test_other_values_where_it_stays_the_integral_pass(spring):
    assert _inspect(spring, "--set", "x0=0.08").returncode == 0
    assert _inspect(spring, "--set", "M=2").returncode == 0  # a parameter outside the law is not re-checked


def test_the_python_api_checks_the_same(spring):
    system = compile_model(spring)
    with pytest.raises(ModelError, match="energy"):
        with_parameter_values(system, {"x0": -0.05})
    with pytest.raises(ModelError, match="energy"):
        compile_model(spring, {"x0": -0.05})
    assert with_parameter_values(system, {"x0": 0.02}).graph.parameter_values["x0"] == 0.02


def test_the_check_differentiates_without_sympys_derivative_objects(monkeypatch):
    """``energy_problem`` differentiates a stated energy by ``sympy_diff`` (the expression ``diff`` gives, without
    a ``Derivative`` built for every node: a fifth of the rig's model reading), and judges the same: the rig's
    stated energies pass, the tester's spring with a negative limit is refused as by hand."""
    import sympy
    from sympy.core.function import Derivative

    from ehspcs_sym.model.format import energy_problem

    def refused(cls, *args, **kwargs):
        raise AssertionError("a Derivative was built")

    monkeypatch.setattr(Derivative, "__new__", refused)
    x, kk, x0 = sympy.symbols("x kk x0")
    energy = kk * x0 * x - kk * x0**2 / 2  # the spring's energy beyond its limit, as a stated energy would be
    assert energy_problem(energy, kk * x0, x, {kk: 100.0, x0: 0.05}) is None
    assert "differs from the law" in energy_problem(energy, kk * x, x, {kk: 100.0, x0: 0.05})
    compile_model("ehspcs_rig")  # its two stated energies checked without one
