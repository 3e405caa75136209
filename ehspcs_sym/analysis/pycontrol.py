"""Export to python-control: a labelled ``control.StateSpace``."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ehspcs_sym.analysis.operating_point import linearise_at
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.statespace import NumericStateSpace


def numeric_to_control(numeric: NumericStateSpace, name: str | None = None):
    """``control.ss(A, B, C, D)`` with the state, input and output names as labels (no state removed)."""
    import control

    return control.ss(
        numeric.A, numeric.B, numeric.C, numeric.D,
        states=list(numeric.states), inputs=list(numeric.inputs), outputs=list(numeric.outputs),
        name=name, remove_useless_states=False,
    )


def to_control(
    model: SymbolicSystem | str | Path | None,
    parameters: Mapping[str, float] | None = None,
    at: Mapping[str, float] | None = None,
):
    """The model's linear(ised) state space as a ``control.StateSpace``.

    Parameters
    ----------
    model
        A derived :class:`~ehspcs_sym.equations.SymbolicSystem`, or a model
        file (None: the built-in paper model).
    parameters
        Values replacing some of the model's parameter values.
    at
        Operating point (state and input values by name) for a nonlinear
        model; missing ones are zero.

    Returns
    -------
    control.StateSpace
        ``A, B, C, D`` of eq. (16) at the parameter values, in the model's
        state order, with ``state_labels``, ``input_labels`` and
        ``output_labels`` the model's names and ``name`` the model's name.
    """
    point = linearise_at(model, parameters, at)
    return numeric_to_control(point.numeric, point.system.graph.name)
