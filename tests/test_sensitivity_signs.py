"""Sensitivities of entries that hold |theta| or sign(theta): a mass on a quadratic damper.

Physics: ``dp/dt = F - c v |v|`` with ``v = p/m``; linearised at the momentum ``p``,
``lambda = -2 c |p| / m^2``, so ``d lambda/dm = 4 c |p| / m^3`` and ``d lambda/dc = -2 |p| / m^2``,
and the DC gain F -> v is ``G = m / (2 c |p|)`` per unit of m (``dG/dm = 1/(2 c |p|)``,
``dG/dc = -m/(2 c^2 |p|)``), worked out by hand.  The derived entry holds ``Abs(m)`` and
``sign(1/m)``, which sympy left as an unevaluated derivative for a symbol of unknown sign.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import sympy

from ehspcs_sym.analysis.sensitivity import sensitivities
from ehspcs_sym.derivatives import NoParameterDerivative, parameter_derivative

MODELS = Path(__file__).parent / "data" / "models"


@pytest.mark.parametrize("p, m, c", [(0.4, 2.0, 3.0), (-0.4, 2.0, 3.0), (0.7, 3.0, 0.5)])
def test_quadratic_damper_derivatives_by_hand(p, m, c):
    result = sensitivities(MODELS / "abs_damper.toml", ["m", "c"], parameters={"m": m, "c": c}, at={"p": p})
    (mode,) = result.modes
    assert mode.eigenvalue == pytest.approx(-2 * c * abs(p) / m**2, rel=1e-12)
    assert mode.derivatives["m"] == pytest.approx(4 * c * abs(p) / m**3, rel=1e-12)
    assert mode.derivatives["c"] == pytest.approx(-2 * abs(p) / m**2, rel=1e-12)
    (gain,) = result.dc_gain
    assert gain.derivatives["m"] == pytest.approx(1 / (2 * c * abs(p)), rel=1e-12)
    assert gain.derivatives["c"] == pytest.approx(-m / (2 * c**2 * abs(p)), rel=1e-12)


def test_kink_of_a_parameter_is_refused_in_one_line(capsys):
    """``(c + |c - 3|) v``: no derivative by c at c = 3 (slopes 0 and 2/m on the two sides)."""
    from ehspcs_sym.cli import main

    model = str(MODELS / "kinked_damper.toml")
    assert main(["sensitivity", model, "--wrt", "c"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "A(p, p)" in err and "by c at c = 3.0" in err and "kink" in err
    assert main(["sensitivity", model, "--wrt", "c", "--set", "c=4", "--json"]) == 0  # off the kink: -(1 + 1)/m
    assert '"c": -1.0' in capsys.readouterr().out


def test_parameter_derivative_of_a_negative_value_and_a_step():
    m, c = sympy.symbols("m c")
    assert parameter_derivative(sympy.Abs(m) * c, m, {"m": -2.0, "c": 3.0}, "A(x, x)") == -c
    assert parameter_derivative(sympy.Heaviside(m - 1) * c, m, {"m": 2.0, "c": 3.0}, "A(x, x)") == 0
    with pytest.raises(NoParameterDerivative, match="B\\(x, u\\): no derivative by m at m = 1.0"):
        parameter_derivative(sympy.Max(m, 1) * c, m, {"m": 1.0, "c": 3.0}, "B(x, u)")


def test_inspect_names_the_kink_of_a_coulomb_law(capsys):
    """``c v + sign(v)`` at rest steps from -1 to 1: it has no derivative there, and inspect refuses it (it printed
    A = -c/m, a damper without its Coulomb force, and a note); beside it (v = p/m = 1) its slope is c = 3."""
    from ehspcs_sym.cli import main

    assert main(["inspect", str(MODELS / "coulomb_damper.toml")]) == 2
    assert ("the law of 'd' has no derivative at the operating point (f(d) = 0): it steps there, from e = -1 below "
            "to 1 above") in capsys.readouterr().err
    assert main(["inspect", str(MODELS / "coulomb_damper.toml"), "--at", "p=2"]) == 0
    assert "nonlinear d: damping d effort/d flow = 3 at f(d) = 1" in capsys.readouterr().out
