"""A switch of a step inside a sample is resolved to about h/4096, and the run says so once, with the samples' local error estimate.

``end_stop_sign.toml`` integrates ``z = sign(v)`` of a mass on a spring with an end stop: every sign change
of ``v`` inside a sample leaves ``z`` off by up to h/4096 (2e-8 to 7e-8 s at h = 1e-3), far beyond the
1e-9 tolerance.  The reference is scipy's Radau at rtol 1e-12 with event location on ``p = 0`` and on
``x_s = d``, ``z`` summed exactly from the crossing times, under the tool's own held inputs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main

MODEL = Path(__file__).parent / "data" / "models" / "end_stop_sign.toml"
MODEL_M, K, KS, D, B = 1.0, 100.0, 1e5, 0.02, 2.0  # the file's parameter values


def _reference(t: np.ndarray, force: np.ndarray) -> tuple[np.ndarray, list[int]]:
    """``(p, x_s, z)`` at every sample by event-located Radau, and the samples holding a sign change of ``p``."""
    from scipy.integrate import solve_ivp

    y, z = np.zeros(2), 0.0
    states, switching = [np.zeros(3)], []
    for k in range(len(t) - 1):
        u, tc, t1 = force[k], t[k], t[k + 1]

        def rhs(_, s, engaged):
            return [u - K * s[1] - KS * engaged * (s[1] - D) - B * s[0] / MODEL_M, s[0] / MODEL_M]

        def stop(_, s, engaged):
            return s[1] - D

        stop.terminal = True
        crossed = False
        while tc < t1:
            engaged = 1.0 if (y[1] > D or (y[1] == D and y[0] > 0)) else 0.0
            sol = solve_ivp(rhs, (tc, t1), y, method="Radau", rtol=1e-12, atol=1e-15, args=(engaged,),
                            events=[stop, lambda _, s, e: s[0]], dense_output=True)
            end = sol.t[-1]
            cuts = [tc, *[c for c in sol.t_events[1] if tc < c < end], end]
            signs = [np.sign(sol.sol(0.5 * (a + b))[0]) for a, b in zip(cuts[:-1], cuts[1:])]
            crossed |= any(a * b < 0 for a, b in zip(signs[:-1], signs[1:]))  # p changes sign (not at rest at 0)
            z += sum(sign * (b - a) for sign, a, b in zip(signs, cuts[:-1], cuts[1:]))
            y, tc = sol.y[:, -1].copy(), end
            if sol.status == 1:  # at the stop: step just past it on the side the motion goes
                y[1] = D + (1e-16 if y[0] > 0 else -1e-16)
        if crossed:
            switching.append(k)
        states.append(np.array([y[0], y[1], z]))
    return np.array(states), switching


def test_an_unresolved_switch_is_counted_with_a_bound_that_covers_the_true_error(capsys):
    """Open loop at h = 1e-3 over 0.3 s: the run names the samples that ended at h/4096 short of the tolerance,
    the first of them no later than the reference's first sign change of v, and its summed error bound covers
    the error the reference finds in z, which is far beyond the tolerance (the warning is not idle)."""
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
    from ehspcs_sym.simulate.signals import parse_inputs

    system = compile_model(str(MODEL))
    run = simulate_open_loop(system, parse_inputs(["F=sine(20, 2)"], system.inputs), system.graph.parameter_values,
                             OpenLoopOptions(t_end=0.3, h=1e-3, integrator="radau"))
    reference, switching = _reference(run.t, run.inputs[:, 0])
    assert [s.name for s in system.states] == ["p", "xs", "z"]
    assert len(switching) >= 4  # v changes sign inside four samples or more
    error = np.abs(run.states[:, 2] - reference[:, 2])
    assert error.max() > 100 * 1e-9 * np.abs(reference[:, 2]).max()  # a real miss, not rounding

    unmet = run.unmet
    assert unmet is not None and unmet.state == "z"
    assert unmet.count >= len(switching) and unmet.samples == len(run.t) - 1
    assert unmet.first_t <= run.t[switching[0]] + 1e-12
    assert unmet.bound >= error.max()  # the bound covers the accumulated error
    jumps = np.abs(np.diff(run.states[:, 2] - reference[:, 2]))
    assert unmet.worst >= jumps.max()  # and the worst sample's its own
    assert unmet.relative == pytest.approx(unmet.bound / np.abs(run.states[:, 2]).max())

    assert main(["simulate", str(MODEL), "--input", "F=sine(20, 2)", "--t-end", "0.3", "--h", "1e-3"]) == 0
    (line,) = [line for line in capsys.readouterr().err.splitlines() if "finest substep" in line]
    assert line.startswith("ehspcs-gen: warning: ") and f"{unmet.count} of {unmet.samples} samples" in line
    assert f"the first over t = [{unmet.first_t:.6g}," in line and f"{unmet.bound:.3g} in z" in line


def test_a_closed_loop_with_a_switch_says_it_in_its_warnings_and_json(tmp_path, capsys):
    """The motor-screw loop cycling against its end stop, with z = sign(v) integrated: simulate --json carries
    the record and one warning, and there are at least as many counted samples as samples over which the logged
    v changes sign (22 here), the first no later than the first of those."""
    base = (Path(__file__).parent / "data" / "models" / "motor_screw_stop.toml").read_text()
    model = tmp_path / "sign_loop.toml"
    model.write_text(base.replace('name = "motor_screw_stop"', 'name = "sign_loop"') + '\n[integrators]\nz = "sign(f(jx))"\n')
    csv = tmp_path / "run.csv"
    assert main(["simulate", str(model), "--json", "--csv", str(csv)]) == 0
    captured = capsys.readouterr()
    summary = json.loads(captured.out)
    record = summary["unmet_substeps"]
    assert record is not None and record["state"] == "z" and record["samples"] == summary["samples"]
    lines = [w for w in summary["warnings"] if "finest substep" in w]
    assert len(lines) == 1 and f"{record['count']} of {record['samples']} samples" in lines[0]
    assert captured.err.count("finest substep") == 1
    table = np.genfromtxt(csv, delimiter=",", names=True)
    v, t = table["v"], table["t"]
    changes = np.flatnonzero(np.sign(v[1:]) * np.sign(v[:-1]) < 0)  # v changes sign over sample k
    assert len(changes) >= 10 and record["count"] >= len(changes)
    assert record["first_t_s"] <= t[changes[0]] + 1e-12
    assert main(["energy", str(model), "--json"]) == 0  # the energy path: the same record in its JSON, one warning
    captured = capsys.readouterr()
    assert json.loads(captured.out)["unmet_substeps"] == record and captured.err.count("finest substep") == 1


def test_the_closed_loop_bound_covers_each_switch_samples_own_error(tmp_path):
    """Each sample of the cycling loop over which v changes sign, integrated again from its logged state under its
    logged voltage by scipy's Radau at rtol 1e-12 with event location on v = 0 (z summed exactly from the crossing
    times; z does not act back on the plant): the error in z the sample itself adds is within the worst sample's
    bound, their sum within the summed bound, and beyond the tolerance."""
    from scipy.integrate import solve_ivp

    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import scenario

    base = (Path(__file__).parent / "data" / "models" / "motor_screw_stop.toml").read_text()
    model = tmp_path / "sign_loop.toml"
    model.write_text(base.replace('name = "motor_screw_stop"', 'name = "sign_loop"') + '\n[integrators]\nz = "sign(f(jx))"\n')
    system = compile_model(str(model))
    run = simulate(system, scenario("step"))
    library = build_library(system)
    library.set_parameters(**system.graph.parameter_values)
    names = [s.name for s in system.states]
    iz, iv = names.index("z"), system.output_names.index("v")
    v = run.output("v")
    switching = np.flatnonzero(np.sign(v[1:]) * np.sign(v[:-1]) < 0)
    assert len(switching) >= 10
    errors = []
    for k in switching:
        start, u = run.states[k].copy(), run.inputs[k]
        sol = solve_ivp(lambda _, y: library.rhs(y, u), (run.t[k], run.t[k + 1]), start, method="Radau", rtol=1e-12,
                        atol=1e-16, dense_output=True, events=lambda _, y: library.outputs(y, u)[iv],
                        jac=lambda _, y: library.jacobian_x(y, u))
        cuts = [run.t[k], *sol.t_events[0], run.t[k + 1]]
        z = start[iz] + sum(np.sign(library.outputs(sol.sol(0.5 * (a + b)), u)[iv]) * (b - a) for a, b in zip(cuts[:-1], cuts[1:]))
        errors.append(abs(run.states[k + 1, iz] - z))
    errors = np.array(errors)
    unmet = run.unmet
    assert errors.max() > 10 * 1e-9 * np.abs(run.states[:, iz]).max()  # 38 times the tolerance, at h = 1e-4
    assert errors.max() <= unmet.worst and errors.sum() <= unmet.bound
