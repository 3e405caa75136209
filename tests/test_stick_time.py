"""A Coulomb friction that sticks is located inside its sample, and one that nothing loads holds the model at rest.

``coast_friction`` (m = 1 kg, c = 0.01 N s/m, F_c sign(v) with F_c = 0.5 N) pushed by 2 N to 0.5 s slides at
v(0.5) = 150 (1 - e^-0.005) m/s; then under 0.3 N (within F_c) it comes to rest at 0.5 + 100 ln((v(0.5) + 20) / 20)
= 4.1723758022 s and sticks: the law gives no force at 0 (sign(0) = 0) to hold the load.  Before, ``simulate``
said the start of the sample the stick was in (4.1723 s, up to h early; 0.699 s for ``stop_friction_mass`` at
h = 1e-3, 4.4e-5 s early) and the Co-Simulation FMU the start of its sub-step ("the step failed at t = 4.879");
now the stick is bisected inside the sample (``<prefix>_step_law_stick``) and said to 1e-8 s.

Under no load (0 N from 0.5 s) the mass comes to rest at 0.5 + 100 ln((v(0.5) + 50) / 50) = 1.9851727500 s and
stays there (sign(0) = 0 needs no force: the coast-down ends at rest, x constant), as Model Exchange's event
decides.  Before, ``simulate`` and Co-Simulation refused it as a stick that "cannot hold the load" (at 1.9851 s).

Oracle: the closed form of m v' = F - F_c sign(v) - c v, x' = v.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from fmpy import simulate_fmu

from ehspcs_sym.cli import main

MODEL = Path(__file__).resolve().parent / "data" / "models" / "coast_friction.toml"
M, C, F_C = 1.0, 0.01, 0.5
"""coast_friction.toml's values."""
PUSH, RELEASED = 2.0, 0.5
"""The push [N] until RELEASED [s]."""


def slide(v0: float, x0: float, force: float, t: float) -> tuple[float, float]:
    """Velocity and position after ``t`` sliding forward (v > 0) under ``force``."""
    terminal = (force - F_C) / C
    decay = math.exp(-C * t / M)
    return terminal + (v0 - terminal) * decay, x0 + terminal * t + (v0 - terminal) * M / C * (1.0 - decay)


def rest_time(v0: float, force: float) -> float:
    """Time for v0 > 0 to slide to rest under ``force`` < F_C."""
    terminal = (force - F_C) / C
    return M / C * math.log((v0 - terminal) / -terminal)


def coast(force: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """``(v, x)`` at ``t`` pushed by PUSH to RELEASED, then ``force`` (within F_C, no other load: at rest, held, from
    the stick) and the stick's time."""
    v_off, x_off = slide(0.0, 0.0, PUSH, RELEASED)
    stick = RELEASED + rest_time(v_off, force)
    v, x = np.zeros(len(t)), np.zeros(len(t))
    for k, time in enumerate(t):
        if time <= RELEASED:
            v[k], x[k] = slide(0.0, 0.0, PUSH, time)
        else:
            v[k], x[k] = slide(v_off, x_off, force, min(time, stick) - RELEASED)
            v[k] = v[k] if time < stick else 0.0
    return v, x, stick


def _simulate(tmp_path, force: float, t_end: float) -> tuple[int, str]:
    table = tmp_path / "force.csv"
    table.write_text(f"t,value\n0,{PUSH}\n{RELEASED},{force}\n")
    code = main(["simulate", str(MODEL), "--input", f"F=table({table}, held)", "--t-end", str(t_end),
                 "--csv", str(tmp_path / "run.csv")])
    return code


def test_the_oracle():
    assert coast(0.3, np.array([0.0]))[2] == pytest.approx(4.1723758022, abs=1e-10)
    assert coast(0.0, np.array([0.0]))[2] == pytest.approx(1.9851727500, abs=1e-10)


def test_simulate_says_the_stick_at_its_time_inside_the_sample(tmp_path, capsys):
    """Under 0.3 N from 0.5 s: refused at 4.172375802 s (measured 2e-13 s off the closed form; before, 4.1723 s)."""
    code = _simulate(tmp_path, 0.3, 5.0)
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    said = re.match(r"ehspcs-gen: error: the run sticks on a step law at t = ([0-9.e-]+) s: fr's law F_c\*sign\(f\(fr\)\) ",
                    err)
    assert said, err
    assert "the load is within the law's bound" in err and "cannot hold the load" in err
    assert float(said.group(1)) == pytest.approx(coast(0.3, np.array([0.0]))[2], abs=1e-8)


def test_simulate_holds_an_unloaded_coast_down_at_rest(tmp_path, capsys):
    """Under 0 N from 0.5 s: the run goes on to 3 s, at rest from the stick at 1.98517 s with x held at the closed
    form's (measured within 1e-12 m), no error (before: refused, "cannot hold the load", at 1.9851 s)."""
    code = _simulate(tmp_path, 0.0, 3.0)
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "ehspcs-gen: error" not in err and "stick" not in err
    lines = (tmp_path / "run.csv").read_text().splitlines()
    header = lines[0].split(",")
    rows = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    t, v, x = rows[:, 0], rows[:, header.index("v")], rows[:, header.index("x")]
    v_ref, x_ref, stick = coast(0.0, t)
    assert t[-1] == pytest.approx(3.0)
    after = t > stick
    assert np.all(v[after] == 0.0) and np.all(x[after] == x[after][0])
    np.testing.assert_allclose(v, v_ref, rtol=0, atol=1e-9)
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-9)


@pytest.fixture(scope="module")
def coast_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fmu") / "coast.fmu"
    assert main(["fmu", str(MODEL), "--out", str(path)]) == 0
    return path


@pytest.mark.parametrize("kind", ["CoSimulation", "ModelExchange"])
def test_the_fmu_holds_an_unloaded_coast_down_at_rest(coast_fmu, kind):
    """From v = 1 m/s under 0 N: at rest from 100 ln(51/50) = 1.98026 s, x held there, in Co-Simulation as in Model
    Exchange (measured: x 1.3e-13 m and 4.1e-10 m off the closed form; before, Co-Simulation failed at 1.9802 s,
    "the run sticks on a step law ... cannot hold the load")."""
    options = {"relative_tolerance": 1e-10} if kind == "ModelExchange" else {}
    result = simulate_fmu(str(coast_fmu), fmi_type=kind, stop_time=3.0, output_interval=1e-2,
                          start_values={"F": 0.0, "p": 1.0}, output=["v", "x"], **options)
    stick = rest_time(1.0, 0.0)
    x_stick = slide(1.0, 0.0, 0.0, stick)[1]
    after = result["time"] > stick + 1e-6
    assert result["time"][-1] == pytest.approx(3.0)
    assert np.all(np.abs(result["v"][after]) <= 1e-12)
    np.testing.assert_allclose(result["x"][after], x_stick, rtol=0, atol=1e-9)


def test_co_simulation_says_the_stick_at_its_time_inside_the_sub_step(coast_fmu, capfd):
    """From v = 1 m/s under 0.3 N: fmi2DoStep fails at the stick, 100 ln(21/20) = 4.8790164169 s (measured 1e-14 s
    off), said as Model Exchange's event says it (before: "the step failed at t = 4.879", the sub-step's start)."""
    with pytest.raises(Exception, match="fmi2DoStep"):
        simulate_fmu(str(coast_fmu), fmi_type="CoSimulation", stop_time=6.0, output_interval=1e-2,
                     start_values={"F": 0.3, "p": 1.0}, output=["v", "x"])
    text = "".join(capfd.readouterr())
    said = re.search(r"fmi2DoStep: the run sticks on a step law at t = ([0-9.e-]+): fr's law F_c\*sign\(f\(fr\)\) "
                     r".*the load is within the law's bound", text)
    assert said, text
    assert float(said.group(1)) == pytest.approx(rest_time(1.0, 0.3), abs=1e-8)
