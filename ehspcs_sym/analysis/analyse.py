"""``ehspcs-gen analyse``: linearise, analyse, and optionally plot (one orchestrating function)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ehspcs_sym.analysis.equilibrium import OperatingPoint, operating_point_check
from ehspcs_sym.analysis.linear import AnalysisOptions, LinearAnalysis, analyse_linear
from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.equations import SymbolicSystem


def analyse(
    model: SymbolicSystem | str | Path | None,
    parameters: Mapping[str, float] | None = None,
    at: Mapping[str, float] | None = None,
    options: AnalysisOptions = AnalysisOptions(),
    plot: bool = False,
) -> tuple[str, LinearAnalysis, bytes | None]:
    """The model's name, its linear analysis and (with ``plot``) the Bode, pole-zero and step plots as PNG."""
    return analyse_at(model, parameters, at, options, plot)[:3]


def analyse_at(
    model: SymbolicSystem | str | Path | None,
    parameters: Mapping[str, float] | None = None,
    at: Mapping[str, float] | None = None,
    options: AnalysisOptions = AnalysisOptions(),
    plot: bool = False,
) -> tuple[str, LinearAnalysis, bytes | None, OperatingPoint]:
    """:func:`analyse` and the operating point, with a warning where it is not an equilibrium of a nonlinear
    model (``ehspcs-gen analyse`` echoes the point and prints the warning)."""
    point = linearise_at(model, parameters, at)
    operating = operating_point_check(point.system, point.parameters, at, point.space.linear)
    if point.numeric.A.shape[0] == 0:
        _refuse_static(point.system.graph.source, point.numeric)
    result = analyse_linear(point.numeric, options, point.exact)
    png = None
    if plot:
        from ehspcs_sym.analysis.linear import AnalysisError
        from ehspcs_sym.report.plots import linear_png

        if result.frequency_response is None:
            raise AnalysisError("--plot needs an input and an output")
        png = linear_png(point.numeric, result)
    return point.system.graph.name, result, png, operating


def _refuse_static(source: str, numeric) -> None:
    """A model without states has no modes; its response is ``y = D u`` at every frequency (the DC gain is ``D``)."""
    from ehspcs_sym.analysis.linear import AnalysisError

    gains = [f"{u} -> {y}: {numeric.D[k, j]:.6g}" for k, y in enumerate(numeric.outputs) for j, u in enumerate(numeric.inputs)]
    shown = "; ".join(gains[:6]) + ("; ..." if len(gains) > 6 else "")
    raise AnalysisError(f"{source}: the model has no states, so no modes to analyse: it is static, y = D u at every "
                        f"frequency ({shown or 'no input-output pair'})")
