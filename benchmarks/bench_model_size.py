"""Model size: the pipeline on the N-lump line at 10^3, 10^4 and 10^5 elements.

``python -m benchmarks.bench_model_size [ELEMENTS ...]``

Each size runs in a fresh process (cold sympy cache) and reports the time
of each stage (TOML text -> BondGraph, causality and equations with the law
checks, sparse Jacobians, the C library rendered) and the peak memory.
5 elements per lump, so N lumps are 5N + 2 elements and 2N states.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time

STAGES = """
import json, resource, sys, time
from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise
lumps = int(sys.argv[1]); render = sys.argv[2] == "1"
text = lumped_line_model(lumps)
times = {}
t = time.perf_counter(); graph = parse_model(text); times["parse"] = time.perf_counter() - t
t = time.perf_counter(); system = compile_graph(graph); times["equations"] = time.perf_counter() - t
t = time.perf_counter(); linearise(system); times["jacobians"] = time.perf_counter() - t
if render:
    from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
    t = time.perf_counter(); render_library(system, CLibraryOptions(prefix="line", banner="benchmark")); times["render C"] = time.perf_counter() - t
times["elements"] = len(graph.elements)
times["peak MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(times))
"""


def measure(elements: int, render: bool) -> dict:
    lumps = max((elements - 2) // 5, 1)
    result = subprocess.run([sys.executable, "-c", STAGES, str(lumps), "1" if render else "0"], capture_output=True, text=True, check=True)
    return json.loads(result.stdout)


def main(argv: list[str]) -> None:
    sizes = [int(a) for a in argv if a.isdigit()] or [1_000, 10_000, 100_000]
    render = "--render" in argv
    for size in sizes:
        start = time.perf_counter()
        times = measure(size, render)
        wall = time.perf_counter() - start
        stages = ", ".join(f"{k} {v:.2f} s" for k, v in times.items() if k not in ("elements", "peak MB"))
        print(f"{times['elements']} elements: {stages}; process {wall:.1f} s, peak {times['peak MB']:.0f} MB", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
