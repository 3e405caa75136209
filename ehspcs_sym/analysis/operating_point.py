"""A model, parameter values and an operating point -> the numeric A, B, C, D there.

The one place the analyses turn their ``model``/``parameters``/``at``
arguments into numbers: the matrices are the exact symbolic Jacobians of
:func:`ehspcs_sym.statespace.linearise`, evaluated at run time with the
model's parameter values updated by ``parameters`` (nothing is baked in).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import ModelError
from ehspcs_sym.statespace import NumericStateSpace, StateSpace, linearise


@dataclass(frozen=True)
class Linearisation:
    """The derived system, its symbolic matrices, and their values at the parameter values."""

    system: SymbolicSystem
    space: StateSpace
    numeric: NumericStateSpace
    parameters: Mapping[str, float]

    @cached_property
    def exact(self):
        """What decides ``s = 0`` and the DC gains: the matrices over the rationals at these values
        (:class:`~ehspcs_sym.analysis.zero_modes.ExactMatrices`), or for entries that are not rational
        the matrices at two high precisions (:attr:`precise`); None for a model too large for either."""
        from ehspcs_sym.analysis.zero_modes import ExactMatrices

        exact = ExactMatrices.of(self.space, self.parameters)
        return exact if exact is not None else self.precise

    @cached_property
    def precise(self):
        """The matrices at 60 and 90 digits (:class:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices`;
        None without states or above its size limits): the derivatives of the DC gains are decided on them."""
        from ehspcs_sym.analysis.linear import BalancedSystem
        from ehspcs_sym.analysis.precise_gains import precise_matrices
        import numpy as np

        if not self.numeric.A.size:
            return None
        from ehspcs_sym.analysis.zero_modes import exact_nullity, structural_nullity

        balanced = BalancedSystem.of(self.numeric)
        nullity = int(np.sum(balanced.singular_values <= balanced.rank_tolerance))
        if nullity != structural_nullity(self.numeric.A):  # (the doubles' count in doubt: the checked exact one)
            nullity = exact_nullity(self.space, self.parameters)
        return None if nullity is None else precise_matrices(self.space, self.parameters, nullity)


def as_system(model: SymbolicSystem | str | Path | None, parameters: Mapping[str, float] | None = None) -> SymbolicSystem:
    """A derived system: ``model`` itself, or the model file it names (None: the built-in model),
    compiled with ``parameters`` (``--set``) so that its checks judge the values that will run."""
    if isinstance(model, SymbolicSystem):
        return model
    from ehspcs_sym.pipeline import compile_model

    return compile_model(model, parameters)


def parameter_values(system: SymbolicSystem, parameters: Mapping[str, float] | None) -> dict[str, float]:
    """The model's values with ``parameters`` replacing some; refuses unknown or non-finite ones, and
    values the laws do not allow (checked as ``compile_model`` checks the file's: a resistor law that
    generates power with the new values is refused here as it is by ``inspect --set``)."""
    from ehspcs_sym.laws import check_laws
    from ehspcs_sym.model.checks import override_parameters

    if not parameters:
        return dict(system.graph.parameter_values)
    values = override_parameters(system.graph, dict(parameters)).parameter_values
    check_laws(system, values)
    return values


def linearise_at(
    model: SymbolicSystem | str | Path | None,
    parameters: Mapping[str, float] | None = None,
    at: Mapping[str, float] | None = None,
) -> Linearisation:
    """Derive (if needed), linearise at ``at`` and evaluate at the parameter values.

    Raises
    ------
    ModelError
        For an unknown parameter, state or input name, or values that do not
        give finite matrices.
    AnalysisError
        For values at which double precision cannot tell the zero modes
        (:func:`~ehspcs_sym.analysis.zero_modes.check_zero_modes`).
    """
    from ehspcs_sym.analysis.zero_modes import check_zero_modes

    system = as_system(model, parameters)
    values = parameter_values(system, parameters)
    space = linearise(system, at, movable=True)  # checks the laws at a non-zero ``at`` with the file's values
    if parameters and at and any(at.values()):
        from ehspcs_sym.laws import check_laws

        check_laws(system, values, at, active=True)
    if not isinstance(values, dict):
        raise ModelError("parameter values must be a mapping of names to numbers")
    numeric = space.numeric(values)
    check_zero_modes(space, numeric, values, {"--set": dict(parameters or {}), "--at": dict(at or {})})
    return Linearisation(system, space, numeric, values)
