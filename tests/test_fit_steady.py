"""The still holds the Table 2 fit solves, and the fit itself, against oracles written by hand from the paper's
equations (2), (3), (6), (7), (9), (10) at v = 0, and scipy's least squares on that hand-written model."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import least_squares

from ehspcs_sym.analysis.fit import fit_table2
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.paper_data import TABLE2
from ehspcs_sym.pipeline import compile_model

STAGES = ("electric_input", "pmsm_output", "pump_output")


def still_hold(p: dict, load: float) -> dict[str, float]:
    """The still hold by hand: v = 0 and every derivative 0, the voltage what it needs.

    Cylinder (9), (10): dp_c = F/A, the leakage Q_c = dp_c/R_c through both lines; pump (6) at the inlet:
    D_p w = Q_c + dp/R_p (with any k_ep the outlet settles at p_a = 0, so k_ep leaks nothing); (7): the shaft
    torque D_p dp + B_p w; motor (3): K_t i = torque + B_m w; (2): U = R_w i + K_t w.
    """
    dp_c = load / p["A"]
    leak = dp_c / p["R_c"]
    dp = dp_c + leak * (p["R_g1"] + p["R_g2"])
    speed = (leak + dp / p["R_p"]) / p["D_p"]
    torque = p["D_p"] * dp + p["B_p"] * speed
    current = (torque + p["B_m"] * speed) / p["m"]
    voltage = p["R_w"] * current + p["m"] * speed
    return {"electric_input": voltage * current, "pmsm_output": torque * speed, "pump_output": dp * leak, "U": voltage}


@pytest.fixture(scope="module")
def system():
    return compile_model()


@pytest.fixture(scope="module")
def fit(system):
    return fit_table2(system, TABLE2)


def test_the_fitted_still_holds_are_the_hand_solution(system, fit):
    """The report's steady-hold table: the old solve held a combination of states at zero that is not
    conserved, and printed -1162 W (PMSM) and -2.56 MW (pump) where the hand solution gives +736 W and +1.19 W."""
    values = {**system.graph.parameter_values, **fit.values}
    for load in TABLE2:
        oracle = still_hold(values, load)
        for stage in STAGES:
            assert fit.powers[load][stage] == pytest.approx(oracle[stage], rel=1e-6), (load, stage)
        assert abs(fit.powers[load]["cylinder_output"]) <= 1e-12 * oracle["electric_input"]


def test_the_fit_converges_to_the_least_squares_of_the_hand_model(system, fit):
    """IPOPT's minimum is scipy's on the hand-written still hold, and near the closed form (geometric means)."""
    defaults = dict(system.graph.parameter_values)
    loads = sorted(TABLE2)

    def residuals(z):
        values = {**defaults, "R_p": np.exp(z[0]), "R_c": np.exp(z[1])}
        return [np.log(still_hold(values, f)[s] / TABLE2[f][s]) for f in loads for s in STAGES]

    best = least_squares(residuals, np.log([defaults["R_p"], defaults["R_c"]]), xtol=1e-15, ftol=1e-15, gtol=1e-15)
    assert fit.status == "Solve_Succeeded" and not fit.at_bound and fit.unfitted_stages == ("cylinder_output",)
    assert fit.values["R_p"] == pytest.approx(np.exp(best.x[0]), rel=1e-6)
    assert fit.values["R_c"] == pytest.approx(np.exp(best.x[1]), rel=1e-6)
    assert fit.misfit == pytest.approx(np.sqrt(np.mean(np.square(best.fun))), rel=1e-9)
    from ehspcs_sym.report.fit_section import closed_form_leakages

    r_c, r_p = closed_form_leakages(defaults, TABLE2)
    assert r_c == pytest.approx(fit.values["R_c"], rel=1e-4) and r_p == pytest.approx(fit.values["R_p"], rel=1e-3)


@pytest.mark.parametrize("changed", [{}, {"R_p": 1e10, "R_c": 1e12, "B_m": 1e-2, "B_p": 1e-2},
                                     {"k_ep": 1e-12, "B_p": 1e-3}, {"k_ep": 1e-9, "R_c": 3e13}])
def test_still_holds_off_the_default_values(system, changed):
    """Other values, with friction and with external leakage (where the outlet settles at p_a = 0), and a load
    that pulls instead of pushing."""
    from ehspcs_sym.analysis.fit import steady_holds

    loads = [-35e3, 70e3, 210e3]
    holds = steady_holds(system, loads, changed)
    values = {**system.graph.parameter_values, **changed}
    for load in loads:
        oracle = still_hold(values, load)
        assert holds.voltages[load] == pytest.approx(oracle["U"], rel=1e-9)
        for stage in STAGES:
            assert holds.powers[load][stage] == pytest.approx(oracle[stage], rel=1e-6), (changed, load, stage)


def test_equations_chosen_where_the_oil_volume_is_conserved_are_refused_where_it_leaks(system):
    """The old defect, caught: a solve that holds the total oil volume (right at k_ep = 0) is not a steady state
    once the pump leaks out, and is refused instead of printed."""
    from ehspcs_sym.analysis.fit import evaluate_holds, steady_hold_function

    holds = steady_hold_function(system, [70e3])  # chosen at the model's values, k_ep = 0
    values = dict(system.graph.parameter_values)
    assert evaluate_holds(system, holds, [70e3], values).powers[70e3]["pump_output"] == pytest.approx(
        still_hold(values, 70e3)["pump_output"], rel=1e-6)
    with pytest.raises(EhspcsError, match="not a steady state of the derived model"):
        evaluate_holds(system, holds, [70e3], {**values, "k_ep": 1e-12})


def _hand_slopes(values: dict, names: list[str]) -> np.ndarray:
    """d ln(P_model / P_table) / d ln(value) of the hand-written still hold, by central differences."""
    loads, step = sorted(TABLE2), 1e-5

    def terms(logs):
        changed = {**values, **{n: float(np.exp(v)) for n, v in zip(names, logs)}}
        return np.array([np.log(still_hold(changed, f)[s] / TABLE2[f][s]) for f in loads for s in STAGES])

    base = np.log([values[n] for n in names])
    return np.column_stack([(terms(base + step * e) - terms(base - step * e)) / (2 * step) for e in np.eye(len(names))])


def test_the_fit_says_how_well_table2_determines_it(system, fit):
    """The slopes' singular values are the hand model's (R_c 2.3, R_p 0.15: determined, R_p weakly)."""
    values = {**system.graph.parameter_values, **fit.values}
    expected = np.linalg.svd(_hand_slopes(values, list(fit.values)), compute_uv=False)
    assert fit.undetermined == () and np.allclose(fit.sensitivity, expected, rtol=1e-5)
    assert fit.sensitivity[-1] > 0.1


def test_friction_and_external_leakage_are_not_determined_by_table2(system, fit):
    """Fitting B_m, B_p and k_ep too: they are named as not determined (the hand model's slopes along them are
    below 1e-6 of the largest), k_ep stays where it starts, and R_p, R_c where the two-parameter fit puts them."""
    names = {"R_p": None, "R_c": None, "B_m": 1e-3, "B_p": 1e-3, "k_ep": 1e-11}
    wider = fit_table2(system, TABLE2, names)
    assert wider.undetermined == ("B_m", "B_p", "k_ep")
    slopes = _hand_slopes({**system.graph.parameter_values, **wider.values}, ["R_p", "R_c", "B_m", "B_p"])
    largest = np.linalg.svd(slopes, compute_uv=False)[0]
    assert np.abs(slopes[:, 2:]).max() < 1e-6 * largest  # k_ep is not in the hand model at all
    assert wider.values["k_ep"] == pytest.approx(1e-11, rel=1e-6)
    assert wider.values["R_p"] == pytest.approx(fit.values["R_p"], rel=1e-5)
    assert wider.values["R_c"] == pytest.approx(fit.values["R_c"], rel=1e-5)
