"""``ehspcs-gen sweep``: its flags and the wrapper over :func:`ehspcs_sym.sweep.api.sweep`.

Kept apart from ``cli.py`` so that the subcommand there is a few lines;
this module imports only argparse at parser-building time.
"""

from __future__ import annotations

import argparse
import os
import sys

from ehspcs_sym.numbers import count_option, integer_option
from ehspcs_sym.sweep import SCHEDULER_TIMEOUT_S

WORKERS_PER_CORE = 4
"""Most local worker processes per core: each is a Python process with the model (about 150 MB); more
only compete for the same cores."""
MAX_SEED = 2**63 - 1  # numpy's generators take any non-negative integer; a seed of one 64-bit word is portable
DEFAULT_METRICS = ("energy_in_J", "final_error_m", "settle_time_s", "max_abs_U_V", "max_abs_i_A", "max_p_Pa")


def add_arguments(command: argparse.ArgumentParser) -> None:
    """The sweep's own flags (the model, ``--set`` and the scenario flags come from cli.py)."""
    command.add_argument("--grid", action="append", metavar="NAME=v1,v2,...|NAME=start:stop:num[:log]",
                         help="a grid axis (repeatable; the points are the Cartesian product; --grid or --sample is needed); "
                              "values in SI units, whatever unit the model file writes")
    command.add_argument("--sample", type=count_option, metavar="N", help="Monte Carlo: N points drawn from the --dist distributions (--grid or --sample is needed)")
    command.add_argument("--dist", action="append", metavar="NAME=uniform(a,b)|normal(mu,sigma)|lognormal(mu,sigma)",
                         help="a sampled parameter's distribution (repeatable; lognormal: mu, sigma of the log; default: none); "
                              "in SI units, whatever unit the model file writes")
    command.add_argument("--seed", type=integer_option, metavar="K", help=f"random seed of --sample, 0 to {MAX_SEED} (default 0)")
    command.add_argument("--lhs", action="store_true", help="Latin hypercube instead of plain random sampling")
    engine = command.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=count_option, metavar="N", help="local worker processes (default: the number of cores)")
    engine.add_argument("--scheduler", metavar="ADDRESS",
                        help=f"an existing Dask scheduler, e.g. tcp://host:8786 (default: a local cluster of --workers "
                             f"processes; waits up to {SCHEDULER_TIMEOUT_S:g} s for it)")
    command.add_argument("--batch", type=count_option, metavar="B", help="points per task (default: about 4 tasks per worker, at most 200)")
    command.add_argument("--out", required=True, metavar="FILE.parquet|FILE.csv", help="the table, one row per point")
    command.add_argument("--resume", action="store_true", help="skip the batches the manifest beside --out marks as done")
    command.add_argument("--plot", metavar="FILE.png", help="heat maps (2-D grid), curves (1-D grid) or a scatter matrix with histograms (Monte Carlo), in this one file")
    command.add_argument("--metric", action="append", metavar="NAME", help=f"a column to plot (repeatable; default: {', '.join(DEFAULT_METRICS)})")


def _points(args: argparse.Namespace):
    from ehspcs_sym.sweep.points import MonteCarlo, SweepError, parse_axis, parse_distribution

    if bool(args.grid) == (args.sample is not None):
        raise SweepError("give either --grid NAME=... (repeatable) or --sample N with --dist NAME=...")
    if args.grid:
        if args.dist or args.lhs or args.seed is not None:
            given = "--dist" if args.dist else "--lhs" if args.lhs else "--seed"
            raise SweepError(f"{given}: --dist, --lhs and --seed go with --sample, not --grid (they choose Monte Carlo points)")
        axes = _once_each("--grid", [parse_axis(text) for text in args.grid])
        return axes, None
    distributions = _once_each("--dist", [parse_distribution(text) for text in args.dist or []])
    seed = 0 if args.seed is None else args.seed
    if not 0 <= seed <= MAX_SEED:
        raise SweepError(f"--seed {seed}: must be an integer from 0 to {MAX_SEED}")
    return None, MonteCarlo(args.sample, distributions, seed, "lhs" if args.lhs else "random")


def _once_each(flag: str, pairs: list) -> dict:
    """``(name, value)`` pairs as a dict, refusing a name given twice (named in the refusal)."""
    from ehspcs_sym.sweep.points import SweepError

    names = [name for name, _ in pairs]
    twice = list(dict.fromkeys(name for name in names if names.count(name) > 1))
    if twice:
        raise SweepError(f"{flag} {', '.join(twice)}: given twice (one {flag} per parameter)")
    return dict(pairs)


def _refuse_ignored(args: argparse.Namespace) -> None:
    """Flags that would change nothing are refused, so that no number in the table silently ignores one
    (a ``--set`` of a swept parameter is refused by :func:`ehspcs_sym.sweep.api.sweep`)."""
    from ehspcs_sym.sweep.points import SweepError

    if args.metric and not args.plot:
        raise SweepError("--metric chooses the plotted columns: it needs --plot (the table holds every metric)")


def run_command(args: argparse.Namespace, assignments) -> int:
    """Run the sweep, write the table (and the plot), print one summary line."""
    from pathlib import Path

    from ehspcs_sym.sweep.api import SweepOptions, sweep
    from ehspcs_sym.sweep.points import SweepError

    grid, samples = _points(args)
    for flag, count, what in (("--workers", args.workers, "worker"), ("--batch", args.batch, "point per task")):
        if count is not None and count < 1:
            raise SweepError(f"{flag} {count}: needs at least one {what}")
    if args.workers is not None and args.workers > (most := WORKERS_PER_CORE * (os.cpu_count() or 1)):
        raise SweepError(f"--workers {args.workers}: more than {WORKERS_PER_CORE} per core of this machine (at most {most})")
    _refuse_ignored(args)
    options = SweepOptions(
        set=assignments(args.set, "--set"), load=args.load, t_end=args.t_end, controller=args.controller,
        workers=args.workers, scheduler=args.scheduler, batch=args.batch, out=args.out, resume=args.resume,
        progress=True,
    )
    figures, written, metrics = None, [], tuple(args.metric or DEFAULT_METRICS)
    if args.plot:
        from ehspcs_sym.files import check_output
        from ehspcs_sym.report.sweep_plots import sweep_figures

        check_output(args.plot)  # before the points run
        names = [c for c in (grid or samples.distributions)]

        def figures(frame):  # written with the table, all or none
            pairs = sweep_figures(frame, names, "grid" if grid else "samples", metrics, Path(args.plot))
            written.extend(path for path, _ in pairs)
            return pairs

    frame = sweep(args.model, args.scenario, grid, samples, options=options, figures=figures, metrics=metrics if figures else ())
    if written:
        from ehspcs_sym.report.sweep_plots import empty_metric_notes

        sys.stderr.write("".join(f"ehspcs-gen: wrote {p}\n" for p in written))
        sys.stderr.write("".join(f"ehspcs-gen: warning: {note}\n" for note in empty_metric_notes(frame, metrics)))
    sys.stdout.write(summary_line(args.out, frame) + "\n")
    return 0


SUMMARY_ORDER = ("ok", "infeasible", "oscillating", "unsettled", "unstable", "error")
"""The statuses the summary line counts, in its order (every one of ``evaluate.STATUSES``)."""


def summary_line(out, frame) -> str:
    """``"sw.csv: 2 points (1 ok, 0 infeasible, 0 oscillating, 0 unsettled, 1 unstable, 0 error)"``."""
    counts = frame["status"].value_counts()
    summary = ", ".join(f"{int(counts.get(s, 0))} {s}" for s in SUMMARY_ORDER)
    return f"{out}: {len(frame)} points ({summary})"
