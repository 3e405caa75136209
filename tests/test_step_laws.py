"""A law made of a step (``sign``, ``Heaviside``) of a state is a nonlinear model, whatever its Jacobian says.

``sign' = 0`` away from the step (``ehspcs_sym.derivatives``), so a spring
``100 sign(x)`` has a Jacobian free of the state, and the model was called
linear: its exact hold dropped the spring's 100 N (the screw ran at
0.00079 m/s where the force balance gives 0.00012 m/s), and ``capability``
died on sympy's ``DiracDelta`` in its Jacobian.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from ehspcs_sym.cli import main

SCREW = (Path(__file__).parent / "data" / "models" / "screw_saturating_spring.toml").read_text()
STEP = SCREW.replace('effort = "k*xs*tanh(x/xs)"', 'effort = "100*sign(x)", energy = "100*abs(x)"')


@pytest.fixture
def model(tmp_path):
    assert STEP != SCREW
    path = tmp_path / "sign_spring.toml"
    path.write_text(STEP)
    return path


def test_a_step_law_makes_the_model_nonlinear_and_its_force_is_kept(model, tmp_path, capsys):
    """Oracle: the steady speed of the screw at U = 1 V, F = 0, by hand: U = R_a i + K_t w, K_t i = B_m w + r (c r w +
    100 + M g) with r = lead / (2 pi); the run settles there within 0.1 s (its time constants are a few ms)."""
    import math

    assert main(["inspect", str(model), "--json"]) == 2  # at rest the step 100 sign(x) has no derivative
    assert "the law of 'Ck' has no derivative at the operating point (x = 0): it steps there" in capsys.readouterr().err
    assert main(["inspect", str(model), "--json", "--at", "x=0.001"]) == 0
    assert json.loads(capsys.readouterr().out)["linear"] is False
    target = tmp_path / "run.csv"
    assert main(["simulate", str(model), "--input", "U=1", "--input", "F=0", "--t-end", "0.1", "--h", "1e-3",
                 "--csv", str(target)]) == 0
    assert "radau plant" in capsys.readouterr().out
    header, *rows = target.read_text().splitlines()
    speed = float(rows[-1].split(",")[header.split(",").index("v")])
    R_a, K_t, B_m, c, M, g = 1.5, 0.3, 2e-4, 800.0, 20.0, 9.81
    r = 4e-3 / (2 * math.pi)
    omega = (K_t / R_a - (100 + M * g) * r) / (K_t**2 / R_a + B_m + c * r * r)  # U = 1 V
    assert speed == pytest.approx(omega * r, rel=1e-6)


def test_capability_of_a_step_law_answers_without_a_traceback(model, capsys):
    assert main(["capability", str(model), "--u-max", "48", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["free_speed_m_s"] > 0 and "tends to a finite limit" in data["motion"]


@pytest.mark.parametrize("h, tolerance", [(1e-4, 1e-8), (1e-3, 1e-7)])
def test_an_integrator_of_a_step_makes_the_model_nonlinear_and_its_switch_is_resolved(tmp_path, capsys, h, tolerance):
    """An integrator of sign(i) on the RLC was called linear (its rate's Jacobian is 0) and the exact hold kept it at
    0; the integral of sign(i) over 0.1 s is 0.1 - 2 (0.1 - pi/w), w = sqrt(1/(L C) - (R/2L)^2), the current
    changing sign once, at pi/w = 0.0720731 s.  The generated step called the model linear too (one Newton iteration,
    at f(x0): the sample holding the switch was integrated as if the current kept its sign, 5.4e-5 off at h = 1e-4);
    at h = 1e-3 the switch lies 7 % into its sample, before the first stage point of one and of two steps, so the two
    counts agreed on a sample 0.146 h off, and only the embedded estimate sees it (f at the start is not f at the
    stages).  Now the sample is split down to h / 4096 around the switch."""
    import math

    model = tmp_path / "rlc_sign.toml"
    model.write_text((Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text()
                     + '[integrators]\nQs = "sign(f(L1))"\n')
    assert main(["inspect", str(model), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["linear"] is False
    target = tmp_path / "run.csv"
    assert main(["simulate", str(model), "--input", "E=1", "--t-end", "0.1", "--h", str(h), "--csv", str(target)]) == 0
    header, *rows = target.read_text().splitlines()
    integral = float(rows[-1].split(",")[header.split(",").index("Qs")])
    w = math.sqrt(1 / (0.5 * 1e-3) - (10.0 / (2 * 0.5)) ** 2)
    assert abs(integral - (0.1 - 2 * (0.1 - math.pi / w))) < tolerance
