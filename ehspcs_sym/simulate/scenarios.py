"""The paper's two working conditions as data.

``step``: dynamic position following (Sec. 5.2): 2 s from rest, the position
command rises 3 mm at 0.75 s.  ``hold``: steady-state position holding
(Sec. 5.3): the position held at its command (zero) under a constant load
force, 70, 140 or 210 kN in the paper.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, replace

import numpy as np

from ehspcs_sym.errors import EhspcsError, did_you_mean


@dataclass(frozen=True)
class Scenario:
    """A position command and a load force over time, sampled every ``h`` seconds.

    Attributes
    ----------
    name, doc
    t_end, h
        Duration and controller sample time [s].
    x_start, x_step, t_step
        The command: ``x_start`` until ``t_step``, then ``x_step`` [m].
    x_rate
        A constant speed added to the command [m/s] (0: none): the slowly
        moving piston Table 2's cylinder column implies (F x 7.0e-5 m/s).
    load
        Constant load force on the piston [N]: the value of the input ``F``, which opposes positive motion
        when its bond points out of the piston's junction (``jx -> SF``, the library's models) and aids it
        when the bond points in (``SF -> jx``).
    """

    name: str
    doc: str
    t_end: float = 2.0
    h: float = 1e-4
    x_start: float = 0.0
    x_step: float = 0.0
    t_step: float = 0.0
    load: float = 0.0
    x_rate: float = 0.0

    @property
    def samples(self) -> int:
        return int(round(self.t_end / self.h)) + 1

    def times(self) -> np.ndarray:
        return np.arange(self.samples) * self.h

    def command(self) -> np.ndarray:
        t = self.times()
        return np.where(t >= self.t_step - 1e-12, self.x_step, self.x_start) + self.x_rate * t

    def loads(self) -> np.ndarray:
        return np.full(self.samples, float(self.load))

    def described(self, position_unit: str = "m") -> str:
        """``doc`` with the command's step in the model's position unit: the paper's ``+3 mm`` for a position in
        metres, ``+0.003 rad`` for an angle (the same 0.003 of the command, in the model's own unit)."""
        paper = f"+{self.x_step * 1e3:g} mm"
        if position_unit == "m" or not self.x_step or paper not in self.doc:
            return self.doc
        return self.doc.replace(paper, f"+{self.x_step:g} {position_unit}")

    def with_options(self, load: float | None = None, t_end: float | None = None, h: float | None = None) -> "Scenario":
        """A copy with the CLI's overrides; refuses non-positive or non-finite times."""
        changed = {k: v for k, v in {"load": load, "t_end": t_end, "h": h}.items() if v is not None}
        result = replace(self, **changed)
        check_run_times(result.t_end, result.h)
        if "load" in changed and not np.isfinite(changed["load"]):
            raise EhspcsError(f"--load {changed['load']}: must be a finite force in newtons")
        return result


def check_run_times(t_end: float, h: float) -> None:
    """Refuse a duration ``t_end`` or sample time ``h`` [s] that is not positive and finite, or a run that would end
    at another time than asked (``t_end`` not a whole number, at least 1, of samples ``h``): the closed and the
    open loop share it.

    Raises
    ------
    EhspcsError
        Naming the option (``--t-end``, ``--h``) and what it must be.
    """
    for flag, value in (("--t-end", t_end), ("--h", h)):
        if not (np.isfinite(value) and value > 0):
            raise EhspcsError(f"{flag} {value}: must be a positive number of seconds")
    steps = t_end / h  # within 1e-6 of a whole number either side (the run ends on the grid, at round(steps) h)
    if not math.isfinite(steps):
        raise EhspcsError(f"--t-end {t_end:.15g}: {t_end:.15g} s / {h:.15g} s is more samples than a double counts")
    if round(steps) < 1 or abs(steps - round(steps)) > 1e-6 * steps:
        raise EhspcsError(f"--t-end {t_end:.15g}: must be a whole number (at least 1) of samples of h = {h:.15g} s",
                          advice=[("--h", " (--h)")])  # energy and sweep sample at the default h: they have no --h


SCENARIOS = {
    "step": Scenario("step", "dynamic position following: +3 mm at 0.75 s (paper Sec. 5.2)", x_step=3e-3, t_step=0.75),
    "hold": Scenario("hold", "steady-state position holding under a constant load (paper Sec. 5.3)", load=70e3),
}


def scenario(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise EhspcsError(f"unknown scenario {name!r}{did_you_mean(name, SCENARIOS)} (valid: {', '.join(SCENARIOS)})") from None
