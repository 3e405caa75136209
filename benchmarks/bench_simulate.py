"""The 2 s closed-loop step scenario: generated C against a bare C loop and Python-driven integrators.

* generated C: ``ehspcs_closed_loop`` (fuzzy SMC + exact ZOH plant), one call;
* bare C loop: only ``x = Phi x + Gamma u`` for the same number of samples
  (the floor for a C loop over this plant);
* CasADi cvodes stepped from Python over every sample with the Python controller;
* scipy ``solve_ivp`` (Radau, analytic Jacobian) over every sample, same controller.

The two C loops run in interleaved rounds (``--rounds``), each a median of
21 runs (warm); the round with the median ratio is printed, with every round's
ratio.  Fresh: the first run of the generated loop in the process (the
library just loaded, the logs not yet touched) against the first of the 21
runs of the first bare program (a new process).

``--line-lumps N`` instead times ``ehspcs-gen simulate`` of the N-lump line
(2N states) under a step of its inflow, in fresh processes on an empty and
then a warm compiled-library cache, then the time to render and to compile
its C library (in this process), and prints the Newton systems' fill.

Run: ``python -m benchmarks.bench_simulate [--python-seconds S]`` (the two
Python-driven runs cover the first S seconds after the step unless S = 0,
which runs all 2 s).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.simulate.controllers import design_controller, python_closed_loop
from ehspcs_sym.simulate.integrators import cvodes_stepper, zero_order_hold
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise

BARE = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
enum { NX = %(nx)d, NU = %(nu)d, N = %(n)d };
static const double phi[NX * NX] = { %(phi)s };
static const double gamma[NX * NU] = { %(gamma)s };
int main(void)
{
    double x[NX] = {0}, next[NX], u[NU] = { 1.0 }, runs[21], tmp, first;
    int r, k, i, j;
    for (r = 0; r < 21; ++r) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < N; ++k) {
            for (i = 0; i < NX; ++i) {
                double s = 0.0;
                for (j = 0; j < NX; ++j) s += phi[i * NX + j] * x[j];
                for (j = 0; j < NU; ++j) s += gamma[i * NU + j] * u[j];
                next[i] = s;
            }
            for (i = 0; i < NX; ++i) x[i] = next[i];
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        runs[r] = b.tv_sec - a.tv_sec + 1e-9 * (b.tv_nsec - a.tv_nsec);
    }
    first = runs[0];
    for (r = 0; r < 21; ++r)  /* sort, for the median */
        for (k = r + 1; k < 21; ++k)
            if (runs[k] < runs[r]) { tmp = runs[r]; runs[r] = runs[k]; runs[k] = tmp; }
    printf("%%.9f %%g %%.9f\n", runs[10], x[0], first);
    return 0;
}
"""


def timed_python_loop(system, numeric, design, scenario, step, samples) -> float:
    start = time.perf_counter()
    python_closed_loop(system, numeric, design, scenario, step, samples)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python-seconds", type=float, default=0.25)
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the two C loops (default 5)")
    parser.add_argument("--line-lumps", type=int, default=0, metavar="N",
                        help="instead: a 1 s open-loop step of the N-lump line through ehspcs-gen simulate (N = 2000: 4000 states)")
    parser.add_argument("--line-t-end", type=float, default=1.0, metavar="S")
    args = parser.parse_args()
    if args.line_lumps:
        large_line(args.line_lumps, args.line_t_end)
        return
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    scenario = SCENARIOS["step"]
    design = design_controller(system, numeric, "smc", scenario.h, linear=True)
    transition = zero_order_hold(numeric, scenario.h)
    compiled = build_library(system)

    def generated_runs() -> list[float]:
        times = []
        for _ in range(21):
            loop = compiled.closed_loop(design, transition)
            x = np.zeros(len(system.states))
            start = time.perf_counter()
            loop.run(x, scenario.command(), scenario.loads())
            times.append(time.perf_counter() - start)
        return times

    phi, gamma = transition
    source = BARE % {
        "nx": phi.shape[0], "nu": gamma.shape[1], "n": scenario.samples,
        "phi": ", ".join(repr(float(v)) for v in phi.ravel()), "gamma": ", ".join(repr(float(v)) for v in gamma.ravel()),
    }
    pairs, fresh = [], None
    with tempfile.TemporaryDirectory() as scratch:
        (Path(scratch) / "bare.c").write_text(source)
        subprocess.run(["cc", "-O2", "-std=c99", "bare.c", "-o", "bare"], cwd=scratch, check=True)
        for _ in range(args.rounds):  # interleaved, so the other load of a shared machine hits both alike
            fields = subprocess.run(["./bare"], cwd=scratch, capture_output=True, text=True, check=True).stdout.split()
            times = generated_runs()
            fresh = fresh or (times[0], float(fields[2]))
            pairs.append((statistics.median(times), float(fields[0])))
    ratios = sorted(g / b for g, b in pairs)
    generated, bare = next(pair for pair in pairs if pair[0] / pair[1] == ratios[len(ratios) // 2])
    print(f"2 s step, {scenario.samples} samples: generated closed loop in C {generated * 1e3:.2f} ms (median of 21, "
          f"one call from Python, logging every state, input and output), bare C ZOH loop {bare * 1e3:.2f} ms "
          f"(median of 21), ratio {generated / bare:.2f} (goal <= 1.5); ratios of the {len(pairs)} interleaved rounds: "
          + ", ".join(f"{r:.2f}" for r in ratios))
    print(f"fresh: the first generated run in this process {fresh[0] * 1e3:.2f} ms, the first run of the first bare program "
          f"{fresh[1] * 1e3:.2f} ms, ratio {fresh[0] / fresh[1]:.2f}")

    first = int(round(scenario.t_step / scenario.h))
    span = scenario.samples - first if args.python_seconds <= 0 else int(round(args.python_seconds / scenario.h))
    samples = range(first, first + span)
    scale = (scenario.samples - first) / span
    cvodes = timed_python_loop(system, numeric, design, scenario, cvodes_stepper(system, scenario.h, rtol=1e-8, atol=1e-14), samples)

    def radau_step(x, u, A=numeric.A, B=numeric.B, h=scenario.h):
        return solve_ivp(lambda t, y: A @ y + B @ u, (0.0, h), x, method="Radau", jac=A, rtol=1e-8, atol=1e-14).y[:, -1]

    radau = timed_python_loop(system, numeric, design, scenario, radau_step, samples)
    covered = f"{span} samples after the step" + (f", scaled by {scale:.2f} to the {scenario.samples - first} after it" if scale != 1 else "")
    print(f"CasADi cvodes from Python, Python controller: {cvodes:.2f} s for {covered}; "
          f"x{cvodes * scale / generated:.0f} the generated loop")
    print(f"scipy solve_ivp Radau from Python, Python controller: {radau:.2f} s for {covered}; "
          f"x{radau * scale / generated:.0f} the generated loop")
    print("(the samples before the step, at rest, are left out of the Python-driven runs; this favours them)")


def large_line(lumps: int, t_end: float) -> None:
    """``ehspcs-gen simulate LINE --input Q_in=step(0,1)`` on the N-lump line in fresh processes: first on an
    empty compiled-library cache (render and compile included), then warm; wall time and peak memory."""
    import os
    import resource
    import sys

    from benchmarks.lumped_line import lumped_line_model
    from ehspcs_sym.codegen.build import compile_shared, library_sources
    from ehspcs_sym.codegen.c_functions import model_functions
    from ehspcs_sym.codegen.tables import CodeForm
    from ehspcs_sym.codegen.ordering import band_layout
    from ehspcs_sym.model.format import parse_model
    from ehspcs_sym.pipeline import compile_graph

    with tempfile.TemporaryDirectory() as scratch:
        model, cache = Path(scratch) / "line.toml", Path(scratch) / "cache"
        model.write_text(lumped_line_model(lumps))
        cache.mkdir(mode=0o700)
        command = [sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(model), "--input", "Q_in=step(0,1)", "--t-end", str(t_end)]
        for label in ("empty cache", "warm cache"):
            before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            start = time.perf_counter()
            result = subprocess.run(command, capture_output=True, text=True, env={**os.environ, "EHSPCS_CACHE": str(cache)})
            wall = time.perf_counter() - start
            peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
            status = result.stdout.strip().splitlines()[-1] if result.returncode == 0 else result.stderr.strip()
            print(f"line of {lumps} lumps ({2 * lumps} states), {t_end:g} s open-loop step, {label}: {wall:.1f} s wall, "
                  f"peak {max(peak, before) / 1024:.0f} MB{' (at least; an earlier child peaked higher)' if peak == before else ''}; {status}")
        system = compile_graph(parse_model(model.read_text(), model.name))
        start = time.perf_counter()
        sources = library_sources(system, "line", "benchmark")
        rendered = time.perf_counter() - start
        start = time.perf_counter()
        compile_shared(sources, Path(scratch) / "libline.so")
        compiled = time.perf_counter() - start
    units = sum(1 for name in sources if name.endswith(".c"))
    print(f"C library of the line ({CodeForm.for_states(2 * lumps).value} form): rendered in {rendered:.2f} s, "
          f"{sum(len(text) for text in sources.values()) / 1e6:.2f} MB in {units} translation units, compiled (cc -O2) in {compiled:.2f} s")
    pattern = model_functions(system, "line").jacobian_x
    layout = band_layout(pattern.columns, pattern.entries)
    n = pattern.columns
    structural = 9 * len(pattern.entries) + 3 * (n - sum(1 for r, c in pattern.entries if r == c))
    lower2, upper2 = layout.pair_bandwidths
    print(f"Newton matrix of the step ({3 * n} x {3 * n}): {structural} structural non-zeros; the stages transformed into "
          f"a real {n} x {n} and a pair {2 * n} x {2 * n} system, banded in reverse Cuthill-McKee order ({layout.lower} and "
          f"{layout.upper}, {lower2} and {upper2} sub- and super-diagonals; states: bandwidth {layout.state_bandwidth}), "
          f"{layout.storage} doubles of factors with their fill ({layout.storage / structural:.2f}x the 3n-system's non-zeros), "
          f"against {9 * n * n} dense")

if __name__ == "__main__":
    main()
