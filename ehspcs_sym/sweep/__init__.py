"""Parameter sweeps and Monte Carlo runs of a scenario, on dask.distributed.

``ehspcs_sym.sweep(model, scenario, grid=..., samples=..., client=...)``
returns a pandas DataFrame with one row per point (see
:func:`ehspcs_sym.sweep.api.sweep`).  The package is itself callable so that
this reads as the one function it offers; its modules are the stages:
``points`` (grid, Monte Carlo, Latin hypercube), ``evaluate`` (one point on
the serial code path of ``energy --set``), ``engine`` (batches as Dask tasks,
the compiled library shipped by a worker plugin), ``store`` (the output and
the manifest of ``--resume``), ``api`` (the function that chains them).
Dask and pandas are imported only when a sweep runs.
"""

from __future__ import annotations

import sys
import types

SCHEDULER_TIMEOUT_S = 60.0
"""How long ``--scheduler ADDRESS`` waits for the scheduler to answer."""


def sweep(*args, **kwargs):
    """See :func:`ehspcs_sym.sweep.api.sweep`."""
    from ehspcs_sym.sweep.api import sweep as run

    return run(*args, **kwargs)


class _CallableModule(types.ModuleType):
    """``ehspcs_sym.sweep(...)`` calls :func:`sweep`; the package's modules stay reachable as attributes."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule

__all__ = ["SCHEDULER_TIMEOUT_S", "sweep"]
