"""Wall time of the command line, each run in a fresh process: ``python -m benchmarks.bench_cli``.

Commands: ``--help``, ``inspect`` of the built-in model (fresh: an empty cache
folder every run; warm: the output cache filled by a first run), ``generate``
when nothing changed, and ``report`` (the main job; the compiled-library cache
filled by a first run, so the figure is the run a user repeats, not the first
compile).  ``python -c pass`` is the floor: the interpreter's own start.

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
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
_LAUNCH = ("import sys; sys.meta_path[:] = [f for f in sys.meta_path if not type(f).__module__.startswith('__editable__')]; "
           "sys.path.insert(0, sys.argv[1]); sys.argv = ['ehspcs-gen', *sys.argv[2:]]; "
           "from ehspcs_sym.cli import main; raise SystemExit(main())")


def _command(source: Path | None, args: list[str]) -> list[str]:
    if source is None:  # the installed entry point
        return [str(Path(sys.executable).with_name("ehspcs-gen")), *args]
    return [sys.executable, "-c", _LAUNCH, str(source), *args]


def _time(command: list[str], env: dict[str, str], cwd: Path) -> float:
    start = time.perf_counter()
    done = subprocess.run(command, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(command[-3:])} failed: {done.stderr.strip()[:300]}")
    return elapsed


def _runs(command: list[str], runs: int, env: dict[str, str], cwd: Path, fresh_cache: bool) -> list[float]:
    times = []
    for _ in range(runs):
        if fresh_cache:
            with tempfile.TemporaryDirectory(prefix="ehspcs-bench-cache-") as cache:
                times.append(_time(command, {**env, "EHSPCS_CACHE": cache}, cwd))
        else:
            times.append(_time(command, env, cwd))
    return times


def _cases(source: Path | None, work: Path, runs: int, report_runs: int) -> dict[str, list[float]]:
    """Every row's times for one copy of the sources (``work`` is its private scratch folder)."""
    cache = work / "cache"
    cache.mkdir(mode=0o700)
    env = {**os.environ, "EHSPCS_CACHE": str(cache)}
    generated = work / "generated"
    report = work / "report"
    _time(_command(source, ["inspect"]), env, REPO)  # fills the output cache (where there is one) and the .pyc files
    _time(_command(source, ["generate", "--out", str(generated)]), env, REPO)
    _time(_command(source, ["report", "--out", str(report)]), env, REPO)  # compiles the library once
    return {
        "--help": _runs(_command(source, ["--help"]), runs, env, REPO, False),
        "inspect, fresh (empty cache folder)": _runs(_command(source, ["inspect"]), runs, env, REPO, True),
        "inspect, warm (same model again)": _runs(_command(source, ["inspect"]), runs, env, REPO, False),
        "generate, nothing changed": _runs(_command(source, ["generate", "--out", str(generated)]), runs, env, REPO, False),
        "report (library compiled)": _runs(_command(source, ["report", "--out", str(report)]), report_runs, env, REPO, False),
    }


def _cell(times: list[float] | None) -> str:
    return f"{statistics.median(times):.3f} s (min {min(times):.3f})" if times else ""


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, metavar="SRC", help="another copy of the sources, timed in the same run")
    parser.add_argument("--runs", type=int, default=5, help="runs of each quick command (default 5)")
    parser.add_argument("--report-runs", type=int, default=3, help="runs of report (default 3)")
    args = parser.parse_args(argv)
    floor = _runs([sys.executable, "-c", "pass"], args.runs, dict(os.environ), REPO, False)
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-") as scratch:
        root = Path(scratch)
        (root / "after").mkdir()
        after = _cases(REPO, root / "after", args.runs, args.report_runs)
        before = None
        if args.before is not None:
            (root / "before").mkdir()
            before = _cases(args.before.resolve(), root / "before", args.runs, args.report_runs)
        (root / "entry").mkdir()
        entry = {k: v for k, v in _cases(None, root / "entry", args.runs, 1).items() if not k.startswith("report")}
        shutil.rmtree(root, ignore_errors=True)
    print(f"each a fresh process; median (min) of {args.runs} runs, report {args.report_runs}; python -c pass: {_cell(floor)}\n")
    print("| command | " + ("before | " if before else "") + "now | " + ("before / now |" if before else ""))
    print("| --- | " + ("--- | " if before else "") + "--- | " + ("--- |" if before else ""))
    for name, times in after.items():
        ratio = f" {statistics.median(before[name]) / statistics.median(times):.1f}x |" if before else ""
        print(f"| {name} | " + (f"{_cell(before[name])} | " if before else "") + f"{_cell(times)} |" + ratio)
    for name, times in entry.items():
        print(f"| {name}, installed `ehspcs-gen` | " + ("| " if before else "") + f"{_cell(times)} |" + (" |" if before else ""))


if __name__ == "__main__":
    main()
