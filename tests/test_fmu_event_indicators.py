"""The FMU's event indicators: the switching functions of the right-hand side (``ehspcs_sym/switching.py``).

Before, every FMU declared ``numberOfEventIndicators="0"``.  Model Exchange of ``stop_friction_mass`` (Coulomb
friction F_c sign(v), an end stop k_s max(x - x_s, 0)) with F = 12 N then ground CVode to "mxstep steps taken" at
t = 0.699 s (with F = 3 N at 0.199 s), where the mass sticks (the load within the friction's bound: the equations have no solution beyond,
as ``simulate`` refuses).  Now the importer locates each switch (v = 0, x = x_s), and the event where the mass
sticks ends the run with the reason, at the time an event-located reference gives.
"""

from __future__ import annotations

import ctypes
from pathlib import Path

import numpy as np
import pytest
import sympy
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Model
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main
from ehspcs_sym.switching import switching_functions

MODELS = Path(__file__).resolve().parent / "data" / "models"
M, C, K, K_S, X_S, F_C = 1.0, 4.0, 1000.0, 1e8, 5e-3, 0.5
"""stop_friction_mass.toml's values."""


@pytest.fixture(scope="module")
def stop_fmu(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fmu") / "stop_friction_mass.fmu"
    assert main(["fmu", str(MODELS / "stop_friction_mass.toml"), "--out", str(path)]) == 0
    return path


def test_switching_functions_of_each_kind():
    x, v, u, a = sympy.symbols("x v u a")
    varying = (x, v, u)
    found = switching_functions([
        sympy.sign(v) + sympy.Abs(-v),  # one surface, v = 0, whatever the sign it is written with
        sympy.Max(x - a, 0) + sympy.Min(u, 2 * x),
        sympy.Heaviside(u - 1) * sympy.sign(a),  # sign(a): parameters alone, constant during a run
        sympy.Piecewise((x, v > a), (0, True)),
    ], varying)
    expected = [v, x - a, 2 * x - u, u - 1, v - a]
    assert len(found) == len(expected)
    assert all(any(sympy.expand(e - z) == 0 or sympy.expand(e + z) == 0 for z in found) for e in expected)
    assert switching_functions([x**2 + sympy.tanh(v)], varying) == ()


def test_indicators_declared_and_evaluated(stop_fmu, tmp_path):
    description = read_model_description(str(stop_fmu))
    assert description.numberOfEventIndicators == 2
    vr = {v.name: v.valueReference for v in description.modelVariables}
    model = FMU2Model(guid=description.guid, unzipDirectory=extract(str(stop_fmu), str(tmp_path)),
                      modelIdentifier=description.modelExchange.modelIdentifier, instanceName="indicators")
    model.instantiate()
    model.setupExperiment(startTime=0.0)
    model.setReal([vr["m"], vr["x_s"]], [2.5, 7e-3])  # values set through the importer, not those it was built with
    model.enterInitializationMode()
    model.exitInitializationMode()
    model.newDiscreteStates()
    model.enterContinuousTimeMode()
    for p, x in ((0.3, 1e-3), (-2.0, 9e-3), (0.0, 7e-3)):
        model.setContinuousStates((ctypes.c_double * 2)(p, x), 2)
        z = (ctypes.c_double * 2)()
        model.getEventIndicators(z, 2)
        z = np.array(z)
        assert sorted(np.abs(z)) == pytest.approx(sorted([abs(p / 2.5), abs(x - 7e-3)]), rel=1e-15, abs=1e-18)
    model.terminate()
    model.freeInstance()


def test_smooth_model_has_none(tmp_path):
    path = tmp_path / "ehspcs.fmu"
    assert main(["fmu", "ehspcs", "--out", str(path)]) == 0
    assert read_model_description(str(path)).numberOfEventIndicators == 0


def reference(force: float, t_end: float):
    """scipy's Radau on the hand-written equations m p' = F - c p/m - F_c sign(p) - k x - k_s max(x - x_s, 0), x' = p/m,
    each mode (sign(p), the stop's contact) held fixed between the events it locates (v = 0, x = x_s).

    Returns the position as a function of time up to ``t_end`` or the stick, and the time the mass sticks (at a
    v = 0 with ``|F - k x - k_s max(x - x_s, 0)| <= F_c``), or None.
    """
    t0, y0, sv, contact, pieces = 0.0, np.array([0.0, 0.0]), np.sign(force), False, []
    while True:
        def f(t, y, sv=sv, contact=contact):
            p, x = y
            return [force - C * p / M - F_C * sv - K * x - K_S * (x - X_S) * contact, p / M]

        def reverses(t, y, t0=t0, sv=sv):
            return y[0] if t > t0 + 1e-12 else sv

        def touches(t, y, t0=t0, contact=contact):
            return y[1] - X_S if t > t0 + 1e-12 else (1.0 if contact else -1.0)

        reverses.terminal = touches.terminal = True
        run = solve_ivp(f, (t0, t_end), y0, method="Radau", rtol=1e-12, atol=1e-16, events=[reverses, touches],
                        dense_output=True)
        pieces.append((t0, run.t[-1], run.sol))
        stuck = None
        if run.status == 1:
            t0, y0 = run.t[-1], run.y[:, -1].copy()
            if run.t_events[1].size:
                contact, y0[1] = not contact, X_S
            if run.t_events[0].size:
                net = force - K * y0[1] - K_S * max(y0[1] - X_S, 0.0)
                if abs(net) <= F_C:
                    stuck = t0
                sv, y0[0] = np.sign(net), 0.0
        if run.status != 1 or stuck is not None:
            def position(t):
                t = np.asarray(t, dtype=float)
                out = np.full(t.shape, np.nan)
                for a, b, sol in pieces:
                    inside = (t >= a) & (t <= b)
                    if inside.any():
                        out[inside] = sol(t[inside])[1]
                return out

            return position, stuck


def test_model_exchange_refuses_the_stick_with_its_reason(stop_fmu, capfd):
    _, expected = reference(3.0, 1.0)  # short of the stop; at 12 N the stop's contacts first, stuck at 0.69904 s
    assert expected == pytest.approx(0.19909, abs=1e-4)
    with pytest.raises(Exception, match="fmi2NewDiscreteStates"):
        simulate_fmu(str(stop_fmu), fmi_type="ModelExchange", stop_time=1.0, relative_tolerance=1e-8,
                     start_values={"F": 3.0}, output=["x"], output_interval=1e-3)
    log = capfd.readouterr()
    text = log.out + log.err
    assert "sticks on a step law" in text and "F_c*sign(f(fr))" in text
    at = float(text.split("sticks on a step law at t = ")[1].split(":")[0])
    assert at == pytest.approx(expected, abs=1e-4)


def test_model_exchange_follows_reversals_before_the_stick(stop_fmu):
    """Up to the stick (0.1991 s at 3 N) the run is the reference's, to the importer's accuracy."""
    position, stuck = reference(3.0, 0.19)
    assert stuck is None
    result = simulate_fmu(str(stop_fmu), fmi_type="ModelExchange", stop_time=0.19, relative_tolerance=1e-10,
                          start_values={"F": 3.0}, output=["x"], output_interval=1e-3)
    exact = position(result["time"])  # the importer's rows hold each event's time twice, before and after
    assert np.max(np.abs(result["x"] - exact)) < 1e-7 * np.max(np.abs(exact))
