"""Mean |power| on every bond over a run (for the drawing's bond widths)."""

from __future__ import annotations

import numpy as np

from ehspcs_sym.equations import SymbolicSystem


def mean_bond_powers(system: SymbolicSystem, states: np.ndarray, inputs: np.ndarray, samples: int = 2000) -> dict[int, float]:
    """The mean of ``|e f|`` of each bond over (at most ``samples`` evenly spaced) samples of a run,
    from the generated C library."""
    from ehspcs_sym.codegen.build import build_library

    library = build_library(system)
    step = max(1, len(states) // samples)
    powers = np.array([library.bond_power(x, u) for x, u in zip(states[::step], inputs[::step])])
    means = np.abs(powers).mean(axis=0)
    return {b.index: float(means[b.index]) for b in system.graph.bonds}


def scenario_bond_powers(system: SymbolicSystem, scenario_name: str, load: float | None = None
                         ) -> tuple[dict[int, float], str, tuple[str, ...]]:
    """Run the closed-loop scenario ``scenario_name`` (``load``: its load force, default the scenario's own) and
    average each bond's ``|e f|``; with what the widths show (the scenario and its load) and the run's warnings
    (a load the drive cannot hold among them, as ``energy`` says)."""
    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import scenario

    chosen = scenario(scenario_name).with_options(load=load)
    trajectory = simulate(system, chosen)
    from ehspcs_sym.analysis.rod_force import load_units

    shown = f"mean |power| of the {chosen.name} scenario, load F = {chosen.load:g} {load_units(system)[0]}"
    return mean_bond_powers(system, trajectory.states, trajectory.inputs), shown, tuple(trajectory.warnings)
