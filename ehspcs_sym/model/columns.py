"""Names a model may not take because an output file names a column of its own so.

Every data output puts the model's names beside columns the tool names
itself, in one header, so two columns of one name would be one column to a
reader (pandas keeps the last, a dict the last written):

- ``simulate --csv``: ``t``, the states, the inputs, the outputs and ``x_ref``
  (the position command of the closed loop);
- ``energy --csv`` (and the Fig. 9 curves): ``t``, ``P_<stage>`` for every
  stage, ``P_loss_<component>`` for every component that has a resistor
  (``other`` for the resistors of no component), ``H``, then the per-sample
  energies ``E_<stage>`` and ``E_loss_<component>``: a stage named
  ``loss_<component>`` would be that component's loss columns.

A name that would collide is refused at model load, naming the column and a
rename; the column names themselves are the CSV contract (README).
"""

from __future__ import annotations

from collections.abc import Iterable

from ehspcs_sym.graph import Element, ElementKind

TRAJECTORY_COLUMNS = {"t": "the time", "x_ref": "the closed loop's position command"}
"""The columns of ``simulate --csv`` the tool names itself (beside the states, inputs and outputs)."""

LOSS_PREFIX = "loss_"
"""A stage's column is ``P_<stage>``, a component's dissipation ``P_loss_<component>``: stages share this prefix."""


def loss_components(elements: Iterable[Element]) -> dict[str, None]:
    """The components that have a loss column ``P_loss_<component>`` in ``energy --csv``, in order: those with
    an R element (``other`` for an R of no component), as :func:`~ehspcs_sym.analysis.energy.power_samples`
    groups them."""
    return dict.fromkeys(e.component or "other" for e in elements if e.kind is ElementKind.R)


def stage_column_problem(stage: str, components: Iterable[str]) -> str | None:
    """Why stage ``stage``'s column ``P_<stage>`` is another column of ``energy --csv``, or None."""
    if stage.startswith(LOSS_PREFIX) and (component := stage[len(LOSS_PREFIX):]) in set(components):
        return (f"its columns P_{stage} and E_{stage} in energy --csv (and its Fig. 9 curve) would be the same "
                f"columns as the dissipation of component {component!r} (P_loss_<component>, E_loss_<component>); "
                f"rename the stage, "
                f"e.g. {component + '_loss'!r}")
    return None


def trajectory_column_problem(name: str) -> str | None:
    """Why a state, input or output named ``name`` would share a column of ``simulate --csv`` with one the tool
    names itself (:data:`TRAJECTORY_COLUMNS`), or None."""
    if name in TRAJECTORY_COLUMNS:
        return (f"simulate --csv names its column of {TRAJECTORY_COLUMNS[name]} {name!r}: the two would share one "
                f"column name; rename it, e.g. {name + '_1'!r}")
    return None
