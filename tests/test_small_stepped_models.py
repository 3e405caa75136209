"""A model of few states whose right-hand side holds a step or kink of a state is stepped with the embedded
error estimate, as large ones are.

``stop_friction_mass`` (two states: an end stop ``k_s max(x - x_s, 0)`` of 1e8 N/m and Coulomb friction
``F_c sign(v)``) had the dense Newton layout, which has no estimate, so its samples were kept where two step
counts agreed; a contact ending before the first stage point of both of the coarsest counts was missed by
both, which agreed: at t = 0.0246 s the momentum lost the contact's impulse, and by 0.05 s the run was 1.8e-3
of its largest momentum off an event-located reference (now 4.9e-9).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ehspcs_sym.cli import main

MODEL = Path(__file__).resolve().parent / "data" / "models" / "stop_friction_mass.toml"
M, C, K, K_S, X_S, F_C = 1.0, 4.0, 1000.0, 1e8, 5e-3, 0.5
"""The model file's values."""


def _reference(h: float, t_end: float) -> np.ndarray:
    """Rows (p, x) at every sample of m v' = F - c v - F_c sgn - k x - k_s max(x - x_s, 0), x' = v, from rest, F =
    20 cos(2 pi 5 t_k) held over each sample: Radau (rtol 1e-12) between located events, the contact x = x_s and
    the velocity's zero, where the mass sticks while |F - spring force| <= F_c (Coulomb's law, the sticking
    phase that sign(v) at v = 0 gives) and otherwise slips towards the net force."""
    state, rows, stuck = np.zeros(2), [np.zeros(2)], True
    for j in range(round(t_end / h)):
        t, t1, force = j * h, (j + 1) * h, 20.0 * np.cos(2.0 * np.pi * 5.0 * j * h)
        for _ in range(50):
            if t >= t1 - 1e-18:
                break
            p, x = state
            contact = x > X_S
            net = force - K * x - K_S * max(x - X_S, 0.0)
            if stuck:
                if abs(net) <= F_C:
                    state = np.array([0.0, x])
                    break
                stuck, sliding = False, np.sign(net)
            else:
                sliding = np.sign(p)

            def rhs(_t, y, s=sliding, f=force, touching=contact):
                return [f - C * y[0] / M - F_C * s - K * y[1] - (K_S * (y[1] - X_S) if touching else 0.0), y[0] / M]

            def stops(_t, y):
                return y[0]

            def touches(_t, y):
                return y[1] - X_S

            stops.terminal, stops.direction = True, -sliding
            touches.terminal, touches.direction = True, (-1 if contact else 1)
            solution = solve_ivp(rhs, (t, t1), state, method="Radau", rtol=1e-12, atol=[1e-15, 1e-17], events=[stops, touches])
            assert solution.success, solution.message
            state, t = solution.y[:, -1].copy(), solution.t[-1]
            if solution.status == 1:
                if solution.t_events[0].size:
                    state[0], stuck = 0.0, True
                else:
                    state[1] = X_S + (-1e-16 if contact else 1e-16)
        else:
            raise AssertionError(f"sample {j}: more than 50 events")
        rows.append(state.copy())
    return np.array(rows)


def test_a_two_state_end_stop_with_coulomb_friction_keeps_its_contacts(tmp_path):
    h, t_end = 1e-4, 0.05
    table = tmp_path / "run.csv"
    assert main(["simulate", str(MODEL), "--input", "F=sine(20,5,90)", "--t-end", str(t_end), "--h", str(h),
                 "--csv", str(table)]) == 0
    run = np.genfromtxt(table, delimiter=",", names=True)
    reference = _reference(h, t_end)
    assert len(run) == len(reference) and run["x"].max() > X_S  # it reaches the stop
    for column, name in enumerate(("p", "x")):
        peak = np.abs(reference[:, column]).max()
        error = np.abs(run[name] - reference[:, column]).max() / peak
        assert error < 1e-7, (name, error)  # p: 1.8e-3 with the dense step, 4.9e-9 now
