"""Position controllers: fuzzy equivalent sliding-mode control (the paper's, ref. [8]) and a PI baseline.

The design (docs/controller.md) uses only what a drive measures: the piston
position ``x`` and velocity ``v``, the motor current ``i`` and speed
``omega`` (for the current limit), the load force, and the voltage it
applied.  From the derived linear model, for the parameter values it runs
with, it takes a reduced model ``x''' = -a2 x'' - a1 x' - a0 x + b U + b_load F``
(:func:`~ehspcs_sym.simulate.reduced.reduced_model`) and an observer of the
acceleration ``a`` and of the reduced model's error ``d``
(:func:`~ehspcs_sym.simulate.reduced.acceleration_observer`).  With the
position error ``e = x_ref - x`` the sliding variable is
``s = e'' + 2 lambda e' + lambda^2 e = -a - 2 lambda v + lambda^2 e`` (on
``s = 0`` the error decays with a double pole at ``-lambda``).  The equivalent
control makes ``ds/dt = 0`` on the reduced model; the switching term
``K(s, ds/dt) sat(s/phi) / b`` drives ``s`` to the boundary layer, its gain
adapted by four fuzzy rules.  The voltage is then limited to the window that
keeps the current at the next sample within ``+-i_max`` (tapered to 0 over the
last 5 % below the speed limit ``omega_max``, so the drive gives no torque
that would speed the motor past it), and to ``+-u_max``.

:class:`PythonController` is the same law in plain Python, and
:func:`python_closed_loop` runs it: the oracle the generated C
(``runtime/ehspcs_rt_control.c``) is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ehspcs_sym.drive_limits import declared_limits, require_limit_outputs
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError, did_you_mean
from ehspcs_sym.simulate.reduced import DesignError, acceleration_observer, motor_current_model, reduced_model
from ehspcs_sym.statespace import NumericStateSpace

KINDS = ("smc", "pi")
SURFACE_BANDWIDTH = 20.0
"""lambda [1/s]: the double pole of the error on the sliding surface."""
SPEED_TAPER = 0.05
"""The current window closes linearly over the last 5 % of the speed below ``omega_max``."""
OBSERVER_RATIO = 20.0
"""The observer's poles at ``-OBSERVER_RATIO * lambda`` (capped below the sample rate, see :func:`design_controller`).

400 s^-1, above the paper model's oil-column resonance (381 rad/s at R_p = 1e12), which the
reduced model leaves out: at 200 s^-1 the acceleration estimate lags that resonance and the
equivalent control's ``(a2 - 2 lambda) a / b`` term undamps it (the sampled loop inside the
boundary layer is unstable for R_w >= 1.6 Ohm at R_p = 1e12; docs/controller.md)."""


@dataclass(frozen=True)
class ControllerDesign:
    """Every number the controllers use (the C ``_loop`` struct, field for field).

    ``observer_phi`` (3x3) and ``observer_gamma`` (3x4, columns U, F, x, v) are
    row-major; the reduced model and the observer work in deviations from the
    operating point ``(x_rest, u_rest)`` the design linearised at; ``output_i = -1`` means no current limit, ``omega_max = inf`` no
    speed limit.
    """

    kind: str
    h: float
    u_max: float
    input_u: int
    input_load: int
    output_x: int
    output_v: int
    lam: float
    a0: float
    a1: float
    a2: float
    b: float
    b_load: float
    phi: float
    k0: float
    observer_bandwidth: float
    observer_phi: tuple[float, ...]
    observer_gamma: tuple[float, ...]
    u_rest: float = 0.0
    x_rest: float = 0.0
    output_i: int = -1
    output_omega: int = -1
    i_max: float = math.inf
    current_alpha: float = 0.0
    current_gain: float = 1.0
    current_emf: float = 0.0
    omega_max: float = math.inf
    speed_band: float = math.inf
    gain_small: float = 0.6
    gain_medium: float = 1.0
    gain_big: float = 1.6
    rate_scale: float = 60.0
    kp: float = 200.0  # V/m, and ki V/(m s): the smallest final error of a scan (docs/controller.md)
    ki: float = 2.0
    fit_warning: str = ""  # the reduced model's fit is poor (:meth:`~ehspcs_sym.simulate.reduced.ReducedModel.fit_warning`)


class PlantError(EhspcsError):
    """The model lacks the voltage input or the outputs the position controller needs."""


def plant_indices(system: SymbolicSystem) -> tuple[int, int, int, int]:
    """Indices of the voltage input ``U``, the load input ``F`` (-1 if none), the outputs ``x`` and ``v``."""
    missing = [n for n in ("U",) if n not in system.inputs] + [n for n in ("x", "v") if n not in system.output_names]
    if missing:
        raise PlantError(
            f"{system.graph.source}: the closed loop (simulate, energy, draw --scenario, sweep) needs an input U "
            "(voltage) and outputs x and v (position, velocity); "
            f"missing: {', '.join(missing)}"
        )
    load = system.inputs.index("F") if "F" in system.inputs else -1
    return system.inputs.index("U"), load, system.output_names.index("x"), system.output_names.index("v")


def check_limit_structure(system: SymbolicSystem) -> None:
    """Refuse drive limits that no value can make usable: ``omega_max`` without ``i_max``, or a limit without the
    outputs ``i`` and ``omega`` the current model reads (a sweep asks before any point runs, as every point would)."""
    if not declared_limits(system):
        return
    if "i_max" not in system.graph.parameter_values:
        raise EhspcsError(f"{system.graph.source}: the speed limit omega_max acts through the current limit: give i_max too")
    require_limit_outputs(system, measured=("i", "omega"))  # the current model reads both, for either limit


def _drive_limits(system: SymbolicSystem, numeric: NumericStateSpace, input_u: int, output_v: int, h: float) -> dict:
    """The current limit (parameter ``i_max``) and speed limit (``omega_max``), with the outputs ``i`` and ``omega``."""
    values, names = system.graph.parameter_values, system.output_names
    wanted = declared_limits(system)
    if not wanted:
        return {}
    check_limit_structure(system)
    limits = {"output_i": names.index("i"), "output_omega": names.index("omega")}
    for name in wanted:
        if not (values[name] > 0 and math.isfinite(values[name])):
            raise EhspcsError(f"{system.graph.source}: {name} = {values[name]}: a drive limit must be positive and finite")
    current = motor_current_model(numeric, input_u, limits["output_i"], limits["output_omega"], h)
    limits.update(i_max=float(values["i_max"]), current_alpha=current.alpha, current_gain=current.gain,
                  current_emf=current.emf)
    if "omega_max" in values:
        limits.update(omega_max=float(values["omega_max"]), speed_band=SPEED_TAPER * float(values["omega_max"]))
    return limits


def check_controller(kind: str, u_max: float) -> None:
    """Refuse an unknown controller ``kind`` or a voltage limit that is not positive (what
    :func:`design_controller` refuses before it looks at the model: a sweep asks it before any point runs)."""
    if kind not in KINDS:
        raise EhspcsError(f"unknown controller {kind!r}{did_you_mean(kind, KINDS)} (valid: {', '.join(KINDS)})")
    if not (np.isfinite(u_max) and u_max > 0):
        raise EhspcsError(f"voltage limit {u_max}: must be positive")


def design_controller(
    system: SymbolicSystem,
    numeric: NumericStateSpace,
    kind: str = "smc",
    h: float = 1e-4,
    u_max: float = 380.0,
    linear: bool = False,
    rest: tuple[float, float] = (0.0, 0.0),
) -> ControllerDesign:
    """The controller for a model with input ``U`` (and ``F``) and outputs ``x``, ``v`` (and ``i``, ``omega``).

    Designed from ``numeric``, the derived model at the values it runs with:
    the reduced model's ``a0, a1, a2, b, b_load``, the observer's poles at
    ``-min(20 lambda, 0.1 / h)``, and the drive limits of the model's
    parameters ``i_max`` [A] and ``omega_max`` [rad/s].  ``rest = (x, U)`` is
    the operating point ``numeric`` was linearised at (the position held and
    the voltage that holds it).  ``linear`` is accepted for
    callers of the old signature and changes nothing: the law never reads
    the plant's state.
    """
    del linear
    check_controller(kind, u_max)
    input_u, input_load, output_x, output_v = plant_indices(system)
    try:
        model = reduced_model(numeric, input_u, input_load, output_v, drive=drive_words(system))
    except DesignError as exc:
        reversed_voltage = _reversed_voltage(system, numeric, input_u, input_load, output_v)
        raise (reversed_voltage or exc) from None
    lam, phi = SURFACE_BANDWIDTH, 0.3
    bandwidth = min(OBSERVER_RATIO * lam, 0.1 / h)
    observer_phi, observer_gamma = acceleration_observer(model, bandwidth, h)
    return ControllerDesign(
        kind=kind, h=h, u_max=u_max, input_u=input_u, input_load=input_load, output_x=output_x, output_v=output_v,
        lam=lam, a0=model.a0, a1=model.a1, a2=model.a2, b=model.b, b_load=model.b_load, phi=phi, k0=60.0 * phi,
        observer_bandwidth=bandwidth, observer_phi=tuple(map(float, observer_phi.ravel())),
        observer_gamma=tuple(map(float, observer_gamma.ravel())), x_rest=float(rest[0]), u_rest=float(rest[1]),
        fit_warning=model.fit_warning() if kind == "smc" else "", **_drive_limits(system, numeric, input_u, output_v, h),
    )


def drive_words(system: SymbolicSystem) -> str:
    """The controller's input in the model's own terms: ``the input U [V]`` (its name and the unit the file gives it)."""
    unit = next((item.unit for item in system.graph.inputs if item.name == "U"), None)
    return f"the input U [{unit}]" if unit else "the input U"


def _reversed_voltage(system: SymbolicSystem, numeric: NumericStateSpace, input_u: int, input_load: int,
                      output_v: int) -> DesignError | None:
    """Why the design failed where the cause is the sign of the gain ``U -> v``: the response to ``-U`` is one
    the design takes (a positive voltage drives the piston backward), naming the supply bond where it points into
    its source (``je -> SU``: the junction sees ``-U``); None where ``-U`` fails as well."""
    B, D = numeric.B.copy(), numeric.D.copy()
    B[:, input_u] *= -1
    D[:, input_u] *= -1
    try:
        reduced_model(replace(numeric, B=B, D=D), input_u, input_load, output_v)
    except DesignError:
        return None
    source = next(e.name for e in system.graph.elements if e.input == "U")
    (bond,) = system.graph.bonds_of[source]
    cause = (f"the supply bond '{bond.tail} -> {bond.head}' points into its source, so the junction sees -U: write "
             f"'{bond.head} -> {bond.tail}'" if bond.head == source else "a modulus or bond of the drive train reverses it")
    return DesignError(f"the velocity's response to the voltage U has the wrong sign (a positive U drives the piston "
                       f"backward: {cause}); the controllers need a positive U to move it forward")


@dataclass(frozen=True)
class Measurement:
    """What the controller reads at one sample."""

    error: float
    position: float
    velocity: float
    current: float
    speed: float
    load: float


class PythonController:
    """The law of ``runtime/ehspcs_rt_control.c`` in plain Python (the test oracle), one sample per call."""

    def __init__(self, design: ControllerDesign):
        self.d = design
        self.integral = self.s_prev = self.u_prev = self.load_prev = 0.0
        self.z = np.zeros(3)
        self.started = False

    def fuzzy_gain(self, s: float, s_rate: float) -> float:
        d = self.d
        large = min(max(abs(s) / d.phi, 0.0), 1.0)
        leaving = min(max(0.5 + s * s_rate / (d.phi * d.phi * d.rate_scale), 0.0), 1.0)
        weights = [large * leaving, large * (1 - leaving), (1 - large) * leaving, (1 - large) * (1 - leaving)]
        gains = [d.gain_big, d.gain_medium, d.gain_medium, d.gain_small]
        total = sum(weights)
        return d.k0 * (sum(w * g for w, g in zip(weights, gains)) / total if total > 0 else d.gain_medium)

    def observe(self, x: float, v: float) -> None:
        """``z_k = Phi z_(k-1) + Gamma (U_(k-1), F_(k-1), x_k, v_k)``; ``z = (v, 0, 0)`` at the first sample."""
        d = self.d
        if not self.started:
            self.z = np.array([v, 0.0, 0.0])
            return
        phi, gamma = np.reshape(d.observer_phi, (3, 3)), np.reshape(d.observer_gamma, (3, 4))
        self.z = phi @ self.z + gamma @ np.array([self.u_prev - d.u_rest, self.load_prev, x - d.x_rest, v])

    def limit(self, u: float, m: Measurement) -> float:
        """The voltage window: the current at the next sample within +-i_max (tapered near +-omega_max), then +-u_max."""
        d = self.d
        if d.output_i >= 0:
            emf, i_high, i_low = d.current_emf * m.speed, d.i_max, -d.i_max
            if math.isfinite(d.omega_max):
                i_high *= min(max((d.omega_max - m.speed) / d.speed_band, 0.0), 1.0)
                i_low *= min(max((d.omega_max + m.speed) / d.speed_band, 0.0), 1.0)
            high = (i_high - d.current_alpha * m.current) / d.current_gain + emf
            low = (i_low - d.current_alpha * m.current) / d.current_gain + emf
            u = min(max(u, low), high)
        return min(max(u, -d.u_max), d.u_max)

    def control(self, m: Measurement) -> float:
        d = self.d
        e, v = m.error, m.velocity
        if d.kind == "pi":
            raw = d.u_rest + d.kp * e + d.ki * self.integral
            u = self.limit(raw, m)
            if raw == u or (raw - u) * e < 0:  # no integration while a limit holds the output back (anti-windup)
                self.integral += e * d.h
        else:
            self.observe(m.position, v)
            a, model_error = float(self.z[1]), float(self.z[2])
            s = -a - 2 * d.lam * v + d.lam**2 * e
            s_rate = (s - self.s_prev) / d.h if self.started else 0.0
            u_eq = d.u_rest + ((d.a2 - 2 * d.lam) * a + (d.a1 - d.lam**2) * v + d.a0 * (m.position - d.x_rest)
                               - d.b_load * m.load - model_error) / d.b
            u = self.limit(u_eq + self.fuzzy_gain(s, s_rate) * min(max(s / d.phi, -1.0), 1.0) / d.b, m)
            self.s_prev = s
        self.started = True
        self.u_prev, self.load_prev = u, m.load
        return u


def measure(design: ControllerDesign, y: np.ndarray, x_ref: float, load: float) -> Measurement:
    """The measurement of one sample from the outputs ``y``."""
    d = design
    return Measurement(
        error=x_ref - y[d.output_x], position=y[d.output_x], velocity=y[d.output_v], load=load,
        current=y[d.output_i] if d.output_i >= 0 else 0.0, speed=y[d.output_omega] if d.output_omega >= 0 else 0.0,
    )


def python_closed_loop(system: SymbolicSystem, numeric: NumericStateSpace, design: ControllerDesign, scenario, step,
                       samples=None, outputs=None, start=None) -> np.ndarray:
    """The closed loop in plain Python: :class:`PythonController`, the plant advanced by ``step(x, u)``.

    ``outputs(x, u)`` gives the measured outputs (default ``C x + D u`` of the
    linear model).  Returns the state at every sample of ``samples`` (default:
    the whole scenario), from ``start`` (default the zero state).
    """
    outputs = outputs or (lambda x, u: numeric.C @ x + numeric.D @ u)
    controller = PythonController(design)
    x = np.zeros(len(system.states)) if start is None else np.array(start, dtype=float)
    held, states = np.zeros(len(system.inputs)), []
    command, loads = scenario.command(), scenario.loads()
    for k in range(scenario.samples) if samples is None else samples:
        states.append(x.copy())
        voltage = controller.control(measure(design, outputs(x, held), command[k], loads[k]))
        held = np.zeros(len(system.inputs))
        held[design.input_u] = voltage
        if design.input_load >= 0:
            held[design.input_load] = loads[k]
        x = step(x, held)
    return np.array(states)
