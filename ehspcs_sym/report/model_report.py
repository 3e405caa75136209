"""The generic report of any model: drawing, matrices, modes, Bode and step plots, energy stages.

:func:`model_report_sections` returns the Markdown sections and the files
they refer to (``bond_graph.svg``, ``linear.png``, ``step_response.csv``);
:func:`model_report_files` adds a title and ``report.md``.  The paper
model's reproduction study (``report/report.py``) can append these
sections to its own.  Energy stages (a model's ``[stages]``) are integrated
over the open-loop unit step of the analysed input (the same run as the step
plot, exact zero-order hold for a linear model): exactly on the hold where a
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
    lines = [f"Stage powers over the open-loop unit step of `{response.input}` ({t_end:.4g} s, "
             f"{run.integrator} plant; {'; '.join(how[m] for m in sorted(methods)) or 'no stages'}):", "",
             "| stage | power | energy [J] | share of the first |", "|---|---|---|---|"]
    first = energies[0][2] if energies else 0.0
    for name, power, energy in energies:
        share = f"{100 * energy / first:.3g} %" if first else "-"
        lines.append(f"| {name} | ${sympy.latex(power)}$ | {energy:.6g} | {share} |")
    return "\n".join(lines) + "\n", {"step_response.csv": run.csv()}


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
                     f"{analysis.zeros_text()}, {len(analysis.poles)} poles.\n")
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
