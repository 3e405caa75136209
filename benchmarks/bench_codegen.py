"""Generated code speed: one RHS evaluation in C and through the Python binding, and build time.

* C: the generated ``ehspcs_rhs`` vs a straight-line hand-written RHS with
  precomputed coefficients (one statement per row, ``dxdt[i] = c[k] x[j] +
  ...`` over the non-zeros of the numeric A and B, the coefficients read from
  an array filled at run time as the generated code reads its derived
  coefficients), and vs a loop over the same non-zeros (CSR); each the
  fastest of 10 rounds of 10^6 calls from a C loop, the three in turn, then
  the median of 5 such programs.
* Python: one call of the ctypes binding vs numpy ``A @ x + B @ u`` vs a
  CasADi Function call.
* Time to render the C library and to compile it.

Run: ``python -m benchmarks.bench_codegen``.
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from ehspcs_sym.codegen.build import build_library, compile_shared
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.casadi_functions import casadi_functions
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.statespace import linearise

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "ehspcs.h"

extern double coefficient[];
void straight_rhs(const double *x, const double *u, double *dxdt);  /* hand.c, its own translation unit like ehspcs.c */

static const int row_start[] = { ROW_START };
static const int column[] = { COLUMN };
static const double value[] = { VALUE };   /* [A B] row by row, non-zeros only */

static void sparse_rhs(const double *xu, double *dxdt)
{
    int i, k;
    for (i = 0; i < ehspcs_NX; ++i) {
        double sum = 0.0;
        for (k = row_start[i]; k < row_start[i + 1]; ++k) {
            sum += value[k] * xu[column[k]];
        }
        dxdt[i] = sum;
    }
}

static double seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

int main(void)
{
    enum { N = 1000000, ROUNDS = 10 };  /* rounds of the three loops in turn: a load spike hits one round of each */
    ehspcs_params p;
    double xu[ehspcs_NX + ehspcs_NU], dxdt[ehspcs_NX], sink = 0.0, t0;
    double generated = 1e9, sparse = 1e9, straight = 1e9;
    long n;
    int i, round;
    ehspcs_params_default(&p);
    for (i = 0; i < (int)(sizeof value / sizeof value[0]); ++i) coefficient[i] = value[i];
    for (i = 0; i < ehspcs_NX + ehspcs_NU; ++i) xu[i] = 1e-3 * (i + 1);
    for (round = 0; round < ROUNDS; ++round) {
        t0 = seconds();
        for (n = 0; n < N; ++n) {
            xu[0] += 1e-12;
            ehspcs_rhs(xu, xu + ehspcs_NX, &p, dxdt);
            sink += dxdt[n % ehspcs_NX];
        }
        t0 = (seconds() - t0) / N;
        generated = t0 < generated ? t0 : generated;
        t0 = seconds();
        for (n = 0; n < N; ++n) {
            xu[0] += 1e-12;
            sparse_rhs(xu, dxdt);
            sink += dxdt[n % ehspcs_NX];
        }
        t0 = (seconds() - t0) / N;
        sparse = t0 < sparse ? t0 : sparse;
        t0 = seconds();
        for (n = 0; n < N; ++n) {
            xu[0] += 1e-12;
            straight_rhs(xu, xu + ehspcs_NX, dxdt);
            sink += dxdt[n % ehspcs_NX];
        }
        t0 = (seconds() - t0) / N;
        straight = t0 < straight ? t0 : straight;
    }
    printf("%.3f %.3f %.3f %g\n", generated * 1e9, sparse * 1e9, straight * 1e9, sink);
    return 0;
}
"""


HAND = r"""
double coefficient[] = { VALUE };  /* set again by the harness at run time: nothing to fold */

void straight_rhs(const double *x, const double *u, double *dxdt)
{
STRAIGHT
}
"""


def straight_line(matrix: np.ndarray, nx: int) -> str:
    """One C statement per row of [A B] over its non-zeros, coefficient k = the k-th non-zero."""
    lines, k = [], 0
    for i, row in enumerate(matrix):
        terms = []
        for j in np.flatnonzero(row):
            terms.append(f"coefficient[{k}] * " + (f"x[{j}]" if j < nx else f"u[{j - nx}]"))
            k += 1
        lines.append(f"    dxdt[{i}] = {' + '.join(terms) or '0.0'};")
    return "\n".join(lines)


def c_benchmark(system, numeric) -> tuple[float, float, float]:
    """(generated, CSR loop, straight line) ns per RHS call."""
    matrix = np.hstack([numeric.A, numeric.B])
    rows, cols = np.nonzero(matrix)
    row_start = np.searchsorted(rows, np.arange(matrix.shape[0] + 1))
    harness = (
        HARNESS.replace("ROW_START", ", ".join(map(str, row_start)))
        .replace("COLUMN", ", ".join(map(str, cols)))
        .replace("VALUE", ", ".join(repr(float(v)) for v in matrix[rows, cols]))
    )
    hand = HAND.replace("VALUE", ", ".join(repr(float(v)) for v in matrix[rows, cols])).replace(
        "STRAIGHT", straight_line(matrix, numeric.A.shape[0]))
    with tempfile.TemporaryDirectory() as scratch:
        sources = render_library(system, CLibraryOptions("ehspcs", "bench"))
        for name, text in sources.items():
            (Path(scratch) / name).write_text(text)
        (Path(scratch) / "bench.c").write_text(harness)
        (Path(scratch) / "hand.c").write_text(hand)
        c_files = ["bench.c", "hand.c", *sorted(n for n in sources if n.endswith(".c"))]
        subprocess.run(["cc", "-O2", "-std=c99", *c_files, "-o", "bench", "-lm"], cwd=scratch, check=True)
        runs = [subprocess.run(["./bench"], cwd=scratch, capture_output=True, text=True, check=True).stdout.split() for _ in range(5)]
    return tuple(statistics.median(float(r[k]) for r in runs) for k in range(3))


def per_call(function, repeats: int = 20000) -> float:
    function()
    start = time.perf_counter()
    for _ in range(repeats):
        function()
    return (time.perf_counter() - start) / repeats


def main() -> None:
    system = compile_model()
    numeric = linearise(system).numeric(system.graph.parameter_values)
    generated, sparse, straight = c_benchmark(system, numeric)
    print(f"C, one RHS evaluation: generated {generated:.2f} ns, hand-written straight line with precomputed coefficients "
          f"{straight:.2f} ns, ratio {generated / straight:.2f} (goal <= 1.1); hand-written CSR loop over the A,B non-zeros "
          f"{sparse:.2f} ns, ratio {generated / sparse:.2f}")

    start = time.perf_counter()
    sources = render_library(system, CLibraryOptions("ehspcs", "bench"))
    rendered = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as scratch:
        start = time.perf_counter()
        compile_shared(sources, Path(scratch) / "libehspcs.so")
        compiled = time.perf_counter() - start
    print(f"render C library {rendered * 1e3:.1f} ms, compile with cc -O2 {compiled * 1e3:.0f} ms")

    binding = build_library(system)
    x, u = np.linspace(1, 2, len(system.states)) * 1e-3, np.array([10.0, 1.0])
    p = np.array([system.graph.parameter_values[n] for n in system.parameters])
    rhs = casadi_functions(system, "ehspcs")[0]
    print(
        f"Python, one RHS call: ctypes binding {per_call(lambda: binding.rhs(x, u)) * 1e6:.1f} us, "
        f"numpy A@x+B@u {per_call(lambda: numeric.A @ x + numeric.B @ u) * 1e6:.1f} us, "
        f"CasADi Function {per_call(lambda: rhs(x, u, p)) * 1e6:.1f} us"
    )
    print(f"Python, one Radau IIA step through the binding: {per_call(lambda: binding.step(x, u, 1e-4)) * 1e6:.1f} us")


if __name__ == "__main__":
    main()
