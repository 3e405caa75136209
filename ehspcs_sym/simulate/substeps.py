"""The samples whose error control ran out of substeps, said once per run.

The generated ``<prefix>_advance`` takes each sample of ``h`` in ``m`` equal
Radau IIA steps, ``m`` doubled up to 4096.  A sample that holds a switch of a
step of a state in the right-hand side (``sign(v)``, ``max(x - d, 0)``) never
meets the tolerance by the embedded estimate: it ends at ``h/4096`` and the
switch is resolved to about that fraction of ``h``, not to the tolerance (an
integrator of ``sign(v)`` at ``h = 1e-3``: 2e-8 to 7e-8 s per switch).  The C
records such samples in its workspace (``<prefix>_advance_unmet``) with a
local error estimate per state (not a bound on the run's error: a tester's
event-located reference was 1.8 times the summed estimate at h = 3e-3, the
samples' errors carried on by the later ones); :func:`unmet_substeps` reads that record into the
run's one warning line and its ``--json`` entry.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FINEST = 4096
"""The most equal steps ``<prefix>_advance`` divides a sample into."""
ADVANCE_RTOL = 1e-9
"""The relative tolerance of ``<prefix>_advance`` (its ``ADVANCE_RTOL``)."""


@dataclass(frozen=True)
class UnmetSubsteps:
    """``count`` samples of ``samples`` ended at ``h/4096`` without meeting the tolerance; the first over
    ``[first_t, first_t + h)``; ``state`` the state whose local error estimate is largest against its largest
    magnitude over the run, ``bound`` that estimate summed over the samples, ``worst`` its largest in one
    sample, ``relative`` the sum over that magnitude."""

    count: int
    samples: int
    h: float
    first_t: float
    state: str
    bound: float
    worst: float
    relative: float

    @property
    def matters(self) -> bool:
        """Whether the estimate exceeds the tolerance against the run's own magnitudes (a state resting at 0 can miss
        its rounding-level floor by 1e-20 there: not worth a warning, though counted in ``--json``)."""
        return self.relative > ADVANCE_RTOL

    def warning(self) -> str | None:
        """The run's one warning line (None when the estimate does not :attr:`matter <matters>`)."""
        if not self.matters:
            return None
        return (f"{self.count} of {self.samples} samples ended at the finest substep (h/{FINEST} = "
                f"{self.h / FINEST:.3g} s) without meeting the tolerance ({ADVANCE_RTOL:g} relative): a switch of a "
                f"step inside them is resolved only to about h/{FINEST}; the first over t = [{self.first_t:.6g}, "
                f"{self.first_t + self.h:.6g}) s; their local error estimate: {self.bound:.3g} in {self.state} summed over "
                f"them ({self.relative:.3g} of its largest magnitude; {self.worst:.3g} in the worst one), an estimate, "
                f"not a bound on the run's error (it is carried on by the later samples); a smaller --h shrinks it")

    def as_json(self) -> dict:
        return {"count": self.count, "samples": self.samples, "substep_s": self.h / FINEST, "first_t_s": self.first_t,
                "state": self.state, "error_estimate": self.bound, "worst_sample_estimate": self.worst,
                "relative_error_estimate": self.relative}


def unmet_substeps(record, h: float, state_names: tuple[str, ...], states: np.ndarray) -> UnmetSubsteps | None:
    """What ``record`` (:class:`~ehspcs_sym.codegen.build.AdvanceRecord`, of samples ``0, 1, ...`` of a run of
    step ``h`` whose states are the rows of ``states``) says; None when every sample met the tolerance."""
    if record.unmet == 0 or not len(state_names):
        return None
    largest = np.abs(states).max(axis=0) if len(states) else np.zeros(len(state_names))
    scale = np.where(largest > 0, largest, 1.0)
    ratio = record.bound / scale
    j = int(np.argmax(ratio))
    return UnmetSubsteps(record.unmet, record.advanced, h, record.first * h, state_names[j], float(record.bound[j]),
                         float(record.worst[j]), float(ratio[j]))
