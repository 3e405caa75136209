"""A fast, hardly damped mode that the error-controlled Radau samples damp out is said, once per run.

The built-in model (and ``ehspcs_rig``) has a shaft mode of 131 kHz, damping ratio 1.4e-8 (``V1``, ``P3``):
at ``h = 1e-4`` the L-stable Radau steps of every coarse count remove it (counts 4 and 8 keep 5e-4 and 1e-4
of it over a sample and agree), so ``<prefix>_advance`` took the samples as converged with ``V1`` 7.4e-4 of
its peak off the exact hold, and said nothing.  ``--min-substeps`` makes the samples follow it.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.simulate.fast_modes import KEPT, hiding_pair, radau_factor, unfollowed_mode

MODELS = Path(__file__).parent / "data" / "models"


def _run_json(capsys, *argv: str) -> tuple[dict, list[str]]:
    assert main(list(argv)) == 0
    captured = capsys.readouterr()
    return json.loads(captured.out), [line for line in captured.err.splitlines() if line.startswith("ehspcs-gen: warning:")]


def _shaft_eigenvalue(A: np.ndarray) -> complex:
    """numpy's eigenvalue of ``A`` with the largest imaginary part (the shaft mode, Im > 0)."""
    values = np.linalg.eigvals(A)
    return complex(values[np.argmax(values.imag)])


def test_radau_factor_on_the_imaginary_axis():
    """|R(iy)| of Radau IIA: its closed form, 0.32 at y = 10 and 0.15 at 20 (about 3/y), 1 - y^6/7200 for small y."""
    for y in (0.3, 1.0, 10.0, 20.0, 82.0):
        closed = 1 / np.sqrt(1 + y ** 6 / (3600 * (1 + 0.06 * y ** 2 + y ** 4 / 400)))
        assert abs(radau_factor(1j * y)) == pytest.approx(closed, rel=1e-12)
    assert abs(radau_factor(10j)) == pytest.approx(0.3214, abs=1e-4)
    assert abs(radau_factor(20j)) == pytest.approx(0.1528, abs=1e-4)
    assert 1 - abs(radau_factor(0.3j)) == pytest.approx(0.3 ** 6 / 7200, rel=1e-2)
    # the shaft mode at h = 1e-4: the pair (4, 8) hides it; a mode 10 times slower is followed by the counts
    assert hiding_pair(-0.0112 + 821962j, 1e-4)[0] == 8
    assert hiding_pair(-0.0112 + 821962j, 1e-4)[1] < KEPT < hiding_pair(-0.0112 + 82196j, 1e-4)[1]


def test_builtin_model_on_the_radau_path_says_which_mode_it_damps_out(capsys):
    """``simulate --integrator radau`` of the built-in model: one warning line naming the mode, its JSON entry, the
    eigenvalue that of numpy's eigvals of the numeric A (the old code said nothing: 0 unmet, no warning)."""
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.statespace import linearise

    summary, warnings = _run_json(capsys, "simulate", "--integrator", "radau", "--scenario", "hold", "--load", "500",
                                  "--t-end", "0.02", "--json")
    mode = summary["unfollowed_mode"]
    assert mode is not None
    system = compile_model("ehspcs", {})
    expected = _shaft_eigenvalue(linearise(system).numeric(system.graph.parameter_values).A)
    assert complex(mode["eigenvalue_re"], mode["eigenvalue_im"]) == pytest.approx(expected, rel=1e-9)
    assert mode["natural_frequency_Hz"] == pytest.approx(1.308e5, rel=1e-3)
    assert mode["damping_ratio"] < 1e-7
    assert set(mode["states"]) == {"V1", "P3"}
    assert mode["lambda_h"] == pytest.approx(82.2, rel=1e-2)
    assert mode["run_kept"] < 0.9 and mode["following_substeps"] >= 64
    said = [w for w in warnings if "damped it out" in w]
    assert len(said) == 1 and "V1" in said[0] and "1.308e+05 Hz" in said[0] and "--min-substeps" in said[0]
    assert said[0].removeprefix("ehspcs-gen: warning: ") in summary["warnings"]


def test_the_exact_hold_keeps_the_mode_and_says_nothing(capsys):
    """The default (exact zero-order hold) run of the linear built-in model has no such statement."""
    summary, warnings = _run_json(capsys, "simulate", "--scenario", "hold", "--load", "500", "--t-end", "0.02", "--json")
    assert summary["integrator"] == "zoh" and summary["unfollowed_mode"] is None
    assert not any("damped it out" in w for w in warnings)


def test_min_substeps_follows_the_mode_at_a_known_cost():
    """``--min-substeps 512``: V1 within 1e-6 of its peak of the exact hold (6e-4 with the default counts), and the
    run no longer says the mode is damped out."""
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
    from ehspcs_sym.simulate.scenarios import scenario

    system = compile_model("ehspcs", {})
    plant = prepare_plant(system)
    chosen = scenario("hold").with_options(load=500.0, t_end=0.02)
    exact = simulate(system, chosen, SimulateOptions(integrator="zoh"), plant)
    j = exact.state_names.index("V1")
    peak = np.abs(exact.states[:, j]).max()
    errors = {}
    for m in (1, 512):
        run = simulate(system, chosen, SimulateOptions(integrator="radau", min_substeps=m), plant)
        errors[m] = np.abs(run.states[:, j] - exact.states[:, j]).max() / peak
        assert (run.unfollowed is None) == (m == 512)
    assert errors[1] > 1e-4 and errors[512] < 1e-6


def test_min_substeps_is_refused_off_the_radau_path(capsys):
    assert main(["simulate", "--min-substeps", "64", "--t-end", "0.01"]) == 2
    assert "--min-substeps does not apply to the exact zero-order hold" in capsys.readouterr().err
    assert main(["simulate", "--integrator", "radau", "--min-substeps", "5000", "--t-end", "0.01"]) == 2
    assert "expected 1 ... 4096" in capsys.readouterr().err


def test_the_rig_says_it_once(capsys):
    """The nonlinear rig (always on the Radau path): the mode of its linearisation at the held start, against
    numpy's eigvals of that numeric A."""
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
    from ehspcs_sym.simulate.scenarios import scenario

    system = compile_model("ehspcs_rig", {})
    plant = prepare_plant(system)
    chosen = scenario("step").with_options(t_end=0.01)
    run = simulate(system, chosen, SimulateOptions(), plant)
    assert run.integrator == "radau" and run.unfollowed is not None
    start = plant.numeric(system, plant.rest_state(system, chosen.x_start))
    assert run.unfollowed.eigenvalue == pytest.approx(_shaft_eigenvalue(start.A), rel=1e-9)
    assert run.unfollowed.frequency_Hz == pytest.approx(1.308e5, rel=1e-3)
    assert sum("damped it out" in w for w in run.warnings) == 1


@pytest.mark.parametrize("name", ["duffing.toml", "stick_slip_mass.toml", "motor_screw_spring.toml", "screw_linear_spring.toml"])
def test_no_statement_without_such_a_mode(name, capsys):
    """Models whose modes are damped or slower than the sample (motor-screw models among them): nothing
    is said on the Radau path, open loop or closed."""
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.statespace import linearise

    path = str(MODELS / name)
    system = compile_model(path, {})
    numeric = linearise(system).numeric(system.graph.parameter_values)
    assert unfollowed_mode(numeric, 1e-4, 1001) is None
    if "U" in system.inputs:
        summary, warnings = _run_json(capsys, "simulate", path, "--integrator", "radau", "--t-end", "0.05", "--json")
        assert summary["integrator"] == "radau" and summary["unfollowed_mode"] is None
        assert not any("damped it out" in w for w in warnings)
    else:
        assert main(["simulate", path, "--input", "F=step(0.001,1)", "--t-end", "0.05", "--integrator", "radau"]) == 0
        assert "damped it out" not in capsys.readouterr().err


def test_a_well_damped_fast_mode_is_not_said():
    """A stiff decaying mode (and an oscillatory one decaying within the sample) is damped rightly by L-stability."""
    from ehspcs_sym.statespace import NumericStateSpace

    def space(eigenvalue: complex) -> NumericStateSpace:
        a, w = -eigenvalue.real, eigenvalue.imag
        A = np.array([[-a, w], [-w, -a]])
        return NumericStateSpace(A, np.zeros((2, 1)), np.eye(2), np.zeros((2, 1)), ("p", "q"), ("u",), ("p", "q"))

    assert unfollowed_mode(space(-0.01 + 821962j), 1e-4, 1000) is not None
    assert unfollowed_mode(space(-0.5 * 821962 + 0.866 * 821962j), 1e-4, 1000) is None  # damping ratio 0.5
    assert unfollowed_mode(space(-0.01 + 8219j), 1e-4, 1000) is None  # slower than the sample can follow
    kept = (1000,) + (0,) * 12
    assert unfollowed_mode(space(-0.01 + 821962j), 1e-4, 1000, kept) is not None  # one step a sample: damped out
    followed = (0,) * 12 + (1000,)
    assert unfollowed_mode(space(-0.01 + 821962j), 1e-4, 1000, followed) is None  # 4096 steps: followed


def test_fmu_build_warns_of_the_mode():
    from ehspcs_sym.codegen.fmu import FmuOptions, fast_mode_warning
    from ehspcs_sym.pipeline import compile_model

    said = fast_mode_warning(compile_model("ehspcs", {}), FmuOptions("ehspcs"))
    assert said is not None and "Co-Simulation" in said and "can damp it out unseen" in said
    assert fast_mode_warning(compile_model(str(MODELS / "duffing.toml"), {}), FmuOptions("duffing")) is None


def test_the_energy_replay_takes_the_samples_min_substeps():
    """The replay of a run with ``--min-substeps`` takes its samples' steps again, ending where they did."""
    from ehspcs_sym.analysis.energy_states import replay_stages
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, simulate
    from ehspcs_sym.simulate.scenarios import scenario

    system = compile_model("ehspcs", {})
    run = simulate(system, scenario("hold").with_options(load=500.0, t_end=0.002),
                   SimulateOptions(integrator="radau", min_substeps=64))
    library = build_library(system)
    library.set_parameters(**system.graph.parameter_values)
    _, sizes = replay_stages(library, len(system.states), run)
    assert len(sizes) >= 64 * (len(run.t) - 1)
