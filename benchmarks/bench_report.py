"""The report's time, fresh and by stage: ``python -m benchmarks.bench_report [--runs 3] [--before SRC] [--timeline]``.

Fresh: ``ehspcs-gen report --out DIR --no-cache`` in a new process, the
compiled-library cache filled by a first run (not the first compile), wall
time and the user + system CPU of the process and its worker; once with the
rig's half in a forked worker (forced on: as shipped it forks only when the
load average leaves a CPU free) and once with the worker off (one process),
interleaved; "repeated" is the
same command without ``--no-cache`` after a first run, answered from the
result cache.  ``--before SRC``
times a copy of older sources (a folder holding ``ehspcs_sym/`` and
``templates/``, e.g. from ``git archive``) in the same run, interleaved too,
worker off and (where the older sources have one) worker on.

By stage: one report in this process with the worker off, the CPU time of
each stage (process time, so the machine's load inflates it less than the
wall), split into the rig's half and the paper model's half: which is the
longer one sets the wall time with the worker on.  The report's numbers are
checked to be the same with the worker on and off.

``--timeline``: one report in a new process, the workers forced on, each
step of each process (the caller, the rig's worker, the drawing process)
with its wall time since the interpreter started and its CPU: where the
wall time goes on the critical path.
"""

from __future__ import annotations

import argparse
import collections
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.sources import PREAMBLE

REPO = Path(__file__).resolve().parents[1]
_LAUNCH = "\n".join((
    *PREAMBLE,
    "sys.argv = ['ehspcs-gen', *sys.argv[2:]]",
    "try:",  # the worker forced on or off, whatever the load (older sources: one process anyway)
    "    import ehspcs_sym.report.parallel as p; p.parallel_pays = lambda: os.environ.get('BENCH_REPORT_SERIAL') != '1'",
    "except ImportError:",
    "    pass",
    "import ehspcs_sym.cli as cli",  # the console script's own entry (older sources: main and the usual exit)
    "cli.entry() if hasattr(cli, 'entry') else sys.exit(cli.main())",
))


_TIMELINE = "\n".join((
    "import time; T0 = time.perf_counter()",
    *PREAMBLE,
    "import json",
    "import ehspcs_sym.report.parallel as p; p.parallel_pays = lambda: True",
    "import ehspcs_sym.report.figures as figures",
    "ROLE = ['caller']",  # this process's role (the rig's worker sets its own copy)
    "def log(role, what):",  # one line per event on stderr: seconds since the start, process role, its CPU so far
    "    sys.stderr.write(json.dumps([time.perf_counter() - T0, role or ROLE[0], time.process_time(), what]) + '\\n')",
    "def timed(owner, name, role, what):",
    "    function = getattr(owner, name)",
    "    def wrapper(*args, **kwargs):",
    "        log(role, what + ' starts')",
    "        try:",
    "            return function(*args, **kwargs)",
    "        finally:",
    "            log(role, what + ' ends')",
    "    setattr(owner, name, wrapper)",
    "class Logged:",  # the drawer's painter, each figure logged
    "    def __init__(self, painter): self.painter = painter",
    "    def __call__(self, plot):",
    "        log('drawer', 'draws ' + type(plot).__name__)",
    "        data = self.painter(plot)",
    "        log('drawer', 'drew it')",
    "        return data",
    "prepare = figures.prepared_painter",
    "def prepared():",
    "    log('drawer', 'forked, imports matplotlib')",
    "    painter = Logged(prepare())",
    "    log('drawer', 'ready')",
    "    return painter",
    "figures.prepared_painter = prepared",
    "start = p.Drawer.__init__",
    "def drawer_started(self, *args, **kwargs):",  # the drawer is forked before the report's imports: wrap them after it
    "    start(self, *args, **kwargs)",
    "    log('caller', 'drawer forked; imports the report')",
    "    try:",  # imported as the command imports it (without numpy's tools, where the sources have that)
    "        from ehspcs_sym.report.lean_imports import without_numpy_tools",
    "    except ImportError:",
    "        import contextlib; without_numpy_tools = contextlib.nullcontext",
    "    with without_numpy_tools():",
    "        import ehspcs_sym.report.report as report",
    "    log('caller', 'imported')",
    "    rig = report._rig_column",
    "    def rig_half(*args):",
    "        ROLE[0] = 'rig'",
    "        log('rig', 'forked, starts its half')",
    "        try:",
    "            return rig(*args)",
    "        finally:",
    "            log('rig', 'half done')",
    "    report._rig_column = rig_half",
    "    for name, what in (('model_report_sections', 'model sections'), ('fit_table2', 'IPOPT fit'),",
    "                       ('_reading_runs', 'a reading')):",
    "        timed(report, name, None, what)",
    "    timed(p.Beside, 'result', 'caller', 'waiting for the rig')",
    "    timed(p.Drawer, 'results', 'caller', 'waiting for the figures')",
    "    timed(report, '_compose', 'caller', 'composing report.md')",
    "    timed(p.Drawer, '_end', 'caller', 'ending the drawing process')",
    "p.Drawer.__init__ = drawer_started",
    "import ehspcs_sym.files as files",  # the end of the process: the files written, the writers flushed, the exit
    "timed(files, 'write_tree', 'caller', 'writing the files')",
    "try:",
    "    import ehspcs_sym.process_end as end",
    "    timed(end, '_flush_writers', 'caller', 'flushing the writers')",
    "    exit_now = end.os._exit",
    "    end.os = type(sys)('os_logged'); end.os.__dict__.update(os.__dict__)",
    "    end.os._exit = lambda code: (log('caller', 'exits'), exit_now(code))",
    "except ImportError:",
    "    pass",
    "sys.argv = ['ehspcs-gen', *sys.argv[2:]]",
    "import ehspcs_sym.cli as cli",
    "try:",
    "    cli.entry()",
    "finally:",
    "    log('caller', 'ends')",
))


def timeline(out: Path) -> None:
    """One report in a new process, the workers forced on, every process's steps with their wall time since the
    start and their CPU: where the wall time goes on the critical path."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    subprocess.run([sys.executable, "-c", _TIMELINE, str(REPO), "report", "--out", str(out), "--no-cache"], env=env, cwd=REPO,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)  # a first run: .pyc files, library cache
    done = subprocess.run([sys.executable, "-c", _TIMELINE, str(REPO), "report", "--out", str(out), "--no-cache"], env=env,
                          cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, check=True)
    import json

    events = sorted(json.loads(line) for line in done.stderr.splitlines() if line.startswith("["))
    print(f"\nTimeline of one report (workers forced on), load {os.getloadavg()[0]:.1f}: wall since the start, the "
          "process, its CPU so far")
    last: dict[str, float] = {}
    for wall, role, cpu, what in events:
        print(f"  {wall:6.3f} s  {role:6s}  CPU {cpu:5.2f} s (+{cpu - last.get(role, 0.0):4.2f})  {what}")
        last[role] = cpu
    print("  CPU by process: " + ", ".join(f"{role} {cpu:.2f} s" for role, cpu in last.items())
          + f"; {sum(last.values()):.2f} s in all")


def _command(source: Path, out: Path, cache: bool) -> list[str]:
    """The report of ``source``; without ``cache`` computed afresh (``--no-cache``, where the sources have that
    option: the oldest have no result cache)."""
    fresh = [] if cache or "--no-cache" not in (source / "ehspcs_sym" / "cli.py").read_text() else ["--no-cache"]
    return [sys.executable, "-c", _LAUNCH, str(source), "report", "--out", str(out), *fresh]


def _fresh(source: Path, out: Path, env: dict[str, str], serial: bool, cache: bool = False) -> tuple[float, float]:
    """(wall, CPU of the process and its children) of one report in a new process."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(_command(source, out, cache), env={**env, "BENCH_REPORT_SERIAL": "1" if serial else "0"}, cwd=REPO,
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if done.returncode != 0:
        raise SystemExit(f"report failed: {done.stderr.strip()[:300]}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def fresh_figures(sides: dict[str, tuple[Path, bool, bool]], runs: int) -> dict[str, list[tuple[float, float]]]:
    """Every side ``(sources, worker off, result cache on)`` ``runs`` times, interleaved, after one warm-up run
    each (``.pyc`` files, library cache, and for the cached side its result-cache entry)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in sides}
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-report-") as scratch:
        env["EHSPCS_CACHE"] = str(Path(scratch) / "cache")
        (Path(scratch) / "cache").mkdir(mode=0o700)
        for name, (source, serial, cache) in sides.items():
            _fresh(source, Path(scratch) / "warmup", env, serial, cache)
        for _ in range(runs):
            for name, (source, serial, cache) in sides.items():
                results[name].append(_fresh(source, Path(scratch) / name.replace(" ", "_"), env, serial, cache))
        texts = {name: (Path(scratch) / name.replace(" ", "_") / "report.md").read_text() for name in sides}
    reference = texts[next(iter(sides))]
    for name, text in texts.items():
        print(f"report.md of {name!r}: {'the same as' if text == reference else 'DIFFERENT from'} {next(iter(sides))!r}")
    return results


def stage_breakdown() -> None:
    """CPU by stage of one report in this process, the worker off."""
    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(variable, "1")
    start = time.process_time()
    import ehspcs_sym.analysis.energy as energy
    import ehspcs_sym.analysis.energy_states as energy_states
    import ehspcs_sym.codegen.build as build
    import ehspcs_sym.report.parallel as parallel
    import ehspcs_sym.report.plots as plots
    import ehspcs_sym.report.report as report
    import ehspcs_sym.simulate.run as run

    imports = time.process_time() - start
    spent: dict[str, float] = collections.defaultdict(float)
    calls: collections.Counter = collections.Counter()
    half = ["paper model's half"]

    def timed(owner, name: str, label: str, per_half: bool = True):
        function = getattr(owner, name)

        def wrapper(*args, **kwargs):
            began = time.process_time()
            try:
                return function(*args, **kwargs)
            finally:
                key = f"{half[0]}: {label}" if per_half else label
                spent[key] += time.process_time() - began
                calls[key] += 1

        setattr(owner, name, wrapper)

    rig_column = report._rig_column

    def rig_half(*args):
        half[0] = "rig's half"
        began = time.process_time()
        try:
            return rig_column(*args)
        finally:
            spent["rig's half (total)"] += time.process_time() - began
            half[0] = "paper model's half"

    report._rig_column = rig_half
    for owner, name, label in (
        (report, "compile_model", "derive the model"), (report, "prepare_plant", "linearise, load the library"),
        (report, "energy_terms", "energy terms"), (report, "fit_table2", "IPOPT fit"),
        (report, "model_report_sections", "model sections (bond graph, matrices, Bode)"),
        (plots.EnergyPlot, "png", "draw energy figures"), (plots.PanelsPlot, "png", "draw Fig. 8 figures"),
        (plots.LinearPlot, "png", "draw the Bode, pole-zero and step figure"),
        (report, "fig8_signals", "Fig. 8 signals (C)"), (report, "power_samples", "power samples (C)"),
        (run, "design_controller", "controller design"), (run, "machine_events", "capability check"),
        (run, "rest_state", "rest state"), (build.ClosedLoop, "run", "closed loop (C)"),
        (energy_states, "replay_stages", "Radau energy replay (C)"), (energy, "interval_gramian", "exact energy (expm)"),
        (report, "write_tree", "write the files"),
    ):
        timed(owner, name, label)
    parallel.parallel_pays = lambda: False
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-report-") as scratch:
        began = time.process_time()
        report.write_report(Path(scratch) / "report")
        total = time.process_time() - began
    rig = spent.pop("rig's half (total)")
    print(f"\nBy stage, CPU of one report in this process, worker off (imports {imports:.3f} s before it):")
    print(f"  total {total:.3f} s = paper model's half {total - rig:.3f} s + rig's half {rig:.3f} s "
          f"(the worker on: wall at least max of the halves, {max(rig, total - rig):.3f} s, plus the imports)")
    for key, value in sorted(spent.items(), key=lambda item: -item[1]):
        print(f"  {key:62s} {value:7.3f} s  x{calls[key]}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="fresh runs of each side (default 3)")
    parser.add_argument("--before", type=Path, help="older sources to time in the same run")
    parser.add_argument("--no-stages", action="store_true", help="skip the in-process breakdown")
    parser.add_argument("--timeline", action="store_true", help="only the timeline of one report's processes")
    args = parser.parse_args(argv)
    if args.timeline:
        with tempfile.TemporaryDirectory(prefix="ehspcs-bench-report-") as scratch:
            timeline(Path(scratch) / "report")
        return 0
    sides = {"worker on": (REPO, False, False), "worker off": (REPO, True, False), "repeated": (REPO, False, True)}
    if args.before:
        sides["before"] = (args.before.resolve(), True, False)
        sides["before, worker on"] = (args.before.resolve(), False, False)  # where the older sources have one
    load = os.getloadavg()
    results = fresh_figures(sides, args.runs)
    print(f"\nFresh `ehspcs-gen report` (new process, library compiled), {args.runs} runs, load {load[0]:.1f} -> "
          f"{os.getloadavg()[0]:.1f}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}:")
    medians = {}
    for name, figures in results.items():
        walls, cpus = [w for w, _ in figures], [c for _, c in figures]
        medians[name] = statistics.median(walls)
        print(f"  {name:17s} wall median {medians[name]:6.2f} s (min {min(walls):6.2f}), CPU median {statistics.median(cpus):6.2f} s")
    print(f"  worker off / worker on: {medians['worker off'] / medians['worker on']:.2f}x wall; "
          f"repeated (result cache) / worker on: {medians['repeated'] / medians['worker on']:.3f}x")
    if args.before:
        print(f"  before / worker on: {medians['before'] / medians['worker on']:.2f}x wall; "
              f"before, worker on / worker on: {medians['before, worker on'] / medians['worker on']:.2f}x wall")
    if not args.no_stages:
        stage_breakdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
