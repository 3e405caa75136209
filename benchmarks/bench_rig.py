"""The rig's half of the report, in process: ``python -m benchmarks.bench_rig [--before SRC] [--runs 3]``.

Times ``report._rig_column()`` (the rig's step and its three holds: four Radau closed
loops in the generated C, their energy analyses and samples) warm, in a new process
for each side (the first call compiles or loads the library and fills sympy's caches;
the figure is the best of ``--runs`` calls after it), and for this tree each run's
closed loop and the energy replay that is now only its check.  Then the equality the
loop's logged energies must keep: for every rig scenario of the report (the step and the
70/140/210 kN holds, 2 s each), the largest relative difference between each energy term
the loop integrated as it went and the replay's (:func:`radau_energies`, a second C pass
that must end at every logged state, powers by ``sympy.lambdify``), and both balance
residuals.  ``--before SRC``: the same timing on a copy of older sources (``git archive``),
interleaved.  ``--report N``: also ``ehspcs-gen report --no-cache --out DIR`` in a new process, N times a side,
interleaved (the library cache filled by a warm-up run of each side; wall time and the CPU of the process and
its children).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_TIMING = r"""
import sys, time
sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')]
sys.path.insert(0, sys.argv[1])
from ehspcs_sym.report import report
report._rig_column()
best = min(__import__('timeit').repeat(report._rig_column, number=1, repeat=int(sys.argv[2])))
print(best)
"""


def warm_rig_column(source: Path, runs: int) -> float:
    """The best warm ``_rig_column()`` of ``source`` in a fresh process [s]."""
    result = subprocess.run([sys.executable, "-P", "-c", _TIMING, str(source), str(runs)], capture_output=True, text=True, check=True)
    return float(result.stdout.split()[-1])


_REPORT = ("import sys; sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')]; "
           "sys.path.insert(0, sys.argv[1]); sys.argv = ['ehspcs-gen', *sys.argv[2:]]; "
           "from ehspcs_sym.cli import main; raise SystemExit(main())")


def fresh_reports(sides: list[tuple[str, Path]], runs: int) -> dict[str, list[tuple[float, float]]]:
    """``(wall, CPU)`` of ``report --no-cache`` in new processes, every side ``runs`` times, interleaved."""
    results = {name: [] for name, _ in sides}
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-rig-") as scratch:
        env = {**os.environ, "EHSPCS_CACHE": str(Path(scratch) / "cache")}
        (Path(scratch) / "cache").mkdir(mode=0o700)
        for k in range(runs + 1):  # the first round fills the library cache
            for name, source in sides:
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                start = time.perf_counter()
                subprocess.run([sys.executable, "-P", "-c", _REPORT, str(source), "report", "--no-cache", "--out",
                                str(Path(scratch) / name.replace(" ", "_"))], env=env, check=True, capture_output=True)
                wall = time.perf_counter() - start
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                if k:
                    results[name].append((wall, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime))
    return results


def energy_equality() -> None:
    """Per scenario: loop and replay times, the largest relative difference of any term, both residuals."""
    import time
    from dataclasses import replace

    import numpy as np

    from ehspcs_sym.analysis.energy import analyse
    from ehspcs_sym.analysis.energy_states import logged_energies, radau_energies
    from ehspcs_sym.report.report import HOLD_LOADS, RIG, _Runs
    from ehspcs_sym.simulate.run import SimulateOptions, simulate
    from ehspcs_sym.simulate.scenarios import SCENARIOS

    runs = _Runs()
    rig = runs.system(None, RIG.model)
    plant, terms = runs.shared(rig)
    names = ["supplied", "absorbed", *rig.resistors, *rig.stage_names]
    numeric = plant.space.numeric(rig.graph.parameter_values)
    worst = 0.0
    print("| scenario | loop [s] | replay [s] | largest relative difference (term) | of E_in | residual, loop's log | residual, replay |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for scenario in [SCENARIOS["step"], *(SCENARIOS["hold"].with_options(load=load) for load in HOLD_LOADS)]:
        start = time.perf_counter()
        trajectory = simulate(rig, scenario, SimulateOptions(), plant)
        loop = time.perf_counter() - start
        start = time.perf_counter()
        replayed = radau_energies(rig, trajectory, terms.power_functions, plant.library)
        replay = time.perf_counter() - start
        logged = logged_energies(rig, trajectory, len(terms.powers))
        difference = np.abs(logged - replayed)
        relative = np.where(replayed != 0, difference / np.where(replayed != 0, np.abs(replayed), 1.0), difference)
        k = int(relative.argmax())
        worst = max(worst, float(relative[k]))
        with_log = analyse(rig, trajectory, numeric, terms, plant.library).balance_residual
        without = analyse(rig, replace(trajectory, interval_energies=None), numeric, terms, plant.library).balance_residual
        print(f"| {scenario.name} {scenario.load / 1e3:g} kN | {loop:.3f} | {replay:.3f} | {relative[k]:.1e} ({names[k]}) | "
              f"{difference.max() / abs(replayed[0]):.1e} | {with_log:.1e} | {without:.1e} |")
    print(f"largest relative difference over every term and scenario: {worst:.1e}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="a copy of older sources to time the same way")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--report", type=int, default=0, help="fresh report --no-cache runs of each side (default none)")
    args = parser.parse_args(argv)
    here = Path(__file__).resolve().parents[1]
    sides = [("this tree", here)] + ([("before", args.before)] if args.before else [])
    times = {name: [] for name, _ in sides}
    for _ in range(2 if args.before else 1):  # interleaved
        for name, source in sides:
            times[name].append(warm_rig_column(source, args.runs))
    for name, values in times.items():
        print(f"_rig_column() warm, {name}: {min(values):.3f} s (best of {len(values)} processes x {args.runs} calls)")
    if args.before:
        print(f"ratio before / this tree: {min(times['before']) / min(times['this tree']):.2f}")
    if args.report:
        for name, values in fresh_reports(sides, args.report).items():
            walls, cpus = sorted(v[0] for v in values), sorted(v[1] for v in values)
            print(f"report --no-cache, fresh process, {name}: wall median {walls[len(walls) // 2]:.2f} s (min {walls[0]:.2f}), "
                  f"CPU median {cpus[len(cpus) // 2]:.2f} s (min {cpus[0]:.2f}), {len(values)} runs")
    energy_equality()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
