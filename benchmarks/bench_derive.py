"""Derive the paper's EHSPCS model: ehspcs_sym vs BondGraphTools 0.4.6, fresh and warm, in one run.

Both start from the same parsed graph, the hand-drawn bond graph of the
paper's Fig. 5 (``tests/data/models/ehspcs_eq15_plain.toml``; BondGraphTools
gets it through benchmarks/bgt_peer.py).  The peer's
``constitutive_relations`` derives its state equations.  Ours is measured
three ways, each in its own fresh processes:

- exact: graph -> causality -> the linear fast path
  (:func:`ehspcs_sym.pipeline.exact_state_space`, with the law checks the
  pipeline runs) -> A, B, C, D as exact coefficient maps;
- exact + sympy: the same, then its entries converted to sympy
  (``to_state_space``), timed separately in the same process (the
  conversion is what a consumer that wants sympy matrices pays);
- general: graph -> causality -> the sympy equations (with the law checks)
  -> A, B, C, D by differentiation (``linearise(compile_graph(graph))``),
  the path every model can take.

- fresh: each measurement in a new process, after its imports and after the
  graph is parsed (for the peer: after ``import BondGraphTools`` and after its
  model is built from the graph, which is timed separately and reported);
  sympy's caches are cold for the derivation, as a user's first call finds
  them.  ``sympy.tensor.tensor``, which sympy imports on the first sum it
  builds (about 30 ms), is imported beforehand in both processes: it is an
  import, not derivation;
- warm: the same derivation repeated in one process (sympy's global cache
  then holds the expressions; reported only beside the fresh figures).

The exact path's matrices are checked against the general path's, entry by
entry (``expand(a - b) == 0``), and the general path's against the peer's
eigenvalues.

``--before SRC`` also times the general path of another copy of the sources
(e.g. ``git worktree add /tmp/before <commit>``), fresh, interleaved with
ours, in the same run.

Run: ``python -m benchmarks.bench_derive [--fresh 7] [--peer-fresh 3] [--repeats 200] [--before SRC]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

PLAIN = Path(__file__).resolve().parents[1] / "tests" / "data" / "models" / "ehspcs_eq15_plain.toml"

OURS = r"""
import json, sys, time
from pathlib import Path
import sympy.tensor.tensor  # imported lazily by sympy's first Add: an import, not derivation
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise
if sys.argv[2] == "exact":
    from ehspcs_sym.pipeline import exact_state_space
path = Path(sys.argv[1])
graph = parse_model(path.read_text(), path.name)
start = time.perf_counter(); cpu = time.process_time()
if sys.argv[2] == "general":
    space = linearise(compile_graph(graph))
else:
    space = exact_state_space(graph)
wall, cpu = time.perf_counter() - start, time.process_time() - cpu
result = {"wall": wall, "cpu": cpu, "nonzeros": sum(len(e) for e in space.entries.values())}
if sys.argv[2] == "exact":
    start = time.perf_counter(); cpu = time.process_time()
    converted = space.to_state_space()
    result["to_sympy_wall"], result["to_sympy_cpu"] = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps(result))
"""

PEER = r"""
import json, sys, time
from pathlib import Path
import sympy.tensor.tensor  # as for ours
import BondGraphTools
from benchmarks.bgt_peer import to_bondgraphtools
from ehspcs_sym.model.format import parse_model
path = Path(sys.argv[1])
graph = parse_model(path.read_text(), path.name)
start = time.perf_counter()
model = to_bondgraphtools(graph)
built = time.perf_counter() - start
start = time.perf_counter(); cpu = time.process_time()
relations = model.constitutive_relations
wall, cpu = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps({"wall": wall, "cpu": cpu, "build": built, "relations": len(relations)}))
"""


def fresh(code: str, runs: int, *arguments: str, sources: Path | None = None) -> list[dict]:
    """``runs`` measurements, each in a new interpreter (importing ehspcs_sym from ``sources`` if given)."""
    environment = {**os.environ, "PYTHONPATH": str(sources)} if sources else None
    results = []
    for _ in range(runs):
        completed = subprocess.run([sys.executable, "-c", code, str(PLAIN), *arguments], capture_output=True, text=True,
                                   check=True, env=environment, cwd=sources)
        results.append(json.loads(completed.stdout.strip().splitlines()[-1]))
    return results


def fresh_interleaved(runs: int, before: Path | None) -> dict[str, list[dict]]:
    """Our exact and general derivations (and the general one of ``before``), ``runs`` new processes each,
    alternating so that the load drifts alike for all."""
    results: dict[str, list[dict]] = {"exact": [], "general": [], "before": []}
    for _ in range(runs):
        results["exact"] += fresh(OURS, 1, "exact")
        results["general"] += fresh(OURS, 1, "general")
        if before:
            results["before"] += fresh(OURS, 1, "general", sources=before)
    return results


def warm(function, repeats: int) -> float:
    """Median of ``repeats`` calls after a first one, in this process."""
    function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _median(results: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in results)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fresh", type=int, default=7, help="fresh processes for ehspcs_sym")
    parser.add_argument("--peer-fresh", type=int, default=3, help="fresh processes for BondGraphTools")
    parser.add_argument("--repeats", type=int, default=200, help="warm repetitions for ehspcs_sym")
    parser.add_argument("--peer-repeats", type=int, default=3, help="warm repetitions for BondGraphTools")
    parser.add_argument("--before", type=Path, metavar="SRC",
                        help="another copy of the sources: its general path, fresh, timed in the same run")
    args = parser.parse_args()

    measured = fresh_interleaved(args.fresh, args.before.resolve() if args.before else None)
    exact_fresh, general_fresh = measured["exact"], measured["general"]
    peer_fresh = fresh(PEER, args.peer_fresh)

    from benchmarks.bgt_peer import to_bondgraphtools
    from ehspcs_sym.model.format import parse_model
    from ehspcs_sym.pipeline import compile_graph, exact_state_space
    from ehspcs_sym.statespace import linearise

    graph = parse_model(PLAIN.read_text(), PLAIN.name)
    exact_warm = warm(lambda: exact_state_space(graph), args.repeats)
    converted_warm = warm(lambda: exact_state_space(graph).to_state_space(), args.repeats)
    general_warm = warm(lambda: linearise(compile_graph(graph)), args.repeats)
    model = to_bondgraphtools(graph)
    peer_warm = warm(lambda: to_bondgraphtools(graph).constitutive_relations, args.peer_repeats)

    pf, pfc = _median(peer_fresh, "wall"), _median(peer_fresh, "cpu")
    for r in exact_fresh:
        r["with_sympy_wall"], r["with_sympy_cpu"] = r["wall"] + r["to_sympy_wall"], r["cpu"] + r["to_sympy_cpu"]
    rows = [
        ("exact A, B, C, D (fast path)", exact_fresh, "", exact_warm),
        ("the same + conversion to sympy", exact_fresh, "with_sympy_", converted_warm),
        ("general path (sympy equations)", general_fresh, "", general_warm),
    ]
    if args.before:
        rows.append(("general path, --before sources", measured["before"], "", None))
    print(f"BondGraphTools constitutive_relations  fresh: median {pf:.3f} s wall, {pfc:.3f} s CPU "
          f"(min {min(r['wall'] for r in peer_fresh):.3f} s, {args.peer_fresh} processes; building its model from the graph, "
          f"not included: {_median(peer_fresh, 'build') * 1e3:.1f} ms); warm (model built each time): median {peer_warm:.3f} s ({args.peer_repeats} runs)")
    print(f"ehspcs_sym, graph -> A, B, C, D ({args.fresh} fresh processes each, medians; warm: median of {args.repeats} runs):")
    for label, results, key, warm_time in rows:
        wall, cpu = _median(results, key + "wall"), _median(results, key + "cpu")
        warm_text = f"warm {warm_time * 1e3:7.3f} ms" if warm_time else "warm    (not run)"
        warm_ratio = f", {peer_warm / warm_time:6.0f}x warm" if warm_time else ""
        print(f"  {label:32s} fresh {wall * 1e3:7.2f} ms wall, {cpu * 1e3:6.2f} ms CPU;  {warm_text};  "
              f"BondGraphTools / this: {pf / wall:5.0f}x wall, {pfc / cpu:5.0f}x CPU fresh{warm_ratio}")
    print(f"  (the conversion alone: {_median(exact_fresh, 'to_sympy_cpu') * 1e3:.2f} ms CPU fresh)")

    # the two derivations agree: same eigenvalues of A (BondGraphTools orders states its own way)
    import numpy as np
    import sympy

    relations = model.constitutive_relations
    states = [sympy.Symbol(f"x_{i}") for i in range(len(model.state_vars))]
    rates = [sympy.Symbol(f"dx_{i}") for i in range(len(states))]
    rhs = [sympy.solve(rel, rate)[0] for rel, rate in zip(relations, rates)]
    peer_A = np.array(sympy.Matrix(rhs).jacobian(states), dtype=float)
    general = linearise(compile_graph(graph))
    converted = exact_state_space(graph).to_state_space()
    differ = [(m, k) for m in "ABCD" for k in set(general.entries[m]) | set(converted.entries[m])
              if sympy.expand(general.entries[m].get(k, 0) - converted.entries[m].get(k, 0)) != 0]
    print(f"exact and general A, B, C, D: {'identical' if not differ else f'DIFFER at {differ[:3]}'} "
          f"({sum(map(len, general.entries.values()))} non-zeros)")
    ours_A = general.numeric(graph.parameter_values).A[:9, :9]
    ours_eig = np.sort_complex(np.linalg.eigvals(ours_A))
    peer_eig = np.sort_complex(np.linalg.eigvals(peer_A))
    scale = np.abs(ours_eig).max()
    print(f"eigenvalues of A agree to {np.abs(ours_eig - peer_eig).max() / scale:.1e} (relative to the largest)")


if __name__ == "__main__":
    main()
