"""The drive limits a model may declare and the measured outputs they act on.

A model declares a current limit with the parameter ``i_max`` and a speed
limit with ``omega_max``; each acts on a measured output, ``i`` (motor
current) and ``omega`` (motor speed).  A declared limit whose output is
missing cannot be applied: every command that applies the limits
(``simulate``'s controller, ``capability``'s steady envelope) refuses the
model with the same one-line message rather than silently dropping the limit.
"""

from __future__ import annotations

from collections.abc import Iterable

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError

LIMIT_OUTPUTS = {"i_max": "i", "omega_max": "omega"}
"""Each drive limit (a model parameter) and the output it limits."""

OUTPUT_MEANINGS = {"i": "motor current", "omega": "motor speed"}


def declared_limits(system: SymbolicSystem) -> list[str]:
    """The drive limits ``system`` declares as parameters, in :data:`LIMIT_OUTPUTS` order."""
    return [name for name in LIMIT_OUTPUTS if name in system.graph.parameter_values]


def require_limit_outputs(system: SymbolicSystem, measured: Iterable[str] | None = None) -> list[str]:
    """Refuse a model that declares a drive limit without the outputs the limit needs.

    Parameters
    ----------
    system
        The derived model.
    measured
        The outputs every declared limit needs (``simulate``'s controller
        reads both ``i`` and ``omega`` for either limit); by default each
        limit needs its own output (:data:`LIMIT_OUTPUTS`).

    Returns
    -------
    list of str
        The declared limits (empty when there are none: nothing is needed).

    Raises
    ------
    EhspcsError
        Naming the declared limits, the outputs they need and the missing ones.
    """
    wanted = declared_limits(system)
    if not wanted:
        return wanted
    needed = list(measured) if measured is not None else [LIMIT_OUTPUTS[name] for name in wanted]
    missing = [name for name in needed if name not in system.output_names]
    if missing:
        plural = len(wanted) > 1
        outputs = " and ".join(f"{name} ({OUTPUT_MEANINGS[name]})" for name in needed)
        raise EhspcsError(f"{system.graph.source}: the drive limit{'s' if plural else ''} {', '.join(wanted)} "
                          f"need{'' if plural else 's'} the measured output{'s' if len(needed) > 1 else ''} {outputs}; "
                          f"missing: {', '.join(missing)}")
    return wanted
