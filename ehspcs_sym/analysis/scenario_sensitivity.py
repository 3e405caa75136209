"""Sensitivities of a scenario's stage energies and efficiencies by CasADi AD.

The run is the closed-loop scenario (``simulate``); its sampled inputs are
then held fixed, so these are the *frozen-input* sensitivities: how the
stage energies of that same input history change with a parameter, without
the controller's reaction.  The plant and the stage powers are the model's
own expressions translated to CasADi (``codegen.casadi_functions.to_casadi``)
with the chosen parameters as symbols:

* ``Phi(p), Gamma(p)``: the exact zero-order-hold transition as CasADi
  expressions, ``expm`` of the augmented generator ``[[A, B], [0, 0]] h`` by
  a degree-18 Taylor polynomial on the LAPACK-balanced generator scaled by
  ``2**-k`` (``k`` and the scaling from the nominal values), then ``k``
  squarings -- the same plan as ``simulate.integrators.zero_order_hold``;
* ``x_{k+1} = Phi x_k + Gamma u_k`` over the samples (``mapaccum``), and
  each stage energy by the trapezoidal rule on the samples with the input
  held, ``E += h/2 (P(x_k, u_k) + P(x_{k+1}, u_k))``;
* ``jacobian`` of the energies and of the efficiencies (stage energy over
  the first stage's) with respect to the parameters: forward AD.

Linear models only (the transition must not depend on the state).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi
import numpy as np

from ehspcs_sym.analysis.linear import AnalysisError
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.statespace import StateSpace

_TAYLOR_DEGREE = 18


@dataclass(frozen=True)
class StageSensitivity:
    name: str
    energy_J: float
    efficiency: float
    d_energy: dict[str, float]
    d_efficiency: dict[str, float]

    normalised: dict[str, float | None]  # (theta / E) dE/d theta

    def as_json(self) -> dict:
        return {"name": self.name, "energy_J": self.energy_J, "efficiency": self.efficiency,
                "d_energy": self.d_energy, "d_efficiency": self.d_efficiency, "normalised": self.normalised}


def _expm(scaled: casadi.Function, size: int, doublings: int) -> casadi.Function:
    """``theta -> expm(M(theta) 2**doublings)`` for ``M = scaled(theta)`` of norm below 1/2:
    a Taylor polynomial, then squarings (MX, so the graph stays small)."""
    theta = casadi.MX.sym("theta", scaled.size1_in(0))
    matrix = scaled(theta)
    term = casadi.MX.eye(size)
    total = casadi.MX.eye(size)
    for order in range(1, _TAYLOR_DEGREE + 1):
        term = casadi.mtimes(term, matrix) / order
        total = total + term
    for _ in range(doublings):
        total = casadi.mtimes(total, total)
    return casadi.Function("transition", [theta], [total])


def energy_function(system: SymbolicSystem, space: StateSpace, values: dict[str, float], wrt: Sequence[str],
                    inputs: np.ndarray, h: float) -> casadi.Function:
    """``theta -> (stage energies, efficiencies)`` over the held ``inputs`` (one row per sample), from rest."""
    from ehspcs_sym.codegen.casadi_functions import to_casadi
    from ehspcs_sym.simulate.integrators import augmented_generator, balance, squaring_plan

    if not space.linear:
        raise AnalysisError("scenario energy sensitivities need a linear model (the transition must not depend on the state)")
    if not system.stage_names:
        raise AnalysisError("the model declares no [stages]: there are no stage energies")
    n, m = len(system.states), len(system.inputs)
    theta = casadi.SX.sym("theta", len(wrt))
    table = {make_symbol(p): (theta[wrt.index(p)] if p in wrt else casadi.SX(values[p])) for p in system.parameters}
    generator = casadi.SX(n + m, n + m)
    for name, (rows, cols) in (("A", (0, 0)), ("B", (0, n))):
        for (i, j), entry in space.entries[name].items():
            generator[rows + i, cols + j] = to_casadi(entry, table)
    nominal = augmented_generator(space.numeric(values))
    _, scaling = balance(nominal)
    tau, doublings = squaring_plan(nominal * scaling[None, :] / scaling[:, None], h)
    balanced = generator * casadi.DM(scaling[None, :] / scaling[:, None])
    exponential = _expm(casadi.Function("balanced", [theta], [balanced * tau]), n + m, doublings)
    x, u = casadi.SX.sym("x", n), casadi.SX.sym("u", m)
    point = {**table, **{s: x[k] for k, s in enumerate(system.state_symbols)},
             **{s: u[k] for k, s in enumerate(system.input_symbols)}}
    power = casadi.Function("stage_power", [x, u, theta], [casadi.vertcat(*(to_casadi(q, point) for q in system.stage_powers))])
    stages = len(system.stage_names)
    energy = casadi.SX.sym("E", stages)
    phi_in, gamma_in = casadi.SX.sym("Phi", n, n), casadi.SX.sym("Gamma", n, m)
    following = casadi.mtimes(phi_in, x) + casadi.mtimes(gamma_in, u)
    gained = energy + h / 2 * (power(x, u, theta) + power(following, u, theta))
    step = casadi.Function("step", [casadi.vertcat(x, energy), u, phi_in, gamma_in, theta], [casadi.vertcat(following, gained)])
    parameters = casadi.MX.sym("theta", len(wrt))
    transition = exponential(parameters) * casadi.DM(scaling[:, None] / scaling[None, :])
    run = step.mapaccum("run", inputs.shape[0] - 1)
    final = run(casadi.DM.zeros(n + stages), casadi.DM(inputs[:-1].T), transition[:n, :n], transition[:n, n:], parameters)[:, -1]
    energies = final[n:]
    efficiencies = energies / energies[0]
    return casadi.Function("stage_energies", [parameters], [energies, efficiencies, casadi.jacobian(energies, parameters),
                                                              casadi.jacobian(efficiencies, parameters)])


def scenario_sensitivities(system: SymbolicSystem, space: StateSpace, values: dict[str, float], wrt: Sequence[str],
                           inputs: np.ndarray, h: float) -> tuple[StageSensitivity, ...]:
    """Stage energies, efficiencies and their derivatives w.r.t. ``wrt`` over the held ``inputs``."""
    function = energy_function(system, space, values, wrt, inputs, h)
    energies, efficiencies, d_energies, d_efficiencies = (np.array(v) for v in function([values[p] for p in wrt]))
    result = []
    for k, name in enumerate(system.stage_names):
        energy = float(energies[k, 0])
        d_energy = {p: float(d_energies[k, j]) for j, p in enumerate(wrt)}
        result.append(StageSensitivity(
            name, energy, float(efficiencies[k, 0]), d_energy,
            {p: float(d_efficiencies[k, j]) for j, p in enumerate(wrt)},
            {p: None if energy == 0 else values[p] * d_energy[p] / energy for p in wrt},
        ))
    return tuple(result)


def run_scenario_sensitivities(system: SymbolicSystem, space: StateSpace, values: dict[str, float], wrt: Sequence[str],
                               scenario_name: str, t_end: float | None = None) -> tuple[StageSensitivity, ...]:
    """Run the closed-loop scenario at ``values``, then the frozen-input sensitivities of its stage energies."""
    from dataclasses import replace

    from ehspcs_sym.simulate.run import simulate
    from ehspcs_sym.simulate.scenarios import scenario

    chosen = scenario(scenario_name).with_options(t_end=t_end)
    valued = replace(system, graph=system.graph.with_parameter_values(dict(values)))
    run = simulate(valued, chosen)
    return scenario_sensitivities(system, space, values, wrt, run.inputs, chosen.h)
