"""Sweep throughput on Dask and the cost of one point, stage by stage (a minute or two).

* one point of the 1 s step scenario with every energy metric, in this
  process, median CPU and wall milliseconds of each stage: the value checks
  (compiled once per structure, against the exact sympy checks of ``--set``),
  A/B/C/D at the point's values, the controller design, the exact ZOH
  transition matrices, the closed loop in the generated C, the energy
  integration, the other metrics; against one plain ``simulate()`` (which
  also prepares the structure);
* the scheduler's overhead: a round trip of no-op tasks;
* a Latin-hypercube Monte Carlo on a LocalCluster of 1 and of 2 worker
  processes (one thread each): wall points per minute, and the CPU time the
  workers spent (``time.process_time`` read in every worker before and after)
  and the client and scheduler process spent, per point.  The first sweep on
  a fresh cluster (each worker derives the model and loads the library) is
  printed apart from the warm one.

On a shared machine the wall figures follow the load; the CPU per point and
the ratios are what to compare.  ``points/min if CPU-bound`` is
``workers * 60 / (worker CPU per point)``: what the workers would do with a
core each, a projection, printed beside the measurement, never instead of it.

Run: ``python -m benchmarks.bench_sweep [--samples 2000] [--t-end 1.0]``.
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # as the CLI and the dask workers: one BLAS thread

import argparse  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass, replace  # noqa: E402

import numpy as np  # noqa: E402

from ehspcs_sym.analysis.energy import analyse  # noqa: E402
from ehspcs_sym.laws import check_laws  # noqa: E402
from ehspcs_sym.model.checks import override_parameters  # noqa: E402
from ehspcs_sym.simulate.controllers import design_controller  # noqa: E402
from ehspcs_sym.simulate.integrators import zero_order_hold  # noqa: E402
from ehspcs_sym.simulate.run import SimulateOptions, simulate  # noqa: E402
from ehspcs_sym.simulate.scenarios import scenario  # noqa: E402
from ehspcs_sym.sweep.api import SweepOptions, sweep  # noqa: E402
from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, _probe_maxima, evaluate_point, prepare, settle_time  # noqa: E402
from ehspcs_sym.sweep.points import Distribution, MonteCarlo  # noqa: E402

DISTRIBUTIONS = {
    "R_w": Distribution("uniform", 1.0, 2.0),
    "I_c": Distribution("uniform", 100.0, 200.0),
    "R_p": Distribution("lognormal", math.log(1.98e8), 0.3),
}


def _median_ms(function, repeats: int) -> tuple[float, float]:
    """Median wall and CPU milliseconds of ``function`` (CPU time is what a loaded machine does not inflate)."""
    function()
    walls, cpus = [], []
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        function()
        walls.append(time.perf_counter() - wall)
        cpus.append(time.process_time() - cpu)
    return 1e3 * statistics.median(walls), 1e3 * statistics.median(cpus)


def point_breakdown(t_end: float, repeats: int) -> float:
    """Print the median milliseconds of each stage of one point, in this process; return evaluate_point's CPU ms."""
    chosen = scenario("step").with_options(t_end=t_end)
    prepared = prepare(ModelSpec.from_file().system())
    values = {"R_w": 1.7, "I_c": 160.0, "R_p": 2.2e8}
    graph = override_parameters(prepared.system.graph, values)
    system = replace(prepared.system, graph=graph)
    space, library = prepared.plant.space, prepared.plant.library
    numeric = space.numeric(graph.parameter_values)
    design = design_controller(system, numeric, "smc", chosen.h, 380.0, linear=True)
    transition = zero_order_hold(numeric, chosen.h)
    library.set_parameters(**graph.parameter_values)
    trajectory = simulate(system, chosen, SimulateOptions(), prepared.plant)
    parameters = [graph.parameter_values[n] for n in system.parameters]

    def c_loop():
        loop = library.closed_loop(design, transition)
        loop.run(np.zeros(len(system.states)), chosen.command(), chosen.loads())

    stages = {
        "value checks, compiled (sweep)": lambda: (prepared.value_check.apply(values), prepared.law_check.check(values)),
        "  the same, exact (--set: override + check_laws)": lambda: check_laws(
            replace(system, graph=override_parameters(prepared.system.graph, values))),
        "A, B, C, D at the point's values": lambda: space.numeric(graph.parameter_values),
        "controller design": lambda: design_controller(system, numeric, "smc", chosen.h, 380.0, linear=True),
        "transition matrices (ZOH expm)": lambda: zero_order_hold(numeric, chosen.h),
        f"C loop (closed loop, {chosen.samples} samples)": c_loop,
        "energy integration (analyse)": lambda: analyse(system, trajectory, space.numeric(graph.parameter_values), prepared.terms),
        "other metrics (current, pressure, settling)": lambda: (_probe_maxima(prepared, trajectory, parameters), settle_time(trajectory)),
    }
    print(f"one point of the {t_end:g} s step scenario, median of {repeats} (ms), "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores:")
    print(f"  {'':52s} {'wall':>8s} {'CPU':>8s}")
    total = np.zeros(2)
    for name, function in stages.items():
        ms = np.array(_median_ms(function, repeats))
        total += 0 if name.startswith("  ") else ms
        print(f"  {name:52s} {ms[0]:8.3f} {ms[1]:8.3f}")
    print(f"  {'sum of the stages':52s} {total[0]:8.3f} {total[1]:8.3f}")
    whole = _median_ms(lambda: evaluate_point(prepared, values, RunSettings(chosen)), repeats)
    print(f"  {'evaluate_point (the sweep, per point)':52s} {whole[0]:8.3f} {whole[1]:8.3f}")
    plain = _median_ms(lambda: simulate(system, chosen), max(3, repeats // 8))
    print(f"  {'one plain simulate() (prepares the structure)':52s} {plain[0]:8.3f} {plain[1]:8.3f}")
    return whole[1]


def _cluster(workers: int):
    import dask
    from distributed import Client, LocalCluster

    from ehspcs_sym.sweep.engine import worker_environment

    start = time.perf_counter()
    with dask.config.set({"distributed.nanny.pre-spawn-environ": worker_environment()}):  # as the sweep's own cluster
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    client.wait_for_workers(workers)
    return cluster, client, time.perf_counter() - start


def scheduler_overhead(client, tasks: int = 400) -> float:
    """Milliseconds per no-op task, submitted together and gathered."""
    client.gather(client.map(abs, range(20), pure=False))
    start = time.perf_counter()
    client.gather(client.map(abs, range(tasks), pure=False))
    return 1e3 * (time.perf_counter() - start) / tasks


@dataclass(frozen=True)
class Run:
    """One sweep: its size, wall seconds, CPU seconds of the workers and of this (client + scheduler) process."""

    points: int
    ok: int
    wall_s: float
    worker_cpu_s: float
    client_cpu_s: float

    @property
    def per_minute(self) -> float:
        return 60.0 * self.points / self.wall_s


def _workers_cpu(client) -> float:
    return float(sum(client.run(time.process_time).values()))


def timed_sweep(client, plan: MonteCarlo, t_end: float, batch: int | None = None) -> Run:
    options = SweepOptions(t_end=t_end, batch=batch)
    before, cpu, wall = _workers_cpu(client), time.process_time(), time.perf_counter()
    frame = sweep(None, "step", samples=plan, client=client, options=options)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    return Run(plan.count, int((frame.status == "ok").sum()), wall, _workers_cpu(client) - before, cpu)


def _show(label: str, run: Run, workers: int) -> None:
    per_point = 1e3 * run.worker_cpu_s / run.points
    print(f"    {label}: {run.points} points ({run.ok} ok) in {run.wall_s:.2f} s = {run.per_minute:,.0f} points/min; "
          f"worker CPU {per_point:.2f} ms/point ({60e3 * workers / per_point:,.0f} points/min if CPU-bound), "
          f"client+scheduler CPU {1e3 * run.client_cpu_s / run.points:.2f} ms/point; "
          f"load average {os.getloadavg()[0]:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--t-end", type=float, default=1.0)
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args()
    in_process = point_breakdown(args.t_end, args.repeats)
    warm: dict[int, Run] = {}
    for workers in (1, 2):
        cluster, client, startup = _cluster(workers)
        try:
            print(f"LocalCluster of {workers} worker(s): started in {startup:.2f} s; "
                  f"scheduler overhead {scheduler_overhead(client):.3f} ms per no-op task")
            fresh = timed_sweep(client, MonteCarlo(2 * workers, DISTRIBUTIONS, seed=2), args.t_end, batch=1)
            print(f"    fresh (each worker derives the model, loads the library): {fresh.wall_s:.2f} s for "
                  f"{fresh.points} points")
            warm[workers] = timed_sweep(client, MonteCarlo(args.samples, DISTRIBUTIONS, seed=1, method="lhs"), args.t_end)
            _show("warm", warm[workers], workers)
        finally:
            client.close()
            cluster.close()
    one, two = warm[1], warm[2]
    cpu_one, cpu_two = (1e3 * r.worker_cpu_s / r.points for r in (one, two))
    print(f"speed-up 1 -> 2 workers: {two.per_minute / one.per_minute:.2f}x wall (goal >= 1.5x); "
          f"2 workers: {two.per_minute:,.0f} points/min wall (goal >= 10,000)")
    print(f"worker CPU per point: {cpu_one:.2f} ms (1 worker), {cpu_two:.2f} ms (2 workers), "
          f"{in_process:.2f} ms evaluate_point in this process; CPU-bound, 2 workers would do "
          f"{120e3 / cpu_two:,.0f} points/min (a projection, not a measurement)")


if __name__ == "__main__":
    main()
