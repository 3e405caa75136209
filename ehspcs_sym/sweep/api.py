"""``sweep()``: points -> batches on Dask -> one table, one row per point.

The stages, in order: choose the points (:mod:`~ehspcs_sym.sweep.points`);
derive the model and compile its library once on the client; run the
batches not yet finished on the workers (:mod:`~ehspcs_sym.sweep.engine`),
recording each in the manifest when there is an output file
(:mod:`~ehspcs_sym.sweep.store`); assemble the rows in point order.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Mapping, Sequence
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ehspcs_sym.simulate.run import SimulateOptions
from ehspcs_sym.simulate.scenarios import Scenario, scenario as named_scenario
from ehspcs_sym.sweep.evaluate import STATUSES, ModelSpec, RunSettings, metric_columns
from ehspcs_sym.sweep.points import MonteCarlo, SweepError, SweepPoints, grid_points, sample_points

logger = logging.getLogger(__name__)

FAILED = ("error", "unstable")


@dataclass(frozen=True)
class SweepOptions:
    """How the points run and where the rows go.

    Attributes
    ----------
    set
        Fixed parameter values for every point (``--set``), before the swept ones.
    load, t_end
        Scenario overrides (``--load``, ``--t-end``).
    controller, u_max
        As for ``simulate``.
    workers, scheduler
        A new LocalCluster of ``workers`` processes (default: the number of
        cores), or the address of an existing scheduler.  Ignored when a
        client is passed.
    batch
        Points per task (default: about four tasks per worker, at most 200 points).
    out, resume
        The ``.parquet`` or ``.csv`` file to write; with ``resume``, skip the
        batches its manifest marks as done.
    progress
        A progress bar on stderr.
    """

    set: Mapping[str, float] = field(default_factory=dict)
    load: float | None = None
    t_end: float | None = None
    controller: str = "smc"
    u_max: float = 380.0
    workers: int | None = None
    scheduler: str | None = None
    batch: int | None = None
    out: str | Path | None = None
    resume: bool = False
    progress: bool = False


def _points(grid, samples) -> SweepPoints:
    if (grid is None) == (samples is None):
        raise SweepError("give either a grid or samples (Monte Carlo), not both or neither")
    if isinstance(grid, SweepPoints):
        return grid
    if grid is not None:
        return grid_points(grid)
    if isinstance(samples, SweepPoints):
        return samples
    if not isinstance(samples, MonteCarlo):
        raise SweepError("samples must be a MonteCarlo(count, distributions, seed, method)")
    return sample_points(samples)


def _settings(chosen: Scenario | str, options: SweepOptions) -> RunSettings:
    base = named_scenario(chosen) if isinstance(chosen, str) else chosen
    return RunSettings(
        base.with_options(load=options.load, t_end=options.t_end),
        SimulateOptions(controller=options.controller, u_max=options.u_max),
    )


def _check_names(points: SweepPoints, system, fixed: Mapping[str, float]) -> None:
    both = [n for n in points.names if n in fixed]
    if both:
        raise SweepError(f"--set {both[0]}: {both[0]!r} is also swept (--grid or --dist), which would override it; "
                         "give each parameter one way only")
    unknown = [n for n in points.names if n not in system.parameters]
    if unknown:
        valid = f"valid: {', '.join(system.parameters)}" if system.parameters else "the model has no parameters"
        raise SweepError(f"{unknown[0]!r} is not a parameter of {system.graph.name} ({valid})")
    if len(set(points.names)) != len(points.names):
        raise SweepError("a parameter is swept twice")
    results = metric_columns(system.stage_names)
    clash = [n for n in points.names if n in results]
    if clash:
        flag = "--grid" if points.kind == "grid" else "--dist"
        raise SweepError(f"{flag} {clash[0]}: the parameter {clash[0]!r} has the name of a result column of this "
                         f"model's table ({', '.join(results)}); rename the parameter in the model file to sweep it")


def _library(system):
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.sweep.engine import CompiledLibrary, platform_tag

    compiled = build_library(system)
    data = compiled.path.read_bytes()
    return CompiledLibrary(hashlib.sha256(data).hexdigest(), compiled.prefix, platform_tag(), data, compiled.key)


def _frame(tables: Sequence[dict], columns: Sequence[str], names: Sequence[str]):
    import pandas

    merged = {c: [v for t in tables for v in t[c]] for c in columns}
    frame = pandas.DataFrame(merged, columns=list(columns))
    frame = frame.astype({n: float for n in names} | {"sample": "int64", "status": str, "message": str})
    return frame.sort_values("sample", kind="stable").reset_index(drop=True)


@dataclass(frozen=True)
class _Plan:
    """Everything decided before any worker runs: the points, the model, the settings, the library."""

    points: SweepPoints
    spec: ModelSpec
    settings: RunSettings
    stage_names: tuple[str, ...]
    library: object

    @property
    def columns(self) -> tuple[str, ...]:
        return (*self.points.names, "sample", "status", "message", *metric_columns(self.stage_names))

    def sweep_id(self, batch: int) -> str:
        """The fingerprint a manifest must carry to be resumed by this sweep."""
        from ehspcs_sym.sweep.store import fingerprint

        description = {
            "model": self.spec.text, "set": dict(self.spec.overrides), "scenario": asdict(self.settings.scenario),
            "options": asdict(self.settings.options), "names": self.points.names, "batch": batch,
            "library": self.library.digest,
        }
        return fingerprint(description, np.ascontiguousarray(self.points.values).tobytes())


def _check_runnable(system, settings: RunSettings, options: SweepOptions) -> None:
    """Refuse what every point would fail on, as ``simulate`` and ``energy`` refuse it before their one run: a
    model without the voltage input and the outputs the controller needs, a load on a model without a load
    input, a run whose logged samples exceed the memory budget (each worker holds one run), drive limits
    without the outputs they act on (the controller's own check)."""
    from ehspcs_sym.simulate.budget import check_run_memory, logged_columns
    from ehspcs_sym.simulate.controllers import check_limit_structure, plant_indices

    plant_indices(system)
    check_limit_structure(system)
    if "F" not in system.inputs and (options.load is not None or settings.scenario.name == "hold"):
        what = "--load" if options.load is not None else "--scenario hold"
        raise SweepError(f"{system.graph.source}: {what} does not apply: the model has no load input F "
                         f"(inputs: {', '.join(system.inputs) or 'none'})")
    check_run_memory(settings.scenario.t_end, settings.scenario.h, logged_columns(system, True), "sweep")


def check_metrics(metrics: Sequence[str], stage_names: Sequence[str]) -> None:
    """Refuse a plotted ``--metric`` that is not a metric column of the table (known before any point runs)."""
    valid = metric_columns(stage_names)
    unknown = [m for m in metrics if m not in valid]
    if unknown:
        raise SweepError(f"--metric {unknown[0]}: not a metric column of the table (valid: {', '.join(valid)})")


BASE_TRIES = 200
"""Points tried, in order, for one valid with the fixed values when the file's values of the swept ones are not."""
BASE_DERIVATIONS = 3
"""Of those, the most whose derivation runs (the law checks): each costs what deriving the model costs."""


def fixed_values_system(spec: ModelSpec, points: SweepPoints):
    """``(spec, system)``: the model with the fixed ``--set`` values, checked with each point's values.

    The fixed values are first checked beside the file's values of the swept parameters (as ``--set``
    would). If that refuses, no point runs those file values: the check is repeated leaving out every
    constant that involves a swept parameter (a refusal left holds at every point, and is raised in
    ``--set``'s words), then the model is derived at the first of the first :data:`BASE_TRIES` points
    that passes with the fixed values (``spec.base``): every point then checks its own combination and
    one invalid with the fixed values is an ``error`` row.

    Raises
    ------
    ModelError, SweepError
        When the fixed values are invalid for every point tried.
    """
    from dataclasses import replace

    from ehspcs_sym.errors import ModelError
    from ehspcs_sym.model.checks import override_parameters
    from ehspcs_sym.model.format import parse_model

    try:
        return spec, spec.system()
    except ModelError as refusal:
        graph = parse_model(spec.text, spec.source)
        names = set(points.names)
        if not spec.overrides or not names <= {p.name for p in graph.parameters} or names & set(spec.overrides):
            raise  # no --set, or a swept name that _check_names refuses in its own words
        override_parameters(graph, spec.overrides, varying=points.names)  # what no swept value changes
        derivations = 0
        for row in points.values[:BASE_TRIES]:
            base = dict(zip(points.names, map(float, row)))
            try:
                override_parameters(graph, {**spec.overrides, **base})
                derivations += 1
                chosen = replace(spec, base=base)
                return chosen, chosen.system()
            except ModelError:
                if derivations >= BASE_DERIVATIONS:
                    break
        tried = min(len(points), BASE_TRIES)
        which = "no point of the sweep" if tried == len(points) else f"none of its first {tried} points"
        raise SweepError(f"{refusal.summary()} (with the file's values of the swept parameters; {which} is valid "
                         "with the --set values either)") from None


def _check_options(settings: RunSettings) -> None:
    """Refuse the run options that every point would fail on (an unknown controller or integrator, a
    voltage limit that is not positive), with ``simulate``'s words, before the model is derived."""
    from ehspcs_sym.simulate.controllers import check_controller
    from ehspcs_sym.simulate.run import check_integrator

    check_controller(settings.options.controller, settings.options.u_max)
    check_integrator(settings.options.integrator)


def _plan(model, scenario, grid, samples, options: SweepOptions, metrics: Sequence[str] = ()) -> _Plan:
    points = _points(grid, samples)
    settings = _settings(scenario, options)
    _check_options(settings)
    spec, system = fixed_values_system(ModelSpec.from_file(model, options.set), points)
    _check_names(points, system, options.set)
    check_metrics(metrics, system.stage_names)
    _check_runnable(system, settings, options)
    return _Plan(points, spec, settings, system.stage_names, _library(system))


def sweep_id_of(model, scenario, grid, samples, options: SweepOptions, batch: int) -> str:
    """The fingerprint of a sweep (what ``--resume`` checks the manifest against)."""
    return _plan(model, scenario, grid, samples, options).sweep_id(batch)


def sweep(
    model: str | Path | None = None,
    scenario: Scenario | str = "step",
    grid: Mapping[str, Sequence[float]] | SweepPoints | None = None,
    samples: MonteCarlo | SweepPoints | None = None,
    client=None,
    options: SweepOptions = SweepOptions(),
    figures=None,
    metrics: Sequence[str] = (),
):
    """Run ``scenario`` at every point of a grid or Monte Carlo sample, in parallel on Dask.

    Parameters
    ----------
    model
        A model file (default: the built-in paper model).
    scenario
        ``"step"``, ``"hold"`` or a :class:`~ehspcs_sym.simulate.scenarios.Scenario`.
    grid
        ``{name: values}``: the Cartesian product of the axes.
    samples
        A :class:`~ehspcs_sym.sweep.points.MonteCarlo` plan.
    client
        A ``distributed.Client``; default a LocalCluster (or ``options.scheduler``).
    options
        See :class:`SweepOptions`.
    figures
        ``figures(frame) -> [(path, bytes), ...]``: files written with the table, all or none.
    metrics
        The metric columns ``figures`` draws: checked before any point runs.

    Returns
    -------
    pandas.DataFrame
        One row per point, in point order: the swept parameters, ``sample``,
        ``status``, ``message``, then the metrics (NaN where the point failed).

    Raises
    ------
    SweepError
        When the sweep cannot start, or when every point failed (the table is
        written first).
    """
    from ehspcs_sym.sweep.engine import dask_client
    from ehspcs_sym.sweep.store import output_target

    from ehspcs_sym.sweep.interrupts import SweepSignals

    signals = SweepSignals()  # SIGINT and SIGTERM stop the sweep resumably, whenever they come (the plan's too)
    with signals.installed():
        target = output_target(options.out) if options.out is not None else None
        plan = _plan(model, scenario, grid, samples, options, metrics)
        context = nullcontext(client) if client is not None else dask_client(
            options.workers, options.scheduler, announce=options.progress, signals=signals)
        with context as active:
            tables = _run(active, plan, target, options, signals)
        frame = _frame([tables[k] for k in sorted(tables)], plan.columns, plan.points.names)
        pairs = figures(frame) if figures is not None else []
        signals.check()  # one that was swallowed: the manifest stays, the table is not written
        # the table and its figures all or none: a figure that fails keeps the manifest, so --resume redraws at once
        _write_rows(frame, target, pairs)
    _refuse_all_failed(frame)
    return frame


def _write_rows(frame, target, others) -> None:
    from ehspcs_sym.files import write_files
    from ehspcs_sym.sweep.store import write_table

    if target is not None:
        write_table(frame, target, others)
        _remove_manifest(target)
    elif others:
        write_files(others)


def _remove_manifest(target) -> None:
    from ehspcs_sym.sweep.store import Manifest

    Manifest(target, "", 0).remove()


def _run(client, plan: _Plan, target, options: SweepOptions, signals=None) -> dict[int, dict]:
    """The tables of every batch: those the manifest has, and those the workers compute now."""
    from ehspcs_sym.sweep.engine import batches, default_batch_size, worker_count
    from ehspcs_sym.sweep.store import Manifest

    size = options.batch if options.batch is not None else default_batch_size(len(plan.points), worker_count(client))
    if size < 1:
        raise SweepError(f"--batch {size}: needs at least one point per task")
    schedule = batches(len(plan.points), size)
    manifest = Manifest.start(target, plan.sweep_id(size), len(schedule), options.resume) if target is not None else None
    try:
        return _run_batches(client, plan, schedule, manifest, options, signals)
    except BaseException:  # Ctrl-C or a failure: keep what --resume can use, remove a manifest with nothing done
        if manifest is not None and not manifest.done:
            manifest.remove()
        raise


def _run_batches(client, plan: _Plan, schedule, manifest, options: SweepOptions, signals=None) -> dict[int, dict]:
    from ehspcs_sym.sweep.engine import run_batches

    frames = manifest.finished_frames({b.index: range(b.start, b.stop) for b in schedule}) if manifest is not None else {}
    tables = {k: {c: frame[c].tolist() for c in plan.columns} for k, frame in frames.items()}
    todo = [b for b in schedule if b.index not in tables]
    progress = _progress(len(plan.points), sum(len(t["sample"]) for t in tables.values()), options.progress)

    def record(batch, table) -> None:
        tables[batch.index] = table
        if manifest is not None:  # a part and its manifest entry whole: a signal meanwhile acts once they are written
            with signals.quiet() if signals is not None else nullcontext():
                manifest.record(batch.index, _frame([table], plan.columns, plan.points.names))
        progress.advance(batch.stop - batch.start, sum(s in FAILED for s in table["status"]))

    if todo:
        run_batches(client, plan.spec, plan.library, plan.points, todo, plan.settings, plan.stage_names, record,
                    signals=signals)
    return tables


def _progress(total: int, done: int, enabled: bool):
    from ehspcs_sym.sweep.engine import Progress

    progress = Progress(total, enabled)
    progress.done = done
    return progress


def _refuse_all_failed(frame) -> None:
    failed = frame["status"].isin(FAILED)
    if len(frame) and failed.all():
        first = frame["message"].iloc[0]
        raise SweepError(f"all {len(frame)} points failed; the first: {first}")


def grid_dataset(frame, names: Sequence[str]):
    """A grid sweep's table as an xarray Dataset, one dimension per swept parameter (needs xarray).

    ``names`` are the swept parameters (the grid's axes); every other column
    but ``message`` becomes a data variable, NaN where a combination is missing.
    """
    try:
        import xarray  # noqa: F401  (pandas' to_xarray needs it)
    except ImportError:
        raise SweepError("grid_dataset needs xarray: python -m pip install xarray") from None
    indexed = frame.drop(columns=["message"]).set_index(list(names))
    if not indexed.index.is_unique:
        raise SweepError("grid_dataset: the swept parameters do not identify the rows (not a grid)")
    return indexed.to_xarray()


__all__ = ["STATUSES", "SweepOptions", "MonteCarlo", "sweep", "grid_dataset"]
