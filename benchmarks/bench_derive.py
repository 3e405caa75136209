"""Derive the paper's EHSPCS model: ehspcs_sym vs BondGraphTools 0.4.6, fresh and warm, in one run.

Both start from the same parsed graph, the hand-drawn bond graph of the
paper's Fig. 5 (``tests/data/models/ehspcs_eq15_plain.toml``; BondGraphTools
gets it through benchmarks/bgt_peer.py).  Ours goes graph -> causality ->
equations (with the law checks the pipeline runs) -> A, B, C, D; the peer's
``constitutive_relations`` derives its state equations.

- fresh: each measurement in a new process, after its imports and after the
  graph is parsed (for the peer: after ``import BondGraphTools`` and after its
  model is built from the graph, which is timed separately and reported);
  sympy's caches are cold for the derivation, as a user's first call finds
  them.  ``sympy.tensor.tensor``, which sympy imports on the first sum it
  builds (about 30 ms), is imported beforehand in both processes: it is an
  import, not derivation;
- warm: the same derivation repeated in one process (sympy's global cache
  then holds the expressions; reported only beside the fresh figures).

Run: ``python -m benchmarks.bench_derive [--fresh 7] [--peer-fresh 3] [--repeats 200]``.
"""

from __future__ import annotations

import argparse
import json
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
path = Path(sys.argv[1])
graph = parse_model(path.read_text(), path.name)
start = time.perf_counter(); cpu = time.process_time()
space = linearise(compile_graph(graph))
wall, cpu = time.perf_counter() - start, time.process_time() - cpu
print(json.dumps({"wall": wall, "cpu": cpu, "nonzeros": sum(len(e) for e in space.entries.values())}))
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


def fresh(code: str, runs: int) -> list[dict]:
    """``runs`` measurements, each in a new interpreter."""
    results = []
    for _ in range(runs):
        completed = subprocess.run([sys.executable, "-c", code, str(PLAIN)], capture_output=True, text=True, check=True)
        results.append(json.loads(completed.stdout.strip().splitlines()[-1]))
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
    args = parser.parse_args()

    ours_fresh = fresh(OURS, args.fresh)
    peer_fresh = fresh(PEER, args.peer_fresh)

    from benchmarks.bgt_peer import to_bondgraphtools
    from ehspcs_sym.model.format import parse_model
    from ehspcs_sym.pipeline import compile_graph
    from ehspcs_sym.statespace import linearise

    graph = parse_model(PLAIN.read_text(), PLAIN.name)
    ours_warm = warm(lambda: linearise(compile_graph(graph)), args.repeats)
    model = to_bondgraphtools(graph)
    peer_warm = warm(lambda: to_bondgraphtools(graph).constitutive_relations, args.peer_repeats)

    of, pf = _median(ours_fresh, "wall"), _median(peer_fresh, "wall")
    ofc, pfc = _median(ours_fresh, "cpu"), _median(peer_fresh, "cpu")
    print(f"ehspcs_sym graph -> A, B, C, D  fresh: median {of * 1e3:.2f} ms wall, {ofc * 1e3:.2f} ms CPU "
          f"(min {min(r['wall'] for r in ours_fresh) * 1e3:.2f} ms, {args.fresh} processes); warm: median {ours_warm * 1e3:.3f} ms ({args.repeats} runs)")
    print(f"BondGraphTools constitutive_relations  fresh: median {pf:.3f} s wall, {pfc:.3f} s CPU "
          f"(min {min(r['wall'] for r in peer_fresh):.3f} s, {args.peer_fresh} processes; building its model from the graph, "
          f"not included: {_median(peer_fresh, 'build') * 1e3:.1f} ms); warm (model built each time): median {peer_warm:.3f} s ({args.peer_repeats} runs)")
    print(f"ratio fresh/fresh: {pf / of:.0f}x wall, {pfc / ofc:.0f}x CPU;   warm/warm: {peer_warm / ours_warm:.0f}x")

    # the two derivations agree: same eigenvalues of A (BondGraphTools orders states its own way)
    import numpy as np
    import sympy

    relations = model.constitutive_relations
    states = [sympy.Symbol(f"x_{i}") for i in range(len(model.state_vars))]
    rates = [sympy.Symbol(f"dx_{i}") for i in range(len(states))]
    rhs = [sympy.solve(rel, rate)[0] for rel, rate in zip(relations, rates)]
    peer_A = np.array(sympy.Matrix(rhs).jacobian(states), dtype=float)
    ours_A = linearise(compile_graph(graph)).numeric(graph.parameter_values).A[:9, :9]
    ours_eig = np.sort_complex(np.linalg.eigvals(ours_A))
    peer_eig = np.sort_complex(np.linalg.eigvals(peer_A))
    scale = np.abs(ours_eig).max()
    print(f"eigenvalues of A agree to {np.abs(ours_eig - peer_eig).max() / scale:.1e} (relative to the largest)")


if __name__ == "__main__":
    main()
