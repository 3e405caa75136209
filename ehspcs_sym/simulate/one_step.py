"""The accuracy of the one-step-a-sample path of a large model, said once per run.

Above :data:`~ehspcs_sym.codegen.c_functions.DENSE_LIMIT` states ``simulate
--input`` takes each sample in one Radau IIA step (``<prefix>_step_sample``):
the error control of ``<prefix>_advance`` (``m`` steps a sample, doubled until
within 1e-9 of the states) would cost about 230x the run (the 4000-state
line's step response at ``h = 1e-4``: 75 s CPU against 0.33 s for 0.1 s of
it, mean ``m`` 138).  Instead every one-step sample is followed by its
embedded error estimate (``<prefix>_step_error``: one banded solve with the
real factor the step already holds, about +26 % of the stepping), and the run
warns when, for some state, the largest estimate of one step exceeds
:data:`ONE_STEP_TOLERANCE` of that state's scale: its largest magnitude over the run, or
:data:`QUANTITY_FLOOR` of the largest magnitude of any state of the same quantity
(:func:`state_quantities`: the same unit, the momenta of a line's lumps) where that is larger
(the 102-state line at ``h = 4e-3``: 0.19, its end pressure 10 % off; at
``h = 4e-4``: 5.8e-4, its states up to 1.2e-3 off; at ``h = 2e-4``: 4.6e-5, quiet; the 4000-state
line's step at ``h = 1e-4``: 2.8e-5, quiet).  The floor is for the states ahead of a wave front: a
300-lump line's G60 peaked at 1.15e-27 while G1 peaked at 557, and its estimate of 3.9e-31, 3.4e-4 of its
own peak, warned, though the whole run was within 1.8e-7 of the largest value of a Radau run at rtol 1e-10.
"""

from __future__ import annotations

import re
from collections.abc import Hashable, Sequence
from dataclasses import dataclass

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ehspcs_sym.equations import SymbolicSystem

ONE_STEP_TOLERANCE = 1e-4
"""The largest embedded estimate of one step, against the state's largest magnitude over the run, a run may
reach without a warning."""
RESOLVED_SCALE = np.finfo(float).tiny / np.finfo(float).eps
"""About 1e-292: a state whose largest magnitude over the run is at most this (subnormal, or nearly: the far
end of a line the step has not reached) is not judged (its 1 ulp was 0.2 of it on a 2000-state line)."""
NEGLIGIBLE = 1e-30
"""A state whose largest magnitude is at most this fraction of the largest of any state's is not judged (units
differ by far less; a 2000-lump line of its own values with a nonlinear R every 10th: 0.0055 at a state of
1.3e-291, the wave 200 lumps short of it)."""
QUANTITY_FLOOR = ONE_STEP_TOLERANCE
"""A state's scale is at least this fraction of the largest magnitude over the run of any state of its quantity:
an error of a state the run left near 0 (ahead of a wave front) is judged against ONE_STEP_TOLERANCE *
QUANTITY_FLOOR (1e-8) of its quantity's largest value, as an absolute tolerance of an error-controlled solver
is, not against its own 1e-27."""
_LUMP_INDEX = re.compile(r"_?[0-9]+\Z")
SUGGESTION_ORDER = 3
"""The ``--h`` suggested scales the estimate as O(h^3): it is O(h^4) for small ``h lambda``, less where ``h`` is
coarse (the 102-state line: 0.2 at ``h = 4e-3``, 0.011 at ``1e-3``), so the suggestion errs small."""


@dataclass(frozen=True)
class OneStepEstimate:
    """Of ``samples`` one-step samples of ``h``, ``estimated`` had an estimate; ``state`` the state whose largest
    estimate ``worst`` (at the sample starting at ``worst_t``) is largest against its largest magnitude ``scale``
    over the run, ``relative`` that ratio."""

    samples: int
    estimated: int
    h: float
    state: str
    worst: float
    worst_t: float
    scale: float
    relative: float

    @property
    def matters(self) -> bool:
        return self.relative > ONE_STEP_TOLERANCE

    def suggested_h(self) -> float:
        """The ``h`` at which the worst estimate would be about the tolerance (:data:`SUGGESTION_ORDER`)."""
        return self.h * (ONE_STEP_TOLERANCE / self.relative) ** (1.0 / SUGGESTION_ORDER)

    def warning(self) -> str | None:
        """The run's one warning line (None unless it :attr:`matters`)."""
        if not self.matters:
            return None
        return (f"above the dense limit each sample is one Radau IIA step without error control, and its embedded "
                f"error estimate reaches {self.worst:.3g} in {self.state} at t = {self.worst_t:.6g} s, "
                f"{self.relative:.3g} of its scale {self.scale:.3g} (its largest magnitude, at least {QUANTITY_FLOOR:g} of "
                f"the largest of its quantity; tolerance {ONE_STEP_TOLERANCE:g}): "
                f"the results may be that far off; choose --h {self.suggested_h():.2g} or smaller")

    def as_json(self) -> dict:
        return {"samples": self.samples, "estimated": self.estimated, "h_s": self.h, "state": self.state,
                "worst_estimate": self.worst, "worst_t_s": self.worst_t, "state_scale": self.scale,
                "relative_estimate": self.relative, "tolerance": ONE_STEP_TOLERANCE}


class EstimateTally:
    """The largest estimate of each state over a run's one-step samples, and where it was, and each state's
    largest magnitude (kept as the run goes: no temporary of the size of the run's states)."""

    def __init__(self, nx: int):
        self.largest = np.zeros(nx)
        self.worst = np.zeros(nx)
        self.at = np.zeros(nx, dtype=np.int64)
        self.samples = 0
        self.estimated = 0

    def add(self, k: int, state: np.ndarray, error: np.ndarray | None) -> None:
        """The estimate of the sample starting at sample ``k`` (None: none, a sample Newton halved) and the
        state it ended at."""
        np.maximum(self.largest, np.abs(state), out=self.largest)
        self.samples += 1
        if error is None:
            return
        self.estimated += 1
        size = np.abs(error)
        larger = size > self.worst
        self.worst[larger] = size[larger]
        self.at[larger] = k

    def result(self, h: float, state_names: tuple[str, ...],
               quantities: Sequence[Hashable] | None = None) -> OneStepEstimate | None:
        """What the run's estimates say against its states' scales (each state's largest magnitude, at least
        :data:`QUANTITY_FLOOR` of the largest of the states of its quantity, ``quantities`` one key a state;
        None: each state its own); None with no estimate."""
        if not self.estimated or not len(state_names):
            return None
        largest = self.largest
        # a state that stays subnormal, or 30 decades below the run's largest (the far end of a line the step has
        # not reached: its exponentially small tail), has no relative accuracy to speak of
        resolved = largest > max(RESOLVED_SCALE, NEGLIGIBLE * float(largest.max(initial=0.0)))
        scale = largest.copy()
        if quantities is not None:
            peaks: dict[Hashable, float] = {}
            for key, value in zip(quantities, largest.tolist()):
                peaks[key] = max(peaks.get(key, 0.0), value)
            np.maximum(scale, QUANTITY_FLOOR * np.array([peaks[key] for key in quantities]), out=scale)
        ratio = np.where(resolved, self.worst / np.where(resolved, scale, 1.0), 0.0)
        ratio[~np.isfinite(ratio)] = np.inf
        j = int(np.argmax(ratio))
        return OneStepEstimate(self.samples, self.estimated, h, state_names[j], float(self.worst[j]),
                               float(self.at[j] * h), float(scale[j]), float(ratio[j]))


def state_quantities(system: "SymbolicSystem") -> tuple[Hashable, ...]:
    """One key a state, equal for states of one physical quantity: its unit where the model's units give one,
    else its storage kind and its name without a trailing lump number (``G1``, ``G2``, ... of a line without
    units are one quantity; ``V1`` another)."""
    from ehspcs_sym.check import variable_units
    from ehspcs_sym.errors import EhspcsError

    try:
        units = variable_units(system).units
    except EhspcsError:
        units = {}
    keys = []
    for state in system.states:
        unit = units.get(state.name, (None, None))[0]
        keys.append(("unit", unit) if unit is not None else ("name", state.kind, _LUMP_INDEX.sub("", state.name)))
    return tuple(keys)
