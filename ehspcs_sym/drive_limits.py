"""The drive limits a model may declare and the measured outputs they act on.

A model declares a current limit with the parameter ``i_max`` and a speed
limit with ``omega_max``; each acts on a measured output, ``i`` (motor
current) and ``omega`` (motor speed).  A declared limit whose output is
missing cannot be applied: every command that applies the limits
(``simulate``'s controller, ``capability``'s steady envelope) refuses the
model with the same one-line message rather than silently dropping the limit.

One rule holds for a limit's value wherever it is read (the model file, ``--set``,
every command, the generated ``params_check``): it is positive and finite
(:func:`limit_value_problem`), and its unit, where one is written, is that of
:data:`LIMIT_UNITS`, angle included (:func:`limit_unit_problem`: ``omega_max`` in
``1/min`` or ``Hz`` has no angle, and would be 2*pi too small).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING

from ehspcs_sym.errors import EhspcsError, ModelError
from ehspcs_sym.units import angle_problem, parse_unit, parse_unit_text

if TYPE_CHECKING:
    from ehspcs_sym.equations import SymbolicSystem

LIMIT_OUTPUTS = {"i_max": "i", "omega_max": "omega"}
"""Each drive limit (a model parameter) and the output it limits."""

OUTPUT_MEANINGS = {"i": "motor current", "omega": "motor speed"}

LIMIT_UNITS = {"i_max": "A", "omega_max": "rad/s"}
"""The SI unit of each drive limit (the controller and the capability envelope read them so)."""

LIMIT_MEANINGS = {"i_max": "the current limit", "omega_max": "the speed limit"}


def limit_value_problem(name: str, value: float) -> str | None:
    """Why ``value`` is no value of the drive limit ``name`` (a phrase after ``name = value: ``), or None."""
    if name in LIMIT_OUTPUTS and not (value > 0 and math.isfinite(value)):
        return "a drive limit must be positive and finite"
    return None


def limit_unit_problem(name: str, unit: str) -> str | None:
    """Why ``unit`` (which parses) is not the unit of the drive limit ``name``, or None (also for a parameter
    that is no drive limit): its dimension is not that of :data:`LIMIT_UNITS`, or its angle differs
    (:func:`ehspcs_sym.units.angle_problem`)."""
    if name not in LIMIT_UNITS:
        return None
    wanted, what = LIMIT_UNITS[name], LIMIT_MEANINGS[name]
    try:
        given = parse_unit(unit)
    except ModelError:
        return None  # the reader reports the unit itself
    if given != parse_unit(wanted):
        return f"unit {unit!r} is [{given}], but {what} {name} is in {wanted} [{parse_unit(wanted)}]"
    return angle_problem(unit, wanted, what)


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
