"""A stated stored energy is checked between the fixed test states too (``model/format.py``, ``_scan_suspects``).

A wrong energy whose error lives in a narrow band between the fixed states (1e-9 ... 1e3, times 1 and 1.37)
passed the reader's check: ``k x0 log cosh(x/x0)`` plus a bump ``k x0 (x/x0)^2 exp(-(x/x0 - 40)^2)`` at
x = 4 (x0 = 0.1), and ``inspect --energy`` then ran sympy's simplify on its power identity for minutes.
Oracle: the bump's derivative by hand, d/dx [k x0 a^2 e^(-(a-40)^2)] with a = x/x0, is of order k a^2 e^0 = 1.6e5 near
x = 4, against the law's k tanh(40) = 100: the two cannot agree there.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

MODEL = (Path(__file__).parent / "data" / "nlc.toml").read_text().replace(
    'effort = "k*tanh(xs/x0)"', 'effort = "k*tanh(xs/x0)", energy = "ENERGY"')
RIGHT = "k*x0*log((exp(xs/x0) + exp(-xs/x0))/2)"


def _inspect(tmp_path, energy: str, *options: str) -> subprocess.CompletedProcess:
    path = tmp_path / "nlc.toml"
    path.write_text(textwrap.dedent(MODEL).replace("ENERGY", energy))
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(path), "--energy", *options],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("centre", [40, 300, -75])
def test_an_energy_wrong_only_in_a_narrow_band_is_refused(tmp_path, centre):
    run = _inspect(tmp_path, f"{RIGHT} + k*x0*(xs/x0)**2*exp(-(xs/x0 - ({centre}))**2)")
    assert run.returncode == 2 and run.stdout == ""
    (line,) = run.stderr.splitlines()
    assert "element 'spring': energy: its derivative" in line and "differs from the law" in line
    at = float(line.rsplit("xs = ", 1)[1].split()[0])  # then the relative difference
    assert abs(at / 0.1 - centre) < 3  # found in the band, within a few widths of its centre


def test_the_right_energy_is_still_accepted(tmp_path):
    run = _inspect(tmp_path, RIGHT)
    assert run.returncode == 0, run.stderr
    assert "holds numerically" in run.stdout or "= 0" in run.stdout


@pytest.mark.parametrize("extra", [
    "1e-20*k*x0*(exp(xs/x0) - 1 - xs/x0)",  # 2.7e24 J too much at xs = 10: its derivative beyond 1e100 was skipped
    "1e-30*xs**8",  # 1e-4 of the law at xs = 1e4, beyond the fixed states
])
def test_an_energy_wrong_far_from_zero_is_refused(tmp_path, extra):
    run = _inspect(tmp_path, f"{RIGHT} + {extra}")
    assert run.returncode == 2 and "differs from the law" in run.stderr, run.stderr


def test_an_energy_wrong_at_the_laws_own_tiny_scale_is_refused(tmp_path):
    """k xs (1 + (xs/a)^2) with a = 1e-14: the stated energy lacks k xs^2/2, a third of H at xs = a, and 1e-10 of
    it at the smallest fixed state 1e-9."""
    text = (textwrap.dedent(MODEL).replace("x0 = 0.1", "x0 = 0.1\na = 1e-14")
            .replace('effort = "k*tanh(xs/x0)", energy = "ENERGY"', 'effort = "k*xs*(1 + (xs/a)**2)", energy = "ENERGY"'))
    path = tmp_path / "tiny.toml"
    path.write_text(text.replace("ENERGY", "k*xs**4/(4*a**2)"))
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 2 and "differs from the law" in run.stderr, run.stderr
    path.write_text(text.replace("ENERGY", "k*xs**2/2 + k*xs**4/(4*a**2)"))
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(path)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr


def test_a_constant_energy_is_compared_not_called_unreal(tmp_path):
    """energy = 5 for the law k tanh: its derivative is the integer 0 (was: 'could not be checked ... not real')."""
    run = _inspect(tmp_path, "5")
    assert run.returncode == 2 and "its derivative 0 differs from the law" in run.stderr, run.stderr


def test_a_stated_log_of_exponentials_is_evaluated_without_overflow():
    """The exact energy of k x0 tanh^3, stated as k x0^2 (log((e^z + e^-z)/2) - tanh(z)^2/2), z = xs/x0: its log
    overflowed to inf beyond z = 710 in C and CasADi. By hand at z = 1e4: k x0^2 (z - log 2 - 1/2) = 9998.81 J."""
    import math

    import sympy

    from ehspcs_sym.lambdified import lambdified
    from ehspcs_sym.log_cosh import log_cosh
    from tests.conftest import compile_text

    text = (MODEL.replace('effort = "k*tanh(xs/x0)"', 'effort = "k*x0*tanh(xs/x0)**3"')
            .replace("ENERGY", "k*x0**2*(log((exp(xs/x0) + exp(-xs/x0))/2) - tanh(xs/x0)**2/2)"))
    system = compile_text(text)
    assert system.hamiltonian.has(log_cosh)
    values = {sympy.Symbol(n, real=True): v for n, v in system.graph.parameter_values.items()}
    xs = next(s.symbol for s in system.states if s.name == "xs")
    spring = system.hamiltonian.xreplace({s.symbol: 0 for s in system.states if s.name != "xs"})
    energy = lambdified([xs, *values], spring, "numpy")
    assert math.isclose(float(energy(1000.0, *values.values())), 100 * 0.01 * (1e4 - math.log(2) - 0.5), rel_tol=1e-12)
    assert not spring.has(sympy.exp)  # nothing left to overflow in C or CasADi


@pytest.mark.parametrize("law", ["k*x0*tanh(xs/(m*x0))**3", "k*x0*tanh(xs*b/x0)**3", "k*x0*tanh(xs/x0)**3"])
def test_a_cubed_tanh_over_two_parameters_has_a_real_energy(law):
    """sympy's integral holds log(tanh(z)**2 - 1) + I*pi; its argument's sign was sampled in doubles, where it is -0.0
    at z = 676 (true -4e-588), so a state over two parameters was refused as complex. Oracle: dH/dxs = the law, H real."""
    import sympy

    from ehspcs_sym.energy_law import integrate_law

    xs = sympy.Symbol("xs", real=True)
    names = {n: sympy.Symbol(n, real=True) for n in ("k", "x0", "m", "b")}
    expression = sympy.sympify(law, locals={"xs": xs, **names})
    energy = integrate_law(expression, xs, "element 'spring'")
    assert energy is not None and not energy.has(sympy.I)
    assert sympy.simplify(sympy.diff(energy, xs) - expression) == 0
    assert energy.xreplace({xs: 0}) == 0


LOG_QUADRATIC = "k*x0*log(1 + xs/x0 + (xs/x0)**2/2)"
"""A softening spring whose integral sympy splits on ``x0**2 > 0`` into atan and a complex branch for x0 = 0,
where the law (which divides by x0) is not defined."""


@pytest.mark.parametrize("x0", [0.1, -0.1, 3.0])
def test_a_law_that_divides_by_a_parameter_gets_the_real_energy_of_its_defined_branch(x0):
    """The energy was refused as complex (a 576-character line); it is the real integral taken with x0 non-zero.
    Oracles: dH/dxs = the law (sympy), and scipy's quadrature of the law at states either side of 0."""
    import sympy
    from scipy.integrate import quad

    from ehspcs_sym.energy_law import integrate_law

    xs, k, x0_symbol = sympy.symbols("xs k x0", real=True)
    law = sympy.sympify(LOG_QUADRATIC, locals={"xs": xs, "k": k, "x0": x0_symbol})
    energy = integrate_law(law, xs, "element 'spring'")
    assert energy is not None and not energy.has(sympy.I) and not energy.has(sympy.Piecewise)
    assert sympy.simplify(sympy.diff(energy, xs) - law) == 0 and energy.xreplace({xs: 0}) == 0
    value, integrand = (sympy.lambdify([xs, k, x0_symbol], e) for e in (energy, law))
    for state in (-0.3, -0.05, 0.02, 0.5):
        reference = quad(lambda s: integrand(s, 100.0, x0), 0.0, state, epsabs=0.0, epsrel=1e-13, limit=200)[0]
        assert value(state, 100.0, x0) == pytest.approx(reference, rel=1e-12)


def test_the_model_with_the_log_quadratic_spring_proves_its_power_identity(tmp_path):
    """End to end: the model is accepted and inspect --energy proves dH/dt = supplied - dissipated with it."""
    model = tmp_path / "soft.toml"
    model.write_text(MODEL.replace('effort = "k*tanh(xs/x0)"', f'effort = "{LOG_QUADRATIC}"').replace(", energy = \"ENERGY\"", ""))
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(model), "--energy"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert "simplifies to 0" in run.stdout and "atan" in run.stdout


def test_the_scan_lambdifies_each_side_once_for_both_scales(monkeypatch):
    """The dense scan runs at the file's values and at the perturbed set (times 1.37) on the same two numpy
    functions, the energy's derivative and the law, lambdified once (it made both again for each scale)."""
    import sympy

    import ehspcs_sym.model.format as model_format

    made = []
    own = model_format.lambdified

    def counted(arguments, expression, modules):
        made.append(modules)
        return own(arguments, expression, modules)

    monkeypatch.setattr(model_format, "lambdified", counted)
    xs, k, x0 = sympy.symbols("xs k x0")
    energy = k * x0 * sympy.log((sympy.exp(xs / x0) + sympy.exp(-xs / x0)) / 2)
    assert model_format.energy_problem(energy, k * sympy.tanh(xs / x0), xs, {k: 100.0, x0: 0.1}) is None
    assert made.count("numpy") == 2 and made.count("mpmath") == 2
