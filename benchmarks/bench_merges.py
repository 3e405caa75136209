"""Merged storages (derivative causality): N capacitors on one node, N geared inertias, fresh processes.

Each figure is the CPU time (``time.process_time``) of ``linearise(compile_graph(graph))``
in a new process, after its imports and after the model is parsed, with the
size of the symbolic ``A[0, 0]`` and its relative error against the hand
value (``-1/(R0 sum C)``, ``-b_eq/J_eq``) computed in exact fractions.
``--before SRC`` runs the same models on another copy of the sources (e.g.
``git worktree add /tmp/before <commit>``), interleaved, with a time limit
(a run that does not finish is printed as such) and prints the ratios.

Run: ``python -m benchmarks.bench_merges [--before SRC] [--limit 60]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tests.test_merged_groups import gear_train, parallel_capacitors

_CHILD = """
import json, sys, time
from fractions import Fraction
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise
graph = parse_model(open(sys.argv[1]).read(), source="bench.toml")
start = time.process_time()
space = linearise(compile_graph(graph))
cpu = time.process_time() - start
a = float(space.numeric(graph.parameter_values).A[0, 0])
exact = Fraction(sys.argv[2])
print(json.dumps({"cpu": cpu, "chars": len(str(space.A[0, 0])), "error": float(abs(Fraction(a) - exact) / abs(exact))}))
"""


def _models():
    from fractions import Fraction
    from math import prod

    for n in (4, 5, 6, 7, 12):
        capacitances = [0.01 * (k + 1) for k in range(n)]
        yield f"{n} capacitors", parallel_capacitors(capacitances), -1 / (2 * sum(Fraction(repr(c)) for c in capacitances))
    capacitances = [1e-14, 1.0, 1.0, 1e-14]
    yield "4 capacitors, 1e-14 and 1", parallel_capacitors(capacitances, 3.0), -1 / (3 * sum(Fraction(repr(c)) for c in capacitances))
    for n, magnitudes in ((3, False), (5, False), (7, False), (12, False), (25, False), (4, True)):
        if magnitudes:
            inertias = [1e-14 if k % 2 == 0 else 1.0 for k in range(n)]
            losses = [1.0 if k % 2 == 0 else 1e-14 for k in range(n)]
            ratios = [10.0 if k % 2 == 0 else 0.1 for k in range(n - 1)]
        else:
            inertias = [0.1 * (k + 1) for k in range(n)]
            losses = [0.01 * (k + 1) for k in range(n)]
            ratios = [1.5 + 0.5 * k for k in range(n - 1)]
        rho = [prod(Fraction(repr(r)) for r in ratios[:k]) for k in range(n)]
        j_eq = sum(Fraction(repr(j)) * rho[k] ** 2 for k, j in enumerate(inertias))
        b_eq = sum(Fraction(repr(b)) * rho[k] ** 2 for k, b in enumerate(losses))
        label = f"{n} geared inertias" + (", 1e-14 and 1" if magnitudes else "")
        yield label, gear_train(inertias, losses, ratios), -b_eq / j_eq


def _run(source: str | None, path: Path, exact, limit: float) -> dict | None:
    env = {**os.environ, "PYTHONPATH": source or str(Path(__file__).resolve().parents[1])}
    command = [sys.executable, "-c", _CHILD, str(path), str(exact)]
    try:  # run in the model's directory: ``-c`` puts the working directory first on sys.path
        done = subprocess.run(command, capture_output=True, text=True, env=env, timeout=limit, check=True, cwd=path.parent)
    except subprocess.TimeoutExpired:
        return None
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", help="another copy of the sources to time beside these")
    parser.add_argument("--limit", type=float, default=60.0, help="seconds (wall) a run may take")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as directory:
        for label, text, exact in _models():
            path = Path(directory) / "model.toml"
            path.write_text(text)
            ours = _run(None, path, exact, args.limit)
            row = f"{label:28s} ours " + (f"{ours['cpu']:7.3f} s CPU, A {ours['chars']:5d} chars, rel. error {float(ours['error']):.1e}" if ours else "did not finish")
            if args.before:
                before = _run(args.before, path, exact, args.limit)
                if before is None:
                    row += f" | before: not done in {args.limit:.0f} s"
                else:
                    row += f" | before {before['cpu']:7.3f} s CPU, A {before['chars']:6d} chars, rel. error {float(before['error']):.1e}"
                    row += f", ratio {before['cpu'] / ours['cpu']:.1f}x" if ours else ""
            print(row, flush=True)


if __name__ == "__main__":
    main()
