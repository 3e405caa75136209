"""Sweep throughput on Dask and the cost of one point, stage by stage.

* one point of the 1 s step scenario with every energy metric, in this
  process: the value checks, A/B/C/D at the point's values, the controller
  design, the exact ZOH transition matrices (expm of the balanced generator),
  the closed loop in the generated C, the energy integration (Van Loan's
  interval integrals), the other metrics; against one plain ``simulate()``
  (which also prepares the structure: linearise, load the library);
* the scheduler's overhead: a round trip of no-op tasks, and the same Monte
  Carlo run with one point per task against the default batches;
* points per minute of a Latin-hypercube Monte Carlo sweep on a LocalCluster
  of 1 and of 2 worker processes (one thread each), the cluster started
  before the clock starts; its start-up time is printed apart.

Run: ``python -m benchmarks.bench_sweep [--samples 2000] [--t-end 1.0]``.
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # as in the dask workers; a BLAS pool on a busy machine is 100x slower

import argparse  # noqa: E402
import logging  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402

import numpy as np  # noqa: E402

from ehspcs_sym.analysis.energy import analyse  # noqa: E402
from ehspcs_sym.model.checks import override_parameters  # noqa: E402
from ehspcs_sym.simulate.controllers import design_controller  # noqa: E402
from ehspcs_sym.simulate.integrators import zero_order_hold  # noqa: E402
from ehspcs_sym.simulate.run import SimulateOptions, simulate  # noqa: E402
from ehspcs_sym.simulate.scenarios import scenario  # noqa: E402
from ehspcs_sym.sweep.api import SweepOptions, sweep  # noqa: E402
from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, prepare, settle_time, _probe_maxima  # noqa: E402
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


def point_breakdown(t_end: float, repeats: int) -> None:
    """Median milliseconds of each stage of one point, in this process."""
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
    loop = library.closed_loop(design, transition)
    trajectory = simulate(system, chosen, SimulateOptions(), prepared.plant)
    parameters = [graph.parameter_values[n] for n in system.parameters]

    def c_loop():
        x = np.zeros(len(system.states))
        loop.run(x, chosen.command(), chosen.loads())

    stages = {
        "value checks (override_parameters)": lambda: override_parameters(prepared.system.graph, values),
        "A, B, C, D at the point's values": lambda: space.numeric(graph.parameter_values),
        "controller design": lambda: design_controller(system, numeric, "smc", chosen.h, 380.0, linear=True),
        "transition matrices (ZOH expm)": lambda: zero_order_hold(numeric, chosen.h),
        "C loop (closed loop, %d samples)" % chosen.samples: c_loop,
        "energy integration (analyse)": lambda: analyse(system, trajectory, space.numeric(graph.parameter_values), prepared.terms),
        "other metrics (current, pressure, settling)": lambda: (_probe_maxima(prepared, trajectory, parameters), settle_time(trajectory)),
    }
    print(f"one point of the {t_end:g} s step scenario, median of {repeats} (ms), "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores:")
    print(f"  {'':48s} {'wall':>8s} {'CPU':>8s}")
    total = np.zeros(2)
    for name, function in stages.items():
        ms = np.array(_median_ms(function, repeats))
        total += ms
        print(f"  {name:48s} {ms[0]:8.3f} {ms[1]:8.3f}")
    print(f"  {'sum of the stages':48s} {total[0]:8.3f} {total[1]:8.3f}")
    whole = _median_ms(lambda: evaluate_point(prepared, values, RunSettings(chosen)), repeats)
    print(f"  {'evaluate_point (the sweep, per point)':48s} {whole[0]:8.3f} {whole[1]:8.3f}")
    plain = _median_ms(lambda: simulate(system, chosen), max(3, repeats // 4))
    print(f"  {'one plain simulate() (prepares the structure)':48s} {plain[0]:8.3f} {plain[1]:8.3f}")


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


def throughput(client, samples: int, t_end: float, batch: int | None = None) -> tuple[float, float]:
    """(seconds, points per minute) of a Latin-hypercube sweep of ``samples`` points."""
    plan = MonteCarlo(samples, DISTRIBUTIONS, seed=1, method="lhs")
    options = SweepOptions(t_end=t_end, batch=batch)
    sweep(None, "step", samples=MonteCarlo(4, DISTRIBUTIONS, seed=2), client=client, options=options)  # workers prepared
    start = time.perf_counter()
    frame = sweep(None, "step", samples=plan, client=client, options=options)
    seconds = time.perf_counter() - start
    ok = int((frame.status == "ok").sum())
    print(f"    {samples} points ({ok} ok) in {seconds:.2f} s (load average {os.getloadavg()[0]:.1f})")
    return seconds, 60.0 * samples / seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=2000)
    parser.add_argument("--t-end", type=float, default=1.0)
    parser.add_argument("--repeats", type=int, default=40)
    args = parser.parse_args()
    point_breakdown(args.t_end, args.repeats)
    rates = {}
    for workers in (1, 2):
        cluster, client, startup = _cluster(workers)
        try:
            print(f"LocalCluster of {workers} worker(s): started in {startup:.2f} s; "
                  f"scheduler overhead {scheduler_overhead(client):.3f} ms per no-op task")
            _, rates[workers] = throughput(client, args.samples, args.t_end)
            print(f"  {workers} worker(s): {rates[workers]:,.0f} points per minute")
            if workers == 2:
                small = max(200, args.samples // 10)
                seconds_one, _ = throughput(client, small, args.t_end, batch=1)
                seconds_batched, _ = throughput(client, small, args.t_end)
                print(f"  {small} points, one per task: {seconds_one:.2f} s; default batches: {seconds_batched:.2f} s "
                      f"({1e3 * (seconds_one - seconds_batched) / small:.2f} ms of overhead per extra task)")
        finally:
            client.close()
            cluster.close()
    print(f"speed-up 1 -> 2 workers: {rates[2] / rates[1]:.2f}x (goal >= 1.5x); "
          f"2 workers: {rates[2]:,.0f} points/min (goal >= 10,000)")


if __name__ == "__main__":
    main()
