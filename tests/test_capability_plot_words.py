"""The capability plot names its forces and limits as the text does: the rig's hold is a rod force of 1171 N, a
load F of 571.6 N (the pole piece carries 500 N of preload + 1e5 N/m x 1 mm = 600 N at x = 0, by hand;
599.988 N with its rounded contact), and the limit
that binds there, the speed limit, is in the title (it said only "U <= 380 V, i <= 100 A")."""

from __future__ import annotations

import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.report import capability_plot


def test_the_rig_plot_says_rod_force_load_and_the_binding_limit(monkeypatch):
    system = compile_model("ehspcs_rig")
    values = system.graph.parameter_values
    result = capability(system, trace=False)
    pole = values["F_pre"] + values["k_pole"] * (0.0 - values["x_contact"])  # 600 N by hand
    assert result.max_hold_force_N - result.hold.load_N == pytest.approx(pole, rel=1e-4)
    drawn = {}
    monkeypatch.setattr(capability_plot, "figure_png", lambda figure: drawn.setdefault("figure", figure) and b"")
    capability_plot.capability_png(result, paper_points=False)
    (axis,) = drawn["figure"].axes
    assert f"omega <= {values['omega_max']:g} rad/s" in axis.get_title() and result.hold.binding == "speed"
    labels = axis.get_legend_handles_labels()[1]
    assert (f"max hold: rod force {result.max_hold_force_N:.4g} N, load F {result.hold.load_N:.4g} N "
            "(speed limit)") in labels


def test_the_envelope_is_labelled_with_its_bounds_not_one_voltage(monkeypatch):
    """Points where the current or speed limit binds sit below u_max (the rig's at its speed limit): the legend
    said "steady envelope at 380 V"; it now gives the bounds every point meets, as the title does."""
    system = compile_model("ehspcs_rig")
    result = capability(system, trace=False)
    below = [p for p in result.envelope if p.binding != "voltage" and p.voltage_V < result.u_max - 1.0]
    assert below, [(p.binding, p.voltage_V) for p in result.envelope]
    drawn = {}
    monkeypatch.setattr(capability_plot, "figure_png", lambda figure: drawn.setdefault("figure", figure) and b"")
    capability_plot.capability_png(result, paper_points=False)
    (axis,) = drawn["figure"].axes
    labels = axis.get_legend_handles_labels()[1]
    bound = f"U <= {result.u_max:g} V, i <= {result.i_max:g} A, omega <= {result.omega_max:g} rad/s"
    assert labels[0] == f"steady envelope ({bound})" and not any(" at 380 V" in label for label in labels), labels
