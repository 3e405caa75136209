"""A run of a model with end stops does not estimate the creep its notes would drop (``simulate/run.py``).

The linear estimate of how fast the load pushes the piston back at full
voltage (``physics_warnings``, decided on 60 and 90 digit matrices) ignores
the stops, so a model with a ``stroke`` never shows it: the run says what
happened instead.  The run no longer computes it for such a model (a fifth
of a second of the rig's half of the report).  Oracles: ``physics_warnings``
called afresh on the same run gives only notes the stops' rule drops (on the
rig's holds, none at all); a model without stops still gets its estimate, and
its note ("cannot hold 70 kN", the paper model, which holds 1.33 kN).
"""

from __future__ import annotations

import pytest

from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate import run as run_module
from ehspcs_sym.simulate.run import SimulateOptions, physics_warnings, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import SCENARIOS


@pytest.fixture(scope="module")
def rig():
    system = compile_model("ehspcs_rig")
    return system, prepare_plant(system)


def test_a_model_with_stops_skips_the_creep_estimate_and_loses_no_note(rig, monkeypatch):
    system, plant = rig
    assert "stroke" in system.graph.parameter_values
    calls = []
    monkeypatch.setattr(run_module, "physics_warnings", lambda *args, **kwargs: calls.append(args) or [])
    scenario = SCENARIOS["hold"].with_options(load=210e3, t_end=0.05)
    trajectory = simulate(system, scenario, SimulateOptions(), plant)
    assert calls == []  # not estimated for a model with stops
    monkeypatch.undo()
    point = plant.rest_state(system, scenario.x_start)
    estimate = physics_warnings(trajectory, plant.numeric(system, point), system, plant.linearised_at(system, point))
    assert [note for note in estimate if not note.startswith("the drive cannot hold")] == []  # all the rule drops


def test_a_model_without_stops_still_gets_the_estimate(monkeypatch):
    system = compile_model(None)
    assert "stroke" not in system.graph.parameter_values
    calls = []
    estimate = run_module.physics_warnings
    monkeypatch.setattr(run_module, "physics_warnings", lambda *args, **kwargs: calls.append(1) or estimate(*args, **kwargs))
    trajectory = simulate(system, SCENARIOS["hold"].with_options(load=70e3, t_end=0.02))
    assert calls == [1]
    assert any(note.startswith("the drive cannot hold 70 kN") for note in trajectory.warnings)
