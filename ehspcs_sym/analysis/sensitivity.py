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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ehspcs_sym.analysis.linear import AnalysisError, BalancedSystem, did_you_mean, double_range, drazin, eigen
from ehspcs_sym.analysis.operating_point import Linearisation, linearise_at
from ehspcs_sym.derivatives import parameter_derivative
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.statespace import MATRIX_NAMES, NumericStateSpace, StateSpace

QUANTITIES = ("modes", "dc_gain", "energy")


@dataclass(frozen=True)
class EigenvalueSensitivity:
    """One eigenvalue, its derivatives and normalised sensitivities.

    A defective eigenvalue (a chain of integrators: fewer eigenvectors than its multiplicity) is not
    differentiable in the parameters (it splits like a root, ``theta**(1/k)``): its derivatives and
    normalised sensitivities are None and ``note`` says why (in the JSON only when set).
    """

    eigenvalue: complex
    derivatives: dict[str, complex | None]  # parameter -> d lambda / d theta
    normalised: dict[str, float | None]  # parameter -> (theta/|lambda|) d|lambda|/d theta
    note: str | None = None

    def as_json(self) -> dict:
        result = {
            "eigenvalue_re": self.eigenvalue.real, "eigenvalue_im": self.eigenvalue.imag,
            "d_re": {p: None if d is None else d.real for p, d in self.derivatives.items()},
            "d_im": {p: None if d is None else d.imag for p, d in self.derivatives.items()},
            "normalised": self.normalised,
        }
        return result if self.note is None else {**result, "note": self.note}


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

    def as_json(self) -> dict:
        result: dict = {"parameters": {p: self.values[p] for p in self.parameters}}
        if self.modes is not None:
            result["modes"] = [m.as_json() for m in self.modes]
        if self.dc_gain is not None:
            result["dc_gain"] = [g.as_json() for g in self.dc_gain]
        if self.energy is not None:
            result["energy"] = {"scenario": self.scenario, "inputs": "closed loop", "stages": [e.as_json() for e in self.energy]}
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
    entries = {name: {k: parameter_derivative(v, symbol, values or {}, _entry_name(space, name, k))
                      for k, v in space.entries[name].items() if v.has(symbol)} for name in MATRIX_NAMES}
    return StateSpace({n: {k: v for k, v in e.items() if v != 0} for n, e in entries.items()},
                      space.states, space.inputs, space.outputs, space.operating_point, space.linear, space.source)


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


def eigenvalue_derivatives(balanced: BalancedSystem, derivative: BalancedSystem,
                           zero_multiplicity: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(lambda, d lambda)`` in the order of :func:`ehspcs_sym.analysis.linear.eigen` (``zero_multiplicity``
    as there); ``d lambda`` is NaN for a defective eigenvalue, which has no derivative."""
    values, right, left = eigen(balanced, zero_multiplicity)
    change = np.empty(len(values), dtype=complex)
    tolerance = 1e-8 * max(np.abs(values).max(), 1.0)
    for group in _groups(values, tolerance):
        if np.isnan(left[group]).any():
            change[group] = np.nan
            continue
        block = left[group] @ derivative.A @ right[:, group]
        if len(group) == 1:
            change[group[0]] = block[0, 0]
        else:
            inner = np.linalg.eigvals(block)
            change[group] = inner[np.lexsort((inner.imag, inner.real))]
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
    return Sensitivities(tuple(wrt), values, modes, gains, energy, scenario)


def _mode_sensitivities(balanced, derivatives, point, wrt) -> tuple[EigenvalueSensitivity, ...]:
    """Eigenvalue derivatives in doubles, those of simple eigenvalues decided at 60 and 90 digits where the
    model is small enough (:func:`~ehspcs_sym.analysis.precise_modes.precise_eigenvalue_derivatives`)."""
    from ehspcs_sym.analysis.linear import resolved_eigenvalues, zero_multiplicity
    from ehspcs_sym.analysis.precise_modes import precise_eigenvalue_derivatives

    values = point.parameters
    changes = {}
    eigenvalues = None
    zeros = zero_multiplicity(point.exact)
    for name, derivative in derivatives.items():
        eigenvalues, changes[name] = eigenvalue_derivatives(balanced, derivative, zeros)
        simple = np.flatnonzero(~np.isnan(changes[name]))  # a defective eigenvalue has no derivative to decide
        decided = precise_eigenvalue_derivatives(point.space, symbolic_derivative(point.space, name, values), values,
                                                 eigenvalues[simple], balanced.scaling, name)
        for index, change in (decided or {}).items():
            changes[name][simple[index]] = change
    eigenvalues = resolved_eigenvalues(eigenvalues, balanced, point.exact)  # (a damping below double precision decided)
    result = []
    for i, value in enumerate(eigenvalues):
        if any(np.isnan(changes[name][i]) for name in derivatives):
            none = {name: None for name in derivatives}
            result.append(EigenvalueSensitivity(complex(value), none, none, DEFECTIVE_NOTE))
            continue
        d = {name: complex(changes[name][i]) for name in derivatives}
        modulus = abs(value)
        normalised = {name: None if modulus == 0 else float(values[name] * (value.conjugate() * d[name]).real / modulus**2) + 0.0
                      for name in derivatives}
        result.append(EigenvalueSensitivity(complex(value), d, normalised))
    return tuple(result)


DEFECTIVE_NOTE = ("defective (a chain of integrators, no eigenvector basis): no derivative (such an eigenvalue splits "
                  "like a root of the parameter's change)")


def _gain_sensitivities(point, balanced, derivatives) -> tuple[GainSensitivity, ...]:
    """Every pair's DC gain and its derivatives, decided exactly or at two high precisions where the model
    allows (:attr:`~ehspcs_sym.analysis.operating_point.Linearisation.precise`), else in doubles."""
    from ehspcs_sym.analysis.linear import DefectiveZeroError, dc_gain, origin_gain
    from ehspcs_sym.analysis.precise_gains import UndecidedGain

    result = []
    numeric, precise = point.numeric, point.precise
    symbolic = {p: symbolic_derivative(point.space, p, point.parameters) for p in derivatives} if precise is not None else {}
    none = {p: None for p in derivatives}
    for j, input_name in enumerate(numeric.inputs):
        for k, output_name in enumerate(numeric.outputs):
            try:
                gain = dc_gain(balanced, j, k, point.exact)
            except UndecidedGain as undecided:
                result.append(GainSensitivity(input_name, output_name, None, none, none, str(undecided)))
                continue
            except DefectiveZeroError as error:
                note = origin_gain(balanced, j, k, point.exact)[1] or f"{error}: its derivatives are undefined"
                result.append(GainSensitivity(input_name, output_name, None, none, none, note))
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


def sensitivity_text(result: Sensitivities) -> str:
    """The human-readable ``sensitivity`` output: normalised sensitivities as Markdown tables."""
    names = result.parameters
    lines = []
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
        lines += [f"-: {counts[note]} eigenvalue{'s' if counts[note] > 1 else ''} {note}" for note in notes]
        lines += [""] if notes else []
    if result.dc_gain is not None:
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
            lines.append(f"| {stage.name} | {stage.energy_J:.6g} | {stage.efficiency:.4g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
