"""A model without a load input ``F`` runs its closed loop from its rest state, as one with it does.

The rest state (``capability.rest_state``: ``v = 0`` at the command, no external load) sets ``F = 0``,
so it needs no input ``F``: a weight is held from the first sample whether or not the model declares a load
(the tester's screw drive holding 50 N without ``F`` started from the zero state, U(0) = 0 V against
0.0796 V, and the weight fell 42 um in 0.1 s, with no warning).  A model with no rest state at the command
is refused in one line, never run from the zero state instead.  The oracles: the hand hold
``K_t i = Fg lead``, ``U = R_a i`` and its copper loss ``R_a i^2 t``.
"""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.analysis.energy import analyse
from ehspcs_sym.simulate.run import SimulateOptions, SimulationError, simulate
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.statespace import linearise
from tests.conftest import compile_text

SCREW_WEIGHT_NO_F = """
format = "ehspcs-bondgraph/1"
name = "screw_weight_noF"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> Bm", "jm -> S", "S -> jx",
         "jx -> M", "jx -> c", "jx -> Wg"{extra_bonds}]
[parameters]
R_a = {{ value = 1.0, unit = "ohm" }}
L_a = {{ value = 1.0, unit = "mH" }}
K_t = {{ value = 0.5, unit = "N*m/A" }}
J = {{ value = 10.0, unit = "kg*cm^2" }}
B_m = {{ value = 1e-4, unit = "N*m*s/rad" }}
lead = {{ value = 5.0, unit = "mm/rev" }}
M = {{ value = 50.0, unit = "kg" }}
c = {{ value = 2000.0, unit = "N*s/m" }}
Fg = {{ value = 50.0, unit = "N" }}{extra_parameters}
[inputs]
U = {{ unit = "V" }}
[elements]
SU = {{ kind = "Se", input = "U" }}
je = {{ kind = "1" }}
Ra = {{ kind = "R", value = "R_a" }}
La = {{ kind = "I", value = "L_a", state = "lam" }}
K = {{ kind = "GY", value = "K_t" }}
jm = {{ kind = "1" }}
Jm = {{ kind = "I", value = "J", state = "h" }}
Bm = {{ kind = "R", value = "B_m" }}
S = {{ kind = "TF", value = "lead" }}
jx = {{ kind = "1" }}
M = {{ kind = "I", value = "M", state = "pM" }}
c = {{ kind = "R", value = "c" }}
Wg = {{ kind = "Se", value = "Fg" }}{extra_elements}
[integrators]
x = "f(jx)"
[outputs]
x = "x"
v = "f(jx)"
i = "f(je)"
[stages]
electric = "e(SU)*f(SU)"
copper = "e(Ra)*f(Ra)"
"""


def _screw(extra_bonds: str = "", extra_parameters: str = "", extra_elements: str = ""):
    return compile_text(SCREW_WEIGHT_NO_F.format(extra_bonds=extra_bonds, extra_parameters=extra_parameters,
                                                 extra_elements=extra_elements))


def test_an_affine_model_without_a_load_input_starts_held_at_rest():
    """The screw drive holding 50 N, no input F: over the 0.5 s before the step the weight does not move and the
    drive draws the current whose torque carries it (K_t i = Fg lead, at U = R_a i: 0.0795775 A, 0.0795775 V),
    from the first sample; the energy in is the copper loss R_a i^2 t and nothing else (the zero-state start of
    the old code: U(0) = 0 V, x(0.1 s) = -4.2e-5 m)."""
    system = _screw()
    values = system.graph.parameter_values
    assert "F" not in system.inputs
    held_current = values["Fg"] * values["lead"] / values["K_t"]  # lead in m/rad: 5 mm / 2 pi
    assert held_current == pytest.approx(0.0795775, rel=1e-6)
    chosen = scenario("step").with_options(t_end=0.5)
    trajectory = simulate(system, chosen, SimulateOptions())
    assert trajectory.input("U")[0] == pytest.approx(values["R_a"] * held_current, rel=1e-9)
    assert trajectory.output("i")[0] == pytest.approx(held_current, rel=1e-9)
    assert np.abs(trajectory.output("x")).max() < 1e-15  # held: the hand value is 0
    report = analyse(system, trajectory, linearise(system).numeric(values))
    assert report.energy_in_J == pytest.approx(values["R_a"] * held_current**2 * 0.5, rel=1e-9)


def test_an_affine_model_without_a_rest_state_is_refused_not_run_from_the_zero_state():
    """A constant pump flow into a chamber on the rod (Q0 = A v at any steady state) leaves no state held still:
    the run is refused naming the rest state, not started from the zero state."""
    system = _screw(', "Qs -> n", "n -> Cn", "n -> T", "T -> jx"',
                    '\nQ0 = { value = 1.0, unit = "L/min" }\nCn = { value = 0.5, unit = "cm^3/bar" }\nA = { value = 10.0, unit = "cm^2" }',
                    '\nQs = { kind = "Sf", value = "Q0" }\nn = { kind = "0" }\nCn = { kind = "C", value = "Cn", state = "Vn" }'
                    '\nT = { kind = "TF", value = "1/A" }')
    with pytest.raises(SimulationError, match="starts held still at its rest state") as caught:
        simulate(system, scenario("step").with_options(t_end=0.01), SimulateOptions())
    assert "no steady state found" in str(caught.value)


PRELOADED_SOLENOID = """
format = "ehspcs-bondgraph/1"
name = "sat_solenoid"
doc = "solenoid: saturating flux law, a hardening return spring with a preload F0 on the armature, no load input"
bonds = ["SU -> je", "je -> Rc", "je -> Lc", "je -> G", "G -> jx", "jx -> m", "jx -> d", "jx -> sp"]
[parameters]
Rc = { value = 6.0, unit = "ohm" }
L0 = { value = 50.0, unit = "mH" }
lam_s = { value = 0.3, unit = "Wb" }
Kg = { value = 8.0, unit = "N/A" }
m = { value = 40.0, unit = "g" }
c = { value = 5.0, unit = "N*s/m" }
k1 = { value = 2.0, unit = "N/mm" }
k3 = { value = 5e8, unit = "N/m^3" }
F0 = { value = 2.0, unit = "N" }
[inputs]
U = { unit = "V" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Rc = { kind = "R", value = "Rc" }
Lc = { kind = "I", flow = "lam/L0*(1 + (lam/lam_s)**2)", state = "lam" }
G = { kind = "GY", value = "Kg" }
jx = { kind = "1" }
m = { kind = "I", value = "m", state = "pm" }
d = { kind = "R", value = "c" }
sp = { kind = "C", effort = "F0 + k1*x + k3*x**3", state = "x" }
[outputs]
i = "f(je)"
x = "x"
v = "f(jx)"
"""
SOLENOID = dict(Rc=6.0, L0=0.05, lam_s=0.3, Kg=8.0, m=0.04, c=5.0, k1=2e3, k3=5e8, F0=2.0)


def _solenoid_rates(t, y, u):
    """The solenoid by hand: i = lam/L0 (1 + (lam/lam_s)^2), v = p/m; coil, armature, position."""
    p = SOLENOID
    lam, pm, x = y
    i, v = lam / p["L0"] * (1 + (lam / p["lam_s"]) ** 2), pm / p["m"]
    return [u - p["Rc"] * i - p["Kg"] * v, p["Kg"] * i - p["c"] * v - p["F0"] - p["k1"] * x - p["k3"] * x**3, v]


def test_a_nonlinear_model_without_a_load_input_runs_its_closed_loop_from_rest():
    """The preloaded solenoid (U, x, v, no F) was refused by every closed-loop command ("capability needs inputs U
    and F"). It starts held at its rest by hand: Kg i = F0, lam from the saturating law (a cubic), U = Rc i; the
    armature stays at 0 until the step; from 0.74 s to the end (0.8 s) the states equal scipy's Radau on the hand
    equations driven by the run's own held voltages."""
    from scipy.integrate import solve_ivp

    system = compile_text(PRELOADED_SOLENOID)
    assert "F" not in system.inputs
    p = SOLENOID
    current = p["F0"] / p["Kg"]
    (lam,) = [r.real for r in np.roots([1 / (p["L0"] * p["lam_s"] ** 2), 0, 1 / p["L0"], -current]) if abs(r.imag) < 1e-12]
    trajectory = simulate(system, scenario("step").with_options(t_end=0.8), SimulateOptions())
    names = trajectory.state_names
    assert trajectory.integrator == "radau"
    assert trajectory.input("U")[0] == pytest.approx(p["Rc"] * current, rel=1e-9)
    assert trajectory.states[0, names.index("lam")] == pytest.approx(lam, rel=1e-9)
    before = trajectory.t < 0.75
    assert np.abs(trajectory.output("x")[before]).max() < 1e-12
    first, last = int(np.searchsorted(trajectory.t, 0.74)), len(trajectory.t) - 1
    y = trajectory.states[first, [names.index(n) for n in ("lam", "pm", "x")]]
    for k in range(first, last):
        y = solve_ivp(_solenoid_rates, (trajectory.t[k], trajectory.t[k + 1]), y, method="Radau", rtol=1e-11,
                      atol=1e-14, args=(trajectory.input("U")[k],)).y[:, -1]
    x = trajectory.states[last, names.index("x")]
    assert abs(x) > 1e-4 and y[2] == pytest.approx(x, rel=1e-9)  # 1.2e-13 measured


def test_capability_and_the_closed_loop_name_what_they_miss():
    """Without F: capability (a hold solves for the load) names F; without U the closed-loop commands name U, x, v
    for the closed loop, not a requirement of capability."""
    from ehspcs_sym.analysis.capability import CapabilityError, capability
    from ehspcs_sym.simulate.controllers import PlantError

    with pytest.raises(CapabilityError, match="missing: F$"):
        capability(compile_text(PRELOADED_SOLENOID))
    driven = compile_text(PRELOADED_SOLENOID.replace('input = "U"', 'input = "Q"').replace('U = { unit = "V" }', 'Q = { unit = "V" }'))
    with pytest.raises(PlantError, match=r"the closed loop \(simulate, energy, draw --scenario, sweep\) needs an input U.*missing: U$"):
        simulate(driven, scenario("step").with_options(t_end=0.01), SimulateOptions())


@pytest.mark.parametrize("command", [["simulate"], ["energy"], ["draw", "--scenario", "step"], ["sweep", "--grid", "Rc=5,6"]])
def test_every_closed_loop_command_names_the_missing_voltage_input(command, tmp_path, capsys, monkeypatch):
    """A nonlinear model without U: each closed-loop command refuses in one line naming U (it named capability's
    inputs U and F before), and sweep before it starts its cluster."""
    import ehspcs_sym.sweep.engine as engine
    from ehspcs_sym.cli import main

    def started(*args, **kwargs):
        raise AssertionError("the sweep started its cluster before refusing")

    monkeypatch.setattr(engine, "dask_client", started)
    model = tmp_path / "solenoid_q.toml"
    model.write_text(PRELOADED_SOLENOID.replace('input = "U"', 'input = "Q"').replace('U = { unit = "V" }', 'Q = { unit = "V" }'))
    out = ["--out", str(tmp_path / ("sw.csv" if command[0] == "sweep" else "d.svg"))] if command[0] in ("sweep", "draw") else []
    assert main([command[0], str(model), *command[1:], *out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and "capability" not in err
    assert "the closed loop (simulate, energy, draw --scenario, sweep) needs an input U" in err and err.endswith("missing: U\n")
