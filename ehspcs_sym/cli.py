"""``ehspcs-gen``: the command line, one thin subcommand per pipeline job.

Every subcommand parses its flags, calls one public function and prints.
Exit codes: 0 success; 1 ``generate --check`` found differences; 2 bad
input or a file that cannot be written (one line per problem on stderr,
never a traceback); 3 ``check`` found dimensional problems, or ``generate
--check`` met output printed by other sympy/casadi/jinja2 versions; 141 standard
output was a closed pipe (ended quietly, as a ``SIGPIPE`` would); 130 interrupted
(Ctrl-C: one line, no traceback); 143 a sweep stopped by SIGTERM (one line, resumable).
"""

from __future__ import annotations

if __name__ == "__main__":  # python -m ehspcs_sym.cli: the console script, whose Ctrl-C handling covers the imports below
    from ehspcs_sym.console import entry as _console_entry

    _console_entry()

import argparse
import errno
import logging
import math
import os
import re
import sys
import signal
from collections.abc import Sequence

from ehspcs_sym.errors import EhspcsError, did_you_mean
from ehspcs_sym.numbers import DECIMAL
from ehspcs_sym.numbers import count_option as _count_option
from ehspcs_sym.numbers import number_option as _number_option

EXIT_PROBLEMS = 3
"""``check``: the model has dimensional problems."""
EXIT_BROKEN_PIPE = 141
EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it
"""Standard output was closed by its reader (128 + SIGPIPE)."""



class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line, exit code 2, with a "did you mean" for a bad choice."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        # "--h -1e-4" is a value the range check refuses, not an unknown option (argparse < 3.13 takes -1, -.5 only)
        self._negative_number_matcher = re.compile(rf"^-{DECIMAL.pattern[len('[+-]?'):]}$")

    def error(self, message: str) -> None:  # type: ignore[override]
        bad = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
        if bad:
            message += did_you_mean(bad.group(1), re.findall(r"'([^']*)'", bad.group(2)))
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


class _Help(argparse.HelpFormatter):
    """Help that states every default (options without one, or whose help already gives it, are left alone)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default not in (None, False, argparse.SUPPRESS) and "default" not in text and action.option_strings:
            text += f" (default: {action.default})"
        return text


def strict_number(text: str, what: str = "value") -> float:
    """A finite decimal number in ASCII (:func:`ehspcs_sym.numbers.read_number`: no ``1_5``, ``٣``, `` 1``, ``inf``).

    Raises
    ------
    EhspcsError
        One line naming ``what`` and the text.
    """
    from ehspcs_sym.numbers import read_number

    return read_number(text, what)


def _assignment_hint(name: str, text: str, flag: str, model=None) -> str:
    """What a ``NAME=VALUE`` whose value is no number should be: a value with a unit (``A=12.56cm^2``) is
    told to give the SI value without the unit, with that value and its SI unit (``A=0.001256``, m^2), or,
    for ``--at`` on a ``model`` whose units give the state or input another dimension (``V1=1mm`` for a
    volume), that the dimension is wrong."""
    from ehspcs_sym.units import named_unit, parse_unit_text

    what = "a parameter's" if flag == "--set" else "a state's or input's"
    example = "R_w=1.5" if flag == "--set" else "x=0.003"
    number = re.match(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?", text)
    if number and text[number.end():].strip():
        unit_text = text[number.end():].strip()
        try:
            unit = parse_unit_text(unit_text)
            si = unit.to_si(float(number.group()))
        except (EhspcsError, ValueError):
            unit = None
        wanted = _at_dimension(model, name) if unit is not None and flag == "--at" and model is not None else None
        if unit is not None and wanted is not None and wanted != unit.dimension:
            return (f"unit {unit_text!r} is [{unit.dimension}], but {name} is in {named_unit(wanted)} [{wanted}] (and "
                    f"{flag} takes a value in SI units, without a unit)")
        if unit is not None:
            where = "; inspect --json gives each parameter's si_unit" if flag == "--set" else ""
            return f"{flag} takes {what} value in SI units, without a unit: {text} is {name}={si:.15g} (in {unit.si}{where})"
    return f"expected NAME=VALUE with {what} value, a finite number in SI units without a unit (such as {example})"


def _at_dimension(model, name: str):
    """The dimension of the state or input ``name`` of ``model`` from its units, or None (unknown, or no such model)."""
    from ehspcs_sym.check import variable_dimensions
    from ehspcs_sym.pipeline import compile_model

    try:
        return variable_dimensions(compile_model(model)).get(name)
    except EhspcsError:
        return None


def _assignments(items: Sequence[str] | None, flag: str, model=None) -> dict[str, float]:
    """``NAME=VALUE`` pairs -> dict, refusing malformed or non-finite values (a value with a unit of the wrong
    dimension for ``model``'s ``--at`` state or input as such)."""
    values: dict[str, float] = {}
    for item in items or []:
        name, sep, text = item.partition("=")
        if not sep or not name.strip():
            raise EhspcsError(f"{flag} {item!r}: expected NAME=VALUE with a finite number")
        if name.strip() in values:  # as --input: the last one silently winning hides a typo
            raise EhspcsError(f"{flag} {name.strip()}: given twice")
        if not DECIMAL.fullmatch(text.strip()):
            raise EhspcsError(f"{flag} {item!r}: {_assignment_hint(name.strip(), text.strip(), flag, model)}")
        values[name.strip()] = strict_number(text.strip(), f"{flag} {name.strip()}")
    return values


def _json(data, reasons: dict[str, str] | None = None) -> None:
    """Print JSON with non-finite numbers as null, warning about each (with its reason from ``reasons``, by path)."""
    from ehspcs_sym.files import json_text

    text, replaced = json_text(data)
    sys.stdout.write(text)
    for warning in replaced:
        why = next((why for path, why in (reasons or {}).items() if warning.startswith(f"{path} is ")), None)
        sys.stderr.write(f"ehspcs-gen: warning: {warning}{f' ({why})' if why else ''}\n")


def _cmd_inspect(args: argparse.Namespace) -> int:
    from ehspcs_sym.output_cache import cached_output
    from ehspcs_sym.shipped_output import shipped_output

    options = _inspect_options(args)
    # the built-in model's output as generate shipped it, when every part of its key matches (no sympy imported);
    # else the same inputs print the same text: answered from the cache when nothing changed
    output = shipped_output(args.model, options, args.verbose) or cached_output(
        "inspect", args.model, options, lambda: _inspect_output(args, options), enabled=not args.verbose)
    sys.stdout.write(output.stdout)
    for line in output.stderr:
        sys.stderr.write(line)
    return 0


def _inspect_options(args: argparse.Namespace) -> dict:
    """``inspect``'s normalised options (the output cache's key, and what :func:`_inspect_output` reads)."""
    return {"set": _assignments(args.set, "--set"), "at": _assignments(args.at, "--at", args.model),
            **{flag: bool(getattr(args, flag)) for flag in ("json", "latex", "sparse", "two_ports", "energy")}}


def _inspect_output(args: argparse.Namespace, options: dict, fast: bool = True):
    """``inspect``'s output; ``fast``: by the linear fast path where it applies (the same bytes: tests/test_linear_inspect.py)."""
    from ehspcs_sym.display import inspect_json, inspect_latex, inspect_text
    from ehspcs_sym.output_cache import CommandOutput
    from ehspcs_sym.pipeline import compile_graph, load_graph
    from ehspcs_sym.statespace import linearise

    if args.two_ports:
        from ehspcs_sym.two_ports import two_ports_text

        return CommandOutput(two_ports_text(args.model, options["set"]))
    graph = load_graph(args.model, options["set"])
    if fast:
        from ehspcs_sym.linear_inspect import linear_inspect_output

        if (output := linear_inspect_output(graph, options)) is not None:
            return output
    system = compile_graph(graph)
    if args.energy:
        from ehspcs_sym.analysis.energy import identity_text

        return CommandOutput(identity_text(system))
    space = linearise(system, options["at"], movable=True)
    values = system.graph.parameter_values
    numeric = space.numeric_sparse(values) if args.json and args.sparse else space.numeric(values)
    if args.json:
        from ehspcs_sym.files import json_text

        text, replaced = json_text(inspect_json(system, space, numeric, sparse=args.sparse))
        return CommandOutput(text, tuple(f"ehspcs-gen: warning: {warning}\n" for warning in replaced))
    if args.latex:
        from ehspcs_sym.model_constants import model_constants

        return CommandOutput(inspect_latex(space, model_constants(system, space)))
    from ehspcs_sym.analysis.stiffness import regularisation_notes

    notes, warnings = regularisation_notes(system, space, numeric)
    text = inspect_text(system, space, numeric) + "".join(f"{line}\n" for line in notes)
    return CommandOutput(text, tuple(f"ehspcs-gen: warning: {warning}\n" for warning in warnings))


def _cmd_generate(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ehspcs_sym.codegen.digest import unchanged_output
    from ehspcs_sym.shipped_output import artifact_current, other_versions, shipped_files, ships

    overrides = _assignments(args.set, "--set")
    shipped = ships(args.model, overrides)  # the built-in model's inspect output is shipped beside its code
    if not (args.check or args.force) and (current := unchanged_output(args.model, overrides, args.prefix, args.out)) and (
            not shipped or artifact_current(current)):
        sys.stdout.write(f"{current}: up to date\n")  # the input hash matched: nothing parsed or derived
        return 0
    from ehspcs_sym.codegen.output import GenerateOptions, casadi_size_warning, generate
    from ehspcs_sym.pipeline import compile_model

    system = compile_model(args.model, overrides)
    options = GenerateOptions(args.prefix or system.graph.name, overrides)
    outdir = Path(args.out) if args.out else Path("generated") / system.graph.name
    if args.check and shipped and (note := other_versions(outdir)):  # as for the C below: other versions, other bytes
        sys.stderr.write(f"ehspcs-gen: {outdir} cannot be compared byte for byte: {note} (install with -c constraints.txt)\n")
        return EXIT_PROBLEMS
    result = generate(system, outdir, options, check=args.check, force=args.force, extra=shipped_files(args.model, overrides))
    if result.status == "differs":
        sys.stderr.write(f"ehspcs-gen: {outdir} is out of date: {', '.join(result.changed)}\n")
        return 1
    if result.status == "other versions":
        sys.stderr.write(f"ehspcs-gen: {outdir} cannot be compared byte for byte: {result.note} (install with -c constraints.txt)\n")
        return EXIT_PROBLEMS
    detail = f" ({len(result.changed)} files changed)" if result.status == "written" else ""
    sys.stdout.write(f"{outdir}: {result.status}{detail}\n")
    _warn_rewritten(outdir, result.edited)
    _warn_kept(outdir, result.kept)
    if result.status == "written" and (large := casadi_size_warning(outdir, options.prefix)) is not None:
        sys.stderr.write(f"ehspcs-gen: warning: {large}\n")
    return 0


def _cmd_fmu(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ehspcs_sym.codegen.fmu import FmuOptions, build_fmu, fast_mode_warning, fmu_nominals
    from ehspcs_sym.codegen.nominals import check_overrides, fallback_warning, input_warning
    from ehspcs_sym.pipeline import compile_model

    system = compile_model(args.model, _assignments(args.set, "--set"))
    nominals = _assignments(args.nominal, "--nominal")
    check_overrides(system, nominals)  # before anything is built or written
    prefix = args.prefix or system.graph.name
    target = Path(args.out)
    if args.out.endswith("/") or (target.is_dir() and not target.is_symlink()):
        target = target / f"{prefix}.fmu"  # a folder: the FMU goes inside, named after its model identifier
    options = FmuOptions(prefix, nominals=tuple(nominals.items()))
    nominal_rule = fmu_nominals(system, options)
    warnings = (fast_mode_warning(system, options), fallback_warning(nominal_rule), input_warning(nominal_rule))  # every check before the file is written
    target = build_fmu(system, target, options)
    _summary_stream(args).write(f"{target}: FMI 2.0 FMU (Model Exchange and Co-Simulation)\n")
    for warning in warnings:
        if warning:
            sys.stderr.write(f"ehspcs-gen: warning: {warning}\n")
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from ehspcs_sym.check import check_units
    from ehspcs_sym.laws import check_laws
    from ehspcs_sym.pipeline import derive_graph, load_graph

    system = derive_graph(load_graph(args.model, _assignments(args.set, "--set")))
    problems = check_units(system)  # first: the law checks' numbers mean nothing where the dimensions are wrong
    if not problems:
        check_laws(system)  # (raises as compiling the model does)
    for problem in problems:
        sys.stdout.write(problem + "\n")
    if not problems:
        sys.stdout.write("no dimensional problems\n")
    return EXIT_PROBLEMS if problems else 0


def _scenario(args: argparse.Namespace, system, energy: bool):
    """The scenario the flags ask for, refusing flags that do not apply and runs over the memory budget."""
    from ehspcs_sym.simulate.budget import check_run_memory, logged_columns
    from ehspcs_sym.simulate.scenarios import scenario

    chosen = scenario(args.scenario).with_options(load=args.load, t_end=args.t_end, h=getattr(args, "h", None))
    if "F" not in system.inputs and (args.load is not None or chosen.name == "hold"):
        what = "--load" if args.load is not None else "--scenario hold"
        raise EhspcsError(f"{system.graph.source}: {what} does not apply: the model has no load input F "
                          f"(inputs: {', '.join(system.inputs) or 'none'})")
    check_run_memory(chosen.t_end, chosen.h, logged_columns(system, energy), args.command)
    return chosen


def _cmd_schema(args: argparse.Namespace) -> int:
    from ehspcs_sym.model.schema import schema_text

    sys.stdout.write(schema_text())
    return 0


_CLOSED_LOOP_OPTIONS = ("scenario", "load", "controller", "u_max", "json")
"""The options that ask ``simulate`` for the closed loop: without them a model with no inputs runs its open loop."""


def _min_substeps(args: argparse.Namespace) -> int:
    """``--min-substeps``, refused outside 1 ... 4096 (the counts ``<prefix>_advance`` takes)."""
    if not 1 <= args.min_substeps <= 4096:
        raise EhspcsError(f"--min-substeps {args.min_substeps}: expected 1 ... 4096 (the counts of equal Radau steps a sample takes)")
    return args.min_substeps


def _cmd_simulate_open_loop(args: argparse.Namespace, system=None) -> int:
    """``simulate --input ...``, or (``system``: already compiled) the open loop of a model without inputs."""
    from ehspcs_sym.files import write_files
    from ehspcs_sym.simulate.open_loop import OpenLoopOptions, run_open_loop

    if args.load is not None:
        raise EhspcsError("--load does not apply to an open-loop run: drive the load input with --input F=SIGNAL")
    if args.json:
        raise EhspcsError("--json applies to the closed loop; an --input run writes its summary as text")
    if args.min_substeps != 1:
        raise EhspcsError("--min-substeps does not apply to an open-loop run: it is for the closed loop's Radau samples")
    options = OpenLoopOptions(*(default if given is None else given for given, default in ((args.t_end, 2.0), (args.h, 1e-4))),
                              args.integrator, csv=bool(args.csv))
    outputs = [name.strip() for name in args.outputs.split(",")] if args.outputs else None
    summary, trajectory, png = run_open_loop(args.model if system is None else system, args.input,
                                             _assignments(args.set, "--set"), options,
                                             bool(args.plot), outputs)
    write_files([*([(args.csv, trajectory.csv())] if args.csv else []), *([(args.plot, png)] if png is not None else [])])
    _summary_stream(args).write(summary + "\n")
    for warning in trajectory.warnings:
        sys.stderr.write(f"ehspcs-gen: warning: {warning}\n")
    return 0


def _cmd_simulate(args: argparse.Namespace) -> int:
    if args.input:
        return _cmd_simulate_open_loop(args)
    from ehspcs_sym.files import write_files
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.controllers import PlantError
    from ehspcs_sym.simulate.run import SimulateOptions, simulate

    system = compile_model(args.model, _assignments(args.set, "--set"))
    asked = ["--" + name.replace("_", "-") for name in getattr(args, "given", ()) if name in _CLOSED_LOOP_OPTIONS]
    if not system.inputs and not asked:  # an autonomous model (constant sources only): its open loop is what runs
        return _cmd_simulate_open_loop(args, system)
    if args.outputs:
        raise EhspcsError("--outputs does not apply to the closed loop (it chooses the plotted outputs of an open-loop "
                          "run: --input, or a model without inputs)")
    chosen = _scenario(args, system, energy=False)
    options = SimulateOptions(args.controller, args.u_max, args.integrator, progress=sys.stderr.isatty() and chosen.samples > 20000,
                              min_substeps=_min_substeps(args))
    try:
        trajectory = simulate(system, chosen, options)
    except PlantError as exc:  # no voltage input: a model without inputs runs open loop when nothing asks otherwise
        if system.inputs:
            raise
        raise EhspcsError(f"{exc.problems[0]}; the model has no inputs: without {' and '.join(asked)} simulate runs "
                          "its open loop") from None
    outputs = [(args.csv, trajectory.csv())] if args.csv else []
    if args.plot:
        from ehspcs_sym.report.plots import fig8_png

        outputs.append((args.plot, fig8_png(system, trajectory)))
    write_files(outputs)  # all or none
    from ehspcs_sym.analysis.rod_force import drive_units

    error = trajectory.x_ref[-1] - trajectory.output("x")[-1]
    if args.json:
        import json

        sys.stdout.write(json.dumps(trajectory.summary(), indent=2) + "\n")
    else:
        _summary_stream(args).write(
            f"{chosen.name}: {chosen.samples} samples of {chosen.h:g} s, {args.controller} control, {trajectory.integrator} plant; "
            f"final position error {error:.3g} {drive_units(system).position}, max |U| {abs(trajectory.input('U')).max():.4g} V\n"
        )
    for warning in trajectory.warnings:
        sys.stderr.write(f"ehspcs-gen: warning: {warning}\n")
    return 0


def _cmd_energy(args: argparse.Namespace) -> int:
    import numpy as np

    from ehspcs_sym.analysis.energy import analyse, energy_terms, markdown, power_samples, samples_csv
    from ehspcs_sym.files import write_files
    from ehspcs_sym.paper_data import FIG10_RATIOS_PERCENT
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, simulate
    from ehspcs_sym.statespace import linearise

    system = compile_model(args.model, _assignments(args.set, "--set"))
    chosen = _scenario(args, system, energy=True)
    trajectory = simulate(system, chosen, SimulateOptions(args.controller, args.u_max, args.integrator,
                                                          min_substeps=_min_substeps(args)))
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # a non-finite power fails loudly
        numeric, terms = linearise(system).numeric(system.graph.parameter_values), energy_terms(system)
        report = analyse(system, trajectory, numeric, terms)
        samples = power_samples(system, trajectory) if args.csv or args.plot else None
        if args.csv:
            from ehspcs_sym.analysis.energy_samples import energy_columns

            energies = energy_columns(system, trajectory, numeric, terms)
    outputs = [(args.csv, samples_csv(trajectory, samples, energies))] if args.csv else []
    if args.plot:
        from ehspcs_sym.report.plots import energy_png

        from ehspcs_sym.report.report import figure_title

        paper_model = system.graph.name == "ehspcs" and not args.set  # the paper's bars only beside its own model
        paper = [FIG10_RATIOS_PERCENT[s.name] for s in report.stages] if chosen.name == "step" and paper_model and all(
            s.name in FIG10_RATIOS_PERCENT for s in report.stages) else None
        label = "Table 1 (as printed)" if paper_model else (", ".join(args.set) if args.set else system.graph.source)
        outputs.append((args.plot, energy_png(trajectory, report, samples, paper, figure_title(system, chosen, label))))
    if args.markdown:
        outputs.append((args.markdown, markdown(report, trajectory, system)))
    write_files(outputs)  # all or none
    if args.json:
        _json({**report.as_json(), "unmet_substeps": trajectory.unmet.as_json() if trajectory.unmet else None,
               "unfollowed_mode": trajectory.unfollowed.as_json() if trajectory.unfollowed else None},
              report.null_reasons())
    else:
        _summary_stream(args).write(markdown(report, trajectory, system))
    for warning in trajectory.warnings:
        sys.stderr.write(f"ehspcs-gen: warning: {warning}\n")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from ehspcs_sym.sweep.command import run_command

    return run_command(args, _assignments)


def _frequencies(text: str | None) -> tuple[float, ...] | None:
    """``F1,F2,...`` -> frequencies in Hz (finite and > 0)."""
    if text is None:
        return None
    from ehspcs_sym.analysis.linear import MAX_FREQUENCY_POINTS, AnalysisError

    if (count := text.count(",") + 1) > MAX_FREQUENCY_POINTS:  # before reading them
        raise AnalysisError(f"--freq: {count} frequencies, more than the analysis takes (at most {MAX_FREQUENCY_POINTS})")
    try:
        values = tuple(strict_number(item.strip(), "--freq") for item in text.split(","))
    except EhspcsError as error:  # read_number's reason (not a number, or beyond the double range) kept
        raise EhspcsError(f"{error}; --freq takes comma-separated frequencies in Hz") from None
    if not all(math.isfinite(f) and f > 0 for f in values):
        raise EhspcsError(f"--freq {text!r}: every frequency must be finite and > 0 Hz")
    return values


def _cmd_analyse(args: argparse.Namespace) -> int:
    from ehspcs_sym.analysis.analyse import analyse_at
    from ehspcs_sym.analysis.linear import AnalysisOptions
    from ehspcs_sym.files import write_file
    from ehspcs_sym.report.tables import analysis_text

    options = AnalysisOptions(args.input, args.output, _frequencies(args.freq), args.fmin, args.fmax, args.points, args.reduce)
    name, result, png, point = analyse_at(args.model, _assignments(args.set, "--set"), _assignments(args.at, "--at", args.model), options,
                                       plot=bool(args.plot))
    if png is not None:
        write_file(args.plot, png)
    if args.json:
        _json({**result.as_json(), "operating_point": point.values})
        for reason in result.null_reasons():
            sys.stderr.write(f"ehspcs-gen: warning: {reason}\n")
    else:
        head, _, rest = analysis_text(name, result).partition("\n")
        _summary_stream(args).write("\n".join([head, *_point_line(args.at, point.values), rest]))
    if point.warning:
        sys.stderr.write(f"ehspcs-gen: warning: {point.warning}\n")
    if result.path_note is not None:  # which path decided s = 0, said on every output form
        sys.stderr.write(f"ehspcs-gen: note: {result.path_note}\n")
    if result.precision_note is not None:  # digits of an eigenvalue double precision does not resolve
        sys.stderr.write(f"ehspcs-gen: warning: {result.precision_note}\n")
    if result.unstable_note is not None and (result.frequency_response is not None or result.dc_gain is not None):
        sys.stderr.write(f"ehspcs-gen: warning: {result.unstable_note}\n")
    return 0


def _point_line(at: list[str] | None, values: dict[str, float]) -> list[str]:
    """The operating point a ``--at`` run linearised at, as one line (none without ``--at``)."""
    if not at:
        return []
    given = [f"{name}={value:.10g}" for name, value in values.items() if value != 0]
    return [f"linearised at {', '.join(given) or 'the origin'} (every other state and input at 0)"]


def _cmd_draw(args: argparse.Namespace) -> int:
    from ehspcs_sym.files import write_file
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.report.draw import drawing, render_svg

    system = compile_model(args.model, _assignments(args.set, "--set"))
    powers, shown, notes = None, None, ()
    if args.scenario:
        from ehspcs_sym.analysis.bond_power import scenario_bond_powers

        if "F" not in system.inputs and (args.load is not None or args.scenario == "hold"):
            what = "--load" if args.load is not None else "--scenario hold"
            raise EhspcsError(f"{system.graph.source}: {what} does not apply: the model has no load input F "
                              f"(inputs: {', '.join(system.inputs) or 'none'})")
        powers, shown, notes = scenario_bond_powers(system, args.scenario, args.load)
    picture = drawing(system, powers, shown)
    for note in notes:
        sys.stderr.write(f"ehspcs-gen: warning: {note}\n")
    if args.out:
        write_file(args.out, render_svg(picture))
    if args.json:
        _json(picture.as_json())
    elif not args.out:
        sys.stdout.write(render_svg(picture))
    return 0


def _cmd_components(args: argparse.Namespace) -> int:
    from ehspcs_sym.components import default_library
    from ehspcs_sym.report.components_doc import component_reference, reference_markdown

    reference = component_reference(default_library(), args.type)
    _json(reference) if args.json else sys.stdout.write(reference_markdown(reference))
    return 0


def _cmd_sensitivity(args: argparse.Namespace) -> int:
    from ehspcs_sym.analysis.sensitivity import sensitivities, sensitivity_text
    from ehspcs_sym.files import write_file

    wrt = [name.strip() for name in args.wrt.split(",")]
    default = "modes,dc_gain" + (",energy" if args.scenario else "")
    of = [name.strip() for name in (args.of or default).split(",")]
    for flag, names in (("--wrt", wrt), ("--of", of)):
        if "" in names and names != [""]:  # "R_p," or "R_p,,B": a name left out (an empty list is refused below)
            raise EhspcsError(f"{flag} {','.join(names)}: a name left empty (a comma too many)")
        names[:] = [name for name in names if name]
        if twice := sorted({name for name in names if names.count(name) > 1}):
            raise EhspcsError(f"{flag} {twice[0]}: given twice")
    result = sensitivities(args.model, wrt, of, _assignments(args.set, "--set"), _assignments(args.at, "--at", args.model), args.scenario,
                           scenario_options={"t_end": args.t_end, "load": args.load})
    if args.plot:
        from ehspcs_sym.report.plots import tornado_png

        write_file(args.plot, tornado_png(result))
    _json(result.as_json()) if args.json else _summary_stream(args).write(sensitivity_text(result))
    for warning in result.warnings():
        sys.stderr.write(f"ehspcs-gen: warning: {warning}\n")
    return 0


def _cmd_model_report(args: argparse.Namespace) -> int:
    from ehspcs_sym.analysis.operating_point import linearise_at
    from ehspcs_sym.files import write_tree
    from ehspcs_sym.report.model_report import model_report_files

    point = linearise_at(args.model, _assignments(args.set, "--set"), _assignments(args.at, "--at", args.model))
    written = write_tree(model_report_files(point), args.out, "ehspcs-gen report")
    sys.stdout.write(f"{args.out}: bond graph, matrices, modes, Bode and step plots of {point.system.graph.name}\n")
    _warn_rewritten(args.out, written.edited)
    _warn_kept(args.out, written.kept)
    return 0


def _warn_rewritten(outdir, edited: tuple[str, ...]) -> None:
    """Say which files of ``outdir`` were rewritten over a change made since the tool wrote them (an edit, a
    removal): the tool's output replaces them, as the folder's manifest says it owns them."""
    if edited:
        from pathlib import Path

        names = ", ".join(str(Path(outdir) / name) for name in edited)
        sys.stderr.write(f"ehspcs-gen: warning: rewrote {names}: changed since ehspcs-gen wrote "
                         f"{'it' if len(edited) == 1 else 'them'} (the folder's manifest records the tool's output); "
                         "copy a file elsewhere to keep an edit\n")


def _warn_kept(outdir, kept: tuple[str, ...]) -> None:
    """Say which files of ``outdir`` the tool wrote, the user edited and the new output no longer has: they are
    left as they are and dropped from the folder's manifest (the user's files now, never deleted)."""
    if kept:
        from pathlib import Path

        names = ", ".join(str(Path(outdir) / name) for name in kept)
        one = len(kept) == 1
        sys.stderr.write(f"ehspcs-gen: warning: kept {names}: changed since ehspcs-gen wrote {'it' if one else 'them'} "
                         f"and no longer in its output, so {'it is' if one else 'they are'} yours now (dropped from the "
                         "folder's manifest; move a file away before generating one of its name again)\n")


def _cmd_report(args: argparse.Namespace) -> int:
    from ehspcs_sym.files import check_tree

    check_tree(args.out, "ehspcs-gen report")  # before any work: a folder another command or nobody owns is refused
    if args.model:
        return _cmd_model_report(args)
    if args.set or args.at:
        raise EhspcsError("--set and --at apply to the report of a MODEL file; the paper's study uses its own values")
    from pathlib import Path

    from ehspcs_sym.report.result_cache import write_cached_report

    target, cached, edited, kept = write_cached_report(Path(args.out), enabled=not args.no_cache)
    note = " (from the result cache: nothing changed)" if not edited else " (from the result cache: the tool and its inputs have not changed)"
    sys.stdout.write(f"{target}: the step and holding scenarios next to the paper's Fig. 10 and Table 2"
                     f"{note if cached else ''}\n")
    _warn_rewritten(args.out, edited)
    _warn_kept(args.out, kept)
    return 0


def _cmd_capability(args: argparse.Namespace) -> int:
    from ehspcs_sym.analysis.capability import capability, capability_text
    from ehspcs_sym.pipeline import compile_model

    result = capability(compile_model(args.model, _assignments(args.set, "--set")), args.u_max)
    if result.free_speed_m_s is None:  # no envelope: said beside the output, as the other commands' warnings
        sys.stderr.write(f"ehspcs-gen: warning: no free speed or force-speed curve: steady motion {result.steady_motion}\n")
    if args.plot:
        from pathlib import Path

        from ehspcs_sym.report.capability_plot import plot_capability

        plot_capability(result, Path(args.plot), paper_points=result.model.startswith("ehspcs"))
    if args.json:
        _json(result.as_json())
    else:
        _summary_stream(args).write(capability_text(result))
    return 0


def _cmd_models(args: argparse.Namespace) -> int:
    from ehspcs_sym.model.format import builtin_models, load_model

    for name in builtin_models():
        sys.stdout.write(f"{name}: {load_model(name).doc}\n")
    return 0


def _model_arguments(command: argparse.ArgumentParser) -> None:
    command.add_argument("model", nargs="?", help="model file or built-in model name (ehspcs-gen models; default: ehspcs)")
    command.add_argument("--set", action="append", metavar="NAME=VALUE", help="override a parameter value, in SI units whatever unit the file writes it in (rad/s, not rpm; Pa, not bar; "
                              "default: the model's values)")


def _run_arguments(command: argparse.ArgumentParser) -> None:
    """How a run is sampled, driven and integrated (``simulate`` and ``energy``: an energy is checked for
    convergence by running it again at a smaller ``--h``)."""
    command.add_argument("--h", type=_number_option, metavar="S", help="controller sample time [s] (default: 1e-4)")
    command.add_argument("--u-max", type=_number_option, default=380.0, metavar="V", help="voltage limit [V]")
    command.add_argument("--integrator", default="auto", help="auto, zoh (exact, linear plants) or radau (generated step)")
    command.add_argument("--min-substeps", type=_count_option, default=1, metavar="N",
                         help="Radau samples: start each at N equal steps at least (rounded up to a power of two, at most "
                              "4096), to follow a fast, hardly damped mode the error control damps out unseen, at N "
                              "steps a sample")


def _scenario_arguments(command: argparse.ArgumentParser) -> None:
    command.add_argument("--scenario", default="step", help="step (3 mm at 0.75 s) or hold (a constant load)")
    command.add_argument("--load", type=_number_option, metavar="NEWTONS",
                         help="load force on the piston (default: 0 for step, 70e3 for hold; needs a load input F)")
    command.add_argument("--controller", default="smc", help="smc (fuzzy equivalent sliding mode) or pi")
    command.add_argument("--t-end", type=_number_option, metavar="S", help="duration [s] (default: 2)")


def _with_formatter(add_parser):
    """Every subcommand's help states its defaults, and takes its options spelled out
    (``simulate --out F`` is refused, not read as ``--outputs F``)."""

    def add(name: str, **kwargs) -> argparse.ArgumentParser:
        command = add_parser(name, formatter_class=_Help, allow_abbrev=False, **kwargs)
        # -v after the subcommand too (``inspect M --json -v``); not given there, the one before it stands
        command.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS, help="log what each stage does")
        return command

    return add


def build_parser() -> argparse.ArgumentParser:
    import ehspcs_sym

    parser = _Parser(prog="ehspcs-gen", description="Symbolic bond-graph compiler for EHSPCS models.",
                     epilog="exit codes: 0 done, 1 generate --check differs, 2 bad input or unwritable output, "
                     "3 check found problems or generate --check met other library versions, 141 closed pipe", formatter_class=_Help,
                     allow_abbrev=False)
    parser.add_argument("--version", action="version", version=f"ehspcs-gen {ehspcs_sym.__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log what each stage does")
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    commands.add_parser = _with_formatter(commands.add_parser)

    inspect = commands.add_parser("inspect", help="derive and print the state equations and A, B, C, D")
    _model_arguments(inspect)
    inspect.add_argument("--at", action="append", metavar="NAME=VALUE", help="operating point of a state or input (default: zero)")
    form = inspect.add_mutually_exclusive_group()
    form.add_argument("--json", action="store_true", help="machine-readable output")
    form.add_argument("--latex", action="store_true", help="the matrices as LaTeX")
    inspect.add_argument("--sparse", action="store_true", help="with --json: matrices as coordinate lists")
    inspect.add_argument("--two-ports", action="store_true", help="the energy transfer matrices of eqs. (12)-(14)")
    inspect.add_argument("--energy", action="store_true", help="the power identity dH/dt = P_sources - P_R")
    inspect.set_defaults(run=_cmd_inspect)

    generate = commands.add_parser("generate", help="write the C library and CasADi functions of a model")
    _model_arguments(generate)
    generate.add_argument("--out", metavar="DIR", help="output directory (default: generated/<model name>)")
    generate.add_argument("--prefix", metavar="NAME", help="C symbol prefix (default: the model name)")
    generate.add_argument("--check", action="store_true", help="exit 1 if the files on disk differ, 3 if they were printed by other sympy/casadi/jinja2 versions; write nothing")
    generate.add_argument("--force", action="store_true", help="regenerate even when the content hash is unchanged")
    generate.set_defaults(run=_cmd_generate)

    check = commands.add_parser("check", help="dimensional analysis; exit 0 clean, 3 problems found, 2 bad input")
    _model_arguments(check)
    check.set_defaults(run=_cmd_check)

    schema = commands.add_parser("schema", help="print the JSON Schema of the model format (for TOML editors)")
    schema.set_defaults(run=_cmd_schema)

    simulate = commands.add_parser("simulate", help="closed-loop position control driven by the generated C")
    _model_arguments(simulate)
    _scenario_arguments(simulate)
    _run_arguments(simulate)
    simulate.add_argument("--csv", metavar="FILE", help="write the trajectory, one row per sample: states and outputs at t_k, inputs as "
                               "held over [t_k, t_k+1) (the right limit at a jump)")
    simulate.add_argument("--json", action="store_true", help="closed loop: the run's summary and loop health as JSON")
    simulate.add_argument("--plot", metavar="FILE.png", help="write the analogue of the paper's Fig. 8")
    simulate.add_argument("--input", action="append", metavar="NAME=SIGNAL",
                          help="open loop: drive an input (step(t0,a), ramp(t0,k), sine(a,f[,deg]), chirp(a,f0,f1), table(FILE.csv); default: none, the closed loop)")
    simulate.add_argument("--outputs", metavar="A,B", help="open loop: the outputs to plot (default: all)")
    simulate.set_defaults(run=_cmd_simulate)

    energy = commands.add_parser("energy", help="stage energies, losses and the energy balance of a scenario")
    _model_arguments(energy)
    _scenario_arguments(energy)
    _run_arguments(energy)
    energy.add_argument("--json", action="store_true", help="machine-readable output")
    energy.add_argument("--csv", metavar="FILE",
                        help="per sample: stage powers P_<stage>, losses P_loss_<component> and stored energy H at t_k "
                             "with the input held from t_k (the right limit at an input jump); then E_<stage> and "
                             "E_loss_<component>, the exact energies over [t_k, t_k+1) (0 on the last row), which sum "
                             "to the report's totals (the powers' trapezoid does not)")
    energy.add_argument("--plot", metavar="FILE.png", help="the analogues of the paper's Fig. 9 and Fig. 10")
    energy.add_argument("--markdown", metavar="FILE", help="a Markdown summary")
    energy.set_defaults(run=_cmd_energy)

    from ehspcs_sym.sweep.command import add_arguments as sweep_arguments

    sweep = commands.add_parser("sweep", help="a scenario over a parameter grid or Monte Carlo sample, on Dask")
    _model_arguments(sweep)
    _scenario_arguments(sweep)
    sweep_arguments(sweep)
    sweep.set_defaults(run=_cmd_sweep)

    report = commands.add_parser("report", help="the paper's working conditions, side by side with its figures")
    report.add_argument("--out", default="report", metavar="DIR", help="output directory (default: report)")
    _model_arguments(report)  # a MODEL gives the generic report of that model
    report.add_argument("--at", action="append", metavar="NAME=VALUE", help="with MODEL: operating point of a state or input (default: zero)")
    report.add_argument("--no-cache", action="store_true", help="compute the paper's report afresh, not from the result cache")
    report.set_defaults(run=_cmd_report)

    capability = commands.add_parser("capability", help="steady envelope: max load held still, force-speed curve, binding limit")
    _model_arguments(capability)
    capability.add_argument("--u-max", type=_number_option, default=380.0, metavar="V", help="voltage limit (default 380 V)")
    capability.add_argument("--json", action="store_true", help="machine-readable output")
    capability.add_argument("--plot", metavar="FILE.png", help="the envelope with the paper's working points")
    capability.set_defaults(run=_cmd_capability)

    models = commands.add_parser("models", help="list the built-in models (usable by name wherever a model is taken)")
    models.set_defaults(run=_cmd_models)

    analyse = commands.add_parser("analyse", help="modes, frequency response, poles, zeros and DC gain at an operating point")
    _model_arguments(analyse)
    analyse.add_argument("--at", action="append", metavar="NAME=VALUE", help="operating point of a state or input (default: zero)")
    analyse.add_argument("--input", metavar="NAME", help="input of the frequency response (default: the first)")
    analyse.add_argument("--output", metavar="NAME", help="output of the frequency response (default: the first)")
    analyse.add_argument("--freq", metavar="F1,F2,...", help="explicit frequencies [Hz] (default: the log grid of --fmin, --fmax, --points)")
    analyse.add_argument("--fmin", type=_number_option, metavar="HZ", help="lowest frequency of the log grid (default: a decade below the slowest non-zero mode; 0.01 Hz without one)")
    analyse.add_argument("--fmax", type=_number_option, metavar="HZ", help="highest frequency of the log grid (default: a decade above the fastest non-zero mode; 100 Hz without one)")
    analyse.add_argument("--points", type=_count_option, default=400, help="points of the log grid (default 400)")
    analyse.add_argument("--reduce", type=_count_option, metavar="N", help="keep the N slowest modes, residualise the rest (default: keep every mode)")
    analyse.add_argument("--json", action="store_true", help="machine-readable output")
    analyse.add_argument("--plot", metavar="FILE.png", help="Bode, pole-zero and step-response plots")
    analyse.set_defaults(run=_cmd_analyse)

    draw = commands.add_parser("draw", help="the causal bond graph as SVG (layered along the power flow)")
    _model_arguments(draw)
    draw.add_argument("--out", metavar="FILE.svg", help="write the SVG here (default: print it)")
    draw.add_argument("--json", action="store_true", help="bonds (with the causal stroke end) and element positions")
    draw.add_argument("--scenario", help="bond widths follow the mean |power| of this closed-loop scenario (step, hold; default: none, equal widths)")
    draw.add_argument("--load", type=_number_option, metavar="NEWTONS",
                      help="the scenario's load force on the piston (default: 0 for step, 70e3 for hold; needs a load input F)")
    draw.set_defaults(run=_cmd_draw)

    components = commands.add_parser("components", help="the component types: ports, parameters, states, equations")
    components.add_argument("type", nargs="?", help="one component type (default: all)")
    form = components.add_mutually_exclusive_group()
    form.add_argument("--json", action="store_true", help="machine-readable output")
    form.add_argument("--markdown", action="store_true", help="the README's reference (the default output)")
    components.set_defaults(run=_cmd_components)

    sensitivity = commands.add_parser("sensitivity", help="derivatives of eigenvalues and DC gains w.r.t. parameters")
    _model_arguments(sensitivity)
    sensitivity.add_argument("--wrt", required=True, metavar="P1,P2", help="the parameters")
    sensitivity.add_argument("--of", metavar="Q1,Q2", help="modes, dc_gain, energy (default: modes,dc_gain, and energy with --scenario)")
    sensitivity.add_argument("--scenario", help="the closed-loop scenario whose stage energies are differentiated (--wrt may name its load; default: none)")
    sensitivity.add_argument("--t-end", type=_number_option, metavar="S", help="the scenario's duration [s] (default: 2)")
    sensitivity.add_argument("--load", type=_number_option, metavar="NEWTONS", help="the scenario's load force (default: its own)")
    sensitivity.add_argument("--at", action="append", metavar="NAME=VALUE",
                             help="operating point of a state or input (default: zero), SI; held fixed: the derivatives "
                                  "are at this point, they do not follow an equilibrium as a parameter moves")
    sensitivity.add_argument("--json", action="store_true", help="machine-readable output")
    sensitivity.add_argument("--plot", metavar="FILE.png", help="a tornado chart of the normalised sensitivities")
    sensitivity.set_defaults(run=_cmd_sensitivity)

    fmu = commands.add_parser("fmu", help="build an FMI 2.0 FMU (Model Exchange and Co-Simulation)")
    _model_arguments(fmu)
    fmu.add_argument("--out", metavar="FILE.fmu", required=True, help="the FMU to write")
    fmu.add_argument("--prefix", metavar="NAME", help="model identifier and C prefix (default: the model name)")
    fmu.add_argument("--nominal", action="append", metavar="NAME=VALUE",
                     help="a state's nominal, or an input's typical magnitude (the step the states' nominals are derived from, "
                          "and the input's nominal), in its SI unit; repeatable (default: the state's typical magnitude, "
                          "from 1 of each input's unit or the drive limits, README: FMU nominals)")
    fmu.set_defaults(run=_cmd_fmu)
    return parser


class _Stdout:
    """Standard output whose write errors are :class:`_StdoutFailed` (a closed pipe, a full disk, a closed descriptor)."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        """Write ``text`` whole, to the descriptor itself where the stream has one: a pipe whose reader leaves
        mid-write takes part of a large write, and the buffered stream then reported the whole written and its
        flush succeeded (``inspect`` of a 2000-lump model ``| head -1``: exit 0 with 65536 of 405131 bytes
        delivered); each ``os.write`` returns what it took, and the next one the closed pipe's error."""
        if self._stream is None:
            raise _StdoutFailed(OSError(errno.EBADF, "the descriptor is closed"))
        try:
            descriptor = self._stream.fileno()
        except (AttributeError, OSError, ValueError):  # a stream without a descriptor (a test's capture)
            descriptor = None
        try:
            if descriptor is None:
                return self._stream.write(text)
            self._stream.flush()  # what the stream holds goes first
            view = memoryview(text.encode(self._stream.encoding or "utf-8", self._stream.errors or "strict"))
            while view:
                view = view[os.write(descriptor, view):]
            return len(text)
        except OSError as exc:
            raise _StdoutFailed(exc) from None

    def flush(self) -> None:
        if self._stream is not None:
            try:
                self._stream.flush()
            except OSError as exc:
                raise _StdoutFailed(exc) from None

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


class _Stderr:
    """Standard error that cannot fail: with descriptor 2 closed (``2>&-``: ``sys.stderr`` is None) or full
    (``2>/dev/full``) a refusal's line has nowhere to go, and writing it raised, so the process ended with 1
    (a ``generate --check`` difference) instead of 2; the line is dropped and the exit code kept."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            if self._stream is not None:
                self._stream.write(text)
                self._stream.flush()
        except (OSError, ValueError):  # nowhere to say it
            pass
        return len(text)

    def flush(self) -> None:
        try:
            if self._stream is not None:
                self._stream.flush()
        except (OSError, ValueError):
            pass

    def __getattr__(self, name: str):
        return getattr(self._stream, name)


class _StdoutFailed(Exception):
    def __init__(self, cause: OSError):
        super().__init__(cause)
        self.cause = cause


def _silence_stdout() -> None:
    """Point descriptor 1 at /dev/null, so that the interpreter's final flush cannot fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.close(devnull)


def _interrupted_message(argv: Sequence[str], terminated: bool = False) -> str:
    """The line for Ctrl-C (or a sweep's SIGTERM): only a sweep (the command, the first word not an option) can
    continue with ``--resume``."""
    command = next((word for word in argv if not word.startswith("-")), None)
    what = "terminated" if terminated else "interrupted"
    return f"ehspcs-gen: {what}{' (a sweep continues with --resume)' if command == 'sweep' else ''}\n"


def _sweep_signals(argv: Sequence[str]):
    """For a sweep, SIGTERM is answered as Ctrl-C from the command's start (the model's derivation and its library's
    build come before the sweep's own handling): :func:`~ehspcs_sym.sweep.interrupts.terminated_as_interrupted`."""
    from contextlib import nullcontext

    if next((word for word in argv if not word.startswith("-")), None) != "sweep":
        return nullcontext()
    from ehspcs_sym.sweep.interrupts import terminated_as_interrupted

    return terminated_as_interrupted()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``ehspcs-gen``; returns the exit code (see the module docstring)."""
    for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):  # before numpy loads: the
        os.environ.setdefault(variable, "1")  # matrices are small, a BLAS thread pool only spins on a busy machine
    original = sys.stdout
    if original is None:  # descriptor 1 closed at start: hold it with /dev/null so no file reuses it
        _silence_stdout()
    sys.stdout = _Stdout(original)
    original_error = sys.stderr
    # a closed or full standard error: the exit code still says what happened (closed: /dev/null holds descriptor 2)
    sys.stderr = _Stderr(original_error if original_error is not None else open(os.devnull, "w", encoding="utf-8"))
    try:
        with _sweep_signals(sys.argv[1:] if argv is None else argv):
            code = _run(argv)
        sys.stdout.flush()
        return code
    except KeyboardInterrupt as exc:  # Ctrl-C: outputs are written whole or not at all, so one line is all there is
        # to say; a sweep stops on SIGTERM as well (ehspcs_sym/sweep/interrupts.py): 128 + its number, 143
        signum = getattr(exc, "signum", signal.SIGINT)
        sys.stderr.write(_interrupted_message(sys.argv[1:] if argv is None else argv, signum == signal.SIGTERM))
        return EXIT_INTERRUPTED if signum == signal.SIGINT else 128 + signum
    except _StdoutFailed as failed:
        sys.stdout = original
        _silence_stdout()
        if failed.cause.errno == errno.EPIPE:
            return EXIT_BROKEN_PIPE
        sys.stderr.write(f"ehspcs-gen: error: cannot write to standard output: {failed.cause.strerror or failed.cause}\n")
        return 2
    finally:
        if isinstance(sys.stdout, _Stdout):
            sys.stdout = original
        if isinstance(sys.stderr, _Stderr):
            sys.stderr = original_error


_DOES_NOT_APPLY = (
    ("two_ports", ("json", "latex", "sparse", "at", "energy"), "prints the symbolic transfer matrices only"),
    ("energy", ("json", "latex", "sparse", "at"), "prints the symbolic power identity only"),
    ("check", ("force",), "writes nothing"),
)


def _refuse_inapplicable(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Options that would be ignored are usage errors (issue 11.9; the others: :mod:`ehspcs_sym.run_types`)."""
    if getattr(args, "sparse", False) and not args.json:
        parser.error("--sparse needs --json")
    for mode, others, why in _DOES_NOT_APPLY:
        if getattr(args, mode, False):
            given = [name for name in others if getattr(args, name, None) not in (None, False, [])]
            if given:
                flag = lambda name: "--" + name.replace("_", "-")  # noqa: E731
                parser.error(f"{flag(given[0])} does not apply with {flag(mode)} (which {why})")


def _refuse_empty(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """An empty (or blank) path, name or value is a usage error for every option: ``--csv ''`` wrote nothing,
    ``--prefix ''`` took the default, ``--out ''`` wrote into the working folder."""
    for name, value in vars(args).items():
        if any(isinstance(item, str) and not item.strip() for item in (value if isinstance(value, list) else [value])):
            shown = name.upper() if name in ("model", "type") else "--" + name.replace("_", "-")
            parser.error(f"{shown}: an empty value names nothing; give a file, name or value (or leave the option out)")


_OUTPUT_FILES = ("out", "csv", "plot", "markdown")  # "out": sweep's table beside its --plot
_STREAM_OUTPUTS = ("csv", "plot", "markdown", "out")


def _stdout_outputs(args: argparse.Namespace) -> list[str]:
    """The file options of this run that name standard output (``-``, ``/dev/stdout``, ...)."""
    named = [name for name in _STREAM_OUTPUTS if isinstance(getattr(args, name, None), str)]
    if not named:  # nothing to look at (inspect, generate): ehspcs_sym.files not imported
        return []
    from ehspcs_sym.files import is_standard_output

    return [name for name in named if is_standard_output(getattr(args, name))]


def _summary_stream(args: argparse.Namespace):
    """Where the human summary goes: standard error when a data output goes to standard output."""
    return sys.stderr if _stdout_outputs(args) else sys.stdout


def _refuse_shared_outputs(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Two outputs of one run named as the same file, or on standard output, would mix: a usage error."""
    on_stdout = ["--" + name for name in _stdout_outputs(args)] + (["--json"] if getattr(args, "json", False) else [])
    if len(on_stdout) > 1:
        parser.error(f"{' and '.join(on_stdout)} would write to standard output together: send all but one to a file")
    seen: dict[str, str] = {}
    read = _input_files(args)
    for name in _OUTPUT_FILES:
        value = getattr(args, name, None)
        if isinstance(value, str) and value not in ("", "-"):
            where = os.path.realpath(value)
            if where in seen:
                parser.error(f"--{seen[where]} and --{name} name the same file {value!r}: give each output its own file")
            seen[where] = name
            for path, what in read.items():
                if where == path or (os.path.exists(where) and os.path.samefile(where, path)):
                    parser.error(f"--{name} {value!r} is {what}, which this run reads: writing there would replace it; "
                                 "give the output another file")
            if _in_package(where):
                parser.error(f"--{name} {value!r} is inside the installed package ehspcs_sym (its code and built-in "
                             "models): writing there would change the tool itself; give the output another file")


def _in_package(where: str) -> bool:
    """Whether the real path ``where`` lies in the installed package's folder (a sibling built-in model, a module:
    ``--csv .../ehspcs_sym/data/ehspcs_rig.toml`` replaced the rig's file and the rig no longer loaded)."""
    from importlib import resources

    package = os.path.realpath(str(resources.files("ehspcs_sym")))
    return os.path.commonpath([package, where]) == package


def _input_files(args: argparse.Namespace) -> dict[str, str]:
    """The files a run reads (its model file, the tables of its ``--input`` signals), by real path, each with
    what names it: an output file naming one of them would replace the user's own file with the output."""
    files: dict[str, str] = {}
    if hasattr(args, "model"):
        from ehspcs_sym.model.builtin import builtin_models, default_model_path

        model = args.model
        if isinstance(model, str) and os.path.isfile(model):
            files[os.path.realpath(model)] = f"the model file {model!r}"
        elif model is None or model in builtin_models():  # a built-in model: its file in the package
            path = default_model_path() if model is None else builtin_models()[model]
            files[os.path.realpath(path)] = f"the file of the built-in model {model or 'ehspcs'!r}"
    for signal in getattr(args, "input", None) or []:
        match = re.search(r"table\(\s*([^,)]+?)\s*[,)]", signal) if isinstance(signal, str) else None
        if match and os.path.isfile(match.group(1)):
            files[os.path.realpath(match.group(1))] = f"the table {match.group(1)!r} of --input {signal!r}"
    return files


_WRITTEN_AT_THE_END = {"simulate": ("csv", "plot"), "energy": ("csv", "plot", "markdown"), "analyse": ("plot",),
                       "capability": ("plot",), "sensitivity": ("plot",), "draw": ("out",)}
"""The output files of the commands that write them only once their work is done (sweep, fmu, generate and
report check theirs themselves)."""


def _check_output_files(args: argparse.Namespace) -> None:
    """Refuse, before any work, an output file of :data:`_WRITTEN_AT_THE_END` that cannot be written
    (:func:`ehspcs_sym.files.check_output_early`): a long run is not spent on an output it cannot write."""
    names = [getattr(args, name, None) for name in _WRITTEN_AT_THE_END.get(args.command, ())]
    if any(isinstance(name, str) for name in names):
        from ehspcs_sym.files import check_output_early

        for name in names:
            if isinstance(name, str):
                check_output_early(name)


def _refuse_misnamed_plot(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Every ``--plot`` is written as PNG and ``draw --out`` as SVG: under another suffix (``x.svg`` for a PNG,
    ``x.png`` for an SVG, none) a viewer would be misled."""
    plot = getattr(args, "plot", None)
    if isinstance(plot, str) and not plot.lower().endswith(".png") and "plot" not in _stdout_outputs(args):
        parser.error(f"--plot {plot!r}: the figure is written as PNG; give a file name ending in .png")
    drawn = getattr(args, "out", None) if args.command == "draw" else None
    if isinstance(drawn, str) and not drawn.lower().endswith(".svg") and "out" not in _stdout_outputs(args):
        parser.error(f"--out {drawn!r}: the bond graph is written as SVG; give a file name ending in .svg")


class _MessageFormat(logging.Formatter):
    """The tool's own warnings read like its other warnings (``ehspcs-gen: warning: ...``); ``--verbose``
    progress lines and other libraries' records keep their logger's name."""

    def format(self, record: logging.LogRecord) -> str:
        if record.levelno >= logging.WARNING and record.name.split(".")[0] == "ehspcs_sym":
            return f"ehspcs-gen: {record.levelname.lower()}: {record.getMessage()}"
        return f"{record.name}: {record.getMessage()}"


class _SaidOnce(logging.Filter):
    """A warning of the tool's whose text was already written is not written again: one run may derive its
    model twice (a ``--set`` run, the closed loop's design), and each derivation checks the laws, which would
    repeat the same warning word for word."""

    def __init__(self):
        super().__init__()
        self._said: set[str] = set()

    def forget(self) -> None:
        """A new run: every warning may be said once again."""
        self._said.clear()

    def filter(self, record: logging.LogRecord) -> bool:
        if record.levelno < logging.WARNING or record.name.split(".")[0] != "ehspcs_sym":
            return True
        text = record.getMessage()
        if text in self._said:
            return False
        self._said.add(text)
        return True


def _stderr_handler() -> logging.Handler:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_MessageFormat())
    handler.addFilter(_SaidOnce())
    return handler


def _run(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _refuse_inapplicable(parser, args)
    _refuse_empty(parser, args)
    _refuse_shared_outputs(parser, args)
    _refuse_misnamed_plot(parser, args)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, handlers=[_stderr_handler()])
    for handler in logging.getLogger().handlers:  # a run in a process that ran main() before says its warnings anew
        for said in handler.filters:
            if isinstance(said, _SaidOnce):
                said.forget()
    try:
        from ehspcs_sym.run_types import refuse_unused

        given = sys.argv[1:] if argv is None else argv
        refuse_unused(args, given)
        from ehspcs_sym.run_types import given_options

        args.given = tuple(given_options(given))  # the options spelled on the command line (simulate: which loop)
        from ehspcs_sym.codegen.cache import check_setting

        check_setting()  # a bad EHSPCS_CACHE is refused by every command, before any work
        _check_output_files(args)
        return args.run(args)
    except EhspcsError as exc:  # advice only where this command has the option it names
        for problem in exc.lines("--" + name.replace("_", "-") for name in vars(args)):
            sys.stderr.write(f"ehspcs-gen: error: {' '.join(problem.split())}\n")
        return 2
    except FloatingPointError as exc:  # numpy under errstate("raise"): a value overflowed or went non-finite
        from ehspcs_sym.errors import non_finite_refusal

        sys.stderr.write(f"ehspcs-gen: error: {non_finite_refusal(exc)}\n")
        return 2
    except BrokenPipeError as exc:  # a data output on a closed pipe: the convention of standard output (141)
        raise _StdoutFailed(exc) from None
    except OSError as exc:  # a file the one writer did not see (a model, a cache): one line, never a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"ehspcs-gen: error: {where}{exc.strerror or exc}\n")
        return 2


def entry() -> None:
    """The ``ehspcs-gen`` console script: :func:`main`, then the process ends without tearing down its heap
    (:func:`ehspcs_sym.process_end.end_process`: after a report that took 0.4 s of CPU)."""
    code = main()
    from ehspcs_sym.process_end import end_process

    end_process(code)
