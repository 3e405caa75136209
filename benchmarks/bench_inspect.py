"""``ehspcs-gen inspect`` of the built-in model, each run a new process: ``python -m benchmarks.bench_inspect``.

Sides, interleaved run by run (a change in the machine's load hits all alike):

- ``shipped``: this checkout, which answers from the shipped derivation
  (``generated/ehspcs/ehspcs-inspect.json``, :mod:`ehspcs_sym.shipped_output`);
- ``derived afresh``: a copy of this checkout's ``ehspcs_sym/`` and
  ``templates/`` without the shipped file, so the same code derives with sympy;
- ``installed``: the installed ``ehspcs-gen`` entry point (shipped, if the
  install has the file);
- ``before`` (``--before SRC``): another copy of the sources, e.g.
  ``git archive 2e32877 ehspcs_sym templates | tar -x -C SRC``.

Rows: ``inspect`` and ``inspect --json`` with an empty cache folder every run
(fresh) and ``inspect`` again on a filled one (warm: the output cache, or the
shipped file).  The floors are timed between the rows: ``python -c pass``,
``import sympy``, ``import sympy, numpy, jsonschema`` with sympy's first sum
(what a derivation with sympy cannot go below), and ``import ehspcs_sym.cli``.
Every command starts in a scratch folder (the checkout is not the working
folder, so ``sys.path`` reads no module from it), ``PYTHONDONTWRITEBYTECODE``
dropped (a first run of each side writes its ``.pyc`` files).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

from benchmarks.bench_cli import REPO, Run, _command, _time

ROWS = (("inspect, fresh (empty cache folder)", ["inspect"], True),
        ("inspect --json, fresh (empty cache folder)", ["inspect", "--json"], True),
        ("inspect, warm (same cache folder again)", ["inspect"], False))
FLOORS = (("python -c pass", "pass"), ("import sympy", "import sympy"),
          ("import sympy, numpy, jsonschema and a first sum", "import sympy, numpy, jsonschema; sympy.Symbol('a') + sympy.Symbol('b')"),
          ("import ehspcs_sym.cli (this checkout)", f"import sys; sys.path.insert(0, {str(REPO)!r}); import ehspcs_sym.cli"))


def _derived_copy(folder: Path) -> Path:
    """This checkout's sources without the shipped file (no ``pyproject.toml`` beside them: read as installed)."""
    shutil.copytree(REPO / "ehspcs_sym", folder / "ehspcs_sym", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO / "templates", folder / "templates")
    return folder


def _cell(runs: list[Run]) -> str:
    walls = [r.wall for r in runs]
    return f"{statistics.median(walls):.3f} s (min {min(walls):.3f}), CPU {statistics.median(r.cpu for r in runs):.3f} s"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, metavar="SRC", help="another copy of the sources, timed in the same run")
    parser.add_argument("--runs", type=int, default=7, help="runs of each row and side (default 7)")
    args = parser.parse_args(argv)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    with tempfile.TemporaryDirectory(prefix="ehspcs-bench-inspect-") as scratch:
        root = Path(scratch)
        (root / "cwd").mkdir()
        sides = {"shipped": REPO, "derived afresh": _derived_copy(root / "derived"), "installed": None}
        if args.before:
            sides["before"] = args.before.resolve()
        commands = {name: (lambda a, source=source: _command(source, a)) for name, source in sides.items()}
        warm = {}
        for name in sides:  # the .pyc files written, the warm cache folder filled
            warm[name] = root / f"warm-{name.replace(' ', '-')}"
            warm[name].mkdir(mode=0o700)
            _time(commands[name](["inspect"]), {**env, "EHSPCS_CACHE": str(warm[name])}, root / "cwd")
        times: dict[str, dict[str, list[Run]]] = {name: {} for name in sides}
        floors: dict[str, list[Run]] = {}
        for row, arguments, fresh in ROWS:
            for run in range(args.runs):
                for floor, code in FLOORS:
                    floors.setdefault(floor, []).append(_time([sys.executable, "-c", code], env, root / "cwd"))
                for name in sides:
                    cache = warm[name]
                    if fresh:
                        cache = root / f"cache-{len(list(root.iterdir()))}"
                        cache.mkdir(mode=0o700)
                    times[name].setdefault(row, []).append(
                        _time(commands[name](arguments), {**env, "EHSPCS_CACHE": str(cache)}, root / "cwd"))
    print(f"each a new process, the sides interleaved; median (min) of {args.runs} runs\n")
    for floor, runs in floors.items():
        print(f"- floor, {floor}: {_cell(runs)}")
    names = list(sides)
    print("\n| command | " + " | ".join(names) + " |" + (" before / shipped | before / derived |" if args.before else ""))
    print("| --- |" + " --- |" * (len(names) + (2 if args.before else 0)))
    for row, _, _ in ROWS:
        cells = [_cell(times[name][row]) for name in names]
        ratios = ""
        if args.before:
            median = lambda side, what: statistics.median(getattr(r, what) for r in times[side][row])  # noqa: E731
            ratios = "".join(f" {median('before', 'wall') / median(side, 'wall'):.2f}x (CPU {median('before', 'cpu') / median(side, 'cpu'):.2f}x) |"
                             for side in ("shipped", "derived afresh"))
        print(f"| {row} | " + " | ".join(cells) + " |" + ratios)


if __name__ == "__main__":
    main()
