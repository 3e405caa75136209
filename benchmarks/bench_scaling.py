"""Time and peak memory of every pipeline stage on the N-lump hydraulic line, N = 10 to 10^5.

``python -m benchmarks.bench_scaling [--max-n 1000] [--codegen-max-n 2000] [--compile-max-n 1000] [--lumps N ...]``
``python -m benchmarks.bench_scaling --inspect [--lumps 2000 20000] [--before SRC]``

Each N runs in a fresh process (cold sympy cache, nothing shared between
sizes), from the model text (:func:`benchmarks.lumped_line.lumped_line_model`,
2N states, 5N + 2 elements) through the stages:

- parse: TOML text -> validated BondGraph;
- causality: sequential causality assignment;
- equations: explicit state and output equations, with the law checks the
  pipeline runs for the model's values;
- matrices: sparse symbolic A, B, C, D (:func:`~ehspcs_sym.statespace.linearise`);
- numeric: the same as ``scipy.sparse`` arrays at the model's values;
- codegen: the C library rendered to strings (nothing written; only up to
  ``--codegen-max-n``);
- compile: ``cc -O2`` of the rendered library into a shared object (only up
  to ``--compile-max-n``).

Peak memory is the process's maximum resident set (``ru_maxrss``, imports
included; the imports alone are printed as the baseline).  Stage times are
wall clock; the CPU column (``time.process_time``) is what a loaded shared
machine inflates least (the compiler runs in a child process, whose CPU is
not counted there).  Compare the ratios of one run.

``--inspect`` times the command a user runs instead, ``ehspcs-gen inspect
MODEL --json --sparse`` on the line's model file, each N in a fresh process
with an empty cache folder (so nothing is answered from the output cache):
wall time, CPU of the command (user + system), its peak resident memory and
the size of its output, then t(N = 20000) / t(N = 2000) (goal: at most 11,
with 40,000 states under 1 GiB).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

SIZES = (10, 100, 1_000, 2_000, 10_000, 20_000, 50_000, 100_000)
STAGES = ("parse", "causality", "equations", "matrices", "numeric", "codegen", "compile")

ONE_SIZE = r"""
import json, resource, sys, tempfile, time
from pathlib import Path
if sys.argv[5]:  # another copy of the sources (--before): first on sys.path, the editable install's finder removed
    sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith("__editable__")]
    sys.path.insert(0, sys.argv[5])  # before '' (this checkout), which still gives benchmarks/
from benchmarks.lumped_line import lumped_line_model
import ehspcs_sym
assert not sys.argv[5] or ehspcs_sym.__file__.startswith(sys.argv[5]), ehspcs_sym.__file__
from ehspcs_sym.causality import assign_causality
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.codegen.build import compile_shared
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.equations import derive_equations
from ehspcs_sym.laws import check_laws
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.statespace import linearise
import scipy.sparse  # imported before the clock starts, like the rest

def peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

lumps, render_c, compile_c, until = int(sys.argv[1]), sys.argv[2] == "1", sys.argv[3] == "1", sys.argv[4]
result = {"lumps": lumps, "imports_mb": peak_mb(), "states": 2 * lumps}
text = lumped_line_model(lumps)
def stage(name, function, *args):
    start, cpu = time.perf_counter(), time.process_time()
    value = function(*args)
    result[name], result[name + "_cpu"] = time.perf_counter() - start, time.process_time() - cpu
    return value
def equations(causal):
    with paused_collection():  # as compile_graph runs them
        system = derive_equations(causal)
        check_laws(system)
    return system
def run():
    graph = stage("parse", parse_model, text, f"line_{lumps}.toml")
    if until == "parse":
        return
    causal = stage("causality", assign_causality, graph)
    if until == "causality":
        return
    system = stage("equations", equations, causal)
    space = stage("matrices", linearise, system)
    numeric = stage("numeric", space.numeric_sparse, graph.parameter_values)
    result["states"] = len(system.states)
    result["nonzeros"] = sum(m.nnz for m in (numeric.A, numeric.B, numeric.C, numeric.D))
    if render_c:
        sources = stage("codegen", render_library, system, CLibraryOptions(prefix="line", banner="benchmark"))
    if render_c and compile_c:
        with tempfile.TemporaryDirectory() as scratch:
            stage("compile", compile_shared, sources, Path(scratch) / "libline.so")
run()
result["peak_mb"] = peak_mb()
print(json.dumps(result))
"""


def measure(lumps: int, render_c: bool, compile_c: bool, until: str = "", source: str = "") -> dict:
    """One size in a fresh process (``source``: another copy of the sources; ``until``: the last stage run)."""
    command = [sys.executable, "-c", ONE_SIZE, str(lumps), "1" if render_c else "0", "1" if compile_c else "0", until, source]
    completed = subprocess.run(command, capture_output=True, text=True, cwd=Path(__file__).resolve().parents[1])
    if completed.returncode != 0:
        tail = (completed.stderr.strip().splitlines() or ["(no output)"])[-1]
        return {"lumps": lumps, "error": tail}
    return json.loads(completed.stdout.strip().splitlines()[-1])


INSPECT = r"""
import resource, subprocess, sys, time
start = time.perf_counter()
done = subprocess.run(sys.argv[1:], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
wall = time.perf_counter() - start
usage = resource.getrusage(resource.RUSAGE_CHILDREN)
print(done.returncode, wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024, len(done.stdout),
      done.stderr.decode(errors="replace").strip().splitlines()[-1:] or "")
"""


FROM_SOURCE = r"""
import runpy, sys
source = sys.argv.pop(1)  # the editable install's finder removed, the other sources first on sys.path
sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith("__editable__")]
sys.path.insert(0, source)
import ehspcs_sym
assert ehspcs_sym.__file__.startswith(source), ehspcs_sym.__file__
runpy.run_module("ehspcs_sym.cli", run_name="__main__", alter_sys=True)
"""


def measure_inspect(lumps: int, source: str = "") -> dict:
    """``ehspcs-gen inspect MODEL --json --sparse`` of the N-lump line: a fresh process, an empty cache folder.

    ``source``: another copy of the sources (the folder holding ``ehspcs_sym/``), first on the command's path.
    """
    import tempfile
    from pathlib import Path

    from benchmarks.lumped_line import lumped_line_model

    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-inspect-") as scratch:
        model = Path(scratch) / f"line_{lumps}.toml"
        model.write_text(lumped_line_model(lumps), encoding="utf-8")
        cache = Path(scratch) / "cache"
        cache.mkdir(mode=0o700)
        start = ["-c", FROM_SOURCE, source] if source else ["-m", "ehspcs_sym.cli"]
        command = [sys.executable, *start, "inspect", str(model), "--json", "--sparse"]
        env = {**os.environ, "EHSPCS_CACHE": str(cache)}
        completed = subprocess.run([sys.executable, "-c", INSPECT, *command], capture_output=True, text=True, env=env,
                                   cwd=scratch)  # not this checkout's folder, which -m would put first on sys.path
    code, wall, cpu, peak, size, *error = completed.stdout.split(maxsplit=5)
    if completed.returncode != 0 or code != "0":
        return {"lumps": lumps, "error": (error or [completed.stderr.strip()[-200:]])[0]}
    return {"lumps": lumps, "wall": float(wall), "cpu": float(cpu), "peak_mb": float(peak), "bytes": int(size)}


def inspect_main(sizes: list[int], before: str = "") -> None:
    print("| N | states | inspect --json --sparse wall (s) | CPU (s) | peak MB | output MB |")
    print("| --- | --- | --- | --- | --- | --- |")
    done = {}
    for lumps in sizes:
        old = measure_inspect(lumps, str(Path(before).resolve())) if before else None
        if old is not None:
            print(_inspect_row(lumps, old, " (before)"), flush=True)
        result = measure_inspect(lumps)
        print(_inspect_row(lumps, result, ""), flush=True)
        if "error" in result:
            continue
        done[lumps] = result
        if old is not None and "error" not in old:
            if old["bytes"] != result["bytes"]:
                print(f"N = {lumps}: the outputs differ in size ({old['bytes']} against {result['bytes']} bytes)", flush=True)
            print(f"N = {lumps}, before / now: {old['wall'] / result['wall']:.2f}x wall, {old['cpu'] / result['cpu']:.2f}x CPU",
                  flush=True)
    for small, large in ((2_000, 20_000), (100, 1_000), (1_000, 10_000)):
        if small in done and large in done:
            wall, cpu = done[large]["wall"] / done[small]["wall"], done[large]["cpu"] / done[small]["cpu"]
            print(f"t(N={large}) / t(N={small}) = {wall:.1f} wall, {cpu:.1f} CPU (goal <= 11); "
                  f"peak {done[large]['peak_mb']:.0f} MB (goal < 1024)")


def _inspect_row(lumps: int, result: dict, side: str) -> str:
    if "error" in result:
        return f"| {lumps}{side} | {2 * lumps} | failed: {result['error']} |"
    return (f"| {lumps}{side} | {2 * lumps} | {result['wall']:.2f} | {result['cpu']:.2f} | {result['peak_mb']:.0f} | "
            f"{result['bytes'] / 1e6:.2f} |")


def _row(result: dict) -> str:
    if "error" in result:
        return f"| {result['lumps']} | failed: {result['error']} |"
    cells = [f"{result[s]:.3f} ({result[s + '_cpu']:.3f})" if s in result else "-" for s in STAGES]
    total = sum(result.get(s, 0.0) for s in STAGES)
    cpu = sum(result.get(s + "_cpu", 0.0) for s in STAGES)
    return (
        f"| {result['lumps']}{result.get('side', '')} | {result['states']} | {result.get('nonzeros', '-')} | " + " | ".join(cells)
        + f" | {total:.3f} | {cpu:.3f} | {result['peak_mb']:.0f} |"
    )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--lumps", type=int, nargs="+", help="the sizes N to run (default: 10 to 10^5)")
    parser.add_argument("--max-n", type=int, default=None, help="leave out sizes above this N")
    parser.add_argument("--codegen-max-n", type=int, default=2_000, help="render the C library only up to this N")
    parser.add_argument("--compile-max-n", type=int, default=1_000, help="compile the C library only up to this N")
    parser.add_argument("--until", choices=("parse", "causality"), default="",
                        help="stop after this stage (the model reader and causality alone, at any size)")
    parser.add_argument("--before", metavar="SRC", default="",
                        help="another copy of the sources (the folder holding ehspcs_sym/), run before each N of this one")
    parser.add_argument("--inspect", action="store_true", help="time `ehspcs-gen inspect MODEL --json --sparse` instead "
                        "(default sizes: N = 2000 and 20000)")
    args = parser.parse_args(argv)
    if args.inspect:
        inspect_main(args.lumps or [2_000, 20_000], args.before)
        return
    sizes = [n for n in (args.lumps or SIZES) if args.max_n is None or n <= args.max_n]
    print("| N | states | non-zeros | " + " | ".join(f"{s} (s, CPU)" for s in STAGES) + " | total (s) | total CPU (s) | peak MB |")
    print("| " + " | ".join(["---"] * (len(STAGES) + 6)) + " |")
    results = []
    for lumps in sizes:
        options = (lumps <= args.codegen_max_n, lumps <= args.compile_max_n, args.until)
        if args.before:
            old = {**measure(lumps, *options, source=str(Path(args.before).resolve())), "side": " (before)"}
            print(_row(old), flush=True)
        result = measure(lumps, *options)
        results.append(result)
        print(_row(result), flush=True)
        if args.before and "error" not in old and "error" not in result:
            ratios = [f"{s} {old[s + '_cpu'] / result[s + '_cpu']:.2f}x" for s in STAGES if s in old and s in result]
            print(f"N = {lumps}, CPU before / now: " + ", ".join(ratios), flush=True)
    done = {r["lumps"]: r for r in results if "error" not in r}
    if done:
        print(f"imports alone: {min(r['imports_mb'] for r in done.values()):.0f} MB resident")
    derive = ("parse", "causality", "equations", "matrices", "numeric")
    for small, large in ((100, 1_000), (2_000, 20_000), (1_000, 10_000), (10_000, 100_000)):
        if small in done and large in done and all(s in done[small] for s in derive):
            wall = sum(done[large][s] for s in derive) / sum(done[small][s] for s in derive)
            cpu = sum(done[large][s + "_cpu"] for s in derive) / sum(done[small][s + "_cpu"] for s in derive)
            print(f"text -> numeric sparse A, B, C, D: t(N={large}) / t(N={small}) = {wall:.1f} wall, {cpu:.1f} CPU (linear: 10)")


if __name__ == "__main__":
    main()
