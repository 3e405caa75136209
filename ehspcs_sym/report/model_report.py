"""The generic report of any model: drawing, matrices, modes, Bode and step plots, energy stages.

:func:`model_report_sections` returns the Markdown sections and the files
they refer to (``bond_graph.svg``, ``linear.png``, ``step_response.csv``);
:func:`model_report_files` adds a title and ``report.md``.  The paper
model's reproduction study (``report/report.py``) can append these
sections to its own.  Energy stages (a model's ``[stages]``) are integrated
over the open-loop run of the model itself from rest (x = 0), the analysed
input stepped from 0 to 1 at t = 0, its other inputs 0 and its constant
sources (a weight ``Se`` with a value) acting, over the step plot's time
(:func:`_run_words` says which run it is): the step plot is the change
``A, B, C, D`` give from x = 0, without the constant sources, at the operating
point, so the two are one response only for a linear model without constant
sources.  A linear model's run is the exact zero-order hold: exactly on the hold where a
stage's power is a quadratic form of the states and inputs; on a nonlinear
model's error-controlled Radau plant by the quadrature of the steps it kept, on
their own stages, in the same run (``OpenLoopTrajectory.interval_energies``);
else (a power that is not a quadratic form on the hold, a large model's one
Radau step a sample) by the trapezoidal rule on the samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import sympy

from ehspcs_sym.analysis.linear import AnalysisOptions, LinearAnalysis, analyse_linear
from ehspcs_sym.analysis.operating_point import Linearisation
from ehspcs_sym.analysis.stage_text import percent
from ehspcs_sym.display import inspect_latex
from ehspcs_sym.model_constants import model_constants
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.report.draw import drawing, render_svg
from ehspcs_sym.report.tables import modes_table


@dataclass(frozen=True)
class ReportSections:
    """Markdown text of the sections and the files it links to (name -> content), the figures among them as
    what they draw (name -> :class:`~ehspcs_sym.report.figures.LinearPlot`, drawn by the caller)."""

    markdown: str
    files: dict[str, str | bytes]
    plots: dict = field(default_factory=dict)


def _stage_section(point: Linearisation, analysis: LinearAnalysis, t_end: float) -> tuple[str, dict[str, str]]:
    from ehspcs_sym.graph import make_symbol
    from ehspcs_sym.simulate.open_loop import OpenLoopOptions, simulate_open_loop
    from ehspcs_sym.simulate.signals import parse_signal

    system = point.system
    response = analysis.frequency_response
    samples = 4000
    h = t_end / samples
    run = simulate_open_loop(system, {response.input: parse_signal("step(0, 1)")}, point.parameters,
                             OpenLoopOptions(t_end, h))
    values = {make_symbol(n): v for n, v in point.parameters.items()}
    arguments = [*system.state_symbols, *system.input_symbols]
    logged = _logged_stage_energies(system, run)
    if logged is not None:
        integrated, default = logged, "radau"
    elif run.integrator == "zoh":
        integrated, default = _exact_stage_energies(point, run, h), "exact"
    else:
        integrated, default = [None] * len(system.stage_powers), "trapezoid"
    energies, methods = [], set()
    for name, power, energy in zip(system.stage_names, system.stage_powers, integrated):
        method = default
        if energy is None:  # not a quadratic form on the hold, or one Radau step a sample: the samples' trapezoid
            evaluate = lambdified(arguments, power.xreplace(values), "numpy")
            series = np.broadcast_to(evaluate(*run.states.T, *run.inputs.T), run.t.shape)
            energy, method = float(np.trapezoid(series, run.t)), "trapezoid"
        methods.add(method)
        energies.append((name, power, energy))
    how = {"exact": "integrated exactly on the zero-order hold (Van Loan's block exponential over each of the "
                    f"{samples} samples)",
           "radau": f"by the quadrature of the error-controlled Radau IIA steps kept in each of the {samples} samples, "
                    "on their own stages",
           "trapezoid": f"trapezoidal rule on {samples} samples"}
    described, relation = _run_words(point, response.input)
    lines = [f"Stage powers over {described} ({t_end:.4g} s, {run.integrator} plant; "
             f"{'; '.join(how[m] for m in sorted(methods)) or 'no stages'}). {relation}:", "",
             "| stage | power | energy [J] | share of the first |", "|---|---|---|---|"]
    first = energies[0][2] if energies else 0.0
    for name, power, energy in energies:
        lines.append(f"| {name} | ${sympy.latex(power)}$ | {energy + 0.0:.6g} | {_share_cell(energy, first)} |")  # no -0
    return "\n".join(lines + _share_note([(name, energy) for name, _, energy in energies])) + "\n", \
        {"step_response.csv": run.csv()}


def _run_words(point: Linearisation, input_name: str) -> tuple[str, str]:
    """Which run the energy stages are integrated over, and a sentence on how it differs from the step plot's
    (``A, B, C, D`` from x = 0, without constant terms, at the operating point): the model's own open loop from
    rest, with its constant sources acting (named, ``Wg = m*g``), its other inputs 0, at no operating point."""
    from ehspcs_sym.simulate.affine import constant_terms

    system = point.system
    others = [name for name in system.inputs if name != input_name]
    words = (f"the open-loop run of the model from rest (x = 0), `{input_name}` stepped from 0 to 1 at t = 0"
             + (f", {', '.join(f'`{n}`' for n in others)} at 0" if others else ""))
    constants = _constant_words(system)
    differences = []
    if constants is not None:
        words += f" and {constants} acting"
        differences.append(f"without {constants}")
    if not point.space.linear:
        differences.append("of the linearisation (this run is the nonlinear model's)")
    if any(value != 0 for value in point.space.operating_point.values()):
        differences.append("at the operating point (this run starts at rest)")
    if differences:
        return words, ("This is not the step plot's run: that is the change the matrices A, B, C, D give from x = 0, "
                       + ", ".join(differences))
    return words, "This is the step plot's response (a linear model without constant sources), at more samples"


def _constant_words(system) -> str | None:
    """The constant terms of the state equations by what makes them: ``the constant source Wg = m*g`` (sources
    with a value), else ``the constant terms of dx/dt`` (an offset in a law); None without any."""
    from ehspcs_sym.simulate.affine import constant_terms

    terms = constant_terms(system)
    if not terms.rates:
        return None
    if terms.sources:
        return ("the constant source" + ("s " if len(terms.sources) > 1 else " ")
                + ", ".join(f"{name} = {value}" for name, value in terms.sources))
    return "the constant terms of " + ", ".join(f"d{name}/dt" for name, _ in terms.rates)


def _step_plot_words(system) -> str:
    """What the step plot leaves out, where the state equations have constant terms: it is the change A, B, C, D give."""
    constants = _constant_words(system)
    return "" if constants is None else f" The step plot is the change A, B, C, D give from x = 0, without {constants}."


def _share_cell(energy: float, first: float) -> str:
    """A stage's energy as a share of the first stage's: ``-`` where the first took nothing or less (no share of
    it), and never ``-0 %`` (a stage that took exactly nothing, or a share that rounds to 0, is ``0 %``)."""
    if not first > 0:
        return "-"
    return percent(100 * energy / first)


def _share_note(energies: list[tuple[str, float]]) -> list[str]:
    """A line under the stage table where its shares are not efficiencies, in ``energy``'s words: a first stage
    that took no energy or less (the table gives no shares), or stages that took negative energy (power flowed
    back through them: the vertical model's falling weight drove its pump, -2.54e+04 % of the input)."""
    if not energies:
        return []
    name, first = energies[0]
    if not first > 0:
        return ["", f"The first stage ({name}) took {first:.3g} J: the shares are not efficiencies "
                    "(nothing, or less than nothing, entered it)."]
    backwards = [n for n, energy in energies if energy < 0]
    if backwards:
        return ["", f"Negative energy at {', '.join(backwards)}: power flowed back through "
                    f"{'that stage' if len(backwards) == 1 else 'those stages'} (a source drove the machine), so "
                    "the shares are not efficiencies."]
    return []


def _logged_stage_energies(system, run) -> list[float] | None:
    """Each stage's energy as the Radau plant integrated it in the run (None without that log): the stages are the
    last columns of the balance powers (:func:`~ehspcs_sym.power_balance.balance_powers`).  The samples' trapezoid
    missed 0.18 % of the rig's 18.62 J electric input at 4000 samples."""
    if run.interval_energies is None:
        return None
    first = 2 + len(system.resistors)
    return [float(e) for e in run.interval_energies[:, first:first + len(system.stage_powers)].sum(axis=0)]


def _exact_stage_energies(point: Linearisation, run, h: float) -> list[float | None]:
    """Each stage's energy over the exact-hold run, exactly where its power is a quadratic form of ``z = [x; u; 1]``
    at these values (None where it is not): the inputs are held over every sample, so ``z`` follows ``exp(M t)``
    there and the sum over the samples of ``z_k^T W(h) z_k`` is the integral (:func:`interval_gramian`).  The
    samples' trapezoid missed the paper model's 1.7 ms current transient at its 0.11 s spacing: 1.8 % of the
    electric input."""
    from ehspcs_sym.analysis.energy import interval_gramian, quadratic_form
    from ehspcs_sym.graph import make_symbol
    from ehspcs_sym.simulate.affine import constant_terms
    from ehspcs_sym.simulate.integrators import augmented_generator

    system = point.system
    constants = constant_terms(system).at(system, {**system.graph.parameter_values, **point.parameters})
    generator = augmented_generator(point.numeric, constants.rates)  # z = [x; u; 1]: the 1 carries c and constant terms
    z = np.hstack([run.states, run.inputs, np.ones((len(run.t), 1))])[:-1]  # sample k starts interval k
    gramian = interval_gramian(generator, z.T @ z, h)
    variables = [*system.state_symbols, *system.input_symbols]
    parameters = [point.parameters[name] for name in system.parameters]
    numbers = {make_symbol(name): sympy.Float(value) for name, value in point.parameters.items()}
    result = []
    for power in system.stage_powers:
        form = quadratic_form(power, variables, system.parameter_symbols, homogeneous=True).at(parameters, numbers)
        result.append(None if form is None else float(np.sum(form * gramian)))
    return result


def model_report_sections(point: Linearisation, options: AnalysisOptions = AnalysisOptions(), level: int = 2) -> ReportSections:
    """The generic sections for the linearised model ``point``."""
    from ehspcs_sym.report.plots import linear_plot, step_times

    system = point.system
    heading = "#" * level
    files: dict[str, str | bytes] = {"bond_graph.svg": render_svg(drawing(system))}
    parts = [f"{heading} Bond graph\n\n![bond graph](bond_graph.svg)\n\n"
             f"{len(system.graph.elements)} elements, {len(system.graph.bonds)} bonds, {len(system.states)} states"
             + (f"; derivative causality: {', '.join(system.causal.derivative_storages)}" if system.causal.derivative_storages else "")
             + (f"; {len(system.algebraic_loops)} algebraic loops solved" if system.algebraic_loops else "") + ".\n",
             f"{heading} Matrices\n\n" + ("At the operating point " + ", ".join(f"{k} = {v:g}" for k, v in point.space.operating_point.items())
                                          + ".\n\n" if point.space.operating_point else "")
             + "$$\n" + inspect_latex(point.space, model_constants(system, point.space)).replace("\n\n", "\n$$\n\n$$\n") + "$$\n"]
    if not system.states:
        parts.append(f"{heading} Modes\n\nThe model has no states.\n")
        return ReportSections("\n".join(parts), files)
    plots = {}
    analysis = analyse_linear(point.numeric, options, point.exact)
    parts.append(f"{heading} Modes\n\n" + modes_table(analysis))
    if analysis.frequency_response is not None:
        response = analysis.frequency_response
        plots["linear.png"] = linear_plot(point.numeric, analysis)
        gain = (analysis.dc_gain_note or "infinite") if analysis.dc_gain is None else f"{analysis.dc_gain:.6g}"
        parts.append(f"{heading} Bode and step response\n\n![Bode, poles and zeros, step](linear.png)\n\n"
                     f"`{response.input}` -> `{response.output}`: DC gain {gain}, "
                     f"{analysis.zeros_text()}, {len(analysis.poles)} poles." + _step_plot_words(system) + "\n")
        if system.stage_names:
            text, extra = _stage_section(point, analysis, float(step_times(analysis)[-1]))
            parts.append(f"{heading} Energy stages\n\n" + text)
            files.update(extra)
    return ReportSections("\n".join(parts), files, plots)


def model_report_files(point: Linearisation, options: AnalysisOptions = AnalysisOptions()) -> dict[str, str | bytes]:
    """``report.md`` and its figures for any model."""
    sections = model_report_sections(point, options)
    graph = point.system.graph
    title = f"# {graph.name}: model report\n\n" + (f"{graph.doc}\n\n" if graph.doc else "")
    return {"report.md": title + sections.markdown, **sections.files, **{name: plot.png() for name, plot in sections.plots.items()}}
