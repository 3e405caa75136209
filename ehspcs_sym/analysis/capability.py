"""The steady envelope of a drive from its derived model: the largest load held still and the force-speed curve.

A steady state of the model with the load moving at a constant speed
``v`` (or held, ``v = 0``) solves ``f(x, u) = 0`` for every state except the
positions (the states whose derivative is that speed, or the output ``v``), with
the positions held where they are.  The speed is the load's own: the flow of
the bond of the load input ``F`` (:func:`load_speed`; m/s for a force, rad/s
for a torque), not whatever output is called ``v`` (a piston behind a screw
while ``F`` is a shaft torque, a speed in mm/s).  Every input but ``U`` and
``F`` (a second load, a torque on the shaft) is held at 0 (:func:`held_inputs`),
never solved for.  The other integrators (an angle inside a
law, an energy meter: :func:`integral_states`) are held at 0 and their rows
dropped: their rate row cannot decide where they rest.  One drive limit closes
the system:

* the voltage limit, ``U = u_max``;
* the current limit, ``i = i_max`` (the model parameter ``i_max`` and an output ``i``);
* the speed limit, ``omega = omega_max`` (the parameter ``omega_max`` and an output ``omega``).

A declared limit whose output is missing is refused (one line, as ``simulate``
refuses it: :func:`~ehspcs_sym.drive_limits.require_limit_outputs`), never dropped.

For a hold the load is the unknown (``max_hold_force_N``); along the
envelope the load is given and the speed is the unknown.  At each point the
limit that binds is the one whose solution respects all the others.  The
equations are solved by Newton's method on the exact Jacobian with
least-squares steps (the paper's model conserves its oil volume, so its
steady states form a line: the minimum-norm one is taken), and refused when
the residual does not vanish beside the size of each equation's own terms; every test is relative, so a drive limit
scaled by any factor takes the same steps, and a steady state whose states would lie below the smallest normal
double is refused in one line, never given to a few digits.  For the paper's model the hold is the
balance of FACTS' hand computation: pressure ``F/A``, leakage through
``R_p`` and ``R_c``, torque ``D_p dp``, current ``torque/K_t``, voltage
``R_w i + K_t omega``.
"""

from __future__ import annotations

import copy
import functools
import math
from dataclasses import asdict, dataclass

import numpy as np
import sympy

from ehspcs_sym.analysis.equilibrium import row_terms
from ehspcs_sym.analysis.rod_force import DriveUnits, load_units, rod_force
from ehspcs_sym.analysis.sympy_rules import sympy_diff, sympy_jacobian
from ehspcs_sym.analysis.travel import far_offsets, law_limit, travel_terms
from ehspcs_sym.drive_limits import require_limit_outputs
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.lambdified import lambdified


RESOLUTION = 1e-8
"""The relative residual a steady solve is accepted at (to the size of each row's terms); a speed or current below
it, relative to its own scale, is the solve's rounding and is reported as 0."""


ROUNDING = 16 * np.finfo(float).eps
"""The relative rounding of a row's terms: an unknown is known to this fraction of what moves a row it enters by
its terms' size (:meth:`_Steady._pinned`)."""


TINY = float(np.finfo(float).tiny)
"""The smallest normal double (2.2e-308): below it a double's rounding is no longer relative, and a steady state
there is refused, not given to a few digits."""


class CapabilityError(EhspcsError):
    """The model has no steady state at a drive limit (or lacks what the analysis needs)."""


class OutsideLimitsError(CapabilityError):
    """No steady motion respects every drive limit (:meth:`_Limits.moving`); ``reason`` says what the last one
    tried would take."""

    def __init__(self, message: str, reason: str):
        super().__init__(message)
        self.reason = reason


class UnresolvedError(CapabilityError):
    """A steady state at the drive limit would lie below what a double resolves: refused, never taken as the
    absence of a steady state (no reverse hold, no steady motion)."""


@dataclass(frozen=True)
class SteadyPoint:
    """One steady state at a drive limit."""

    load_N: float
    rod_force_N: float
    speed_m_s: float  # the load's own speed (the flow of F's bond), in Capability.speed_unit
    voltage_V: float
    current_A: float
    omega_rad_s: float | None
    binding: str


@dataclass(frozen=True)
class Capability:
    """``capability --json``: the limits, the largest loads held still, the force-speed envelope."""

    model: str
    u_max: float
    i_max: float | None
    omega_max: float | None
    max_hold_force_N: float
    max_hold_force_at_voltage_limit_N: float
    max_hold_force_at_current_limit_N: float | None
    hold: SteadyPoint
    envelope: tuple[SteadyPoint, ...]
    free_speed_m_s: float | None = float("nan")  # None: no steady motion, or none decided (steady_motion says why)
    steady_motion: str | None = None  # None: the envelope's speeds are steady; else why there is no steady motion
    motion: str | None = None  # how the envelope's steady motion was found where a position enters (a far force)
    hold_position_m: float = 0.0  # the position (every position state) the holds are evaluated at
    held_integrals: tuple[str, ...] = ()  # the integrators other than the positions, held at 0 (integral_states)
    held_inputs: tuple[str, ...] = ()  # the inputs other than U and F, held at 0 in every steady state (held_inputs)
    reverse_hold: SteadyPoint | None = None  # held at -u_max: the load pushing the other way (None: no such state)
    max_hold_force_reverse_N: float | None = None
    load_unit: str = "N"  # the SI units of every force and speed above, whatever their keys say: N*m and rad/s
    speed_unit: str = "m/s"  # for a rotary drive (rod_force.load_units)

    def load_limit(self, load: float) -> tuple[float, SteadyPoint] | None:
        """The load held at most beyond which ``load`` lies (the input ``F``, either way the bond points) and the
        hold that gives it; None when ``load`` is held, or lies on a side no hold was found for.

        The loads held still at the limits are those between the holds at ``+u_max`` and ``-u_max``
        (``hold.load_N`` and ``reverse_hold.load_N``, of either sign: a bond ``SF -> jx`` makes a positive ``F``
        push the piston forward, and ``+u_max`` then holds a negative ``F``; a weight heavier than the drive
        makes both negative)."""
        if self.reverse_hold is None:  # one side known: the loads pushing against +u_max, up to its hold
            h = self.hold
            return (h.load_N, h) if h.load_N * load > 0 and abs(load) > abs(h.load_N) else None
        low, high = sorted((self.hold, self.reverse_hold), key=lambda h: h.load_N)
        if load > high.load_N:
            return high.load_N, high
        if load < low.load_N:
            return low.load_N, low
        return None

    @property
    def units(self) -> DriveUnits:
        """The units and words the forces and speeds are printed in (a rotary drive's: N*m, rad/s, shaft torque)."""
        return DriveUnits(self.load_unit, self.speed_unit, "rad" if self.load_unit == "N*m" else "m")

    @property
    def max_hold_load_F_N(self) -> float:
        """The load input ``F`` of the hold at ``+u_max`` (signed as the input): the most load held that way, which
        differs from the rod force ``max_hold_force_N`` by the rod's other forces (a preload, a weight)."""
        return self.hold.load_N

    @property
    def max_hold_load_F_reverse_N(self) -> float | None:
        """The load input ``F`` of the hold at ``-u_max`` (None where there is none)."""
        return self.reverse_hold.load_N if self.reverse_hold is not None else None

    def as_json(self) -> dict:
        data = asdict(self)
        data["binding"] = self.hold.binding
        data["max_hold_load_F_N"] = self.max_hold_load_F_N
        data["max_hold_load_F_reverse_N"] = self.max_hold_load_F_reverse_N
        return data


class SteadyEquations:
    """The value-free side of :class:`_Steady`, prepared once per model structure.

    ``f(x, u)`` without the position rows, the speed ``v``, the current, ``omega``
    and the rod force, with their Jacobian in ``z = [x; u]``, as numpy functions
    of ``z`` and the parameter vector (``system.parameters`` order): every
    system of one structure, whatever its values, evaluates the same
    functions, so they are lambdified once, never per value set.  With
    ``substituted`` the system's own values are put into the expressions
    first (sympy folds the constants): the functions then serve only that
    value set, and round exactly as the rest state always has.
    """

    def __init__(self, system: SymbolicSystem, substituted: bool = False):
        missing = [n for n in ("U",) if n not in system.inputs] + [n for n in ("v",) if n not in system.output_names]
        if missing:  # the load input F is optional: the rest state sets it to 0, a model without it has none
            raise CapabilityError(f"{system.graph.source}: a steady state needs an input U (voltage) and an output v "
                                  f"(velocity); missing: {', '.join(missing)}")
        outputs = dict(zip(system.output_names, system.outputs))
        speed = load_speed(system)
        self.positions = [k for k, f in enumerate(system.rhs) if _follows(f, speed) or _follows(f, outputs["v"])]
        # positions that follow the output v but not the load's own speed (a piston behind a screw, the load on the
        # shaft): a travel of them is the load's only where they all do, at a ratio to it that no state or input moves
        self.apart = [k for k in self.positions if not _follows(system.rhs[k], speed)]
        self.apart_ratio = _ratio(outputs["v"], speed, system) if self.apart and self.apart == self.positions else None
        self.integrals = integral_states(system, self.positions)
        self.held_inputs = held_inputs(system)
        self.free = [k for k in range(len(system.states)) if k not in self.positions and k not in self.integrals]
        current = outputs.get("i", _source_flow(system, "U"))
        variables = [*system.state_symbols, *system.input_symbols]
        quantities = [*(system.rhs[k] for k in self.free), speed, current, outputs.get("omega", sympy.Integer(0)),
                      rod_force(system)]
        matrix = sympy.Matrix(quantities)
        values = {make_symbol(k): v for k, v in system.graph.parameter_values.items()}
        if substituted:
            matrix = matrix.xreplace(values)
        parameters = list(system.parameter_symbols)
        self.value = lambdified([variables, parameters], list(matrix), "numpy")
        terms = [row_terms(q) for q in matrix]  # the sizes that scale each row's residual
        self.term_rows = np.repeat(np.arange(len(terms)), [len(t) for t in terms])
        self.terms = lambdified([variables, parameters], [t for row in terms for t in row], "numpy")
        # the integrals that the steady quantities depend on (an angle in a law: r0*cos(th)), with where they enter
        self.acting_integrals = [k for k in self.integrals if system.state_symbols[k] in matrix.free_symbols]
        # = jacobian(); the DiracDelta of a step (sign, Heaviside) is its slope away from the step, 0, as
        # ehspcs_sym.derivatives takes it (numpy has no DiracDelta to evaluate)
        jacobian = [[entry.replace(sympy.DiracDelta, lambda *arguments: sympy.Integer(0)) if entry.has(sympy.DiracDelta)
                     else entry for entry in row] for row in sympy_jacobian(matrix, variables)]
        self.jacobian = lambdified([variables, parameters], jacobian, "numpy")
        self.has_omega = "omega" in outputs
        self.n, self.m = len(system.states), len(system.inputs)
        self._travel_of = (system, quantities)

    @functools.cached_property
    def springs(self) -> dict[str, list]:
        """The positions held by a stiffness that is the same at every position (:func:`_constant_stiffness`),
        found when first asked: a steady motion asks, a rest state never does (0.02 s of the rig's)."""
        system, quantities = self._travel_of
        return _constant_stiffness(system, self.positions, [system.rhs[k] for k in self.free] + [quantities[len(self.free)]])

    @functools.cached_property
    def travel(self):
        """The positions' other (nonlinear) laws in the quantities (:func:`~ehspcs_sym.analysis.travel.travel_terms`),
        split when first asked: only a traced envelope needs them, never a run's holds (0.05 s of the rig's)."""
        system, quantities = self._travel_of
        return travel_terms(system, self.positions, quantities)


def load_speed(system: SymbolicSystem) -> sympy.Expr:
    """The speed every steady state is held at or moved with: the flow of the load's own bond (the flow conjugate to
    the input ``F``, in its power over F's unit: m/s for a force, rad/s for a torque), else (a model without F) the
    output ``v``.  The output ``v`` is whatever the model calls it (a piston behind a screw while the load is a
    shaft torque, a speed in mm/s): the speed reported against ``F`` is the load's."""
    source = next((e.name for e in system.graph.elements if e.input == "F"), None)
    if source is None:
        return dict(zip(system.output_names, system.outputs))["v"]
    (bond,) = system.graph.bonds_of[source]
    return system.flows[bond.index]


def held_inputs(system: SymbolicSystem) -> list[int]:
    """The inputs other than the voltage ``U`` and the load ``F`` (a second load, a torque on the shaft), by index in
    ``system.inputs``: a steady solve holds them at 0, never solves for them (left free, a second load ``F2``
    took whatever value let the first be held: 303464 N for the 18328.1 N of ``tests/data/models/pump_two_cylinders.toml``)."""
    return [j for j, name in enumerate(system.inputs) if name not in ("U", "F")]


def _ratio(rate: sympy.Expr, speed: sympy.Expr, system: SymbolicSystem) -> sympy.Expr | None:
    """``rate / speed`` where no state or input enters it (a screw's lead: the piston's speed over the shaft's),
    else None."""
    ratio = sympy.cancel(rate / speed)
    return None if ratio.free_symbols & {*system.state_symbols, *system.input_symbols} else ratio


def _follows(rate: sympy.Expr, speed: sympy.Expr) -> bool:
    """Whether a state's rate is ``speed`` itself."""
    return rate.free_symbols <= speed.free_symbols and sympy.expand(rate - speed) == 0


def integral_states(system: SymbolicSystem, positions: list[int]) -> list[int]:
    """The integrators other than the positions (an angle ``th = f(jm)``, an energy or charge meter): states whose
    rate row does not hold the state itself, so it cannot decide where the state rests.  A steady solve holds them
    at 0 (where a run starts them) and drops their rows: what they integrate (the speed of a pump that spins to
    make up a leakage, the power drawn) need not vanish at a hold."""
    return [k for k, state in enumerate(system.states)
            if state.kind == "integrator" and k not in positions and state.symbol not in system.rhs[k].free_symbols]


def _constant_stiffness(system: SymbolicSystem, positions: list[int], equations: list) -> dict[str, list]:
    """The positions that enter the steady equations with a derivative that no state or input changes (a
    linear spring to ground: the same stiffness at every position), by name, with those derivatives."""
    variables = {*system.state_symbols, *system.input_symbols}
    springs = {}
    for k in positions:
        derivatives = [sympy_diff(f, system.state_symbols[k]) for f in equations]
        constant = [d for d in derivatives if d != 0 and not d.free_symbols & variables]
        if constant:
            springs[system.states[k].name] = constant
    return springs


def _turning_integrals(system: SymbolicSystem, equations: SteadyEquations) -> str | None:
    """Why a steady motion is not decided where an integrator held at 0 (an angle) enters the steady equations
    (a motion turns it, and the law it enters changes as it turns), or None."""
    if not equations.acting_integrals:
        return None
    names = ", ".join(system.states[k].name for k in equations.acting_integrals)
    return (f"the integrator {names} enters the steady equations (a law of it, held at 0 here), and the motion "
            "moves it, so the law changes along the motion")


def no_steady_motion(system: SymbolicSystem, springs: dict[str, list]) -> str | None:
    """Why no steady motion exists (a position pushes back with a stiffness that is the same at every
    position, so every constant voltage and load ends at rest), or None; judged at ``system``'s values."""
    values = {make_symbol(k): v for k, v in system.graph.parameter_values.items()}
    stiff = [name for name, terms in springs.items() if any(float(t.xreplace(values)) != 0 for t in terms)]
    if not stiff:
        return None
    return (f"none: the position {', '.join(stiff)} enters the force balance with a stiffness that is the same at every "
            "position (a spring to ground), so every constant voltage and load ends at rest: the DC gain U -> v is 0")


class _Steady:
    """``f(x, u) = 0`` with the positions fixed, and the measured quantities, at ``system``'s values."""

    def __init__(self, system: SymbolicSystem, equations: SteadyEquations | None = None):
        equations = equations or SteadyEquations(system, substituted=True)  # none shared: this value set's own
        self.system, self.equations = system, equations
        self.positions, self.free, self.has_omega = equations.positions, equations.free, equations.has_omega
        self.integrals = equations.integrals
        self.n, self.m = equations.n, equations.m
        self.held = [self.n + j for j in equations.held_inputs]  # the other inputs, held at 0 in z = [x; u]
        parameters = [system.graph.parameter_values[name] for name in system.parameters]
        self.shift = np.zeros(len(self.free) + 4)  # constant terms added to the quantities (a far force)
        self._value = lambda z: equations.value(z, parameters)
        self.jacobian = lambda z: equations.jacobian(z, parameters)
        self._terms = lambda z: equations.terms(z, parameters)

    @property
    def travel(self):
        """:attr:`SteadyEquations.travel` of the equations."""
        return self.equations.travel

    @property
    def springs(self) -> dict[str, list]:
        """:attr:`SteadyEquations.springs` of the equations."""
        return self.equations.springs

    def value(self, z: np.ndarray) -> np.ndarray:
        """The quantities at ``z`` (with :attr:`shift` added)."""
        return np.asarray(self._value(z), dtype=float) + self.shift

    def shifted(self, offsets: dict[int, float]) -> "_Steady":
        """The same equations with the constants ``offsets`` (quantity row -> value) added: the limits of the
        position-dependent forces far along a motion, with the positions kept at 0."""
        other = copy.copy(self)
        other.shift = self.shift.copy()
        for row, value in offsets.items():
            other.shift[row] += value
        return other

    def solve(self, fixed: dict[int, float], targets: dict[int, float], start: np.ndarray) -> np.ndarray:
        """Variables ``z = [x; u]`` with ``z[k] = fixed[k]``, the state equations and ``quantity[j] = targets[j]``.

        Refused (one line) where no steady state is met beside the rows' own terms, and where one would lie below
        what a double resolves (:meth:`_unresolved`)."""
        rows = list(range(len(self.free))) + list(targets)
        goal = np.array([0.0] * len(self.free) + list(targets.values()))
        held = set(self.positions) | set(self.integrals) | set(self.held)
        unknown = [k for k in range(self.n + self.m) if k not in fixed and k not in held]
        z = start.copy()
        z[self.held] = 0.0  # every input but U and F: held at 0, whatever the start
        for k, value in fixed.items():
            z[k] = value
        with np.errstate(all="ignore"):  # a value that overflows is refused below, never a numpy warning
            given = self._unresolved_given(fixed, targets)
            if given is not None:
                raise UnresolvedError(f"{self.system.graph.source}: no steady state resolved at this drive limit: {given}")
            z = self._newton(z, rows, goal, unknown)
            residual = np.asarray(self.value(z), dtype=float)[rows] - goal
            jac, size = self._sizes(z, rows, goal)
            pinned = self._pinned(jac[:, unknown], size, rows)
            target = np.asarray(rows) >= len(self.free)
            tolerance = RESOLUTION * self._scale(z, rows, goal) + np.where(target, ROUNDING * (jac[:, unknown] @ pinned), 0.0)
            met = bool(np.all(np.abs(residual) <= tolerance))
            unresolved = self._unresolved(np.where(size > tolerance, size, 0.0), rows, pinned, unknown)
        if unresolved is not None:  # beside the smallest normal double the rounding is no longer relative
            raise UnresolvedError(f"{self.system.graph.source}: no steady state resolved at this drive limit: {unresolved}")
        if not met:
            raise CapabilityError(f"{self.system.graph.source}: no steady state found at this drive limit (residual {np.abs(residual).max():.3g})")
        return z

    def _sizes(self, z: np.ndarray, rows: list[int], goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The Jacobian's magnitudes in ``rows`` (every variable's column) and each row's size: the sum of its terms'
        magnitudes at ``z``, with the goal and the constant shift."""
        jac = np.abs(np.asarray(self.jacobian(z), dtype=float)[rows])
        magnitudes = np.abs(np.broadcast_to(np.asarray(self._terms(z), dtype=float), self.equations.term_rows.shape))
        terms = np.bincount(self.equations.term_rows, weights=magnitudes, minlength=len(self.free) + 4)
        return jac, terms[rows] + np.abs(goal) + np.abs(self.shift[rows])

    def _scale(self, z: np.ndarray, rows: list[int], goal: np.ndarray) -> np.ndarray:
        """The size of each row: the sum of its terms' magnitudes at ``z`` (the equation's own terms, never the size
        of an unknown times its coefficient: an angle run off to 1e283 inside a cosine has terms of the cosine's
        size, and its residual of 6000 N was passed), plus each variable's natural size times its coefficient: the
        size at which it makes a term as large as the other terms of a row where its coefficient is not
        negligible (1e-3 of the row's largest).  A speed held at 0 by a rotor momentum of 8e-17 (rounding)
        otherwise has terms of 1e-16 only, and the hold was refused or kept by the last bit of the solve."""
        jac, size = self._sizes(z, rows, goal)
        significant = jac >= 1e-3 * jac.max(axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            natural = np.where(significant & (jac > 0), size[:, None] / jac, 0.0).max(axis=0)
        return size + jac @ natural

    def _pinned(self, jac: np.ndarray, size: np.ndarray, rows: list[int]) -> np.ndarray:
        """Each unknown's own size (``jac``: its columns' slopes): the largest ``size / slope`` over the state rows
        where its slope counts (1e-3 of its largest, the rows scaled by their largest slope), the change of it
        that moves such a row by its terms' size (0 where it enters none, or rows whose terms vanish).

        Times :data:`ROUNDING` it is what the unknown is known to, and a target is met within its slopes times
        those: a target whose terms vanish (``v = 0`` at a hold, ``v = p/I_c`` with ``p`` a rounding remnant) has
        no size of its own to be met to.  The paper model's ``p`` is fixed by the chambers' flow rows, so the
        speed to the rounding of the flows it would displace (1.4e-15 m/s at 1 V); a crank's mass momentum by its
        force row through the damper (its belt row is a remnant at a hold, every speed being 0: 1.4e-13 m/s).  The slopes
        that count are judged in the column, so a damper of 1e-20 N*s/m does not make the speed's rounding
        1e8 m/s.  Nothing is absolute, so the test is the same for a problem scaled by any factor (it was
        ``+ 1e-25`` on every row, which passed an unconverged solve at 1e-160 V, 3.33e-166 N for 3.50e-160 N, and
        refused a converged one at 1e-10 V)."""
        state = (np.asarray(rows) < len(self.free))[:, None]
        slopes = np.where(state, jac, 0.0)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            equilibrated = slopes * _reciprocal(slopes.max(axis=1, initial=0.0))[:, None]
            counts = (equilibrated > 0) & (equilibrated >= 1e-3 * equilibrated.max(axis=0, initial=0.0))
            pinned = np.where(counts, size[:, None] / np.where(counts, slopes, 1.0), 0.0).max(axis=0, initial=0.0)
        return np.where(np.isfinite(pinned), pinned, 0.0)

    def _unresolved_given(self, fixed: dict[int, float], targets: dict[int, float]) -> str | None:
        """Why a fixed variable or a target is below what a double resolves (a nonzero magnitude under the smallest
        normal double, :data:`TINY`), or None."""
        names = self._names()
        for k, value in fixed.items():
            if 0 < abs(value) < TINY:
                return f"{names[k]} = {value:.3g} lies below the smallest normal double ({TINY:.3g})"
        for value in targets.values():
            if 0 < abs(value) < TINY:
                return f"the target {value:.3g} lies below the smallest normal double ({TINY:.3g})"
        return None

    def _unresolved(self, size: np.ndarray, rows: list[int], pinned: np.ndarray, unknown: list[int]) -> str | None:
        """Why the steady state at ``z`` is below what a double resolves, or None: a row whose terms' size (``size``,
        0 where they are the rounding of the unknowns: the speed row of a hold), or an unknown whose own size
        (:meth:`_pinned`), is not 0 but under the smallest normal double (:data:`TINY`), where a double's
        rounding is no longer relative (the paper model's chamber volumes at ``--u-max`` 1e-305
        are 3e-316 m^3, known to 1e-8, and its free speed came out 2e-8 off)."""
        names, k = self._names(), len(self.free)
        small = [(pinned[j], names[v]) for j, v in enumerate(unknown) if 0 < pinned[j] < TINY]
        small += [(size[i], f"the terms of d{names[self.free[r]]}/dt" if r < k else "the terms of a limit's row")
                  for i, r in enumerate(rows) if 0 < size[i] < TINY]
        if not small:
            return None
        value, name = min(small)
        return (f"{name} would be about {value:.3g}, below the smallest normal double ({TINY:.3g}), where a double "
                "no longer holds its 16 digits")

    def _names(self) -> list[str]:
        """The names of ``z = [x; u]``: every state and input."""
        return [*(s.name for s in self.system.states), *self.system.inputs]

    def _newton(self, z: np.ndarray, rows: list[int], goal: np.ndarray, unknown: list[int]) -> np.ndarray:
        """Damped Newton iterations on the scaled equations; stops early on values that are not finite.

        Every test is relative, so a problem scaled by any factor (a linear model at ``--u-max`` 1e-150 or 1e100)
        takes the same steps: the rows are scaled by their Jacobian's largest entry and the unknowns by their
        columns' (an all-zero row or column by 1, never a floor such as 1e-300), the residual by its own largest
        scaled entry before its norm is taken (the norm of a 1e-160 residual squares to 0: every damped step then
        looked no better and the solve stopped at 1e-6 of a step, 3.33e-166 N for 3.50e-160 N), and the solve
        stops where each unknown's step is small beside its own scaled size, or where the residual no longer
        halves and the steps are small beside the largest unknown (not at a step of 1e-12 absolute: at 1e-10 V
        the first step already was, and the solve stopped one step short, residual 4.3e-19, refused; nor at
        steps small beside the largest alone: a turbulent leak's hold at 7.2e144 V stopped with its pump speed
        and load still falling into place, 3.8e-6 off)."""
        for _ in range(100):
            residual = self.value(z)[rows] - goal
            jac = np.asarray(self.jacobian(z), dtype=float)[np.ix_(rows, unknown)]
            if not (np.all(np.isfinite(residual)) and np.all(np.isfinite(jac))):  # LAPACK would fail on them
                raise CapabilityError(f"{self.system.graph.source}: no steady state found at this drive limit (the numbers overflow)")
            row_scale = _reciprocal(np.abs(jac).max(axis=1, initial=0.0))
            col_scale = _reciprocal(np.abs(jac * row_scale[:, None]).max(axis=0, initial=0.0))
            scaled = residual * row_scale
            reference = np.abs(scaled).max(initial=0.0)
            if reference == 0.0:  # met exactly (a rest at 0)
                break
            step = np.linalg.lstsq(jac * row_scale[:, None] * col_scale[None, :], -scaled / reference, rcond=1e-13)[0] * reference
            size, before = 1.0, np.linalg.norm(scaled / reference)
            for _ in range(30):  # damped: halve the step until the scaled residual falls
                trial = z.copy()
                trial[unknown] += size * step * col_scale
                after = np.linalg.norm((self.value(trial)[rows] - goal) * row_scale / reference)
                if after < before or size < 1e-6:
                    break
                size /= 2
            z = trial
            scaled_z = np.abs(z[unknown] / col_scale)
            if np.all(np.abs(step) <= 1e-12 * scaled_z) or (  # every unknown's step small beside itself, or
                    not after < 0.5 * before and np.all(np.abs(step) <= 1e-12 * scaled_z.max(initial=0.0))):  # stalled
                break
        return z

    def _require_resolved_hold(self, z: np.ndarray, rod: float) -> None:
        """Refuse (one line) a hold whose rod force is not resolved: not above its rounding over
        :data:`RESOLUTION`, the rounding being its slopes times the variables' magnitudes, times :data:`ROUNDING`.

        A hold against a weight or a preload balances the load against that force, so its rod force is their
        difference, known only to the rounding of theirs: the built-in model under 100 kg held 0 N at 1e-16 V
        (3.5e-16 N by linearity) and -2.8e-29 A at 1e-120 V, and the rig, with its 600 N pole preload, 2.2 N/V at
        1e-12 V for 3.49 N/V; they are now resolved from 3.5e-4 N (1e-4 V) and 2.2e-4 N (6e-5 V).  Scale-free: a
        hold of the plain model is resolved at any drive limit."""
        k = len(self.free)
        slopes = np.abs(np.asarray(self.jacobian(z), dtype=float)[k + 3])
        rounding = ROUNDING * float(slopes @ np.abs(z))
        if rounding > 0 and not abs(rod) > rounding / RESOLUTION:
            unit = load_units(self.system)[0]
            raise UnresolvedError(
                f"{self.system.graph.source}: no steady state resolved at this drive limit: the rod force held, "
                f"{rod:.3g} {unit}, is within the rounding of the forces it balances ({rounding:.3g} {unit}: a hold "
                f"is resolved from {rounding / RESOLUTION:.3g} {unit})")

    def point(self, z: np.ndarray, binding: str, held: bool = False) -> SteadyPoint:
        """The quantities at ``z``; ``held``: a hold, solved for ``v = 0`` (its speed is that target, not the
        rounding it was met to: ``-3e-31`` m/s on a screw drive), refused where its rod force is not resolved
        (:meth:`_require_resolved_hold`)."""
        q = self.value(z)
        k = len(self.free)
        rows = [k, k + 1, k + 2]  # a speed, current or rotor speed below the solve's resolution is its rounding: 0
        with np.errstate(all="ignore"):  # scaled beside the state rows, which give the variables their natural sizes
            scale = self._scale(z, list(range(k)) + rows, np.zeros(k + 3))[k:]
            q[rows] = np.where(np.abs(q[rows]) <= RESOLUTION * scale, 0.0, q[rows])
            if held:
                self._require_resolved_hold(z, float(q[k + 3]))
        return SteadyPoint(
            load_N=float(z[self.n + self.system.inputs.index("F")]) if "F" in self.system.inputs else 0.0,
            rod_force_N=float(q[k + 3]),
            speed_m_s=0.0 if held else float(q[k]),
            voltage_V=float(z[self.n + self.system.inputs.index("U")]), current_A=float(q[k + 1]),
            omega_rad_s=float(q[k + 2]) if self.has_omega else None, binding=binding,
        )


def _reciprocal(sizes: np.ndarray) -> np.ndarray:
    """``1 / sizes``, with 1 where a size is 0 (a row or column without a slope at the point: nothing to scale) or
    below the smallest normal double (its reciprocal would overflow)."""
    with np.errstate(divide="ignore", over="ignore"):
        return np.where(sizes >= TINY, 1.0 / sizes, 1.0)


def _source_flow(system: SymbolicSystem, name: str) -> sympy.Expr:
    """The flow of the source driven by input ``name`` (the current drawn from the supply)."""
    for element in system.graph.elements:
        if element.input == name:
            (bond,) = system.graph.bonds_of[element.name]
            return system.flows[bond.index]
    raise CapabilityError(f"{system.graph.source}: no source is driven by input {name}")


def capability(system: SymbolicSystem, u_max: float = 380.0, points: int = 11,
               equations: SteadyEquations | None = None, position: float = 0.0, trace: bool = True) -> Capability:
    """The steady envelope at the voltage limit ``u_max`` and the model's ``i_max`` and ``omega_max``.

    The holds (at ``+u_max`` and ``-u_max``) are evaluated with every position
    at ``position`` (a spring to ground takes its share there).  The envelope
    is the steady motion: where a position enters the force balance through a
    law that is not a constant stiffness, the motion carries it far, so the
    envelope is solved with the law's limit there (:mod:`~ehspcs_sym.analysis.travel`),
    in the direction the drive then moves, and ``motion`` says so; where that
    limit is not finite or not decided there is no envelope (``free_speed_m_s``
    None, ``steady_motion`` says why).

    ``equations`` (:class:`SteadyEquations` of a system of this structure) saves
    the symbolic work; the values are always ``system``'s (without it the
    values are substituted into the expressions, which rounds differently in
    the last bits).  Without ``trace`` only the holds are solved (what a run's
    "cannot hold" warning compares, :meth:`Capability.load_limit`): no
    envelope, ``free_speed_m_s`` None, and no limit of a position's law taken.

    Raises
    ------
    CapabilityError
        When the model lacks U, F or v, or has no steady state at a limit.
    EhspcsError
        When the model declares ``i_max`` without an output ``i`` or ``omega_max`` without ``omega``.
    """
    if not (np.isfinite(u_max) and u_max > 0):
        raise EhspcsError(f"--u-max {u_max}: must be a positive voltage")
    missing = [n for n in ("U", "F") if n not in system.inputs] + [n for n in ("v",) if n not in system.output_names]
    if missing:  # a hold solves for the load it holds: without a load input F there is none to find
        raise CapabilityError(f"{system.graph.source}: capability needs inputs U (voltage) and F (the load it holds) "
                              f"and an output v (velocity); missing: {', '.join(missing)}")
    require_limit_outputs(system)  # a declared limit without its output would be dropped: optimistic numbers
    steady = _Steady(system, equations)
    values = system.graph.parameter_values
    limits = _Limits(system, steady, u_max, values.get("i_max"), values.get("omega_max"))
    start = np.zeros(steady.n + steady.m)
    start[steady.positions] = position
    hold, hold_voltage, hold_current, guess = limits.hold(steady, u_max, start)
    try:  # the load pushing the other way: held at -u_max (None where the model has no such steady state)
        reverse = limits.hold(steady, -u_max, start)[0]
    except UnresolvedError:
        raise
    except CapabilityError:
        reverse = None
    result = dict(
        model=system.graph.name, u_max=u_max, i_max=limits.i_max, omega_max=limits.omega_max,
        max_hold_force_N=abs(hold.rod_force_N), max_hold_force_at_voltage_limit_N=abs(hold_voltage.rod_force_N),
        max_hold_force_at_current_limit_N=abs(hold_current.rod_force_N) if hold_current else None,
        hold=hold, hold_position_m=position, reverse_hold=reverse,
        max_hold_force_reverse_N=abs(reverse.rod_force_N) if reverse else None,
    )
    result["load_unit"], result["speed_unit"] = load_units(system)
    result["held_integrals"] = tuple(system.states[k].name for k in steady.integrals)
    result["held_inputs"] = tuple(system.inputs[k - steady.n] for k in steady.held)
    if not trace:
        return Capability(**result, envelope=(hold,), free_speed_m_s=None, steady_motion="not traced: the holds only")
    if (turning := _turning_integrals(system, steady.equations)) is not None:
        return Capability(**result, envelope=(hold,), free_speed_m_s=None, steady_motion=f"none decided: {turning}")
    motion = no_steady_motion(system, steady.springs)
    if motion is not None:  # held still is the only steady state with the piston where it is: no envelope to trace
        return Capability(**result, envelope=(hold,), free_speed_m_s=0.0, steady_motion=motion)
    moving, said = _far_motion(system, steady, limits)
    if moving is None:
        return Capability(**result, envelope=(hold,), free_speed_m_s=None, steady_motion=said)
    if moving is not steady:  # the motion meets the far force: it stalls at another load than the hold's
        stall, _, _, guess = limits.hold(moving, u_max, np.zeros(steady.n + steady.m))
    else:
        stall = hold
    envelope = []
    for load in np.linspace(stall.load_N, 0.0, points)[1:]:  # from the stall down: each point starts the next
        guess, point = limits.moving(moving, load, guess)
        envelope.append(point)
    envelope = [*reversed(envelope), stall]
    return Capability(**result, envelope=tuple(envelope), free_speed_m_s=envelope[0].speed_m_s, motion=said)


class _Limits:
    """The drive's limits and the indices of the variables and quantities they act on."""

    def __init__(self, system: SymbolicSystem, steady: _Steady, u_max: float, i_max: float | None, omega_max: float | None):
        self.u_max, self.i_max, self.omega_max = u_max, i_max, omega_max
        self.iu, self.ifo = steady.n + system.inputs.index("U"), steady.n + system.inputs.index("F")
        k = len(steady.free)
        self.speed, self.current, self.omega = k, k + 1, k + 2

    def hold(self, steady: _Steady, u: float, start: np.ndarray) -> tuple[SteadyPoint, SteadyPoint, SteadyPoint | None, np.ndarray]:
        """Held still (``v = 0``) at the voltage ``u`` (``+-u_max``), or at the current or speed limit (of the sign
        the voltage hold has) where the voltage alone would exceed it: the hold, the voltage's and the current's
        holds, and the solution."""
        at_voltage = steady.solve({self.iu: u}, {self.speed: 0.0}, start)
        hold_voltage = steady.point(at_voltage, "voltage", held=True)
        hold, hold_current, guess = hold_voltage, None, at_voltage
        if self.i_max is not None:
            target = math.copysign(self.i_max, hold_voltage.current_A)
            at_current = steady.solve({}, {self.speed: 0.0, self.current: target}, at_voltage)
            hold_current = steady.point(at_current, "current", held=True)
            if abs(hold_voltage.current_A) > self.i_max:
                hold, guess = hold_current, at_current
        if self.omega_max is not None and abs(hold.omega_rad_s) > self.omega_max:  # the motor would turn faster than allowed
            target = math.copysign(self.omega_max, hold.omega_rad_s)
            at_speed = steady.solve({}, {self.speed: 0.0, self.omega: target}, guess)
            hold, guess = steady.point(at_speed, "speed", held=True), at_speed
        return hold, hold_voltage, hold_current, guess

    def moving(self, steady: _Steady, load: float, guess: np.ndarray) -> tuple[np.ndarray, SteadyPoint]:
        """The steady motion under ``load`` at ``+u_max``, or at the current or speed limit where it binds (of the
        sign the motion beyond it has): the first of these that respects every limit.

        Refused (one line) where none does.  The current and speed limits were targets of ``+i_max`` and
        ``+omega_max`` whatever the motion's sign, and the speed-limited point was taken without a look at the
        others: a torsion spring of 2000 N*m back-driving the rotary drive of ``tests/data/rotary`` gave a free
        speed of +3000 rad/s at 6393 V and 6867 A, beside limits of 380 V and 60 A."""
        z = steady.solve({self.iu: self.u_max, self.ifo: load}, {}, guess)
        point = steady.point(z, "voltage")
        candidates = [(z, point)]
        if self.i_max is not None and abs(point.current_A) > self.i_max:
            z = steady.solve({self.ifo: load}, {self.current: math.copysign(self.i_max, point.current_A)}, z)
            point = steady.point(z, "current")
            candidates.append((z, point))
        if self.omega_max is not None and abs(point.omega_rad_s) > self.omega_max:
            z = steady.solve({self.ifo: load}, {self.omega: math.copysign(self.omega_max, point.omega_rad_s)}, z)
            point = steady.point(z, "speed")
            candidates.append((z, point))
        for z, point in candidates:
            if self._within(point):
                return z, point
        reason = (f"none within every drive limit (at its {point.binding} limit it would take {point.voltage_V:.4g} V, "
                  f"{point.current_A:.4g} A" + (f", {point.omega_rad_s:.4g} rad/s" if point.omega_rad_s is not None else "") + ")")
        raise OutsideLimitsError(f"{steady.system.graph.source}: no steady motion under a load of {load:g} "
                                 f"{load_units(steady.system)[0]}: {reason}", reason)

    def _within(self, point: SteadyPoint) -> bool:
        """Whether a steady point respects every limit (to :data:`RESOLUTION` of each: the limit it is solved at is
        met to that)."""
        bound = 1 + RESOLUTION
        return (abs(point.voltage_V) <= self.u_max * bound
                and (self.i_max is None or abs(point.current_A) <= self.i_max * bound)
                and (self.omega_max is None or point.omega_rad_s is None or abs(point.omega_rad_s) <= self.omega_max * bound))


def _far_motion(system: SymbolicSystem, steady: _Steady, limits: _Limits) -> tuple[_Steady | None, str | None]:
    """The equations the steady motion at ``+u_max`` meets, with what was found, or None and why there is none.

    Without a position in the steady quantities: ``steady`` itself (and None).  Otherwise, for each direction
    where every position-dependent part has a finite limit (:func:`~ehspcs_sym.analysis.travel.far_offsets`),
    the unloaded motion is solved with those limits; it is the motion where it moves that way."""
    terms = steady.travel
    if not terms.rows:
        return steady, None
    values = system.graph.parameter_values
    if (apart := steady.equations.apart) and not _same_way(steady.equations.apart_ratio, values):
        names = ", ".join(system.states[k].name for k in apart)  # its travel is not the load's (or of another sign)
        return None, (f"none decided: {terms.named()} enters the force balance through a law that is not a constant "
                      f"stiffness, and the position {names} moves with the output v, not at a positive ratio to the "
                      "load F's own speed, so its travel along the motion is not decided here. No free speed or "
                      "force-speed curve is given")
    why, decided = [], True
    for direction in (1, -1):
        where = "+inf" if direction > 0 else "-inf"
        offsets, said = far_offsets(terms, values, direction)
        if offsets is None:
            why.append(f"as the position goes to {where} its force {said}")
            decided = decided and said.startswith("has no finite limit")
            continue
        moving = steady.shifted(offsets)
        try:
            _, free = limits.moving(moving, 0.0, np.zeros(steady.n + steady.m))
        except UnresolvedError:
            raise
        except CapabilityError as error:
            found = f": {error.reason}" if isinstance(error, OutsideLimitsError) else " was found"
            why.append(f"as the position goes to {where} its force {said}, but no unloaded steady motion with it{found}")
            decided = decided and isinstance(error, OutsideLimitsError)  # a motion beyond the limits is none
            continue
        forces = law_limit(terms, values, direction)
        force = "; ".join(f"{element}'s law tends to {value:.6g}" for element, value in forces.items())
        said = f"{said}{f' ({force})' if force else ''}"
        if free.speed_m_s * direction > 0:
            return moving, (f"toward {where}: as the position goes to {where} the force of {terms.named()} {said}, and the steady motion is solved with "
                            "that limit force (the force the motion meets), not with the force at the hold's position")
        why.append(f"as the position goes to {where} its force {said}, but against it the unloaded drive "
                   f"({_binding_words(free, limits)}) moves {'the other way' if free.speed_m_s * direction < 0 else 'not at all'}")
    return None, (f"{'none' if decided else 'none decided'}: {terms.named()} enters the force balance through a law that "
                  "is not a constant stiffness, and a constant-speed motion needs that force to tend to a finite limit "
                  f"along the motion: {'; '.join(why)}. No free speed or force-speed curve is given")


def _same_way(ratio: sympy.Expr | None, values: dict[str, float]) -> bool:
    """Whether the positions move at ``ratio`` (positive, finite) times the load's speed, so a travel toward +inf is
    the load moving forward."""
    if ratio is None:
        return False
    try:
        number = float(ratio.xreplace({make_symbol(k): v for k, v in values.items()}))
    except TypeError:
        return False
    return math.isfinite(number) and number > 0


def _binding_words(point: SteadyPoint, limits: "_Limits") -> str:
    """The limit a steady motion is at, as a message names it: ``at its current limit 1e-09 A, -150 V``."""
    if point.binding == "current":
        return f"at its current limit {limits.i_max:g} A, {point.voltage_V:.4g} V"
    if point.binding == "speed":
        return f"at its speed limit {limits.omega_max:g} rad/s, {point.voltage_V:.4g} V"
    return f"at its voltage limit {limits.u_max:g} V"


def capability_text(result: Capability) -> str:
    """A short table of the envelope, for the terminal (forces and speeds in the model's units: N*m and rad/s for a
    rotary drive)."""
    limits = f"U <= {result.u_max:g} V" + (f", i <= {result.i_max:g} A" if result.i_max else "") + (
        f", omega <= {result.omega_max:g} rad/s" if result.omega_max else "")
    h, r, force, speed = result.hold, result.reverse_hold, result.load_unit, result.speed_unit
    units = result.units
    lines = [
        f"{result.model}: {limits}",
        f"max_hold_force_N {result.max_hold_force_N:.6g} {force}: held still ({h.binding} limit binds: {h.voltage_V:.4g} V, "
        f"{h.current_A:.4g} A" + (f", {h.omega_rad_s:.4g} rad/s" if h.omega_rad_s is not None else "")
        + f"), {_held_forces(h, units)}",
        *([f"the other way: max_hold_force_reverse_N {result.max_hold_force_reverse_N:.6g} {force} ({r.binding} limit "
           f"binds: {r.voltage_V:.4g} V), {_held_forces(r, units)}"] if r is not None else []),
        f"held still with the positions at {result.hold_position_m:g}",
        *([f"the integrators {', '.join(result.held_integrals)} held at 0 (not solved for: what they integrate need "
           "not vanish at a hold)"] if result.held_integrals else []),
        *([f"the input{'s' if len(result.held_inputs) > 1 else ''} {', '.join(result.held_inputs)} held at 0 in every "
           "steady state above (only U, the drive, and F, the load, are set by the limits and the envelope)"]
          if result.held_inputs else []),
        *([f"steady motion: {result.steady_motion}"] if result.steady_motion else []),
        *([f"steady motion: {result.motion}"] if result.motion else []),
        f"| load F [{force}] | speed [{speed}] | voltage [V] | current [A] | binding |",
        "| --- | --- | --- | --- | --- |",
        *(f"| {p.load_N:.6g} | {p.speed_m_s:.6g} | {p.voltage_V:.4g} | {p.current_A:.4g} | {p.binding} |" for p in result.envelope),
    ]
    return "\n".join(lines) + "\n"


def _held_forces(point: SteadyPoint, units: DriveUnits) -> str:
    """Which force a hold holds at most: the rod force and the load input F, which differ by the rod's other forces
    (the rig's 600 N pole preload, a weight), or one number where they agree; a rotary drive's (a torque load) are
    the shaft torque and the shaft's other torques."""
    rod, load, unit, member = abs(point.rod_force_N), point.load_N, units.load, units.member
    held = f"a load F of at most {abs(load):.6g} {unit}" + (f" (F = {load:.6g} {unit})" if load < 0 else "")
    if f"{rod:.6g}" == f"{abs(load):.6g}":
        return f"{held}, the {units.force_words} (nothing else acts on the {member})"
    return (f"a {units.force_words} of at most {rod:.6g} {unit}, which is {held}: the difference, {abs(rod - abs(load)):.6g} "
            f"{unit}, is the other {'torques' if units.rotary else 'forces'} on the {member} (a preload, a weight)")


def rest_state(system: SymbolicSystem, position: float = 0.0, equations: SteadyEquations | None = None) -> dict[str, float]:
    """The steady state holding the piston still at ``position`` with no external load (``v = 0``, ``F = 0``, every
    other input held at 0).

    The positions (every state whose derivative is the piston velocity, e.g.
    ``x`` and the pole piece's ``x_pole``) are put at ``position``; the other
    states and the voltage ``U`` solve ``f(x, u) = 0`` with ``v = 0`` (the
    charged chambers and the spinning pump that hold a preloaded rod against
    the pump's leakage).  A model without a load input ``F`` needs none: its
    load is 0.  Returns every state and input by name; ``equations`` as
    :func:`capability` (without them the values are substituted).

    Raises
    ------
    CapabilityError
        When the model lacks U or v or has no such steady state.
    """
    steady = _Steady(system, equations)
    start = np.zeros(steady.n + steady.m)
    start[steady.positions] = position
    z = steady.solve(_loaded(system, steady, 0.0), {len(steady.free): 0.0}, start)
    return _by_name(system, z)


def _by_name(system: SymbolicSystem, z: np.ndarray) -> dict[str, float]:
    """``z = [x; u]`` as every state and input by name."""
    return dict(zip([*(s.name for s in system.states), *system.inputs], map(float, z)))


def steady_motion(system: SymbolicSystem, load: float, speed: float, equations: SteadyEquations | None = None) -> dict[str, float]:
    """The steady state moving the load at ``speed`` against ``load`` (the load's own speed, :func:`load_speed`, in
    m/s against a force in N, rad/s against a torque in N*m; ``F = load``), every other input held at 0.

    The positions stay where they start (0; a constant speed moves them, which
    a model whose force balance holds no position does not feel); every other
    state and the voltage ``U`` solve ``f(x, u) = 0`` without the position
    rows.  Returns every state and input by name; ``equations`` as
    :func:`capability`.  What Table 2's "moving piston" readings ask: the
    stage powers of the piston moving at 7 cm/s (or 70 um/s), not those of a
    closed loop that lags its ramp command.

    Raises
    ------
    CapabilityError
        When the model lacks U or v (or F, for a load), has no such steady state, or a position pushes back with a constant
        stiffness (a spring to ground: no constant speed is steady).
    """
    steady = _moving_steady(system, equations, f"{speed:g} m/s")
    z = steady.solve(_loaded(system, steady, load), {len(steady.free): speed}, np.zeros(steady.n + steady.m))
    return _by_name(system, z)


def steady_at_voltage(system: SymbolicSystem, load: float, voltage: float, equations: SteadyEquations | None = None) -> dict[str, float]:
    """The steady state at the constant voltage ``voltage`` [V] under ``load`` (``U = voltage``, ``F = load``, every
    other input held at 0).

    Where the voltage cannot hold the load this is the steady push-back a
    voltage-limited hold heads to (the speed ``v`` negative); the positions
    stay at 0 as in :func:`steady_motion`, and the same refusals apply.
    Returns every state and input by name, and the load's speed (:func:`load_speed`) as ``v``.
    """
    steady = _moving_steady(system, equations, f"{voltage:g} V")
    fixed = {steady.n + system.inputs.index("U"): voltage, **_loaded(system, steady, load)}
    z = steady.solve(fixed, {}, np.zeros(steady.n + steady.m))
    return {**_by_name(system, z), "v": float(steady.value(z)[len(steady.free)])}


def _loaded(system: SymbolicSystem, steady: _Steady, load: float) -> dict[int, float]:
    """The load input fixed at ``load`` (``{index in z: load}``); none for a model without a load input F, whose
    load is 0.

    Raises
    ------
    CapabilityError
        For a load other than 0 on a model without F.
    """
    if "F" in system.inputs:
        return {steady.n + system.inputs.index("F"): load}
    if load != 0:
        raise CapabilityError(f"{system.graph.source}: no steady state under a load of {load:g} N: the model has no "
                              "load input F")
    return {}


def _moving_steady(system: SymbolicSystem, equations: SteadyEquations | None, at: str) -> _Steady:
    """The steady equations of a constant-speed motion, refused where no such motion is steady (or decided)."""
    steady = _Steady(system, equations)
    if (why := _turning_integrals(system, steady.equations)) is not None:
        raise CapabilityError(f"{system.graph.source}: no steady motion at {at} decided here: {why}")
    if (why := no_steady_motion(system, steady.springs)) is not None:
        raise CapabilityError(f"{system.graph.source}: no steady motion at {at}: {why}")
    if steady.travel.rows:  # a nonlinear law of a position: the force changes as the piston moves
        raise CapabilityError(f"{system.graph.source}: no steady motion at {at} decided here: "
                              f"{steady.travel.named()} changes the force as the piston moves")
    return steady
