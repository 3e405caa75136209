"""Energy transmission: stage energies, losses by component, and a closed energy balance.

Over a run, the net energy of the sources whose bonds point out of them
(``E_in``, the electric input here), that of the sources whose bonds point
into them (``E_out``, the load), the energy dissipated in every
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
time): the balance closes to rounding.  On an affine plant
(:mod:`~ehspcs_sym.simulate.affine`, ``dx/dt = A x + B u + c``) the constant is
one more variable held at 1, ``z = [x; u; 1]`` with ``M = [[A, B, c], [0, 0,
0]]``: a constant source's power ``V0 i`` is linear in ``x``, the cross term
of ``x`` and that 1, so it too is a quadratic form of ``z`` and its integral as
exact.  Summed over the run this is
``sum(Q * X)`` with ``X`` the integral of ``exp(M t) G exp(M^T t)`` and ``G``
the Gram matrix of the samples (:func:`interval_gramian`), one block
exponential for every power.  Plants advanced by the Radau IIA step have
every power integrated by that step's own quadrature on its stage values
(:mod:`ehspcs_sym.analysis.energy_states`).  On the exact hold, a stage power
that is not a quadratic form (``f(jm)**3``) is integrated alone by
Gauss-Legendre on the exact transition, the others keep the exact integral
(each stage states its method).  Each source's own power is integrated too
(:class:`SourceEnergy`), so the balance can say what each source supplied and
what each absorbed (a weight lifted is work done on its source, not a
negative supply): ``E_supplied - E_absorbed - E_R - dH = 0``, the same
identity sorted by what the sources did rather than by their bonds.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import sympy
from scipy.linalg import expm

from ehspcs_sym.analysis.power_identity import identity_terms, identity_verdict
from ehspcs_sym.analysis.stage_text import resolved_energy_J, share_note, stage_row
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError, ModelError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.lambdified import lambdified
from ehspcs_sym.power_balance import balance_powers, first_source, source_powers, sources
from ehspcs_sym.simulate.integrators import augmented_generator, balance, held_transition, squaring_plan
from ehspcs_sym.simulate.run import Trajectory


@dataclass(frozen=True)
class StageEnergy:
    """One stage's energy over the run; ``integration`` says how its power was integrated (:func:`_integrate`)."""

    name: str
    mean_power_W: float
    energy_J: float
    efficiency: float
    integration: str = "exact"


@dataclass(frozen=True)
class SourceEnergy:
    """What one source gave the system over the run.

    ``energy_J`` is the net energy it delivered into the system (its bond's
    ``e * f`` integrated, negated for a bond pointing into it): positive, it
    *supplied* that energy; negative, the system did that much work on it, which
    it *absorbed* (a weight lifted stores it as potential energy, a load pushed
    takes it).  ``outward`` says whether its bond points out of it.
    """

    name: str
    outward: bool
    energy_J: float

    @property
    def supplied(self) -> bool:
        """Whether the source supplied energy over the run (a source at exactly 0 J is read by its bond's direction)."""
        return self.energy_J > 0 or (self.energy_J == 0 and self.outward)

    def as_json(self) -> dict:
        return {"name": self.name, "bond": "out of it" if self.outward else "into it", "energy_J": self.energy_J,
                "role": "supplied" if self.supplied else "absorbed"}


@dataclass(frozen=True)
class EnergyReport:
    """The energy analysis of one run (the ``energy --json`` object).

    ``energy_in_J`` and ``energy_out_J`` are the net energies of the sources by their bonds' direction (out of the
    source, into it), as they always were; ``sources`` says what each source supplied or absorbed, and
    :attr:`energy_supplied_J` and :attr:`energy_absorbed_by_sources_J` sum them (docs/energy.md).
    """

    energy_in_J: float
    energy_out_J: float
    energy_dissipated_J: float
    stored_change_J: float
    balance_residual: float
    stages: tuple[StageEnergy, ...]
    losses: dict[str, float]
    integration: str
    sources: tuple[SourceEnergy, ...] = ()

    @property
    def energy_supplied_J(self) -> float:
        """The energy the sources supplied: the sum of every source's positive net delivery (never negative)."""
        if not self.sources:
            return max(self.energy_in_J, 0.0) + max(-self.energy_out_J, 0.0)
        return float(sum(s.energy_J for s in self.sources if s.supplied))

    @property
    def energy_absorbed_by_sources_J(self) -> float:
        """The energy the system gave the sources that took it (work done on a weight, a load), never negative."""
        if not self.sources:
            return max(-self.energy_in_J, 0.0) + max(self.energy_out_J, 0.0)
        return float(0.0 - sum(s.energy_J for s in self.sources if not s.supplied))

    @property
    def residual_of_supplied(self) -> float:
        """``(E_supplied - E_absorbed - E_R - dH) / E_supplied``: the residual of :attr:`balance_residual` relative
        to the energy supplied (the same number wherever no source takes energy through a bond out of it or gives
        it through a bond into it)."""
        numerator = self.energy_supplied_J - self.energy_absorbed_by_sources_J - self.energy_dissipated_J - self.stored_change_J
        return float(numerator / (self.energy_supplied_J or 1.0))

    def as_json(self) -> dict:
        return {
            "energy_in_J": self.energy_in_J,
            "energy_out_J": self.energy_out_J,
            "energy_dissipated_J": self.energy_dissipated_J,
            "stored_change_J": self.stored_change_J,
            "balance_residual": self.balance_residual,
            "energy_supplied_J": self.energy_supplied_J,
            "energy_absorbed_by_sources_J": self.energy_absorbed_by_sources_J,
            "balance_residual_of_supplied": self.residual_of_supplied,
            "sources": [s.as_json() for s in self.sources],
            "stages": [s.__dict__ for s in self.stages],
            "losses": dict(self.losses),
            "integration": self.integration,
        }

    def null_reasons(self) -> dict[str, str]:
        """Why a value of :meth:`as_json` is null, by its JSON path: a stage's efficiency is its share of the
        first stage's energy, which has none when that energy is 0 (a run the first stage does no work in)."""
        if not self.stages or self.stages[0].energy_J != 0:
            return {}
        return {f"stages[{k}].efficiency": "the first stage's energy is 0 J, so there is no share of it"
                for k, stage in enumerate(self.stages) if not math.isfinite(stage.efficiency)}


@dataclass(frozen=True)
class EnergyTerms:
    """The value-free side of the energy analysis of one model structure, prepared once.

    Attributes
    ----------
    powers
        Supplied, absorbed, every resistor's dissipation, every stage: the powers integrated.
    hamiltonian
        ``H`` at rows of states for a vector of parameter values (``system.parameters`` order).
    variables, parameters
        The symbols of ``z = [x; u]`` and of the parameters, in that order.
    """

    powers: tuple[sympy.Expr, ...]
    hamiltonian: Callable[[np.ndarray, Sequence[float]], np.ndarray]
    variables: tuple[sympy.Symbol, ...] = ()
    parameters: tuple[sympy.Symbol, ...] = ()
    _forms: dict = field(default_factory=dict, compare=False, repr=False)  # power index -> its QuadraticForm, made on first use
    _stage_matrices: dict = field(default_factory=dict, compare=False, repr=False)  # values -> each stage's Q (_stage_forms)

    def form(self, index: int, homogeneous: bool = False) -> "QuadraticForm":
        """Power ``index`` as a :class:`QuadraticForm` of ``z = [x; u]`` (``homogeneous``: of ``z = [x; u; 1]``,
        an affine plant's), split on first use only (the exact path needs every power's, the per-sample stage
        powers only the stages'; the Radau path's energies none)."""
        key = (index, homogeneous)
        if key not in self._forms:
            self._forms[key] = quadratic_form(self.powers[index], self.variables, self.parameters, homogeneous)
        return self._forms[key]

    @property
    def forms(self) -> tuple["QuadraticForm", ...]:
        """Every power as a :class:`QuadraticForm` (see :meth:`form`)."""
        return tuple(self.form(k) for k in range(len(self.powers)))

    @cached_property
    def power_functions(self) -> tuple[Callable, ...]:
        """Each power as a numpy function of ``(z columns, parameter vector)``, lambdified on first use only
        (the Radau and trapezoidal paths need them; the exact path never does)."""
        return tuple(lambdified([list(self.variables), list(self.parameters)], p, "numpy") for p in self.powers)


def energy_terms(system: SymbolicSystem) -> EnergyTerms:
    """The powers of :func:`analyse` and ``H`` as a numpy function of states and parameters."""
    powers = balance_powers(system)
    function = lambdified([system.state_symbols, system.parameter_symbols], system.hamiltonian, "numpy")

    def hamiltonian(states: np.ndarray, parameters: Sequence[float]) -> np.ndarray:
        values = np.asarray(function(states.T, list(parameters)), dtype=float)
        return np.broadcast_to(values, (states.shape[0],)).copy()

    variables = [*system.state_symbols, *system.input_symbols]
    return EnergyTerms(powers, hamiltonian, tuple(variables), system.parameter_symbols)


def energy_identity(system: SymbolicSystem) -> sympy.Expr:
    """``dH/dt - (P_supplied - P_absorbed) + P_R``, which is identically zero for a correct derivation."""
    return sympy.expand(sympy.Add(*identity_terms(system)))


def identity_text(system: SymbolicSystem) -> str:
    """The power identity of the derived model, for ``inspect --energy``: its terms and whether it is shown 0,
    holds numerically, or fails at a point (:func:`~ehspcs_sym.analysis.power_identity.identity_verdict`)."""
    supplied, absorbed = source_powers(system)
    lines = [
        f"H = {system.hamiltonian}",
        f"P_supplied = {sympy.Add(*supplied)}  (the sources whose bonds point out of them, whatever its sign)",
        f"P_absorbed = {sympy.Add(*absorbed)}  (the sources whose bonds point into them, whatever its sign)",
        f"P_dissipated = {sympy.Add(*system.dissipation)}",
        f"dH/dt - (P_supplied - P_absorbed - P_dissipated) {identity_verdict(system).text()}",
    ]
    lines += [f"stage {name} = {power}" for name, power in zip(system.stage_names, system.stage_powers)]
    return "\n".join(lines) + "\n"


def power_samples(system: SymbolicSystem, trajectory: Trajectory, compiled=None, terms: EnergyTerms | None = None) -> dict[str, np.ndarray]:
    """Per-sample powers for tables and plots: stages, supplied, absorbed, dissipation by component, stored energy.

    Dissipation and stored energy come from the generated C library, over all
    samples in one call each (``compiled``: a library of this structure, whose
    parameter struct is set to ``system``'s values here; built if not given).
    The stage powers are the model's ``[stages]`` expressions: ``z^T Q z`` of
    their quadratic forms (``terms``, from :func:`energy_terms` on a system of
    this structure) where the values make them one, else the generated
    ``<prefix>_balance_powers`` at every sample (one call).
    """
    if compiled is None:
        from ehspcs_sym.codegen.build import build_library

        compiled = build_library(system)
    else:
        compiled.set_parameters(**system.graph.parameter_values)
    table = np.hstack([trajectory.states, trajectory.inputs])
    stage_forms = _stage_forms(system, terms)
    if all(q is not None for q in stage_forms):
        powers = None
        dissipation = compiled.dissipation_rows(trajectory.states, trajectory.inputs)
    else:  # a stage that is not a quadratic form: every power of the balance from the C, in one call
        powers = compiled.balance_powers_rows(trajectory.states, trajectory.inputs)
        dissipation = powers[:, 2 : 2 + len(system.resistors)]
    samples = _stage_samples(system, table, stage_forms, powers)
    components = {e.name: e.component or "other" for e in system.graph.elements}
    for component in dict.fromkeys(components[r] for r in system.resistors):
        columns = [k for k, r in enumerate(system.resistors) if components[r] == component]
        samples[f"P_loss_{component}"] = dissipation[:, columns].sum(axis=1)
    samples["H"] = compiled.stored_energy_rows(trajectory.states)
    return samples


def stage_power_rows(system: SymbolicSystem, states: np.ndarray, inputs: np.ndarray, compiled,
                     terms: EnergyTerms | None = None) -> dict[str, np.ndarray]:
    """``P_<stage>`` at every row of ``states`` and ``inputs``: the stage powers of :func:`power_samples` alone
    (``compiled`` and ``terms`` as there), the same numbers at those rows, as a row's powers depend on it alone."""
    compiled.set_parameters(**system.graph.parameter_values)
    stage_forms = _stage_forms(system, terms)
    powers = None if all(q is not None for q in stage_forms) else compiled.balance_powers_rows(states, inputs)
    return _stage_samples(system, np.hstack([states, inputs]), stage_forms, powers)


def _stage_samples(system: SymbolicSystem, table: np.ndarray, stage_forms: list, powers: np.ndarray | None) -> dict[str, np.ndarray]:
    """``P_<stage>`` at the rows ``z = [x; u]`` of ``table``: ``z^T Q z`` where the stage is a quadratic form, else its
    column of the generated ``<prefix>_balance_powers`` (``powers``: sources, every R, every stage, at those rows)."""
    first = 2 + len(system.resistors)
    return {f"P_{name}": np.sum((table @ q) * table, axis=1) if q is not None else powers[:, first + k]
            for k, (name, q) in enumerate(zip(system.stage_names, stage_forms))}


def _stage_forms(system: SymbolicSystem, terms: EnergyTerms | None) -> list[np.ndarray | None]:
    """``Q`` of each stage power at ``system``'s values (None where it is not a quadratic form there, or no terms),
    found once per value set and kept in ``terms`` (read-only: a report asks 44 times for 6 value sets)."""
    if terms is None:
        return [None] * len(system.stage_powers)
    key = tuple(sorted(system.graph.parameter_values.items()))
    if key not in terms._stage_matrices:
        first = 2 + len(system.resistors)
        forms = [terms.form(k) for k in range(first, first + len(system.stage_powers))]
        parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
        values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()}
        matrices = [form.at(parameters, values) for form in forms]
        for q in matrices:
            if q is not None:
                q.setflags(write=False)
        terms._stage_matrices[key] = matrices
    return list(terms._stage_matrices[key])


@dataclass(frozen=True)
class QuadraticForm:
    """A power split as ``P = z^T Q z + rest`` with ``Q``'s entries functions of the parameters.

    ``rest`` holds the terms that are not quadratic in ``z = [x; u]`` (zero for a
    linear model's powers); ``P`` is a quadratic form for given values when
    ``rest`` vanishes at them.  A homogeneous form (:func:`quadratic_form`) is one
    of ``z = [x; u; 1]``: ``size`` counts the 1.
    """

    size: int
    cells: tuple[tuple[int, int], ...]
    coefficients: Callable[..., list]
    rest: sympy.Expr
    expressions: tuple[sympy.Expr, ...] = ()

    def at(self, parameters: Sequence[float], values: dict) -> np.ndarray | None:
        """``Q`` (symmetric) for the parameter vector, or None if ``rest`` does not vanish there.

        A coefficient whose Python float arithmetic overflows (``B_m/I_m**2`` at ``I_m = 1e200``: ``I_m**2``
        raises) is evaluated in IEEE doubles, as the generated C does (``B_m/inf = 0``, the true 1e-400
        rounded); one that is then not finite (``I_m**2 B_m`` beyond a double, ``inf - inf``) is refused in
        one line (:class:`~ehspcs_sym.errors.ModelError`), never integrated.
        """
        if self.rest != 0 and self.rest.xreplace(values) != 0:
            return None
        try:
            coefficients = [float(c) for c in self.coefficients(*parameters)]
        except (OverflowError, ZeroDivisionError):
            try:
                with np.errstate(all="ignore"):
                    coefficients = [float(c) for c in self.coefficients(*map(np.float64, parameters))]
            except (OverflowError, ZeroDivisionError):  # math.exp of a double beyond 709
                coefficients = [math.inf] * len(self.cells)
        q = np.zeros((self.size, self.size))
        for (a, b), c, expression in zip(self.cells, coefficients, self.expressions or (None,) * len(self.cells)):
            if not math.isfinite(c):
                shown = "" if expression is None else f" {str(expression)[:60]}"
                raise ModelError(f"a power's coefficient{shown} is {c} at these parameter values (beyond a double): "
                                 f"its energy cannot be integrated; bring the values nearer 1")
            q[a, b] += c / 2
            q[b, a] += c / 2
        return q


def quadratic_form(expression: sympy.Expr, variables: Sequence[sympy.Symbol], parameters: Sequence[sympy.Symbol],
                   homogeneous: bool = False) -> QuadraticForm:
    """Split ``expression`` into its part quadratic in ``variables`` (coefficients in ``parameters``) and the rest.

    ``homogeneous``: in ``variables`` and one more held at 1 (index ``len(variables)``), so that a term of degree 1
    (``V0 i``) is a cross term with the 1 and a constant term the 1's square: every polynomial of degree at most 2.
    """
    index = {v: i for i, v in enumerate(variables)}
    unit = len(variables)
    cells: dict[tuple[int, int], sympy.Expr] = {}
    rest = []
    for term in sympy.Add.make_args(sympy.expand(expression)):
        powers = term.as_powers_dict()
        factors = [(v, powers[v]) for v in index if v in powers]
        degree = sum(p for _, p in factors) if all(p.is_Integer and p > 0 for _, p in factors) else 0
        coefficient = term / sympy.Mul(*(v**p for v, p in factors)) if factors else term
        if not (degree == 2 or homogeneous and degree < 2 and (degree or not factors)) or coefficient.has(*variables):
            rest.append(term)
            continue
        cell = tuple(sorted(index[v] for v, p in factors for _ in range(int(p)))) + (unit,) * (2 - degree)
        cells[cell] = cells.get(cell, sympy.Integer(0)) + coefficient
    function = lambdified(list(parameters), list(cells.values()), "math")
    return QuadraticForm(len(variables) + homogeneous, tuple(cells), function, sympy.Add(*rest), tuple(cells.values()))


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


def interval_gramian(generator: np.ndarray, gram: np.ndarray, h: float) -> np.ndarray:
    """``X = integral_0^h exp(M t) G exp(M^T t) dt``, the dual of :func:`interval_weights`.

    With ``G = sum_k z_k z_k^T`` over the intervals' starting points,
    ``sum_k z_k^T W_Q z_k = sum(Q * X)`` for every quadratic form ``Q``: one
    block exponential serves all the powers.  Van Loan on the balanced
    generator, ``exp([[-M, G], [0, M^T]] tau)``, then ``X(2 tau) = X(tau) +
    Phi X(tau) Phi^T`` up to ``h``, as :func:`interval_weights`.  A stack of
    matrices ``gram`` (shape ``(m, n, n)``) gives the stack of their ``X``, one
    block exponential each, in one call.
    """
    balanced, scaling = balance(generator)
    n = generator.shape[0]
    tau, doublings = squaring_plan(balanced, h)
    base = expm(balanced * tau)
    outer = np.outer(scaling, scaling)
    block = np.zeros((*np.shape(gram)[:-2], 2 * n, 2 * n))
    block[..., :n, :n], block[..., :n, n:], block[..., n:, n:] = -balanced, gram / outer, balanced.T
    x = base @ expm(block * tau)[..., :n, n:]
    phi = base
    for _ in range(doublings):
        x = x + phi @ x @ phi.T
        phi = phi @ phi
    return (x + np.swapaxes(x, -1, -2)) / 2 * outer  # back to z, exactly (powers of two)


def analyse(system: SymbolicSystem, trajectory: Trajectory, numeric, terms: EnergyTerms | None = None,
            compiled=None) -> EnergyReport:
    """Stage energies, losses and the energy balance of a simulated run.

    ``numeric``: the run's matrices, which only the exact hold's energies read
    (None will do for a Radau or trapezoidal run).  ``terms`` (from
    :func:`energy_terms` on a system of the same structure) saves the
    symbolic work, ``compiled`` (a library of this structure) the loading of
    the library for the Radau replay; the values are always ``system``'s.

    Raises
    ------
    EhspcsError
        For a model without a source (no energy enters).
    """
    supplied, absorbed = source_powers(system)
    if not supplied and not absorbed:
        raise EhspcsError(f"{system.graph.source}: the model has no source, so no energy enters or leaves it")
    terms = terms or energy_terms(system)
    resistors = system.resistors
    components = {e.name: e.component or "other" for e in system.graph.elements}
    energies, methods = _integrate(system, trajectory, numeric, terms, compiled)
    balance = list(dict.fromkeys(methods[: 2 + len(resistors)]))  # one method on a linear or a Radau run
    integration = "+".join(balance)  # a stage may have its own (StageEnergy.integration)
    e_in, e_out, dissipated = energies[0], energies[1], energies[2 : 2 + len(resistors)]
    stage_energies = energies[2 + len(resistors) : first_source(system)]
    own = sources(system)
    source_energies = tuple(SourceEnergy(s.name, s.outward, float(e if s.outward else -e))
                            for s, e in zip(own, energies[first_source(system):]))
    parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
    h_values = terms.hamiltonian(trajectory.states[[0, -1]], parameters)
    stored_change = float(h_values[1] - h_values[0])
    e_diss = float(np.sum(dissipated))
    scale = abs(e_in) if e_in else 1.0
    losses: dict[str, float] = {}
    for name, energy in zip(resistors, dissipated):
        losses[components[name]] = losses.get(components[name], 0.0) + float(energy)
    duration = trajectory.t[-1] - trajectory.t[0]
    reference = stage_energies[0] if len(stage_energies) else e_in
    stages = tuple(
        StageEnergy(name, float(energy) / duration, float(energy), float(energy) / reference if reference else float("nan"), method)
        for name, energy, method in zip(system.stage_names, stage_energies, methods[2 + len(resistors):])
    )
    return EnergyReport(
        energy_in_J=float(e_in), energy_out_J=float(e_out), energy_dissipated_J=e_diss, stored_change_J=stored_change,
        balance_residual=float((e_in - e_out - e_diss - stored_change) / scale), stages=stages, losses=losses,
        integration=integration, sources=source_energies,
    )


def markdown(report: EnergyReport, trajectory: Trajectory, system: SymbolicSystem | None = None) -> str:
    """A Markdown summary of one run's energy analysis (``system``, the run's model: its load's unit, or that it
    has no load input, and its position's unit for the step; without it the load is in newtons and the position in
    metres, as the built-in models')."""
    from ehspcs_sym.analysis.rod_force import drive_units

    s = trajectory.scenario
    first = report.stages[0].name if report.stages else None
    lines = [
        f"### {s.name}: {s.described(drive_units(system).position)}, {_load_words(s.load, system)}, {trajectory.design.kind} control, {s.t_end:g} s",
        "",
        *([f"| stage | mean power [W] | energy [J] | share of the first stage ({first}) |",
           "| --- | --- | --- | --- |",
           *(stage_row(st, resolved_energy_J(report)) for st in report.stages)]
          if report.stages else ["The model declares no [stages]: no stage energies."]),
        *share_note(report, _load_acts(s.load, system, report)),
        "",
        "| losses by component | energy [J] |",
        "| --- | --- |",
        *(f"| {name} | {energy:.6g} |" for name, energy in report.losses.items()),
        "",
        balance_line(report),
        *_balance_note(report, system),
        "",
    ]
    return "\n".join(lines)


def _load_words(load: float, system: SymbolicSystem | None) -> str:
    """The scenario's load as the header says it: in the unit of the model's input F, or that it has none."""
    load = load + 0.0  # --load -0 is no load: "0 N", not "-0 N"
    if system is None:
        return f"load {load:g} N"
    if "F" not in system.inputs:
        return "no load input F"
    from ehspcs_sym.analysis.rod_force import load_units

    return f"load F {load:g} {load_units(system)[0]}"


def _load_acts(load: float, system: SymbolicSystem | None, report: EnergyReport) -> bool:
    """Whether the load drove the machine: a load input F (the built-in models' without ``system``), a load
    that is not 0, and F's source supplied energy over the run (an opposing load that absorbed the machine's
    work drove nothing: a stage negative by its own definition is then only negative on balance)."""
    if load == 0 or (system is not None and "F" not in system.inputs):
        return False
    if system is None:
        return True
    sources = {e.name for e in system.graph.elements if e.kind.is_source and e.input == "F"}
    return any(s.energy_J > 0 for s in report.sources if s.name in sources)


def balance_line(report: EnergyReport) -> str:
    """The balance in words: the energy each source supplied (``E_in``), what the sources that took energy absorbed
    (``E_absorbed``, each by name), the dissipation, the change of the stored energy, and the residual."""
    supplied = [s for s in report.sources if s.supplied]
    absorbed = [s for s in report.sources if not s.supplied]
    def named(items, sign):
        return f" ({', '.join(f'{s.name} {sign * s.energy_J:.9g} J' for s in items)})" if items else ""
    return (
        f"Balance: E_in {report.energy_supplied_J:.9g} J supplied{named(supplied, 1)} - E_absorbed "
        f"{report.energy_absorbed_by_sources_J:.9g} J absorbed by sources{named(absorbed, -1)} - E_R "
        f"{report.energy_dissipated_J:.9g} J dissipated - dH {report.stored_change_J:.6g} J stored = residual "
        f"{report.residual_of_supplied:.2e} of E_in ({report.integration} integration"
        + "".join(f"; stage {st.name}: {st.integration}" for st in report.stages if st.integration != report.integration) + ")."
    )


def _balance_note(report: EnergyReport, system: SymbolicSystem | None = None) -> list[str]:
    """Where a source took energy, or gave it through a bond into it, what the balance's terms are and how they
    differ from ``energy_in_J``/``energy_out_J`` (which net the sources by their bonds' direction); each source that
    took energy is said as what it is in ``system`` (:func:`source_words`)."""
    taken = [s.name for s in report.sources if not s.supplied and s.energy_J < 0]
    crossed = [s for s in report.sources if s.supplied != s.outward]
    if not taken and not crossed:
        return []
    lines = [""]
    if taken:
        named = ", ".join(f"{name} ({source_words(system, name)})" if system is not None else name for name in taken)
        lines.append(f"E_absorbed is the energy the system delivered to {named}, work done on "
                     f"{'it' if len(taken) == 1 else 'them'}: it leaves the model there (what the source stands for "
                     "keeps it or loses it), not a negative supply, and in neither E_R nor dH.")
    if crossed:
        lines.append(f"By the bonds' direction the sources net {report.energy_in_J:.9g} J out of them (JSON energy_in_J) "
                     f"and {report.energy_out_J:.9g} J into them (energy_out_J): {', '.join(s.name for s in crossed)} "
                     f"gave or took energy against the direction of "
                     f"{'its bond' if len(crossed) == 1 else 'their bonds'}.")
    return lines


def source_words(system: SymbolicSystem, name: str) -> str:
    """What the source ``name`` is, from its element: ``"an effort source of constant value p_T = 200000 Pa"`` or
    ``"an effort source driven by the input F"`` (a flow source likewise)."""
    element = system.graph.element.get(name)
    if element is None:
        return "a source"
    kind = "an effort source" if element.kind.value == "Se" else "a flow source"
    if element.input is not None:
        return f"{kind} driven by the input {element.input}"
    if element.value is None:
        return kind
    value = element.value
    number = value.subs({make_symbol(n): v for n, v in system.graph.parameter_values.items()})
    shown = f"{float(number):.6g}" if number.is_number else str(number)
    parameter = next((p for p in system.graph.parameters if p.symbol == value), None)
    if parameter is not None and parameter.unit is not None:  # one parameter: its value in SI, with that unit
        from ehspcs_sym.units import parse_unit_text

        shown += f" {parse_unit_text(parameter.unit).si}"
    return f"{kind} of constant value {value}" + (f" = {shown}" if str(value) != shown else "")


def samples_csv(trajectory: Trajectory, samples: dict, energies: dict | None = None) -> str:
    """Per-sample powers and energies: header ``t, P_<stage>..., P_loss_<component>..., H`` then, with ``energies``
    (:func:`~ehspcs_sym.analysis.energy_samples.energy_columns`), ``E_<stage>..., E_loss_<component>...``.

    Row ``k``'s powers are at ``t_k`` with the input held from ``t_k`` (the right limit at an input jump); its
    energies are the integrals over ``[t_k, t_k+1)``, 0 on the last row, so they sum to the run's totals."""
    columns = {**samples, **(energies or {})}
    names = list(columns)
    rows = np.column_stack([trajectory.t, *(columns[n] for n in names)])
    lines = [",".join(["t", *names])] + [",".join(repr(float(v)) for v in row) for row in rows]
    return "\n".join(lines) + "\n"


def _evaluate(expression: sympy.Expr | Callable, variables, system: SymbolicSystem, rows: np.ndarray) -> np.ndarray:
    """``expression`` at every row of ``rows`` (columns in the order of ``variables``), vectorised; an expression
    already lambdified (:attr:`EnergyTerms.power_functions`) is called as it is."""
    function = lambdified([variables, system.parameter_symbols], expression, "numpy") if isinstance(expression, sympy.Basic) else expression
    parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
    return np.broadcast_to(np.asarray(function(rows.T, parameters), dtype=float), (rows.shape[0],)).copy()


GAUSS_NODES = (0.5 - 15**0.5 / 10, 0.5, 0.5 + 15**0.5 / 10)
GAUSS_WEIGHTS = (5 / 18, 8 / 18, 5 / 18)
MAX_GAUSS_PIECES = 8
"""Most equal pieces of a sample interval for :func:`_gauss_energies` (``|M| h / 2`` of them, at least one)."""


def held_forms(system, trajectory: Trajectory, numeric, terms: EnergyTerms) -> tuple[list, np.ndarray, np.ndarray]:
    """What the exact hold integrates on: ``(forms, z, generator)``.

    ``forms[j]``: ``Q`` of power ``j`` of ``terms`` at ``system``'s values (None where it is not a quadratic form
    there); ``z``: row ``k`` the start ``[x_k; u_k]`` of interval ``[t_k, t_k+1)`` (``[x_k; u_k; 1]`` on an affine
    plant), the input held over it; ``generator``: ``M`` of ``dz/dt = M z`` on every interval.
    """
    constants = trajectory.constants
    affine = constants is not None  # then z = [x; u; 1] and M = [[A, B, c], [0, 0, 0]]
    all_forms = [terms.form(k, affine) for k in range(len(terms.powers))]
    nonlinear = any(form.rest != 0 for form in all_forms)  # only then are the values needed as sympy numbers
    values = {make_symbol(k): sympy.Float(v) for k, v in system.graph.parameter_values.items()} if nonlinear else {}
    parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
    forms = [form.at(parameters, values) for form in all_forms]
    z = np.hstack([trajectory.states, trajectory.inputs, np.ones((len(trajectory.t), int(affine)))])[:-1]  # interval k: row k
    generator = augmented_generator(numeric, constants.rates if affine else None)
    return forms, z, generator


def _integrate(system, trajectory: Trajectory, numeric, terms: EnergyTerms, compiled=None) -> tuple[np.ndarray, list[str]]:
    """The integral of each power over the run and the method of each (``exact``, ``gauss-legendre``, ``radau``).

    On the exact hold every power that is a quadratic form at these values is
    integrated exactly (:func:`interval_gramian`); one that is not (a stage
    ``f(jm)**3`` or ``abs(...)``; the balance's own powers always are one on a
    linear model) by Gauss-Legendre on the exact transition
    (:func:`_gauss_energies`), so adding such a stage changes no other number.
    """
    h = trajectory.scenario.h
    if trajectory.integrator == "zoh":  # the exact path needs every power as a quadratic form at these values
        forms, z, generator = held_forms(system, trajectory, numeric, terms)
        gramian = interval_gramian(generator, z.T @ z, h)  # one block exponential for every power
        energies = np.array([float(np.sum(q * gramian)) if q is not None else np.nan for q in forms])
        others = [k for k, q in enumerate(forms) if q is None]
        if others:
            energies[others] = _gauss_energies(system, z, generator, [terms.power_functions[k] for k in others], h)
        return energies, ["exact" if q is not None else "gauss-legendre" for q in forms]
    if trajectory.integrator == "radau":  # every power by the Radau step's own quadrature (energy_states.py)
        from ehspcs_sym.analysis.energy_states import logged_energies, radau_energies

        logged = logged_energies(system, trajectory, len(terms.powers))
        if logged is None:  # integrated by the loop on the stages it took: no second pass
            logged = radau_energies(system, trajectory, terms.power_functions, compiled)
        return logged, ["radau"] * len(terms.powers)
    variables = [*system.state_symbols, *system.input_symbols]
    rows = np.hstack([trajectory.states, trajectory.inputs])
    return (np.array([np.trapezoid(_evaluate(p, variables, system, rows), dx=h) for p in terms.powers]),
            ["trapezoid"] * len(terms.powers))


def _gauss_energies(system, z: np.ndarray, generator: np.ndarray, functions: Sequence[Callable], h: float,
                    per_sample: bool = False) -> np.ndarray:
    """The integrals of ``functions`` (powers as numpy functions of ``(z columns, parameters)``) over the run.

    Each interval ``[t_k, t_k + h)`` is cut into ``p`` equal pieces (``|M| h / 2``
    after balancing, at most :data:`MAX_GAUSS_PIECES`), and each piece is
    integrated by three-point Gauss-Legendre (exact for a polynomial of degree
    5 in t) at the states the exact transition gives there,
    ``z(t_k + s) = exp(M s) z_k`` with the input held (``M``: ``generator``, an
    affine plant's with the 1 as the last entry of ``z``, which the powers do not take).

    ``per_sample``: the integral over each interval instead, shape ``(len(z), len(functions))``, the same
    nodes and weights (its columns sum to the totals to rounding).
    """
    width = len(system.states) + len(system.inputs)
    balanced, _ = balance(generator)
    pieces = int(min(MAX_GAUSS_PIECES, max(1, np.ceil(float(np.abs(balanced).sum(axis=1).max()) * h / 2))))
    parameters = list(map(system.graph.parameter_values.__getitem__, system.parameters))
    totals = np.zeros((len(z), len(functions)) if per_sample else len(functions))
    for piece in range(pieces):
        for node, weight in zip(GAUSS_NODES, GAUSS_WEIGHTS):
            rows = (z @ held_transition(generator, (piece + node) * h / pieces).T)[:, :width]
            for j, function in enumerate(functions):
                values = np.broadcast_to(np.asarray(function(rows.T, parameters), dtype=float), (rows.shape[0],))
                if per_sample:
                    totals[:, j] += weight * h / pieces * values
                else:
                    totals[j] += weight * h / pieces * float(np.sum(values))
    return totals
