"""The report's eleven figures drawn, fresh and warm: ``python -m benchmarks.bench_draw [--runs 5] [--before SRC]``.

The plot objects the report hands its painters (``EnergyPlot`` x8,
``PanelsPlot`` x2, ``LinearPlot``) are gathered once, by one report in this
process (worker off), and pickled.  Each side then draws all of them in new
processes, one after the other in the report's order on one ``Painter``, as
a process of the report does:

- **fresh**: the first pass in a new process, matplotlib's import included
  (as the report pays it: the first figure imports it), CPU time
  (``time.process_time``) of each figure;
- **warm**: a second pass over the same plots in the same process.

``--before SRC`` draws the same pickled plots with older sources (a folder
holding ``ehspcs_sym/``, e.g. ``git archive main ehspcs_sym templates | tar
-x -C SRC``, with the plot objects in ``ehspcs_sym/report/figures.py``, as
since this tree), interleaved run by run, and compares the two sides' PNGs pixel
by pixel (largest difference in a channel, pixels above 32 of 255) and by
size.  The times are medians over the runs; the ratios are before / this.
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from benchmarks.sources import PREAMBLE

REPO = Path(__file__).resolve().parents[1]

_DRAW = "\n".join((
    *PREAMBLE,
    "import json, pickle, time",
    "from ehspcs_sym.report.figures import Painter",
    "plots = pickle.loads(open(sys.argv[2], 'rb').read())",
    "assert 'matplotlib' not in sys.modules",
    "painter, out, times = Painter(), sys.argv[3], {'fresh': {}, 'warm': {}}",
    "for run in ('fresh', 'warm'):",
    "    for name, plot in plots.items():",
    "        began = time.process_time()",
    "        data = painter(plot)",
    "        times[run][name] = time.process_time() - began",
    "        if run == 'fresh' and out != '-':",
    "            open(os.path.join(out, name), 'wb').write(data)",
    "print(json.dumps(times))",
))


def gather_plots() -> dict:
    """The report's plot objects by file name, from one report in this process (worker off)."""
    import ehspcs_sym.report.parallel as parallel
    import ehspcs_sym.report.report as report

    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(variable, "1")
    gathered: dict = {}
    submit = parallel.Drawer.submit

    def keep(self, name, plot):
        gathered[name] = plot
        return submit(self, name, plot)

    parallel.parallel_pays = lambda: False
    parallel.Drawer.submit = keep
    try:
        report.report_files()
    finally:
        parallel.Drawer.submit = submit
    return gathered


def draw_once(source: Path, plots_file: Path, out: Path | None) -> dict[str, dict[str, float]]:
    """CPU seconds of each figure, fresh and warm, in a new process drawing with ``source``."""
    done = subprocess.run([sys.executable, "-c", _DRAW, str(source), str(plots_file), str(out) if out else "-"],
                          cwd=REPO, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"drawing with {source} failed: {done.stderr.strip()[-400:]}")
    return json.loads(done.stdout)


def pixel_differences(ours: Path, theirs: Path) -> list[str]:
    """One line per figure: largest channel difference, pixels differing by more than 32, sizes."""
    import numpy as np
    from PIL import Image

    lines = []
    for path in sorted(ours.glob("*.png")):
        a = np.asarray(Image.open(path).convert("RGB")).astype(int)
        b = np.asarray(Image.open(theirs / path.name).convert("RGB")).astype(int)
        if a.shape != b.shape:
            lines.append(f"  {path.name:30s} sizes differ: {a.shape} / {b.shape}")
            continue
        difference = np.abs(a - b).max(axis=2)
        lines.append(f"  {path.name:30s} largest difference {difference.max():3d}/255, {int((difference > 32).sum()):6d} "
                     f"pixels above 32, {int((difference > 0).sum()):6d} differ; {path.stat().st_size / 1e3:6.1f} kB "
                     f"(before {(theirs / path.name).stat().st_size / 1e3:6.1f} kB)")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="new processes per side (default 5)")
    parser.add_argument("--before", type=Path, help="older sources to draw the same plots with, interleaved")
    args = parser.parse_args(argv)
    sides = {"this tree": REPO} | ({"before": args.before.resolve()} if args.before else {})
    load = os.getloadavg()[0]
    began = time.process_time()
    plots = gather_plots()
    print(f"gathered {len(plots)} plot objects from one report ({time.process_time() - began:.1f} s CPU)")
    results: dict[str, list] = {name: [] for name in sides}
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-draw-") as scratch:
        plots_file = Path(scratch) / "plots.pickle"
        plots_file.write_bytes(pickle.dumps(plots, protocol=pickle.HIGHEST_PROTOCOL))
        outs = {name: Path(scratch) / name.replace(" ", "_") for name in sides}
        for out in outs.values():
            out.mkdir()
        for run in range(args.runs):
            for name, source in sides.items():
                results[name].append(draw_once(source, plots_file, outs[name] if run == 0 else None))
        differences = pixel_differences(outs["this tree"], outs["before"]) if args.before else []
    print(f"\nThe report's {len(plots)} figures, CPU of drawing them in one process on one painter, median of "
          f"{args.runs} new processes a side, load {load:.1f} -> {os.getloadavg()[0]:.1f}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}:")
    totals = {}
    for name, runs in results.items():
        fresh = statistics.median(sum(r["fresh"].values()) for r in runs)
        warm = statistics.median(sum(r["warm"].values()) for r in runs)
        first = statistics.median(next(iter(r["fresh"].values())) for r in runs)
        totals[name] = fresh, warm
        print(f"  {name:10s} fresh {fresh:6.3f} s (the first figure, with matplotlib's import: {first:.3f} s), "
              f"warm {warm:6.3f} s")
        for figure in plots:
            print(f"      {figure:30s} fresh {statistics.median(r['fresh'][figure] for r in runs):6.3f} s, "
                  f"warm {statistics.median(r['warm'][figure] for r in runs):6.3f} s")
    if args.before:
        print(f"  before / this tree: fresh {totals['before'][0] / totals['this tree'][0]:.2f}x, "
              f"warm {totals['before'][1] / totals['this tree'][1]:.2f}x")
        print("\nPixels of this tree's figures against the older sources':")
        print("\n".join(differences))
    return 0


if __name__ == "__main__":
    sys.exit(main())
