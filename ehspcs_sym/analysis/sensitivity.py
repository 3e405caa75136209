"""Sensitivities to parameters: linear quantities from the symbolic Jacobian, scenario energies by CasADi AD.

For a parameter ``theta`` the symbolic entries of ``A, B, C, D`` are
differentiated exactly (sympy) and evaluated at the parameter values, then

* eigenvalues (simple): ``d lambda_i / d theta = w_i^T (dA/d theta) v_i`` with ``W = V^-1``
  the left eigenvectors (balanced coordinates, so ``dA`` is scaled the same
  way); for a repeated, semisimple eigenvalue the derivatives of the group are
  the eigenvalues of ``W_g (dA/d theta) V_g`` (sorted like the group);
* DC gains: where the model allows, the gains and their derivatives are
  decided exactly or at 60 and 90 digits
  (:mod:`ehspcs_sym.analysis.precise_gains`: with a semisimple zero eigenvalue
  through the group inverse's derivative; none where ``theta`` moves a zero
  eigenvalue off 0; a gain that is exactly 0 is 0.0, one that cannot be
  decided carries a ``note`` and no number).  Beyond those sizes, in doubles,
  ``dG(0) = dD - dC A^-1 B - C A^-1 dB + C A^-1 dA A^-1 B`` for a regular ``A``
  where it stands above the rounding of its terms, and none for a singular one
  (:func:`gain_derivative`).

Scenario stage energies (``energy``) are differentiated in closed loop by
CasADi AD in :mod:`ehspcs_sym.analysis.scenario_sensitivity`: the controller's
reaction and redesign included, the energies those ``ehspcs-gen energy``
reports; where the loop is not differentiable it is refused.

Normalised sensitivities ``(theta / q) dq/d theta`` use ``|lambda|`` for an
eigenvalue (``d|lambda|/d theta``) and are None when ``q`` is 0.
"""

from __future__ import annotations

import math

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ehspcs_sym.analysis.linear import (AnalysisError, BalancedSystem, check_dense_size, did_you_mean, double_range, drazin,
                                        eigen)
from ehspcs_sym.analysis.operating_point import Linearisation, linearise_at
from ehspcs_sym.analysis.stage_text import share_number
from ehspcs_sym.derivatives import parameter_derivative
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.statespace import MATRIX_NAMES, NumericStateSpace, StateSpace

QUANTITIES = ("modes", "dc_gain", "energy")


@dataclass(frozen=True)
class EigenvalueSensitivity:
    """One eigenvalue, its derivatives and normalised sensitivities.

    A defective eigenvalue (a Jordan block, a chain of integrators at 0: fewer eigenvectors than its multiplicity) is not
    differentiable in the parameters (it splits like a root, ``theta**(1/k)``): its derivatives and
    normalised sensitivities are None and ``note`` says why (in the JSON only when set).
    """

    eigenvalue: complex
    derivatives: dict[str, complex | None]  # parameter -> d lambda / d theta
    normalised: dict[str, float | None]  # parameter -> (theta/|lambda|) d|lambda|/d theta
    note: str | None = None
    repeated: dict | None = None  # a repeated eigenvalue: its modes, whether paired, the derivative sets (JSON)

    def as_json(self) -> dict:
        """The eigenvalue, ``d_re``, ``d_im``, ``normalised``; ``note`` and ``repeated`` only when set (``repeated``:
        ``modes`` (numbers from 1), ``multiplicity``, ``paired`` and per parameter the cluster's sets ``d_re``,
        ``d_im``, ``normalised``, the same for each of its modes)."""
        result = {
            "eigenvalue_re": self.eigenvalue.real, "eigenvalue_im": self.eigenvalue.imag,
            "d_re": {p: None if d is None else d.real for p, d in self.derivatives.items()},
            "d_im": {p: None if d is None else d.imag for p, d in self.derivatives.items()},
            "normalised": self.normalised,
        }
        result = result if self.note is None else {**result, "note": self.note}
        return result if self.repeated is None else {**result, "repeated": self.repeated}


@dataclass(frozen=True)
class GainSensitivity:
    """One pair's DC gain (None: infinite or undecided), its derivatives and normalised sensitivities.

    ``note`` says why a number is missing: a gain or derivative that two precisions could
    not decide (:class:`~ehspcs_sym.analysis.precise_gains.UndecidedGain`); in the JSON only when set.
    """

    input: str
    output: str
    dc_gain: float | None
    derivatives: dict[str, float | None]
    normalised: dict[str, float | None]
    note: str | None = None

    def as_json(self) -> dict:
        result = {"input": self.input, "output": self.output, "dc_gain": self.dc_gain,
                  "derivatives": self.derivatives, "normalised": self.normalised}
        return result if self.note is None else {**result, "note": self.note}


@dataclass(frozen=True)
class Sensitivities:
    """The ``sensitivity --json`` object."""

    parameters: tuple[str, ...]
    values: dict[str, float]
    modes: tuple[EigenvalueSensitivity, ...] | None
    dc_gain: tuple[GainSensitivity, ...] | None
    energy: tuple | None = None  # StageSensitivity per stage (analysis.scenario_sensitivity)
    scenario: str | None = None
    operating_point: object = None  # analysis.equilibrium.OperatingPoint: the point, held fixed, and its warning

    def warnings(self) -> list[str]:
        """One line per repeated eigenvalue whose derivatives do not pair with its modes (they are null), and one
        where the operating point of a nonlinear model is not an equilibrium."""
        lines, seen = [], set()
        if self.operating_point is not None and self.operating_point.warning:
            lines.append(self.operating_point.warning)
        for mode in self.modes or ():
            if mode.repeated is None or mode.repeated["paired"] or tuple(mode.repeated["modes"]) in seen:
                continue
            seen.add(tuple(mode.repeated["modes"]))
            lines.append(f"modes {', '.join(map(str, mode.repeated['modes']))}: the eigenvalue {_complex_text(mode.eigenvalue)} "
                         f"is repeated ({mode.repeated['multiplicity']} times) and its derivatives by "
                         f"{', '.join(mode.derivatives)} do not pair with its modes: no mode's own derivative is given "
                         "(d_re, d_im, normalised null); each parameter's set for the eigenvalue is under 'repeated'")
        return lines

    def as_json(self) -> dict:
        result: dict = {"parameters": {p: self.values[p] for p in self.parameters}}
        if self.modes is not None:
            result["modes"] = [m.as_json() for m in self.modes]
        if self.dc_gain is not None:
            result["dc_gain"] = [g.as_json() for g in self.dc_gain]
        if self.energy is not None:
            result["energy"] = {"scenario": self.scenario, "inputs": "closed loop", "stages": [e.as_json() for e in self.energy]}
        if self.operating_point is not None:  # held fixed: the derivatives do not follow the equilibrium's move
            result["operating_point"] = self.operating_point.values
        return result


def symbolic_derivative(space: StateSpace, parameter: str, values: Mapping[str, float] | None = None) -> StateSpace:
    """``d(A, B, C, D)/d parameter``: the symbolic entries differentiated exactly, valid at the
    parameter ``values`` (:func:`~ehspcs_sym.derivatives.parameter_derivative`: each parameter of
    the sign of its value, so ``Abs`` and ``sign`` differentiate; without values, only real).

    Raises
    ------
    NoParameterDerivative
        Naming the entry and the parameter, where a derivative does not exist at the values.
    """
    symbol = make_symbol(parameter)
    found: dict = {}  # an entry's derivative by its expression: a line's 6 n entries are
    # a few distinct ones (the 1000-lump line differentiated 6000 entries, 34 s; each derivative makes fresh
    # signed symbols, so sympy's own cache never answered)

    def derivative(entry, where: str):
        if entry not in found:  # (the first entry of an expression without a derivative is the one named)
            found[entry] = parameter_derivative(entry, symbol, values or {}, where)
        return found[entry]

    def differentiated(matrices):
        entries = {name: {k: derivative(v, _entry_name(space, name, k))
                          for k, v in matrices[name].items() if v.has(symbol)} for name in MATRIX_NAMES}
        return {n: {k: v for k, v in e.items() if v != 0} for n, e in entries.items()}

    exact = None if space.exact_entries is None else differentiated(space.exact_entries)  # (the point as rationals)
    return StateSpace(differentiated(space.entries), space.states, space.inputs, space.outputs, space.operating_point,
                      space.linear, space.source, exact)


def _entry_name(space: StateSpace, matrix: str, entry: tuple[int, int]) -> str:
    """``A(p, p)``: the entry named by its row and column (states, inputs, outputs)."""
    rows = space.outputs if matrix in "CD" else space.states
    columns = space.inputs if matrix in "BD" else space.states
    return f"{matrix}({rows[entry[0]]}, {columns[entry[1]]})"


def matrix_derivative(space: StateSpace, parameter: str, values: Mapping[str, float]) -> NumericStateSpace:
    """``d(A, B, C, D)/d parameter``: the symbolic entries differentiated exactly, then evaluated."""
    return symbolic_derivative(space, parameter, values).numeric(values)


def _balanced_derivative(balanced: BalancedSystem, derivative: NumericStateSpace) -> BalancedSystem:
    t = balanced.scaling
    return BalancedSystem(derivative.A * t[None, :] / t[:, None], derivative.B / t[:, None], derivative.C * t[None, :],
                          derivative.D, t)


COINCIDING = 1e-8
"""Eigenvalues within ``COINCIDING`` times the spectral radius of each other (and within the rank tolerance
``1e3 n eps |A_b|`` of a 0) are one repeated eigenvalue.  Doubles give a semisimple eigenvalue of a balanced
matrix to about ``eps |A_b|`` times its condition number: the band keeps together the copies of one
eigenvalue up to condition numbers near 1e7 (two independent RC circuits with equal R and C: -1 twice,
to the last bit here), while eigenvalues 1e-8 of the radius apart are resolved to about eight digits.
Where the model allows, 60 and 90 digits decide whether the copies are really one eigenvalue
(:func:`_mode_sensitivities`)."""


def _groups(values: np.ndarray, tolerance: float) -> list[list[int]]:
    groups: list[list[int]] = []
    for i, value in enumerate(values):
        for group in groups:
            if abs(values[group[0]] - value) <= tolerance:
                group.append(i)
                break
        else:
            groups.append([i])
    return groups


@dataclass(frozen=True)
class RepeatedEigenvalue:
    """A repeated semisimple eigenvalue (modes ``indices``, the order of :func:`~ehspcs_sym.analysis.linear.eigen`)
    and its derivatives.

    Per parameter the derivatives of the copies are the eigenvalues of the projected derivative
    ``W_g dA V_g`` (``sets``, sorted); they are a mode's derivatives only where one eigenvector basis of the
    eigenvalue diagonalises every parameter's projected derivative at once (``paired``: independent
    subsystems, the block-diagonal case), which then says which copy moves with which parameter.  Otherwise
    no copy has a derivative of its own (the k-th derivative by one parameter and the k-th by another may
    belong to different eigenvectors): the modes' derivatives are None and only the sets are given.
    """

    indices: tuple[int, ...]
    paired: bool
    sets: dict[str, np.ndarray]


_PAIRING_TOLERANCE = 1e-8  # off-diagonal part of Q^-1 W_g dA V_g Q, relative to |dA| |W_g| |V_g|, that is rounding
_PAIRING_CONDITION = 1e8  # cond(Q) above which the common eigenvectors are not a basis


def _common_diagonal(blocks: dict[str, np.ndarray], scales: dict[str, float]) -> dict[str, np.ndarray] | None:
    """The diagonals of every block in one eigenvector basis ``Q`` of them all, or None when there is none.

    ``Q`` diagonalises a combination of the blocks with fixed generic weights (a local generator, the same
    every run): blocks that commute and are diagonalisable are all diagonal in it; blocks that are not
    simultaneously diagonalisable leave an off-diagonal part above the rounding ``scales``.
    """
    generator = np.random.default_rng(20261214)
    weights = generator.uniform(1.0, 2.0, len(blocks))
    combination = sum(w * block / (np.linalg.norm(block) or 1.0) for w, block in zip(weights, blocks.values()))
    _, basis = np.linalg.eig(combination)
    if not np.linalg.cond(basis) < _PAIRING_CONDITION:
        return None
    inverse = np.linalg.inv(basis)
    diagonals = {}
    for name, block in blocks.items():
        transformed = inverse @ block @ basis
        diagonal = np.diag(transformed).copy()
        if np.linalg.norm(transformed - np.diag(diagonal)) > _PAIRING_TOLERANCE * scales[name]:
            return None
        diagonals[name] = diagonal
    return diagonals


def mode_derivatives(balanced: BalancedSystem, derivatives: Mapping[str, BalancedSystem],
                     zero_multiplicity: int | None = None) -> tuple[np.ndarray, dict[str, np.ndarray], list[RepeatedEigenvalue]]:
    """``(lambda, {parameter: d lambda}, repeated)`` in the order of :func:`ehspcs_sym.analysis.linear.eigen`
    (``zero_multiplicity`` as there).

    ``d lambda`` is NaN for a defective eigenvalue, which has no derivative, and for the copies of a repeated
    eigenvalue whose derivatives do not pair with its eigenvectors across the parameters
    (:class:`RepeatedEigenvalue`, listed in ``repeated`` with the derivative sets); where they pair each copy
    has its own (ordered by their values, parameter by parameter).
    """
    values, right, left = eigen(balanced, zero_multiplicity)
    changes = {name: np.empty(len(values), dtype=complex) for name in derivatives}
    repeated = []
    tolerance = max(COINCIDING * float(np.abs(values).max()), balanced.rank_tolerance)
    for group in _groups(values, tolerance):
        if np.isnan(left[group]).any():
            for name in derivatives:
                changes[name][group] = np.nan
            continue
        blocks = {name: left[group] @ derivative.A @ right[:, group] for name, derivative in derivatives.items()}
        if len(group) == 1:
            for name in derivatives:
                changes[name][group[0]] = blocks[name][0, 0]
            continue
        sets = {}
        for name, block in blocks.items():
            inner = np.linalg.eigvals(block)
            sets[name] = inner[np.lexsort((inner.imag, inner.real))]
        scales = {name: np.linalg.norm(derivatives[name].A) * np.linalg.norm(left[group]) * np.linalg.norm(right[:, group])
                  for name in derivatives}
        diagonals = _common_diagonal(blocks, scales)
        if diagonals is not None:
            keys = [part for name in reversed(list(diagonals)) for part in (diagonals[name].imag, diagonals[name].real)]
            order = np.lexsort(keys)
            for name in derivatives:
                changes[name][group] = diagonals[name][order]
        else:
            for name in derivatives:
                changes[name][group] = np.nan
        repeated.append(RepeatedEigenvalue(tuple(group), diagonals is not None, sets))
    return values, changes, repeated


def eigenvalue_derivatives(balanced: BalancedSystem, derivative: BalancedSystem,
                           zero_multiplicity: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(lambda, d lambda)`` by one parameter (:func:`mode_derivatives`; a repeated eigenvalue's copies take
    the sorted eigenvalues of ``W_g dA V_g``, which by one parameter alone pair with some eigenvector basis);
    NaN for a defective eigenvalue."""
    values, changes, repeated = mode_derivatives(balanced, {"theta": derivative}, zero_multiplicity)
    change = changes["theta"]
    for cluster in repeated:
        if not cluster.paired:
            change[list(cluster.indices)] = cluster.sets["theta"]
    return values, change


def gain_derivative(balanced: BalancedSystem, derivative: BalancedSystem, j: int, k: int) -> float:
    """``d G_kj(0) / d theta`` in doubles, for models beyond the sizes of the 60- and 90-digit path.

    For a regular A: ``dd - dc x - w db + w dA x`` (``x = A^-1 b``, ``w = c A^-1``), given only where it
    stands above the rounding of its terms (:func:`_resolved`).  For a singular A not given: a parameter
    that moves a zero eigenvalue (``P dA P`` not 0: the rank of A changes) has no derivative by it
    (``RankChange``), and the group inverse's derivative
    (:meth:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices.gain_derivative`) cancels in doubles far
    below the rounding of its terms on a stiff model.
    """
    from ehspcs_sym.analysis.precise_gains import RankChange, UndecidedGain

    inverse, projector = drazin(balanced)
    b, c = balanced.B[:, j], balanced.C[k, :]
    db, dc, dA, dd = derivative.B[:, j], derivative.C[k, :], derivative.A, derivative.D[k, j]
    norm = np.linalg.norm
    if not projector.any():
        x, w = inverse @ b, c @ inverse
        scale = abs(dd) + abs(dc) @ abs(x) + abs(w) @ abs(db) + abs(w) @ abs(dA) @ abs(x)
        on = [(v != 0).astype(float) for v in (dc, x, w, db, dA)]  # the supports: a term that no entry reaches
        entered = dd != 0 or on[0] @ on[1] + on[2] @ on[3] + on[2] @ on[4] @ on[1] > 0
        return _resolved(dd - dc @ x - w @ db + w @ dA @ x, scale) if entered else 0.0
    tolerance = 1e-9 * norm(dA) * (norm(projector) + 1.0) ** 2
    if norm(projector @ dA @ projector) > tolerance:
        raise RankChange("the DC gain's derivative is not given: the parameter moves a zero eigenvalue of A off 0")
    raise UndecidedGain("the DC gain's derivative is not given in doubles for a singular A (beyond the sizes the 60- and "
                        "90-digit path takes): the group inverse's derivative cancels below what doubles resolve "
                        "(d(U -> v)/d C_c1 of the paper model came out -12.2 where it is exactly 0)")


RESOLVED_DIGITS = 8
"""Significant digits a DC-gain derivative in doubles must keep after its terms cancel (else undecided)."""


def _resolved(value: float, scale: float) -> float:
    """``value`` when it stands above the rounding of the terms it is a sum of (``scale``, their size, times
    ``10**RESOLVED_DIGITS`` times the double epsilon); else ``UndecidedGain``: an exact 0 comes out of
    doubles as the rounding of its terms.  (A derivative none of whose terms any entry reaches is 0 without
    this test: the caller's.)"""
    from ehspcs_sym.analysis.precise_gains import UndecidedGain

    value = float(value)
    if not abs(value) > scale * np.finfo(float).eps * 10.0**RESOLVED_DIGITS:
        raise UndecidedGain(f"the DC gain's derivative cancels below what doubles resolve ({value:.3g} beside terms "
                            f"of {scale:.3g}): not given")
    return value


def _normalised(value: float, derivative: float, theta: float) -> float | None:
    """``theta dq/d theta / q``: None for q = 0, exactly 0.0 (never -0.0) for a derivative that is 0."""
    return None if value == 0 else 0.0 if derivative == 0 else float(theta * derivative / value)


def sensitivities(
    model: SymbolicSystem | str | Path | None,
    wrt: Sequence[str],
    of: Sequence[str] = ("modes", "dc_gain"),
    parameters: Mapping[str, float] | None = None,
    at: Mapping[str, float] | None = None,
    scenario: str | None = None,
    scenario_options: Mapping[str, float | None] | None = None,
) -> Sensitivities:
    """Derivatives of the eigenvalues, of every finite DC gain and (``energy`` with a ``scenario``)
    of the scenario's stage energies and efficiencies w.r.t. the parameters ``wrt``.

    ``scenario_options``: ``t_end`` and ``load`` of the scenario (``--t-end``,
    ``--load``); with ``energy`` alone, ``wrt`` may name ``load``, the
    scenario's load force.

    Raises
    ------
    AnalysisError
        For an unknown parameter or quantity (with a suggestion) or a model
        without states.
    """
    point: Linearisation = linearise_at(model, parameters, at)
    for name in of:
        if name not in QUANTITIES:
            raise did_you_mean(name, QUANTITIES, "quantity")
    if "energy" in of and scenario is None:
        raise AnalysisError("--of energy needs --scenario (step or hold)")
    given = [f"--{k.replace('_', '-')}" for k, v in (scenario_options or {}).items() if v is not None]
    if given and "energy" not in of:
        raise AnalysisError(f"{given[0]} applies to the scenario's energies only (--scenario with --of energy)")
    load_only = set(of) == {"energy"}
    for name in wrt:
        if name not in point.system.parameters and not (name == "load" and load_only):
            raise did_you_mean(name, point.system.parameters, "parameter")
    if not wrt:
        raise AnalysisError("--wrt: name at least one parameter")
    if "modes" in of or "dc_gain" in of:
        check_dense_size(point.numeric.A.shape[0], "the sensitivity analysis")
    with double_range("the sensitivity analysis"):
        balanced = BalancedSystem.of(point.numeric)
        derivatives = {p: _balanced_derivative(balanced, matrix_derivative(point.space, p, point.parameters))
                       for p in wrt if p in point.system.parameters}
        modes = _mode_sensitivities(balanced, derivatives, point, wrt) if "modes" in of else None
        gains = _gain_sensitivities(point, balanced, derivatives) if "dc_gain" in of else None
    energy = None
    if "energy" in of:
        from ehspcs_sym.analysis.scenario_sensitivity import run_scenario_sensitivities

        energy = run_scenario_sensitivities(point.system, point.space, dict(point.parameters), list(wrt), scenario,
                                            **(scenario_options or {}))
    values = dict(point.parameters)
    if "load" in wrt and "load" not in values:
        from ehspcs_sym.simulate.scenarios import scenario as named

        values["load"] = named(scenario).with_options(load=(scenario_options or {}).get("load")).load
    from ehspcs_sym.analysis.equilibrium import operating_point_check

    operating = operating_point_check(point.system, point.parameters, at, point.space.linear)
    return Sensitivities(tuple(wrt), values, modes, gains, energy, scenario, operating)


def _mode_sensitivities(balanced, derivatives, point, wrt) -> tuple[EigenvalueSensitivity, ...]:
    """Eigenvalue derivatives in doubles (:func:`mode_derivatives`), those of simple eigenvalues decided at 60 and 90
    digits where the model is small enough (:func:`~ehspcs_sym.analysis.precise_modes.precise_eigenvalue_derivatives`);
    eigenvalues that coincide in doubles but are simple at those precisions (every copy decided by every
    parameter) take those derivatives and are not repeated."""
    from ehspcs_sym.analysis.linear import refined_eigenvalues, resolved_eigenvalues, zero_multiplicity
    from ehspcs_sym.analysis.precise_modes import precise_eigenvalue_derivatives

    values = point.parameters
    eigenvalues, changes, repeated = mode_derivatives(balanced, derivatives, zero_multiplicity(point.exact))
    in_cluster = {i for cluster in repeated for i in cluster.indices}
    decided_by: dict[str, dict[int, complex]] = {}
    radial_by: dict[str, dict[int, float]] = {}  # d|lambda| of the simple eigenvalues, decided at 60 and 90 digits
    symbolic = {name: symbolic_derivative(point.space, name, values) for name in derivatives}
    for name in derivatives:
        simple = np.arange(len(eigenvalues))  # (defective in doubles too: distinct at 60 and 90 digits, decided there)
        decided = precise_eigenvalue_derivatives(point.space, symbolic[name], values,
                                                 eigenvalues[simple], balanced.scaling, name)
        decided_by[name] = {int(simple[index]): change for index, (change, _) in (decided or {}).items()}
        radial_by[name] = {int(simple[index]): radial for index, (_, radial) in (decided or {}).items() if radial is not None}
    kept = []
    for cluster in repeated:
        if all(i in decided_by[name] for name in derivatives for i in cluster.indices):
            continue  # simple at 60 and 90 digits: each copy its own derivative
        kept.append(cluster)
    for name in derivatives:
        for index, change in decided_by[name].items():
            if not any(index in cluster.indices for cluster in kept):
                changes[name][index] = change
    radial = _decided_clusters(point, symbolic, balanced, eigenvalues, kept, changes)
    eigenvalues = resolved_eigenvalues(eigenvalues, balanced, point.exact)  # (a damping below double precision decided)
    eigenvalues = refined_eigenvalues(eigenvalues, balanced, point.exact)  # (ill-conditioned ones at 60 and 90 digits)
    clusters = {i: cluster for cluster in kept for i in cluster.indices}
    nearly = _nearly_defective(eigenvalues, clusters, balanced)
    result = []
    for i, value in enumerate(eigenvalues):
        modulus = abs(value)

        def normalised_of(name, d, value=value, modulus=modulus, i=i):
            if modulus == 0:
                return None
            cluster = clusters.get(i)  # a repeated eigenvalue's d|lambda|, decided at 60 and 90 digits
            decided = radial_by[name].get(i) if cluster is None else radial.get((name, cluster.indices, complex(d)))
            if decided is not None:
                return float(values[name] * decided / modulus) + 0.0
            return float(values[name] * (value.conjugate() * d).real / modulus**2) + 0.0

        cluster = clusters.get(i)
        summary = None if cluster is None else {
            "modes": [j + 1 for j in cluster.indices], "multiplicity": len(cluster.indices), "paired": cluster.paired,
            "d_re": {name: [float(d.real) for d in cluster.sets[name]] for name in derivatives},
            "d_im": {name: [float(d.imag) for d in cluster.sets[name]] for name in derivatives},
            "normalised": {name: [normalised_of(name, complex(d)) for d in cluster.sets[name]] for name in derivatives},
        }
        if cluster is not None and not cluster.paired:
            none = {name: None for name in derivatives}
            result.append(EigenvalueSensitivity(complex(value), none, none, REPEATED_NOTE, summary))
            continue
        if any(np.isnan(changes[name][i]) for name in derivatives):
            none = {name: None for name in derivatives}
            result.append(EigenvalueSensitivity(complex(value), none, none, defective_note(complex(value))))
            continue
        d = {name: complex(changes[name][i]) for name in derivatives}
        result.append(EigenvalueSensitivity(complex(value), d, {name: normalised_of(name, d[name]) for name in derivatives},
                                            nearly.get(i), summary))
    return tuple(result)


NEARLY_DEFECTIVE_CONDITION = 1e4
"""The condition number ``|w| |v| / |w v|`` above which a nearly repeated eigenvalue is nearly defective (its
eigenvectors nearly parallel; a split of a repeated eigenvalue with independent eigenvectors stays near 1)."""


def _nearly_defective(eigenvalues: np.ndarray, clusters: dict, balanced) -> dict[int, str]:
    """``{index: note}`` for the eigenvalues nearly repeated but distinct (within
    :data:`~ehspcs_sym.analysis.refined_eigenvalues.CLUSTER_RELATIVE` of another, not an exactly repeated cluster)
    and nearly defective (condition above :data:`NEARLY_DEFECTIVE_CONDITION`, or no eigenvector basis in doubles):
    near a double root the derivative is genuinely large, like ``1 / sqrt`` of the distance to it (a damper
    1e-16 below critical gives ``d lambda / d c = -1.7e6 +- 3.6e14j``), and linear only over a change that moves the
    eigenvalue much less than the gap to its partner."""
    from ehspcs_sym.analysis.refined_eigenvalues import clustered, error_bounds

    near = [i for i in clustered(eigenvalues) if i not in clusters]
    if not near:
        return {}
    conditions = error_bounds(balanced, eigenvalues) / (np.finfo(float).eps * balanced.norm_2)
    notes = {}
    for i in near:
        if not conditions[i] > NEARLY_DEFECTIVE_CONDITION:
            continue
        gap = min(abs(complex(eigenvalues[j]) - complex(eigenvalues[i])) for j in range(len(eigenvalues)) if j != i)
        if gap == 0:
            continue
        notes[i] = (f"nearly defective ({gap:.3g} 1/s from another eigenvalue): its derivatives are large (they grow "
                    "like 1/sqrt of the distance to the double root) and hold only for changes that move it much "
                    "less than that gap")
    return notes


def _decided_clusters(point, symbolic, balanced, eigenvalues, kept, changes) -> dict[tuple, float]:
    """The repeated eigenvalues' derivatives decided at 60 and 90 digits where the model allows
    (:func:`~ehspcs_sym.analysis.precise_modes.precise_cluster_derivatives`): each copy's double derivative (and
    each element of the cluster's sets) replaced by the nearest decided one, in place; returns
    ``{(parameter, the cluster's modes, d lambda): d|lambda|}`` for those, decided (its exact 0 is not the doubles' -8.3e-20)."""
    from ehspcs_sym.analysis.precise_modes import precise_cluster_derivatives

    radial: dict[tuple, float] = {}
    if not kept:
        return radial
    values = [complex(eigenvalues[cluster.indices[0]]) for cluster in kept]
    sizes = [len(cluster.indices) for cluster in kept]
    for name in symbolic:
        try:
            found = precise_cluster_derivatives(point.space, symbolic[name], point.parameters, values, sizes, balanced.scaling)
        except ArithmeticError:  # (mpmath: a numerically singular W V)
            continue  # (the eigenvectors of a copy are not independent at high precision: the doubles stand)
        for cluster, decided in zip(kept, found or ()):
            if not decided:
                continue

            def nearest(d, decided=decided):
                return min(decided, key=lambda item: abs(item[0] - d))

            if cluster.paired:
                for i in cluster.indices:
                    if not np.isnan(changes[name][i]):
                        changes[name][i] = nearest(complex(changes[name][i]))[0]
            cluster.sets[name] = np.array([nearest(complex(d))[0] for d in cluster.sets[name]])
            for d, r in decided:
                if r is not None:
                    radial[(name, cluster.indices, d)] = r
    return radial


REPEATED_NOTE = ("repeated: no derivative of its own (each parameter moves the copies along its own eigenvectors, so "
                 "the derivatives do not pair with modes across parameters; each parameter's set is listed below, "
                 "in JSON under 'repeated')")


def _complex_text(z: complex) -> str:
    return f"{z.real:.6g}{f' {z.imag:+.6g}j' if z.imag else ''}"


def defective_note(eigenvalue: complex) -> str:
    """Why a defective eigenvalue has no derivative (a chain of integrators at 0, a Jordan block elsewhere)."""
    from ehspcs_sym.analysis.linear import defective_kind

    return (f"defective ({defective_kind(eigenvalue)}, no eigenvector basis): no derivative (such an eigenvalue splits "
            "like a root of the parameter's change)")


def _gain_sensitivities(point, balanced, derivatives) -> tuple[GainSensitivity, ...]:
    """Every pair's DC gain and its derivatives, decided exactly or at two high precisions where the model
    allows (:attr:`~ehspcs_sym.analysis.operating_point.Linearisation.precise`), else in doubles."""
    from ehspcs_sym.analysis.linear import DefectiveZeroError, dc_gain, origin_gain
    from ehspcs_sym.analysis.precise_gains import UndecidedGain

    result = []
    numeric, precise = point.numeric, point.precise
    symbolic = {p: symbolic_derivative(point.space, p, point.parameters) for p in derivatives} if precise is not None else {}
    symbolic_exact = _ExactDerivatives(point, derivatives)
    none = {p: None for p in derivatives}
    for j, input_name in enumerate(numeric.inputs):
        for k, output_name in enumerate(numeric.outputs):
            try:
                gain = dc_gain(balanced, j, k, point.exact)
            except UndecidedGain as undecided:
                result.append(GainSensitivity(input_name, output_name, None, none, none, str(undecided)))
                continue
            except DefectiveZeroError as error:
                gain, note = origin_gain(balanced, j, k, point.exact)  # the exact polynomials' gain where there are
                if gain is None:
                    note = note or f"{error}: its derivatives are undefined"
                    result.append(GainSensitivity(input_name, output_name, None, none, none, note))
                    continue
                result.append(_beside_chain(point, symbolic_exact, input_name, output_name, gain, j, k, error))
                continue
            if gain is None:
                result.append(GainSensitivity(input_name, output_name, None, none, none))
                continue
            d, notes = {}, []
            for p, derivative in derivatives.items():
                try:
                    d[p] = (precise.gain_derivative(symbolic[p], p, j, k) if precise is not None
                            else gain_derivative(balanced, derivative, j, k))
                except UndecidedGain as undecided:
                    d[p] = None
                    notes.append(str(undecided))
            result.append(GainSensitivity(input_name, output_name, gain, d,
                                          {p: None if d[p] is None else _normalised(gain, d[p], point.parameters[p]) for p in d},
                                          "; ".join(notes) or None))
    return tuple(result)


class _ExactDerivatives:
    """The exact ``d(A, B, C, D)/d theta`` (:class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`) per parameter,
    made on first need (None where an entry is not rational)."""

    def __init__(self, point, parameters):
        self.point, self.parameters, self.made = point, list(parameters), {}

    def __getitem__(self, parameter: str):
        from ehspcs_sym.analysis.zero_modes import ExactMatrices

        if parameter not in self.made:
            change = symbolic_derivative(self.point.space, parameter, self.point.parameters)
            self.made[parameter] = ExactMatrices.of(change, self.point.parameters)
        return self.made[parameter]


def _beside_chain(point, changes: _ExactDerivatives, input_name: str, output_name: str, gain: float, j: int, k: int,
                  error: Exception) -> GainSensitivity:
    """A pair with a finite DC gain beside a defective zero eigenvalue (a chain of integrators it does not see): the
    gain and its derivatives from the exact polynomials (:meth:`~ehspcs_sym.analysis.zero_modes.ExactMatrices.origin_gain_derivative`);
    without rational matrices the derivatives are not given and the note says why."""
    from ehspcs_sym.analysis.zero_modes import ExactMatrices

    exact = point.exact
    d, notes = {}, []
    for p in changes.parameters:
        change = changes[p] if isinstance(exact, ExactMatrices) else None
        if change is None:
            d[p] = None
            notes.append(f"the derivative by {p} is not given: {error} and the matrices are not rational")
            continue
        try:
            d[p] = float(exact.origin_gain_derivative(change, j, k, p))
        except AnalysisError as refused:
            d[p] = None
            notes.append(str(refused))
    return GainSensitivity(input_name, output_name, gain, d,
                           {p: None if d[p] is None else _normalised(gain, d[p], point.parameters[p]) for p in d},
                           "; ".join(dict.fromkeys(notes)) or None)


def _repeated_text(modes, names) -> list[str]:
    """Per repeated eigenvalue: paired (each copy its own row, from the eigenvectors every parameter shares) or
    not (each parameter's set of normalised sensitivities, belonging to no row)."""
    lines, seen = [], set()
    for mode in modes:
        cluster = mode.repeated
        if cluster is None or tuple(cluster["modes"]) in seen:
            continue
        seen.add(tuple(cluster["modes"]))
        where = f"rows {', '.join(map(str, cluster['modes']))}: the eigenvalue {_complex_text(mode.eigenvalue)} is repeated"
        if cluster["paired"]:
            lines.append(f"{where}; each row is one of its eigenvectors, which every parameter's projected derivative shares")
        else:
            sets = "; ".join(f"{p} {{{', '.join('-' if v is None else f'{v:.4g}' for v in cluster['normalised'][p])}}}"
                             for p in names)
            lines.append(f"{where}; its normalised sensitivities belong to no row, per parameter: {sets}")
    return lines + ([""] if lines else [])


def sensitivity_text(result: Sensitivities) -> str:
    """The human-readable ``sensitivity`` output: normalised sensitivities as Markdown tables."""
    names = result.parameters
    lines = []
    if result.operating_point is not None and any(result.operating_point.values.values()):
        given = ", ".join(f"{k}={v:.10g}" for k, v in result.operating_point.values.items() if v != 0)
        lines += [f"at the operating point {given} (every other state and input at 0), held fixed: the derivatives "
                  "are those of the linearisation there, not following the equilibrium as a parameter moves", ""]
    if result.modes is not None:
        lines += ["normalised eigenvalue sensitivities (theta/|lambda|) d|lambda|/d theta:", "",
                  "| eigenvalue [1/s] | " + " | ".join(names) + " |", "|---|" + "---|" * len(names)]
        for mode in result.modes:
            z = mode.eigenvalue
            cells = ["-" if mode.normalised[p] is None else f"{mode.normalised[p]:.4g}" for p in names]
            lines.append(f"| {z.real:.6g}{f' {z.imag:+.6g}j' if z.imag else ''} | " + " | ".join(cells) + " |")
        lines.append("")
        notes = sorted({mode.note for mode in result.modes if mode.note})
        counts = {note: sum(mode.note == note for mode in result.modes) for note in notes}
        marks = {note: "-" if any(mode.note == note and all(v is None for v in mode.normalised.values())
                                  for mode in result.modes) else "note" for note in notes}
        lines += [f"{marks[note]}: {counts[note]} eigenvalue{'s' if counts[note] > 1 else ''} {note}" for note in notes]
        lines += [""] if notes else []
        lines += _repeated_text(result.modes, names)
    if result.dc_gain is not None and not result.dc_gain:
        lines += ["no DC-gain sensitivities: the model has no inputs (or no outputs), so no input -> output pair", ""]
    elif result.dc_gain is not None:
        lines += ["normalised DC-gain sensitivities (theta/G) dG/d theta:", "",
                  "| input -> output | DC gain | " + " | ".join(names) + " |", "|---|---|" + "---|" * len(names)]
        for gain in result.dc_gain:
            value = "infinite" if gain.dc_gain is None else "0 (exactly)" if gain.dc_gain == 0 else f"{gain.dc_gain:.6g}"
            value = "undecided" if gain.dc_gain is None and gain.note and not gain.note.startswith("infinite") else value
            cells = ["-" if gain.normalised[p] is None else f"{gain.normalised[p]:.4g}" for p in names]
            lines.append(f"| {gain.input} -> {gain.output} | {value} | " + " | ".join(cells) + " |")
        lines.append("")
        if any(gain.dc_gain == 0 for gain in result.dc_gain):
            lines += ["-: a DC gain that is exactly 0 has no normalised sensitivity (its derivatives are in --json)", ""]
        lines += [f"{gain.input} -> {gain.output}: {gain.note}" for gain in result.dc_gain if gain.note]
        lines += [""] if any(gain.note for gain in result.dc_gain) else []
    if result.energy is not None:
        lines += [f"stage energies of the {result.scenario} scenario (closed loop) and (theta/E) dE/d theta:", "",
                  "| stage | energy [J] | efficiency | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
        for stage in result.energy:
            cells = ["-" if stage.normalised[p] is None else f"{stage.normalised[p]:.4g}" for p in names]
            efficiency = share_number(stage.efficiency, 4) if math.isfinite(stage.efficiency) else "-"
            lines.append(f"| {stage.name} | {stage.energy_J:.6g} | {efficiency} | " + " | ".join(cells) + " |")
        lines.append("")
        if not all(math.isfinite(stage.efficiency) for stage in result.energy):  # JSON writes these null
            first = result.energy[0]
            why = (f"the {first.name} stage's energy is 0 over the run (nothing flowed: does the run end before the "
                   "scenario's command moves?)" if first.energy_J == 0 else "it is not a finite number")
            lines += [f"-: no efficiency (the stage's energy over the {first.name} stage's, and its derivatives): {why}", ""]
    return "\n".join(lines)
