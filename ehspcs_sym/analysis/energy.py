"""Energy transmission: stage energies, losses by component, and a closed energy balance.

Over a run, the energy supplied by the sources whose bonds point out of them
(``E_in``, the electric input here), the energy taken by the sources whose
bonds point into them (``E_out``, the load), the energy dissipated in every
R (grouped by the component it belongs to) and the change of the stored
energy ``H`` must satisfy

    E_in - E_out - E_dissipated - (H(t_end) - H(t_0)) = 0,

the time integral of the bond graph's power identity ``dH/dt = P_sources -
P_R`` (which :func:`energy_identity` states symbolically).  For a linear
plant advanced by its exact zero-order-hold transition every power is a
quadratic form ``z^T Q z`` of ``z = [x; u]`` with ``dz/dt = M z`` on each
interval, so its integral over an interval is ``z_k^T W z_k`` with ``W =
integral of exp(M^T t) Q exp(M t)`` (Van Loan's block exponential, over a
step small enough to be well conditioned, then doubled up to the sample
time): the balance closes to rounding.  Other plants fall back to the
trapezoidal rule on the samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy
from scipy.linalg import expm

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.simulate.integrators import augmented_generator, balance, squaring_plan
from ehspcs_sym.simulate.run import Trajectory


@dataclass(frozen=True)
class StageEnergy:
    name: str
    mean_power_W: float
    energy_J: float
    efficiency: float


@dataclass(frozen=True)
class EnergyReport:
    """The energy analysis of one run (the ``energy --json`` object)."""

    energy_in_J: float
    energy_out_J: float
    energy_dissipated_J: float
    stored_change_J: float
    balance_residual: float
    stages: tuple[StageEnergy, ...]
    losses: dict[str, float]
    integration: str

    def as_json(self) -> dict:
        return {
            "energy_in_J": self.energy_in_J,
            "energy_out_J": self.energy_out_J,
            "energy_dissipated_J": self.energy_dissipated_J,
            "stored_change_J": self.stored_change_J,
            "balance_residual": self.balance_residual,
            "stages": [s.__dict__ for s in self.stages],
            "losses": dict(self.losses),
            "integration": self.integration,
        }


def source_powers(system: SymbolicSystem) -> tuple[list[sympy.Expr], list[sympy.Expr]]:
    """Powers of the supplying sources (bond out of the source) and of the absorbing ones (bond into it)."""
    supplied, absorbed = [], []
    for element in system.graph.elements:
        if element.kind.is_source:
            (bond,) = system.graph.bonds_of[element.name]
            power = system.efforts[bond.index] * system.flows[bond.index]
            (supplied if bond.tail == element.name else absorbed).append(power)
    return supplied, absorbed


def energy_identity(system: SymbolicSystem) -> sympy.Expr:
    """``dH/dt - (P_supplied - P_absorbed) + P_R``, which is identically zero for a correct derivation."""
    supplied, absorbed = source_powers(system)
    rate = sympy.Add(*(system.hamiltonian.diff(s.symbol) * f for s, f in zip(system.states, system.rhs)))
    return sympy.expand(rate - sympy.Add(*supplied) + sympy.Add(*absorbed) + sympy.Add(*system.dissipation))


def identity_text(system: SymbolicSystem) -> str:
    """The power identity of the derived model, for ``inspect --energy``."""
    supplied, absorbed = source_powers(system)
    lines = [
        f"H = {system.hamiltonian}",
        f"P_supplied = {sympy.Add(*supplied)}",
        f"P_absorbed = {sympy.Add(*absorbed)}",
        f"P_dissipated = {sympy.Add(*system.dissipation)}",
        "dH/dt - (P_supplied - P_absorbed - P_dissipated) simplifies to "
        f"{sympy.simplify(energy_identity(system))}",
    ]
    lines += [f"stage {name} = {power}" for name, power in zip(system.stage_names, system.stage_powers)]
    return "\n".join(lines) + "\n"


def power_samples(system: SymbolicSystem, trajectory: Trajectory) -> dict[str, np.ndarray]:
    """Per-sample powers for tables and plots: stages, supplied, absorbed, dissipation by component, stored energy.

    Bond powers and dissipation come from the generated C library; the stage
    powers from the model's ``[stages]`` expressions.
    """
    from ehspcs_sym.codegen.build import build_library

    compiled = build_library(system)
    rows = list(zip(trajectory.states, trajectory.inputs))
    dissipation = np.array([compiled.dissipation(x, u) for x, u in rows]).reshape(len(rows), -1)
    variables = [*system.state_symbols, *system.input_symbols]
    table = np.hstack([trajectory.states, trajectory.inputs])
    samples: dict[str, np.ndarray] = {}
    for name, power in zip(system.stage_names, system.stage_powers):
        samples[f"P_{name}"] = _evaluate(power, variables, system, table)
    components = {e.name: e.component or "other" for e in system.graph.elements}
    for component in dict.fromkeys(components[r] for r in system.resistors):
        columns = [k for k, r in enumerate(system.resistors) if components[r] == component]
        samples[f"P_loss_{component}"] = dissipation[:, columns].sum(axis=1)
    samples["H"] = np.array([compiled.stored_energy(x) for x in trajectory.states])
    return samples


def _quadratic_form(expression: sympy.Expr, variables: Sequence[sympy.Symbol], values: dict) -> np.ndarray | None:
    """``Q`` with ``expression = z^T Q z`` (numeric), or None if the expression is not a quadratic form."""
    n = len(variables)
    q = np.zeros((n, n))
    index = {v: i for i, v in enumerate(variables)}
    expanded = sympy.expand(expression.xreplace(values))
    for term in sympy.Add.make_args(expanded):
        powers = term.as_powers_dict()
        factors = [(v, int(powers[v])) for v in index if v in powers]
        coefficient = term.xreplace({v: 1 for v, _ in factors})
        if sum(p for _, p in factors) != 2 or coefficient.free_symbols:
            if term != 0:
                return None
            continue
        if len(factors) == 1:
            (v, _), = factors
            q[index[v], index[v]] += float(coefficient)
        else:
            (a, _), (b, _) = factors
            q[index[a], index[b]] += float(coefficient) / 2
            q[index[b], index[a]] += float(coefficient) / 2
    return q


def interval_weights(generator: np.ndarray, forms: Sequence[np.ndarray], h: float) -> list[np.ndarray]:
    """``W = integral_0^h exp(M^T t) Q exp(M t) dt`` for each ``Q``: Van Loan on ``h/2^k``, then doubling.

    On the balanced generator (as :func:`~ehspcs_sym.simulate.integrators.zero_order_hold`)
    and a step ``tau = h/2^k`` with ``|M| tau <= 1/2`` the block exponential is well
    conditioned; ``W(2 tau) = W(tau) + Phi(tau)^T W(tau) Phi(tau)`` then reaches ``h``
    on the very sequence of ``Phi`` that the transition squares.
    """
    balanced, scaling = balance(generator)
    n = generator.shape[0]
    tau, doublings = squaring_plan(balanced, h)
    base = expm(balanced * tau)
    weights = []
    for q in forms:
        block = np.zeros((2 * n, 2 * n))
        block[:n, :n], block[:n, n:], block[n:, n:] = -balanced.T, q * np.outer(scaling, scaling), balanced
        w = base.T @ expm(block * tau)[:n, n:]
        phi = base
        for _ in range(doublings):
            w = w + phi.T @ w @ phi
            phi = phi @ phi
        weights.append((w + w.T) / 2 / np.outer(scaling, scaling))  # back to z, exactly (powers of two)
    return weights


def analyse(system: SymbolicSystem, trajectory: Trajectory, numeric) -> EnergyReport:
    """Stage energies, losses and the energy balance of a simulated run.

    Raises
    ------
    EhspcsError
        For a model without a source (no energy enters).
    """
    supplied, absorbed = source_powers(system)
    if not supplied and not absorbed:
        raise EhspcsError(f"{system.graph.source}: the model has no source, so no energy enters or leaves it")
    resistors = system.resistors
    components = {e.name: e.component or "other" for e in system.graph.elements}
    powers = [sympy.Add(*supplied), sympy.Add(*absorbed), *system.dissipation, *system.stage_powers]
    energies, integration = _integrate(system, trajectory, numeric, powers)
    e_in, e_out, dissipated = energies[0], energies[1], energies[2 : 2 + len(resistors)]
    stage_energies = energies[2 + len(resistors) :]
    h_values = _hamiltonian(system, trajectory.states[[0, -1]])
    stored_change = float(h_values[1] - h_values[0])
    e_diss = float(np.sum(dissipated))
    scale = abs(e_in) if e_in else 1.0
    losses: dict[str, float] = {}
    for name, energy in zip(resistors, dissipated):
        losses[components[name]] = losses.get(components[name], 0.0) + float(energy)
    duration = trajectory.t[-1] - trajectory.t[0]
    reference = stage_energies[0] if len(stage_energies) else e_in
    stages = tuple(
        StageEnergy(name, float(energy) / duration, float(energy), float(energy) / reference if reference else float("nan"))
        for name, energy in zip(system.stage_names, stage_energies)
    )
    return EnergyReport(
        energy_in_J=float(e_in), energy_out_J=float(e_out), energy_dissipated_J=e_diss, stored_change_J=stored_change,
        balance_residual=float((e_in - e_out - e_diss - stored_change) / scale), stages=stages, losses=losses,
        integration=integration,
    )


def markdown(report: EnergyReport, trajectory: Trajectory) -> str:
    """A Markdown summary of one run's energy analysis."""
    s = trajectory.scenario
    lines = [
        f"### {s.name}: {s.doc}, load {s.load:g} N, {trajectory.design.kind} control, {s.t_end:g} s",
        "",
        "| stage | mean power [W] | energy [J] | share of the electric input |",
        "| --- | --- | --- | --- |",
        *(f"| {st.name} | {st.mean_power_W:.6g} | {st.energy_J:.6g} | {100 * st.efficiency:.3g} % |" for st in report.stages),
        "",
        "| losses by component | energy [J] |",
        "| --- | --- |",
        *(f"| {name} | {energy:.6g} |" for name, energy in report.losses.items()),
        "",
        f"Balance: E_in {report.energy_in_J:.9g} J - E_out {report.energy_out_J:.9g} J - E_R {report.energy_dissipated_J:.9g} J "
        f"- dH {report.stored_change_J:.6g} J = residual {report.balance_residual:.2e} of E_in ({report.integration} integration).",
        "",
    ]
    return "\n".join(lines)


def samples_csv(trajectory: Trajectory, samples: dict) -> str:
    """Per-sample powers: header ``t, P_<stage>..., P_loss_<component>..., H``."""
    names = list(samples)
    rows = np.column_stack([trajectory.t, *(samples[n] for n in names)])
    lines = [",".join(["t", *names])] + [",".join(repr(float(v)) for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def _evaluate(expression: sympy.Expr, variables, system: SymbolicSystem, rows: np.ndarray) -> np.ndarray:
    """``expression`` at every row of ``rows`` (columns in the order of ``variables``), vectorised."""
    function = sympy.lambdify([variables, system.parameter_symbols], expression, "numpy")
    parameters = [system.graph.parameter_values[n] for n in system.parameters]
    return np.broadcast_to(np.asarray(function(rows.T, parameters), dtype=float), (rows.shape[0],)).copy()


def _hamiltonian(system: SymbolicSystem, states: np.ndarray) -> np.ndarray:
    return _evaluate(system.hamiltonian, system.state_symbols, system, states)


def _integrate(system, trajectory: Trajectory, numeric, powers) -> tuple[np.ndarray, str]:
    """The integral of each power over the run: exact per interval when possible, else trapezoidal."""
    variables = [*system.state_symbols, *system.input_symbols]
    values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()}
    z = np.hstack([trajectory.states, trajectory.inputs])[:-1]  # interval k starts at row k
    forms = [_quadratic_form(p, variables, values) for p in powers]
    h = trajectory.scenario.h
    if trajectory.integrator == "zoh" and all(f is not None for f in forms):
        weights = interval_weights(augmented_generator(numeric), forms, h)
        return np.array([np.einsum("ki,ij,kj->", z, w, z) for w in weights]), "exact"
    rows = np.hstack([trajectory.states, trajectory.inputs])
    return np.array([np.trapezoid(_evaluate(p, variables, system, rows), dx=h) for p in powers]), "trapezoid"
