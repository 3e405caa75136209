"""The error-controlled Radau sample (``<prefix>_advance_energy``) holds its energies and a stiff layer at its start.

Before, a count of equal Radau steps was kept when the states of two counts agreed (or the embedded estimate of the
states was within 1e-9): the per-sample power integrals were under no control, and two counts that both stepped over
a decay far faster than their steps agreed on the same error.  Two silent wrong numbers followed:

- ``report`` of a relief-valved volume (``VALVE_NODE``) whose valve settles in 2.4e-4 s inside a sample of 0.05 s gave
  the stage ``stored1 = e(C1)*f(C1)`` 146521 J, 1.3 % above its exact value ``V1(T)^2 / (2 Cap)`` (144685 J);
- ``simulate`` of the stuck stick-slip mass at ``--h 10`` gave the states at t = 10 s 3.8e-7 (p) and 5e-7 (x) off an
  independent Radau, without a warning (counts 4 and 8 agreed; the stick is 2e4 1/s).

The oracles here are independent of the tool: an exact identity of the stored energy, and scipy's Radau on the
hand-written equations with the energies as quadrature states.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main

MODELS = Path(__file__).resolve().parent / "data" / "models"

VALVE_NODE = """format = "ehspcs-bondgraph/1"
name = "valvenode"
doc = "a flow source into a volume with a line inertance, relieved to a tank, drained through an orifice"
bonds = ["Q -> n", "n -> C1", "n -> rv.a", "rv.b -> T", "n -> jl", "jl -> L", "jl -> n2", "n2 -> C2", "n2 -> orf.a", "orf.b -> T2"]
[parameters]
Cap = { value = 0.2, unit = "mm^3/kPa" }
Cap2 = { value = 2, unit = "L/MPa" }
Lf = { value = 1e9, unit = "kg/m^4" }
ps = { value = 50, unit = "bar" }
Ko = { value = 5, unit = "L/(min*bar)" }
bnd = { value = 1, unit = "bar" }
pT = { value = 3, unit = "bar" }
Ao = { value = 2, unit = "mm^2" }
pc = { value = 0.5, unit = "bar" }
[inputs]
Q_in = { unit = "m^3/s" }
[elements]
Q = { kind = "Sf", input = "Q_in" }
n = { kind = "0" }
C1 = { kind = "C", value = "Cap", state = "V1" }
T = { kind = "Se", value = "pT" }
jl = { kind = "1" }
L = { kind = "I", value = "Lf", state = "G" }
n2 = { kind = "0" }
C2 = { kind = "C", value = "Cap2", state = "V2" }
T2 = { kind = "Se", value = "0" }
[components]
rv = { type = "relief_valve", p_set = "ps", K_open = "Ko", band = "bnd" }
orf = { type = "orifice", A_o = "Ao", p_cr = "pc" }
[outputs]
p1 = "e(C1)"
p2 = "e(C2)"
q = "f(L)"
[stages]
supplied = "e(Q)*f(Q)"
stored1 = "e(C1)*f(C1)"
line = "e(n)*f(L)"
"""

# the stick-slip mass of tests/data/models/stick_slip_mass.toml, by hand
MASS, DAMPING, STIFFNESS, HARDENING, COULOMB, STICK_SPEED = 1.0, 4.0, 1000.0, 1e7, 2.0, 1e-4


def _stick_slip(t, y, force=1.0):
    """(p, x) and the quadrature states of the damper's and the friction's dissipation."""
    p, x = y[0], y[1]
    v = p / MASS
    friction = COULOMB * np.tanh(v / STICK_SPEED)
    return [force - DAMPING * v - friction - STIFFNESS * x - HARDENING * x ** 3, v, DAMPING * v * v, friction * v]


def _stick_slip_jacobian(t, y, force=1.0):
    v = y[0] / MASS
    slope = COULOMB / STICK_SPEED / np.cosh(v / STICK_SPEED) ** 2
    friction = COULOMB * np.tanh(v / STICK_SPEED)
    return [[-(DAMPING + slope) / MASS, -STIFFNESS - 3 * HARDENING * y[1] ** 2, 0, 0], [1 / MASS, 0, 0, 0],
            [2 * DAMPING * v / MASS, 0, 0, 0], [(slope * v + friction) / MASS, 0, 0, 0]]


def _oracle(t_end: float) -> np.ndarray:
    solution = solve_ivp(_stick_slip, (0.0, t_end), [0.0, 0.0, 0.0, 0.0], method="Radau", rtol=1e-12, atol=1e-22,
                         jac=_stick_slip_jacobian)
    return solution.y[:, -1]


def test_report_stage_energy_of_a_valve_settling_inside_one_sample(tmp_path):
    """stored1 = e(C1)*f(C1) is d/dt V1^2/(2 Cap) from V1(0) = 0: its energy is V1(T)^2/(2 Cap) (was 1.3 % above)."""
    model = tmp_path / "valvenode.toml"
    model.write_text(VALVE_NODE)
    out = tmp_path / "rep"
    assert main(["report", str(model), "--out", str(out)]) in (0, None)
    row = next(line for line in (out / "report.md").read_text().splitlines() if line.startswith("| stored1 "))
    energy = float(row.split("|")[-3])
    with (out / "step_response.csv").open() as handle:
        final = list(csv.DictReader(handle))[-1]
    capacitance = 0.2e-9 / 1e3  # 0.2 mm^3/kPa
    exact = float(final["V1"]) ** 2 / (2.0 * capacitance)
    assert abs(exact - 144685.08) < 0.5  # the states were right before too
    assert abs(energy - exact) <= 1e-5 * exact, (energy, exact)


def test_stuck_mass_in_samples_of_ten_seconds_is_right_or_warned(tmp_path, capsys):
    """At --h 10 the stick's layer at t = 0 (2e4 1/s) is inside the first sample: the tool's t = 10 s is within
    1e-8 of an independent Radau, or the run says that sample did not meet the tolerance (was 5e-7 off, silent)."""
    table = tmp_path / "ss.csv"
    assert main(["simulate", str(MODELS / "stick_slip_mass.toml"), "--input", "F=step(0,1)", "--t-end", "20",
                 "--h", "10", "--csv", str(table)]) in (0, None)
    warned = "without meeting the tolerance" in capsys.readouterr().err
    with table.open() as handle:
        row = next(r for r in csv.DictReader(handle) if float(r["t"]) == 10.0)
    reference = _oracle(10.0)
    error = max(abs(float(row["p"]) - reference[0]) / abs(reference[0]), abs(float(row["x"]) - reference[1]) / reference[1])
    assert error < 1e-8 or warned, error


def test_advance_energy_of_the_stuck_mass_against_quadrature_states():
    """One sample of 2 s from rest (the stick's layer inside it): its states and dissipations against scipy's Radau
    with them as quadrature states, to the tolerance, or the sample recorded as not meeting it (before: counts 1
    and 2 agreed, kept silently, the states 3.2e-6 and the dissipations 2.3e-5 off)."""
    from ehspcs_sym.analysis.operating_point import as_system, parameter_values
    from ehspcs_sym.codegen.build import build_library

    system = as_system(MODELS / "stick_slip_mass.toml")
    library = build_library(system)
    library.set_parameters(**parameter_values(system, {}))
    library.reset_advance_record()
    energy = np.zeros(library.npowers)
    state, _ = library.advance_energy([0.0, 0.0], [1.0], 2.0, energy)
    reference = _oracle(2.0)
    names = list(system.resistors)
    errors = [*(np.abs(state - reference[:2]) / np.abs(reference[:2])),
              *(abs(energy[2 + names.index(name)] - value) / value  # P_supplied, P_absorbed, every R in order
                for name, value in (("d", reference[2]), ("fr", reference[3])))]
    assert max(errors) <= 1e-8 or library.advance_record().unmet == 1, errors
