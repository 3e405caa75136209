"""Plain-text and Markdown tables of the linear analysis (for ``analyse`` and the model report)."""

from __future__ import annotations

import numpy as np

from ehspcs_sym.analysis.linear import AT_POLE, LinearAnalysis


def _number(value: float | None, digits: int = 4) -> str:
    return "-" if value is None else f"{value:.{digits}g}"


def modes_table(analysis: LinearAnalysis, top: int = 2) -> str:
    """A Markdown table: one row per eigenvalue, with its ``top`` most participating states."""
    lines = [
        "| # | eigenvalue [1/s] | f_n [Hz] | damping ratio | time constant [s] | main states |",
        "|---|---|---|---|---|---|",
    ]
    for k, mode in enumerate(analysis.modes, 1):
        z = mode.eigenvalue
        value = f"{z.real:.6g}" + (f" {'+' if z.imag >= 0 else '-'} {abs(z.imag):.6g}j" if z.imag else "")
        if mode.participation is None and not mode.defective:
            states = "nearly defective: no participation (eigenvectors parallel in doubles)"
        elif mode.participation is None:
            states = f"defective (multiplicity {mode.multiplicity}): no eigenvector basis"
        else:
            main = sorted(mode.participation.items(), key=lambda item: -item[1])[:top]
            states = ", ".join(f"{name} ({factor:.2f})" for name, factor in main)
        lines.append(f"| {k} | {value} | {_number(mode.natural_frequency_Hz)} | {_number(mode.damping_ratio)} "
                     f"| {_number(mode.time_constant_s)} | {states} |")
    return "\n".join(lines) + "\n"


def analysis_text(name: str, analysis: LinearAnalysis) -> str:
    """The human-readable ``analyse`` output."""
    parts = [f"{name}: {len(analysis.modes)} modes (slowest first)\n", modes_table(analysis)]
    response = analysis.frequency_response
    if response is not None:
        gain = analysis.dc_gain_note or "infinite (a pole at s = 0 the pair sees)" if analysis.dc_gain is None else f"{analysis.dc_gain:.6g}"
        parts.append(f"\n{response.input} -> {response.output}: DC gain {gain}; "
                     f"{analysis.zeros_text()}; {len(analysis.poles)} poles\n")
        parts.append("\n| f [Hz] | magnitude | phase [deg] |\n|---|---|---|\n")
        shown = range(0, len(response.frequency_Hz), max(1, len(response.frequency_Hz) // 12))
        at_pole = response.at_pole
        for i in sorted({*shown, *np.flatnonzero(at_pole).tolist()}):  # every frequency on a pole is shown
            if at_pole[i]:
                parts.append(f"| {response.frequency_Hz[i]:.4g} | {AT_POLE} | - |\n")
            else:
                parts.append(f"| {response.frequency_Hz[i]:.4g} | {response.magnitude[i]:.4g} | {response.phase_deg[i]:.1f} |\n")
    if analysis.reduction is not None:
        r = analysis.reduction
        parts.append(f"\nreduced to {r.order} states (fast modes residualised): max |G - G_r| = {r.max_abs_error:.3g} "
                     f"({r.max_rel_error:.3g} of max |G|) on the grid\n")
    return "".join(parts)
