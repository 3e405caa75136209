"""The 2 s closed-loop step scenario: generated C against a bare C loop and Python-driven integrators.

* generated C: ``ehspcs_closed_loop`` (fuzzy SMC + exact ZOH plant), one call;
* bare C loop: only ``x = Phi x + Gamma u`` for the same number of samples
  (the floor for a C loop over this plant);
* CasADi cvodes stepped from Python over every sample with the Python controller;
* scipy ``solve_ivp`` (Radau, analytic Jacobian) over every sample, same controller.

The bare loop is built four times: as the floor (no logs at all: x and u on
the stack), like with like (``-DLOGS``: every run allocates three zeroed logs
of the generated loop's shapes, writes x_k, u_k and y_k = C x_k + D u_k into
them, and frees them, all inside the timing, as ``ClosedLoop.run`` does), the
same memory (``-DBLOCK``: the same logs in one uninitialised block made as
``ehspcs_sym/codegen/log_block.py`` makes the generated loop's, its huge part
on a huge-page boundary advised ``MADV_HUGEPAGE``, a short rest advised
``MADV_NOHUGEPAGE``), and column-major (``-DCOLUMNS``: each column of Phi
added to every row, which the compiler vectorises; the same sums in the same
order).
``--loop-lumps N`` runs the C loops on the N-lump line instead (2N states, a
PI loop on its end pressure; above 16 states the generated loop is the
general one, not the register loop), its values scaled to order one.
The C loops run in interleaved rounds (``--rounds``), each a median of 21
runs (warm); the round with the median ratio is printed, with every round's
ratio.  Fresh: the first generated run in each of ``--rounds`` new processes
(``--first-run``: imports, derivation, design, library loading and the loop's
construction not timed; the logs made, the run and the logs freed timed, the
logs in memory the process has not yet touched) against the first of the 21
runs of each bare program (each round a new process); medians.  In a new
process the first touch of each page of new memory is a page fault: the
generated loop's 2.2 MB of logs in 4 KiB pages cost about as much as its
arithmetic, the floor has none to touch, and the bare loops with the same
logs pay the same.  The fresh run's thread CPU time is split into its three
phases, with their minor faults (``getrusage``), and set beside the same run
in a new process on a block made and written before the clock (``--first-run
touched``: only to split the run's time into the first writes into new pages
and the rest; not a figure of what a user pays).  The same runs with three
numpy arrays, as before the log block, are printed too.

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
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.codegen.log_block import HUGE_PAGE, huge_part
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.simulate.controllers import ControllerDesign, design_controller, python_closed_loop
from ehspcs_sym.simulate.integrators import cvodes_stepper, zero_order_hold
from ehspcs_sym.simulate.scenarios import SCENARIOS
from ehspcs_sym.statespace import linearise

BARE = r"""
#ifdef BLOCK
#define _DEFAULT_SOURCE
#define LOGS
#endif
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#ifdef BLOCK
#include <stdint.h>
#include <sys/mman.h>
#endif
enum { NX = %(nx)d, NU = %(nu)d, NY = %(ny)d, N = %(n)d };
#define HUGE_BYTES ((size_t)%(huge)d) /* log_block.huge_part of the logs' bytes */
#define HUGE_PAGE_BYTES ((size_t)%(huge_page)d)
#ifndef COLUMNS
static const double phi[NX * NX] = { %(phi)s };
static const double gamma[NX * NU] = { %(gamma)s };
#else /* column-major: each column added to all rows at once, which the compiler vectorises; same sums, same order */
static const double phi[NX * NX] = { %(phi_columns)s };
static const double gamma[NX * NU] = { %(gamma_columns)s };
#endif
#ifdef LOGS
static const double c_matrix[NY * NX] = { %(c)s };
static const double d_matrix[NY * NU] = { %(d)s };
static double *volatile escape; /* the logs escape, so no store to them can be left out */
#endif
int main(void)
{
    double x[NX] = {0}, next[NX], u[NU] = { 1.0 }, runs[21], cpu[21], tmp, first, first_cpu;
    int r, k, i, j;
    for (r = 0; r < 21; ++r) {
        struct timespec a, b, cpu_a, cpu_b;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_a);
        clock_gettime(CLOCK_MONOTONIC, &a);
#ifdef BLOCK
        /* as ehspcs_sym/codegen/log_block.py: one uninitialised block, its huge part on a huge-page boundary advised
         * MADV_HUGEPAGE, a short rest in small pages advised MADV_NOHUGEPAGE */
        size_t bytes = (size_t)N * (NX + NU + NY) * sizeof(double);
        char *raw = malloc(HUGE_BYTES ? (bytes > HUGE_BYTES ? bytes : HUGE_BYTES) + HUGE_PAGE_BYTES : bytes), *base = raw;
        if (!raw) return 1;
        if (HUGE_BYTES) {
            base = raw + (-(uintptr_t)raw %% HUGE_PAGE_BYTES);
            madvise(base, HUGE_BYTES, MADV_HUGEPAGE);
            if (bytes > HUGE_BYTES)
                madvise(base + HUGE_BYTES, (((uintptr_t)(base + bytes) + 4095) & ~(uintptr_t)4095) - (uintptr_t)(base + HUGE_BYTES), MADV_NOHUGEPAGE);
        }
        double *x_log = (double *)base, *u_log = x_log + (size_t)N * NX, *y_log = u_log + (size_t)N * NU;
#elif defined(LOGS)
        /* as the generated loop's driver: three new zeroed logs a run, x_k, u_k and y_k = C x_k + D u_k written */
        double *x_log = calloc((size_t)N * NX, sizeof(double)), *u_log = calloc((size_t)N * NU, sizeof(double));
        double *y_log = calloc((size_t)N * NY, sizeof(double));
        if (!x_log || !u_log || !y_log) return 1;
#endif
        for (k = 0; k < N; ++k) {
#ifdef LOGS
            for (i = 0; i < NX; ++i) x_log[(size_t)k * NX + i] = x[i];
            for (j = 0; j < NU; ++j) u_log[(size_t)k * NU + j] = u[j];
            for (i = 0; i < NY; ++i) {
                double y = 0.0;
                for (j = 0; j < NX; ++j) y += c_matrix[i * NX + j] * x[j];
                for (j = 0; j < NU; ++j) y += d_matrix[i * NU + j] * u[j];
                y_log[(size_t)k * NY + i] = y;
            }
#endif
#ifndef COLUMNS
            for (i = 0; i < NX; ++i) {
                double s = 0.0;
                for (j = 0; j < NX; ++j) s += phi[i * NX + j] * x[j];
                for (j = 0; j < NU; ++j) s += gamma[i * NU + j] * u[j];
                next[i] = s;
            }
#else
            for (i = 0; i < NX; ++i) next[i] = 0.0;
            for (j = 0; j < NX; ++j) {
                const double xj = x[j];
                for (i = 0; i < NX; ++i) next[i] += phi[j * NX + i] * xj;
            }
            for (j = 0; j < NU; ++j) {
                const double uj = u[j];
                for (i = 0; i < NX; ++i) next[i] += gamma[j * NX + i] * uj;
            }
#endif
            for (i = 0; i < NX; ++i) x[i] = next[i];
        }
#ifdef BLOCK
        escape = x_log; escape = u_log; escape = y_log;
        free(raw);
#elif defined(LOGS)
        escape = x_log; escape = u_log; escape = y_log;
        free(x_log); free(u_log); free(y_log);
#endif
        clock_gettime(CLOCK_MONOTONIC, &b);
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu_b);
        runs[r] = b.tv_sec - a.tv_sec + 1e-9 * (b.tv_nsec - a.tv_nsec);
        cpu[r] = cpu_b.tv_sec - cpu_a.tv_sec + 1e-9 * (cpu_b.tv_nsec - cpu_a.tv_nsec);
    }
    first = runs[0];
    first_cpu = cpu[0];
    for (r = 0; r < 21; ++r)  /* sort, for the median */
        for (k = r + 1; k < 21; ++k)
            if (runs[k] < runs[r]) { tmp = runs[r]; runs[r] = runs[k]; runs[k] = tmp; }
    for (r = 0; r < 21; ++r)
        for (k = r + 1; k < 21; ++k)
            if (cpu[k] < cpu[r]) { tmp = cpu[r]; cpu[r] = cpu[k]; cpu[k] = tmp; }
    printf("%%.9f %%g %%.9f %%.9f %%.9f\n", runs[10], x[0], first, first_cpu, cpu[10]);
    return 0;
}
"""


def timed_python_loop(system, numeric, design, scenario, step, samples) -> float:
    start = time.perf_counter()
    python_closed_loop(system, numeric, design, scenario, step, samples)
    return time.perf_counter() - start


def loop_setup(lumps: int = 0):
    """The paper model, its SMC design, exact transition and compiled library, the step scenario; or
    (``lumps`` > 0) the same for the ``lumps``-lump line (2 x lumps states) under :func:`line_design`."""
    system = compile_model() if not lumps else compile_graph(parse_model(scaled_line(lumps), f"line_{lumps}.toml"))
    numeric = linearise(system).numeric(system.graph.parameter_values)
    scenario = SCENARIOS["step"]
    design = design_controller(system, numeric, "smc", scenario.h, linear=True) if not lumps else line_design(scenario.h)
    return system, numeric, scenario, design, zero_order_hold(numeric, scenario.h), build_library(system)


def scaled_line(lumps: int) -> str:
    """The N-lump line with every value of order one (C_l = I_l = 1e-3, R_l = R_t = 1: modes about 1000 rad/s): with
    the line's SI values the products in Phi x go subnormal after the step, and the time measures that, not the loop."""
    text = lumped_line_model(lumps)
    for old, new in (("C_l = 1e-13", "C_l = 1e-3"), ("I_l = 5e6", "I_l = 1e-3"), ("R_l = 1e8", "R_l = 1.0"), ("R_t = 1e9", "R_t = 1.0")):
        if old not in text:
            raise SystemExit(f"benchmarks/lumped_line.py no longer has {old!r}: update scaled_line")
        text = text.replace(old, new)
    return text


def line_design(h: float) -> ControllerDesign:
    """PI from the line's end pressure to its inflow (only the loop's cost is of interest: the line has no
    piston to design the sliding-mode law from)."""
    return ControllerDesign(
        kind="pi", h=h, u_max=1.0, input_u=0, input_load=-1, output_x=0, output_v=0, lam=1.0, a0=0.0, a1=0.0, a2=0.0,
        b=1.0, b_load=0.0, phi=0.3, k0=18.0, observer_bandwidth=0.0, observer_phi=(0.0,) * 9, observer_gamma=(0.0,) * 12,
        kp=0.1, ki=10.0,
    )


LOGS = ("block", "numpy")
"""How a generated run's logs are made: ``ClosedLoop.new_logs`` (one block, its whole huge pages in huge pages), or
three ``np.zeros`` arrays as before ``ehspcs_sym.codegen.log_block`` (the comparison).  ``--first-run touched``
(a split of the fresh run only, never a figure of the user's): the block made and written before the clock."""


def generated_run(compiled, design, transition, scenario, logs: str = "block", mark=time.perf_counter) -> None:
    """One run of the generated loop from rest, as ``simulate`` makes it: a new loop, new logs (timed), dropped (timed).

    ``mark()`` is called at the start, once the logs are made, after the run and once they are freed.
    """
    loop = compiled.closed_loop(design, transition)
    x = np.zeros(compiled.nx)
    command, loads = scenario.command(), scenario.loads()
    shapes = [(len(command), max(size, 1)) for size in (compiled.nx, compiled.nu, compiled.ny)]
    made = None
    if logs == "touched":
        made = loop.new_logs(len(command))
        for log in made:
            log.fill(0.0)
    mark()
    if made is None:
        made = loop.new_logs(len(command)) if logs == "block" else [np.zeros(shape) for shape in shapes]
    mark()
    failed = loop.run(x, command, loads, made)[3]
    mark()
    del made  # the logs are freed before the clock is read, as the bare loop's are
    mark()
    if failed is not None:
        raise SystemExit(f"the generated loop failed at sample {failed}: no time to report")


def timed_phases(compiled, design, transition, scenario, logs: str) -> tuple[list[float], list[float], list[int]]:
    """:func:`generated_run`'s marks: wall and thread CPU seconds, and minor page faults (``getrusage``), at each
    (the CPU time leaves out a shared machine's preemptions, not the page faults)."""
    import resource

    wall, cpu, faults = [], [], []

    def mark() -> None:
        faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt)
        wall.append(time.perf_counter())
        cpu.append(time.thread_time())

    generated_run(compiled, design, transition, scenario, logs, mark)
    return wall, cpu, faults


def timed_both(compiled, design, transition, scenario, logs: str) -> tuple[float, float]:
    """:func:`generated_run` from start to freed, in wall and thread CPU seconds."""
    wall, cpu, _ = timed_phases(compiled, design, transition, scenario, logs)
    return wall[-1] - wall[0], cpu[-1] - cpu[0]


def first_run(logs: str, lumps: int) -> None:
    """``--first-run LOGS``: the first generated run in this new process (library from the cache): wall and CPU
    seconds, then the CPU seconds and minor faults of its three phases (logs made, run, logs freed)."""
    _, _, scenario, design, transition, compiled = loop_setup(lumps)
    wall, cpu, faults = timed_phases(compiled, design, transition, scenario, logs)
    phases = [cpu[k + 1] - cpu[k] for k in range(3)] + [faults[k + 1] - faults[k] for k in range(3)]
    print(" ".join("%.9f" % v for v in (wall[-1] - wall[0], cpu[-1] - cpu[0], *phases)))


def bare_programs(scratch: Path, numeric, transition, samples: int) -> dict[str, Path]:
    """The bare ZOH loop compiled four times: without logs, with the generated loop's logs in three zeroed arrays
    (-DLOGS), in one block made as :func:`~ehspcs_sym.codegen.log_block.log_block` makes it (-DBLOCK), and
    column-major without logs (-DCOLUMNS)."""
    phi, gamma = transition
    nx, nu, ny = phi.shape[0], gamma.shape[1], numeric.C.shape[0]
    values = {"phi": phi, "gamma": gamma, "c": numeric.C, "d": numeric.D, "phi_columns": phi.T, "gamma_columns": gamma.T}
    source = BARE % {"nx": nx, "nu": nu, "ny": ny, "n": samples, "huge": huge_part(samples * (nx + nu + ny) * 8),
                     "huge_page": HUGE_PAGE, **{name: ", ".join(repr(float(v)) for v in m.ravel()) for name, m in values.items()}}
    (scratch / "bare.c").write_text(source)
    flags = {"bare": [], "logs": ["-DLOGS"], "alike": ["-DBLOCK"], "columns": ["-DCOLUMNS"]}
    programs = {label: scratch / f"bare_{label}" for label in flags}
    for label in programs:
        subprocess.run(["cc", "-O2", "-std=c99", *flags[label], "bare.c", "-o", programs[label].name], cwd=scratch, check=True)
    return programs


def bare_run(program: Path) -> tuple[float, tuple[float, float], float]:
    """(median of its 21 runs, (its first run, that run's thread CPU time), median thread CPU) of one new bare
    program, in seconds."""
    fields = subprocess.run([str(program)], capture_output=True, text=True, check=True).stdout.split()
    return float(fields[0]), (float(fields[2]), float(fields[3])), float(fields[4])


def median_pair(pairs: list[tuple[float, float]]) -> tuple[float, float, list[float]]:
    """The pair with the median ratio, and every ratio sorted."""
    ratios = sorted(g / b for g, b in pairs)
    chosen = next(pair for pair in pairs if pair[0] / pair[1] == ratios[len(ratios) // 2])
    return (*chosen, ratios)


def report_warm(warm: dict, args, compiled, scenario) -> None:
    """The warm lines: the generated loop against each bare program, the round with the median ratio."""
    generated, bare, ratios = median_pair(warm["bare"])
    model = f"the {args.loop_lumps}-lump line ({compiled.nx} states, PI)" if args.loop_lumps else "the paper model"
    print(f"{model}, 2 s step, {scenario.samples} samples: generated closed loop in C {generated * 1e3:.2f} ms (median of 21, "
          f"one call from Python, logging every state, input and output into new logs), bare C ZOH loop {bare * 1e3:.2f} ms "
          f"(median of 21, no logs), ratio {generated / bare:.2f} (goal <= 1.5); ratios of the {len(ratios)} interleaved rounds: "
          + ", ".join(f"{r:.2f}" for r in ratios))
    same, logged, ratios = median_pair(warm["logs"])
    print(f"  like with like: the bare loop writing the same logs (x, u and y = C x + D u into three new zeroed "
          f"arrays a run, freed inside the timing as the generated loop's are) {logged * 1e3:.2f} ms, generated "
          f"{same * 1e3:.2f} ms in that round, ratio {same / logged:.2f}; rounds: " + ", ".join(f"{r:.2f}" for r in ratios))
    same, alike, ratios = median_pair(warm["alike"])
    print(f"  the same memory: the bare loop writing the same logs into one uninitialised block made as log_block makes "
          f"it {alike * 1e3:.2f} ms, ratio {same / alike:.2f}; rounds: " + ", ".join(f"{r:.2f}" for r in ratios))
    generated, bare, ratios = median_pair(warm["bare cpu"])
    same, logged, same_ratios = median_pair(warm["logs cpu"])
    print(f"  warm in thread CPU time: generated {generated * 1e3:.2f} ms, bare {bare * 1e3:.2f} ms: ratio {generated / bare:.2f} "
          f"(rounds {', '.join(f'{r:.2f}' for r in ratios)}); the bare loop with the same logs {logged * 1e3:.2f} ms: ratio "
          f"{same / logged:.2f} (rounds {', '.join(f'{r:.2f}' for r in same_ratios)})")
    generated, columns, ratios = median_pair(warm["columns cpu"])
    print(f"  against the bare loop column-major (vectorised by the compiler: the floor at larger sizes), thread CPU: "
          f"{columns * 1e3:.2f} ms, ratio {generated / columns:.2f} (rounds {', '.join(f'{r:.2f}' for r in ratios)})")
    numpy_warm, numpy_bare, ratios = median_pair(warm["numpy"])
    print(f"  with three np.zeros logs (before the log block): {numpy_warm * 1e3:.2f} ms, ratio "
          f"{numpy_warm / numpy_bare:.2f} to the bare loop (rounds " + ", ".join(f"{r:.2f}" for r in ratios) + ")")


def report_fresh(fresh: dict, rounds: int, log_bytes: int) -> None:
    """The fresh lines (medians over the new processes), and where the generated first run's CPU time goes."""
    def median(label: str, field: int) -> float:
        return statistics.median(v[field] for v in fresh[label])

    for clock, which in (("wall", 0), ("thread CPU", 1)):  # CPU time: a shared machine's preemptions left out, alike
        new, bare, logged, alike, before = (median(label, which) for label in ("block", "bare", "logs", "alike", "numpy"))
        print(f"fresh, {clock} (medians of {rounds} new processes each): the first generated run in a process "
              f"{new * 1e3:.2f} ms, the first run of a bare program {bare * 1e3:.2f} ms: ratio {new / bare:.2f} (goal <= 1.5); "
              f"the first run of a bare program writing the same logs into three zeroed arrays {logged * 1e3:.2f} ms: ratio "
              f"{new / logged:.2f}, into one block made as log_block makes it {alike * 1e3:.2f} ms: ratio {new / alike:.2f}; "
              f"with three np.zeros logs (before the log block) {before * 1e3:.2f} ms: ratio {before / bare:.2f}")
    print("fresh runs (wall/CPU ms), generated: " + ", ".join(f"{v[0] * 1e3:.2f}/{v[1] * 1e3:.2f}" for v in fresh["block"])
          + "; with np.zeros logs: " + ", ".join(f"{v[0] * 1e3:.2f}/{v[1] * 1e3:.2f}" for v in fresh["numpy"]))
    made, run, freed, made_faults, run_faults, freed_faults = (median("block", 2 + k) for k in range(6))
    touched = median("touched", 3)
    kernel = run - touched
    bare_first = median("alike", 1) - median("alike", 2)
    mib = log_bytes / 2**20
    print(f"fresh, where the first generated run's thread CPU goes (medians): logs made {made * 1e6:.0f} us "
          f"({made_faults:.0f} minor faults), the run {run * 1e6:.0f} us ({run_faults:.0f} faults), logs freed "
          f"{freed * 1e6:.0f} us ({freed_faults:.0f}); the run on a block made and written before the clock (a split "
          f"only, not a user's figure) {touched * 1e6:.0f} us: the first writes into the {mib:.2f} MiB of new logs cost "
          f"{kernel * 1e6:.0f} us ({kernel * 1e6 / mib:.0f} us per MiB); the bare program's first run into the same "
          f"kind of block takes {bare_first * 1e6:.0f} us more than its warm median")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python-seconds", type=float, default=0.25)
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the C loops (default 5)")
    parser.add_argument("--line-lumps", type=int, default=0, metavar="N",
                        help="instead: a 1 s open-loop step of the N-lump line through ehspcs-gen simulate (N = 2000: 4000 states)")
    parser.add_argument("--line-t-end", type=float, default=1.0, metavar="S")
    parser.add_argument("--loop-lumps", type=int, default=0, metavar="N",
                        help="the C loops on the N-lump line (2N states; above 8 lumps the general loop) instead of the paper model")
    parser.add_argument("--first-run", choices=(*LOGS, "touched"), help=argparse.SUPPRESS)  # the fresh child
    args = parser.parse_args()
    if args.first_run:
        first_run(args.first_run, args.loop_lumps)
        return
    if args.line_lumps:
        large_line(args.line_lumps, args.line_t_end)
        return
    system, numeric, scenario, design, transition, compiled = loop_setup(args.loop_lumps)
    child = [sys.executable, "-m", "benchmarks.bench_simulate", "--loop-lumps", str(args.loop_lumps), "--first-run"]
    root = Path(__file__).resolve().parent.parent
    labels = ("bare", "logs", "alike", "columns")  # the bare programs (see bare_programs)
    warm = {key: [] for label in labels for key in (label, f"{label} cpu")} | {"numpy": []}
    fresh = {label: [] for label in (*labels, *LOGS, "touched")}
    with tempfile.TemporaryDirectory() as scratch:
        programs = bare_programs(Path(scratch), numeric, transition, scenario.samples)
        for _ in range(args.rounds):  # interleaved, so the other load of a shared machine hits all alike
            for logs in (*LOGS, "touched"):
                run = subprocess.run([*child, logs], cwd=root, capture_output=True, text=True, check=True)
                fresh[logs].append(tuple(map(float, run.stdout.split())))
            runs = {label: bare_run(program) for label, program in programs.items()}
            timed = {logs: [timed_both(compiled, design, transition, scenario, logs) for _ in range(21)] for logs in LOGS}
            generated, before, generated_cpu = (statistics.median(t[which] for t in timed[logs])
                                                for logs, which in (("block", 0), ("numpy", 0), ("block", 1)))
            for label, (median, first, median_cpu) in runs.items():
                warm[label].append((generated, median))
                fresh[label].append((*first, median_cpu))
                warm[f"{label} cpu"].append((generated_cpu, median_cpu))
            warm["numpy"].append((before, runs["bare"][0]))
    report_warm(warm, args, compiled, scenario)
    report_fresh(fresh, args.rounds, scenario.samples * sum(max(size, 1) for size in (compiled.nx, compiled.nu, compiled.ny)) * 8)
    generated = median_pair(warm["bare"])[0]

    if args.loop_lumps:
        return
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

    from ehspcs_sym.codegen.build import compile_shared, library_sources
    from ehspcs_sym.codegen.c_functions import model_functions
    from ehspcs_sym.codegen.tables import CodeForm
    from ehspcs_sym.codegen.ordering import band_layout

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
