"""The report's section on the parameter set fitted to Table 2 (docs/fit.md).

Two tables of the same parameter set claim different things, and the section says which is which: the still
holds the fit solves (the piston still, the voltage whatever the hold needs, no 380 V limit) and the holding
scenario run in the closed loop with the drive's voltage limit (means over 1-2 s), which cannot hold the
load and is pushed back.  The arithmetic that links them is printed from the numbers themselves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ehspcs_sym.analysis.fit import NOT_DETERMINED, SPAN, FitResult

CONVERGED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT's return statuses of a minimum found; any other leaves the fit at its last iterate."""

FRICTION = ("B", "B_m", "B_p")
"""The viscous frictions of the piston, motor and pump: with all three 0 a steadily moving piston keeps the
pressure F/A and the motor the holding current."""


def fit_parameter_lines(fit: FitResult, defaults: Mapping[str, float]) -> list[str]:
    """The fitted parameters' table and the solver's status; a fit IPOPT did not converge is labelled as its
    last iterate, which Table 2 does not determine, never as fitted values; a value on the edge of its box is
    labelled as set by the box."""
    converged = fit.status in CONVERGED
    edge = {n: " (on the edge of its box: set by the box, not by Table 2)" for n in fit.at_bound}
    edge.update({n: " (not determined: the misfit does not change with it)" for n in fit.undetermined})
    lines = [f"| parameter | default | {'fitted' if converged else 'where IPOPT stopped'} |", "| --- | --- | --- |",
             *(f"| {n} | {defaults[n]:.4g} | {v:.4g}{edge.get(n, '')} |" for n, v in fit.values.items()), "",
             f"Solver status: {fit.status}. Remaining misfit: rms of ln(|P_model| / P_table) = {fit.misfit:.3g}",
             f"(a factor of about {np.exp(fit.misfit):.3g}); by column: "
             + ", ".join(f"{stage} {value:.3g} (a factor {np.exp(value):.3g})" for stage, value in fit.stage_misfit.items()) + "."]
    if fit.sensitivity:
        slopes = ", ".join(f"{v:.3g}" for v in fit.sensitivity)
        lines.append(f"The misfit terms' slopes in ln of the parameters have singular values {slopes}: "
                     + (f"not determined by Table 2: {', '.join(fit.undetermined)}." if fit.undetermined
                        else "none near 0, so Table 2 determines each of these values (the smaller, the more weakly)."))
    if fit.unfitted_stages:
        lines.append(f"Not fitted: {', '.join(fit.unfitted_stages)}, which is 0 at every still hold (F v with v = 0), "
                     "whatever the parameters.")
    if not converged:
        lines += ["IPOPT did not converge: these values are its last iterate, not a minimum of the misfit, and Table 2",
                  "does not determine them (the misfit is nearly flat there: a few iterations more or fewer give other",
                  "values, and the last iterate's misfit can be larger than an earlier one's)."]
    return lines


def closed_form_leakages(values: Mapping[str, float], table2: Mapping[float, Mapping[str, float]]) -> tuple[float, float]:
    """``(R_c, R_p)`` from Table 2 by hand, line drops and the electric column left out: with ``dp = F/A`` a still
    hold's pump output is ``dp^2/R_c`` and its PMSM output ``dp^2 (1/R_c + 1/R_p)``, so on a log scale the
    least-squares values are geometric means over the loads (``R_p`` infinite if the PMSM column is not above
    the pump's)."""
    loads = sorted(table2)
    squares = np.array([(load / values["A"]) ** 2 for load in loads])
    r_c = float(np.exp(np.mean(np.log(squares / [table2[load]["pump_output"] for load in loads]))))
    conductance = float(np.exp(np.mean(np.log([table2[load]["pmsm_output"] for load in loads] / squares))))
    return r_c, (1.0 / (conductance - 1.0 / r_c) if conductance > 1.0 / r_c else float("inf"))


CAVITATION_PA = -0.1e6
"""About where oil cavitates (gauge pressure, Pa): a chamber below it boils, whatever a linear model says."""


def suction_caveat(values: Mapping[str, float], loads: Sequence[float]) -> list[str]:
    """Why a still hold's pressures are the model's, not a machine's: with ``p_a = 0`` the low-pressure side holds
    the whole load as suction, ``-F/A`` gauge; without external leakage eq. (15)'s closed circuit keeps its oil
    volume and splits it, about ``-F/(2A)``; oil cavitates near :data:`CAVITATION_PA`."""
    suction = ", ".join(f"{-load / values['A'] / 1e6:.4g} MPa at {load / 1e3:.0f} kN" for load in loads)
    return [
        f"Caveat on p_a = 0: the low-pressure side then holds the whole load as suction, -F/A gauge ({suction});",
        "without external leakage eq. (15)'s closed circuit keeps its oil volume and splits the load between the two",
        f"sides, about -F/(2A) = {-loads[0] / (2 * values['A']) / 1e6:.3g} MPa at {loads[0] / 1e3:.0f} kN. Neither is "
        f"physical: oil cavitates near {CAVITATION_PA / 1e6:g} MPa gauge, and the linear model has no cavitation (a "
        "machine is charged and has check valves, as `ehspcs_rig` has). The still holds' powers do not depend on these",
        "pressures' level (only on the differences), but no real circuit holds such a state.",
        "",
    ]


def fitted_section(system, fit: FitResult, table2: Mapping[float, Mapping[str, float]], refit: Sequence,
                   refit_means: Sequence[Mapping[str, float]], pushed: Sequence | None = None) -> list[str]:
    """The section's lines: the fit, what Table 2 determines, the still holds of the fitted set, and the
    closed-loop holds of the same set (``refit``: the runs; ``refit_means``: their stage powers over 1-2 s;
    ``pushed``: per load, the steady push-back at the drive's voltage limit as ``(speed, stage powers)``, or None
    where it is not solved)."""
    defaults = system.graph.parameter_values
    values = {**defaults, **fit.values}
    stages = list(system.stage_names)
    loads = sorted(fit.powers)
    r_c, r_p = closed_form_leakages(defaults, table2)
    lines = [
        "## A fitted parameter set (not the default model)",
        "",
        f"IPOPT (CasADi `nlpsol`) fits {', '.join(fit.values)} to Table 2's stage powers at a still hold (the piston",
        "still, every other derivative 0, and the voltage whatever the hold needs: no voltage limit), on a logarithmic",
        f"misfit, from the same symbolic system, each within a factor e^{SPAN:g} of Table 1's value. The default model",
        "is unchanged.",
        "",
        "What a still hold determines (eqs. (2), (3), (6), (7), (9), (10) at v = 0, line drops neglected): with",
        "dp = F/A the pump output is dp^2/R_c, the PMSM output the torque D_p dp times the speed (dp/R_c + dp/R_p)/D_p,",
        "i.e. dp^2 (1/R_c + 1/R_p), the electric input the copper loss R_w (D_p dp/K_t)^2 plus the PMSM output, and the",
        "cylinder output F v is 0. So Table 2 determines R_c (pump column) and R_p (PMSM column) and nothing else;",
        "these are left at their values (0, as in eq. (15)):",
        "",
        *(f"- {name}: {reason}." for name, reason in NOT_DETERMINED.items()),
        "",
        *(suction_caveat(defaults, loads) if "k_ep" in NOT_DETERMINED else []),
        *fit_parameter_lines(fit, defaults),
        "",
        "By hand, the geometric means over the three loads (line drops and the electric column left out):",
        f"R_c = exp(mean ln(dp^2 / P_pump)) = {r_c:.4g} Pa s/m^3 and 1/R_c + 1/R_p = exp(mean ln(P_pmsm / dp^2)),",
        f"R_p = {r_p:.4g} Pa s/m^3: {r_c / defaults['R_c']:.3g} and {r_p / defaults['R_p']:.3g} times Table 1's, a machine that leaks",
        "almost nothing. No leakage removes the copper loss of the holding current, so the electric column stays",
        "over 1e5 times Table 2's, and Table 2's powers grow about as F while a still hold's grow as F^2: the",
        "PMSM and pump columns are matched only to the factor above.",
        "",
        "Still holds with this set (the steady state of the derived model, solved at the fitted values and checked",
        "against every equation of eq. (15) left out of the solve; the voltage is what the hold needs, with no limit):",
        "",
        "| load | voltage needed | current | " + " | ".join(stages) + " |",
        "| --- " * (len(stages) + 3) + "|",
    ]
    for load in loads:
        volts = fit.fitted.voltages[load]
        lines.append(f"| {load / 1e3:.0f} kN | {volts:.4g} V | {fit.powers[load]['electric_input'] / volts:.4g} A | "
                     + " | ".join("0 W" if n in fit.unfitted_stages else f"{fit.powers[load][n]:.4g} W" for n in stages) + " |")
    lines += [
        "",
        "The holding scenario again with the fitted parameters (labelled as such), in the closed loop with the",
        "drive's voltage limit: mean stage powers over t = 1-2 s of each 2 s run, as in the study above (not a steady",
        "state: see below):",
        "",
        "| load (fitted set) | " + " | ".join(stages) + " | piston speed at 2 s | balance residual |",
        "| --- " * (len(stages) + 3) + "|",
        *(f"| {load / 1e3:.0f} kN | " + " | ".join(f"{means[n]:.4g} W" for n in stages)
          + f" | {run.trajectory.output('v')[-1]:.3g} m/s | {run.energy.balance_residual:.1e} |"
          for load, run, means in zip(loads, refit, refit_means)),
        "",
        *(f"- {w}" for run in refit for w in run.trajectory.warnings if "holds a load F of at most" in w),
        "",
        *_why_they_differ(values, fit, loads, refit, refit_means),
        *_not_steady(stages, loads, refit, refit_means, pushed),
        "",
    ]
    return lines


def _why_they_differ(values: Mapping[str, float], fit: FitResult, loads: Sequence[float], refit: Sequence,
                     refit_means: Sequence[Mapping[str, float]]) -> list[str]:
    """The arithmetic that links the two tables: the voltage a still hold needs against the drive's limit."""
    limit = refit[0].trajectory.design.u_max
    needed = [fit.fitted.voltages[load] for load in loads]
    if all(abs(v) <= limit for v in needed):
        return ["Both tables are holds within the drive's voltage limit; they differ only by the run's start."]
    load, volts = loads[0], needed[0]
    current = fit.powers[load]["electric_input"] / volts
    lines = [
        "The two tables are different states, not two answers for one: the still hold needs "
        + ", ".join(f"{v:.0f} V at {f / 1e3:.0f} kN" for f, v in zip(loads, needed)) + f", the drive gives at most {limit:.0f} V,",
        "so the closed loop cannot hold the load and it pushes the piston back (the speeds above): the load drives",
        "the pump as a motor, and the PMSM, pump and cylinder columns are negative. A still hold is linear in the",
        f"load, so {limit:.0f} V holds a load F of at most {load / 1e3:.0f} kN x {limit:.0f} / {volts:.0f} = {load * limit / volts / 1e3:.3g} kN (the warnings).",
    ]
    if all(values.get(name, 0.0) == 0.0 for name in FRICTION):
        ratios = ", ".join(f"{v / limit:.2f} at {f / 1e3:.0f} kN" for f, v in zip(loads, needed))
        lines += [
            "With no friction in this set (B = B_m = B_p = 0) a steadily moving piston still needs the pressure F/A, so",
            f"the motor carries the holding current all the same ({current:.0f} A at {load / 1e3:.0f} kN) and the electric",
            f"input is {limit:.0f} V x {current:.0f} A = {limit * current:.4g} W instead of {volts:.0f} V x {current:.0f} A = "
            f"{volts * current:.4g} W: smaller by the voltage ratio ({ratios}).",
        ]
    return lines


def _not_steady(stages: Sequence[str], loads: Sequence[float], refit: Sequence, refit_means: Sequence[Mapping[str, float]],
                pushed: Sequence | None) -> list[str]:
    """The steady push-back solved at the voltage limit, and how far the runs are from it: the speed's trend and
    its oscillation (:func:`~ehspcs_sym.analysis.ripple.ripple` over 1-2 s), so that one sample is not read as steady."""
    from ehspcs_sym.analysis.ripple import ripple

    if not pushed or pushed[0] is None:
        return []
    limit = refit[0].trajectory.design.u_max
    trajectory = refit[0].trajectory
    wave = ripple(trajectory.t, trajectory.output("v"), trajectory.t[-1] / 2)
    speed, steady = pushed[0]
    lines = [
        "",
        f"The steady push-back itself, solved at {limit:g} V (every derivative 0 but the position's: `steady_at_voltage`",
        "in `ehspcs_sym/analysis/capability.py`; the line drops lower the pressure a little from F/A):",
        "",
        "| load (fitted set) | steady speed | " + " | ".join(stages) + " |",
        "| --- " * (len(stages) + 2) + "|",
        *(f"| {load / 1e3:.0f} kN | {p[0]:.5g} m/s | " + " | ".join(f"{p[1][n]:.4g} W" for n in stages) + " |"
          for load, p in zip(loads, pushed) if p is not None),
        "",
        f"The runs have not reached it. At {loads[0] / 1e3:.0f} kN the speed carries an oscillation of about "
        f"{wave.frequency_Hz:.2g} Hz and +-{wave.amplitude:.2g} m/s;",
        f"averaged over one period it goes from {wave.trend_start:.4g} m/s at the window's start to {wave.trend_end:.4g} m/s "
        f"at its end, still short of the steady {speed:.5g} m/s. The speed at 2 s ({wave.last:.4g} m/s) is one sample of "
        "that oscillation, not the steady",
        f"speed, and the mean over 1-2 s ({refit_means[0]['electric_input']:.4g} W electric) is not the steady "
        f"{steady['electric_input']:.4g} W.",
    ]
    return lines
