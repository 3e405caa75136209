"""Wall time of the command line, each run in a fresh process: ``python -m benchmarks.bench_cli``.

Commands: ``--help``, ``inspect`` of the built-in model (fresh: an empty cache
folder every run; warm: the output cache filled by a first run), ``generate``
when nothing changed, and ``report`` (the main job; the compiled-library cache
filled by a first run, so the figure is the run a user repeats, not the first
compile: once answered from the result cache, once ``--no-cache``, computed
afresh, with its worker forked as shipped, i.e. only when the load average
leaves a CPU free), and ``inspect`` warm from another working directory.  The floors,
timed between the rows: ``python -c pass`` (the interpreter's own start),
``import sympy``, and ``import sympy, numpy, jsonschema`` with sympy's first
sum (which imports ``sympy.tensor`` and ``sympy.combinatorics``): what a
fresh ``inspect`` cannot go below while it derives with sympy.
``--only inspect`` keeps the rows whose command starts so.

``--parts`` instead splits a fresh ``inspect`` of the built-in model into its
parts, in a new process each run: the CPU time of each import (sympy, numpy,
jsonschema, ehspcs_sym's own modules) and of each stage (parse, causality,
equations, law checks, linearise, numeric, text), median of ``--runs``.
``PYTHONDONTWRITEBYTECODE`` is dropped, so the first run of each side writes
its ``.pyc`` files, as an ordinary installation has them.

``--before SRC`` times the same commands on another copy of the sources (the
folder holding ``ehspcs_sym/`` and ``templates/``, e.g. from ``git archive``)
in the same run, with the same interpreter and libraries, and prints the
ratios.  Both sides then start through ``python -c`` with the sources first on
``sys.path`` and the editable install's finder removed (it would otherwise
win); the ``installed`` rows time the installed ``ehspcs-gen``.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_LAUNCH = ("import sys; sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')]; "
           "sys.path.insert(0, sys.argv[1]); sys.argv = ['ehspcs-gen', *sys.argv[2:]]; "
           "from ehspcs_sym.cli import main; raise SystemExit(main())")


def _command(source: Path | None, args: list[str]) -> list[str]:
    if source is None:  # the installed entry point
        return [str(Path(sys.executable).with_name("ehspcs-gen")), *args]
    return [sys.executable, "-P", "-c", _LAUNCH, str(source), *args]  # -P: no '' on sys.path, as the entry point


@dataclass(frozen=True)
class Run:
    """One command's wall time and CPU time (user + system of the child: what a loaded machine inflates least)."""

    wall: float
    cpu: float


def _time(command: list[str], env: dict[str, str], cwd: Path) -> Run:
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(command, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command[-3:])} failed: {done.stderr.strip()[:300]}")
    return Run(elapsed, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)


FLOORS = (
    ("python -c pass", "pass"),
    ("python -c 'import sympy'", "import sympy"),
    ("python -c 'import sympy, numpy, jsonschema' and a first sum",
     "import sympy, numpy, jsonschema; sympy.Symbol('a') + sympy.Symbol('b')"),
)


def _once(command: list[str], env: dict[str, str], fresh_cache: bool | str) -> Run:
    if fresh_cache == "elsewhere":
        with tempfile.TemporaryDirectory(prefix="ehspcs-bench-cwd-") as folder:
            return _time(command, env, Path(folder))
    if not fresh_cache:
        return _time(command, env, REPO)
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-cache-") as cache:
        return _time(command, {**env, "EHSPCS_CACHE": cache}, REPO)


ROWS = (  # name, arguments ({generated}/{report}: the side's scratch folders), fresh cache folder per run
    ("--help", ["--help"], False),
    ("inspect, fresh (empty cache folder)", ["inspect"], True),
    ("inspect, warm (same model again)", ["inspect"], False),
    ("inspect, warm, from another folder", ["inspect"], "elsewhere"),
    ("generate, nothing changed", ["generate", "--out", "{generated}"], False),
    ("report (library compiled)", ["report", "--out", "{report}"], False),
    ("report --no-cache (library compiled, computed afresh)", ["report", "--out", "{report}", "--no-cache"], False),
)


def _side(source: Path | None, work: Path, rows=ROWS) -> tuple[dict[str, str], dict[str, str]]:
    """One copy of the sources prepared: its environment and folders, after one run of every command
    (which writes the .pyc files, fills the output cache where there is one and compiles the library)."""
    (work / "cache").mkdir(parents=True, mode=0o700)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}  # the first run writes the .pyc files
    env["EHSPCS_CACHE"] = str(work / "cache")
    folders = {"generated": str(work / "generated"), "report": str(work / "report")}
    for _, arguments, _ in rows:
        if source is not None or "report" not in arguments:
            _time(_command(source, [a.format(**folders) for a in arguments]), env, REPO)
    return env, folders


def _measure(sides: dict[str, Path | None], root: Path, runs: int, report_runs: int,
             rows=ROWS) -> tuple[dict[str, dict[str, list[Run]]], dict[str, list[Run]]]:
    """Every row for every side, the sides interleaved run by run (so a change in the machine's load hits all alike),
    and the floors, one run of each after every round."""
    prepared = {name: _side(source, root / name, rows) for name, source in sides.items()}
    times: dict[str, dict[str, list[Run]]] = {name: {} for name in sides}
    floors: dict[str, list[Run]] = {}
    for row, arguments, fresh in rows:
        count = report_runs if row.startswith("report") else runs
        for _ in range(count):
            for floor, code in FLOORS:
                floors.setdefault(floor, []).append(_time([sys.executable, "-c", code], dict(os.environ), REPO))
            for name, source in sides.items():
                if source is None and row.startswith("report"):
                    continue
                env, folders = prepared[name]
                command = _command(source, [a.format(**folders) for a in arguments])
                times[name].setdefault(row, []).append(_once(command, env, fresh))
    return times, floors


PARTS = r"""
import json, time
parts, mark = {}, [time.process_time()]
def done(name):
    now = time.process_time()
    parts[name], mark[0] = now - mark[0], now
import argparse, hashlib; done("standard library")
import sympy; done("import sympy")
import numpy; done("import numpy")
import jsonschema; done("import jsonschema")
import ehspcs_sym.cli, ehspcs_sym.pipeline, ehspcs_sym.display, ehspcs_sym.statespace, ehspcs_sym.analysis.stiffness
done("import ehspcs_sym modules")
from ehspcs_sym.analysis.stiffness import regularisation_notes
from ehspcs_sym.causality import assign_causality
from ehspcs_sym.display import inspect_text
from ehspcs_sym.equations import derive_equations
from ehspcs_sym.laws import check_laws
from ehspcs_sym.model.format import load_model
from ehspcs_sym.statespace import linearise
graph = load_model(None); done("parse (with sympy's first sum: sympy.tensor, sympy.combinatorics)")
causal = assign_causality(graph); done("causality")
system = derive_equations(causal); done("equations")
check_laws(system); done("law checks")
space = linearise(system, {}); done("linearise")
numeric = space.numeric(graph.parameter_values); done("numeric")
inspect_text(system, space, numeric); regularisation_notes(system, space, numeric); done("text and notes")
print(json.dumps(parts))
"""


def parts_main(runs: int) -> None:
    """The CPU of each part of a fresh ``inspect`` (a new process each run; the parts as the pipeline runs them)."""
    import json

    found: dict[str, list[float]] = {}
    for _ in range(runs):
        done = subprocess.run([sys.executable, "-c", PARTS], capture_output=True, text=True, check=True, cwd=REPO)
        for name, cpu in json.loads(done.stdout).items():
            found.setdefault(name, []).append(cpu)
    total = sum(statistics.median(v) for v in found.values())
    print(f"CPU of a fresh inspect by part, median of {runs} processes (total {total * 1000:.0f} ms):\n")
    print("| part | CPU (ms) | share |\n| --- | --- | --- |")
    for name, values in found.items():
        print(f"| {name} | {statistics.median(values) * 1000:.1f} | {statistics.median(values) / total:.0%} |")


def _cell(runs: list[Run] | None) -> str:
    if not runs:
        return ""
    walls = [r.wall for r in runs]
    return f"{statistics.median(walls):.3f} s (min {min(walls):.3f}), CPU {statistics.median(r.cpu for r in runs):.3f} s"


def _ratio(before: list[Run], now: list[Run]) -> str:
    wall = statistics.median(r.wall for r in before) / statistics.median(r.wall for r in now)
    cpu = statistics.median(r.cpu for r in before) / statistics.median(r.cpu for r in now)
    return f" {wall:.1f}x (CPU {cpu:.1f}x) |"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, metavar="SRC", help="another copy of the sources, timed in the same run")
    parser.add_argument("--after", type=Path, default=REPO, metavar="SRC", help="the sources timed as 'now' (default: this checkout)")
    parser.add_argument("--runs", type=int, default=5, help="runs of each quick command (default 5)")
    parser.add_argument("--report-runs", type=int, default=3, help="runs of report (default 3)")
    parser.add_argument("--only", metavar="COMMAND", help="only the rows of this command (e.g. inspect)")
    parser.add_argument("--parts", action="store_true", help="the CPU of each part of a fresh inspect instead")
    args = parser.parse_args(argv)
    if args.parts:
        parts_main(args.runs)
        return
    rows = tuple(row for row in ROWS if args.only is None or row[1][0] == args.only)
    sides = {"now": args.after.resolve(), **({"before": args.before.resolve()} if args.before else {}), "entry": None}
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-") as scratch:
        times, floors = _measure(sides, Path(scratch), args.runs, args.report_runs, rows)
    before = times.get("before")
    print(f"each a fresh process, the sides interleaved; median (min) of {args.runs} runs, report {args.report_runs}\n")
    for floor, values in floors.items():
        print(f"- floor, {floor}: {_cell(values)}")
    print()
    print("| command | " + ("before | " if before else "") + "now | " + ("before / now |" if before else ""))
    print("| --- | " + ("--- | " if before else "") + "--- | " + ("--- |" if before else ""))
    for name, row in times["now"].items():
        ratio = _ratio(before[name], row) if before else ""
        print(f"| {name} | " + (f"{_cell(before[name])} | " if before else "") + f"{_cell(row)} |" + ratio)
    for name, row in times["entry"].items():
        print(f"| {name}, installed `ehspcs-gen` | " + ("| " if before else "") + f"{_cell(row)} |" + (" |" if before else ""))


if __name__ == "__main__":
    main()
