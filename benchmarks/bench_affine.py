"""An affine model on the exact hold with its constants against the Radau step it took before (a minute).

The built-in model with the library's gravity load (``tests/data/affine/vert.toml``):

* ``simulate --scenario step --t-end 1`` in a fresh process, ``--integrator auto``
  (now the exact hold) against ``--integrator radau`` (what auto took before),
  median wall seconds of a few runs each (``energy`` has no ``--integrator``);
* in this process, warm (library compiled, structure prepared): the closed loop
  of the 1 s step plus its energy analysis, and the 2 s open loop under ``U = 0``,
  median wall milliseconds, and the ratios radau / zoh.

Run: ``python -m benchmarks.bench_affine [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from pathlib import Path

from ehspcs_sym.analysis.energy import analyse, energy_terms
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.run import SimulateOptions, prepare_plant, simulate
from ehspcs_sym.simulate.scenarios import scenario
from ehspcs_sym.simulate.signals import parse_signal
from ehspcs_sym.statespace import linearise

MODEL = Path(__file__).resolve().parent.parent / "tests" / "data" / "affine" / "vert.toml"


def _median_seconds(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def fresh(integrator: str, repeats: int) -> float:
    """Median wall seconds of ``simulate`` (closed loop) on the model in a new process."""
    command = [sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(MODEL), "--scenario", "step", "--t-end", "1",
               "--integrator", integrator]
    subprocess.run(command, check=True, capture_output=True)  # the library compiled once, outside the timing
    return _median_seconds(lambda: subprocess.run(command, check=True, capture_output=True), repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    repeats = parser.parse_args().repeats
    rows = {}
    for integrator in ("auto", "radau"):
        rows[f"simulate step 1 s, fresh process, {integrator}"] = fresh(integrator, repeats)
    system = compile_model(MODEL)
    plant, terms = prepare_plant(system), energy_terms(system)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    step = scenario("step").with_options(t_end=1.0)
    for integrator in ("zoh", "radau"):
        def closed(chosen=integrator):
            analyse(system, simulate(system, step, SimulateOptions(integrator=chosen), plant), numeric, terms, plant.library)

        def open_loop(chosen=integrator):
            simulate_open_loop(system, {"U": parse_signal("0")}, system.graph.parameter_values, OpenLoopOptions(2.0, 1e-4, chosen))

        closed()
        open_loop()
        rows[f"closed loop + energy, step 1 s, warm, {integrator}"] = _median_seconds(closed, repeats)
        rows[f"open loop U = 0, 2 s, warm, {integrator}"] = _median_seconds(open_loop, repeats)
    for name, seconds in rows.items():
        print(f"{name:50s} {1e3 * seconds:9.1f} ms")
    for label, zoh, radau in (("fresh simulate", "simulate step 1 s, fresh process, auto", "simulate step 1 s, fresh process, radau"),
                              ("warm closed loop + energy", "closed loop + energy, step 1 s, warm, zoh", "closed loop + energy, step 1 s, warm, radau"),
                              ("warm open loop", "open loop U = 0, 2 s, warm, zoh", "open loop U = 0, 2 s, warm, radau")):
        print(f"{label}: radau / exact hold = {rows[radau] / rows[zoh]:.2f}x")


if __name__ == "__main__":
    main()
