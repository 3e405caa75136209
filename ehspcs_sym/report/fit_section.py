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


def fitted_section(system, fit: FitResult, table2: Mapping[float, Mapping[str, float]], refit: Sequence,
                   refit_means: Sequence[Mapping[str, float]]) -> list[str]:
    """The section's lines: the fit, what Table 2 determines, the still holds of the fitted set, and the
    closed-loop holds of the same set (``refit``: the runs; ``refit_means``: their stage powers over 1-2 s)."""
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
        "drive's voltage limit: mean stage powers over 1-2 s of each 2 s run, as in the study above:",
        "",
        "| load (fitted set) | " + " | ".join(stages) + " | piston speed at 2 s | balance residual |",
        "| --- " * (len(stages) + 3) + "|",
        *(f"| {load / 1e3:.0f} kN | " + " | ".join(f"{means[n]:.4g} W" for n in stages)
          + f" | {run.trajectory.output('v')[-1]:.3g} m/s | {run.energy.balance_residual:.1e} |"
          for load, run, means in zip(loads, refit, refit_means)),
        "",
        *(f"- {w}" for run in refit for w in run.trajectory.warnings if "holds at most" in w),
        "",
        *_why_they_differ(values, fit, loads, refit, refit_means),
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
        f"load, so {limit:.0f} V holds at most {load / 1e3:.0f} kN x {limit:.0f} / {volts:.0f} = {load * limit / volts / 1e3:.3g} kN (the warnings).",
    ]
    if all(values.get(name, 0.0) == 0.0 for name in FRICTION):
        ratios = ", ".join(f"{v / limit:.2f} at {f / 1e3:.0f} kN" for f, v in zip(loads, needed))
        lines += [
            "With no friction in this set (B = B_m = B_p = 0) a steadily moving piston still needs the pressure F/A, so",
            f"the motor carries the holding current all the same ({current:.0f} A at {load / 1e3:.0f} kN) and the electric",
            f"input is {limit:.0f} V x {current:.0f} A = {limit * current:.4g} W instead of {volts:.0f} V x {current:.0f} A = "
            f"{volts * current:.4g} W: smaller by the voltage ratio ({ratios}).",
            f"The run's mean over 1-2 s is {refit_means[0]['electric_input']:.4g} W at {load / 1e3:.0f} kN: the piston is",
            "still speeding up towards that steady push-back (the line drops lower the pressure a little).",
        ]
    return lines
