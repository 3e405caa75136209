"""Position controllers: fuzzy equivalent sliding-mode control (the paper's, ref. [8]) and a PI baseline.

The design (docs/controller.md) uses a reduced model taken from the derived
linear model: the two slowest modes of the velocity response to the voltage
and to the load, ``x''' = -a2 x'' - a1 x' + b U + b_load F``.  With the
position error ``e = x_ref - x``, the sliding variable is
``s = e'' + 2 lambda e' + lambda^2 e`` (on ``s = 0`` the error decays with a
double pole at ``-lambda``); for a piecewise-constant command
``e' = -v`` and ``e'' = -a``, with the acceleration ``a = dv/dt`` evaluated
from the plant's own right-hand side.  The equivalent control makes
``ds/dt = 0`` on the reduced model; the switching term
``K(s, ds/dt) sat(s/phi) / b`` drives ``s`` to the boundary layer ``|s| <=
phi``, its gain ``K`` adapted by four fuzzy rules.  The voltage saturates at
``u_max``.

:class:`PythonController` is the same law in plain Python, and
:func:`python_closed_loop` runs it: the oracle the generated C is tested
against, and the Python-driven baseline of the benchmarks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError, did_you_mean
from ehspcs_sym.statespace import NumericStateSpace

KINDS = ("smc", "pi")


@dataclass(frozen=True)
class ControllerDesign:
    """Every number the controllers use (the C ``_loop`` struct, field for field)."""

    kind: str
    h: float
    u_max: float
    input_u: int
    input_load: int
    output_x: int
    output_v: int
    accel_row: tuple[float, ...]
    lam: float
    a1: float
    a2: float
    b: float
    b_load: float
    phi: float
    k0: float
    gain_small: float = 0.6
    gain_medium: float = 1.0
    gain_big: float = 1.6
    rate_scale: float = 60.0
    kp: float = 200.0  # V/m, and ki V/(m s): the smallest final error of a scan (docs/controller.md)
    ki: float = 2.0
    accel_x: tuple[float, ...] | None = None  # for a linear plant: dv/dt = accel_x . x + accel_u . u
    accel_u: tuple[float, ...] | None = None


def plant_indices(system: SymbolicSystem) -> tuple[int, int, int, int]:
    """Indices of the voltage input ``U``, the load input ``F`` (-1 if none), the outputs ``x`` and ``v``."""
    missing = [n for n in ("U",) if n not in system.inputs] + [n for n in ("x", "v") if n not in system.output_names]
    if missing:
        raise EhspcsError(
            f"{system.graph.source}: simulate needs an input U (voltage) and outputs x and v (position, velocity); "
            f"missing: {', '.join(missing)}"
        )
    load = system.inputs.index("F") if "F" in system.inputs else -1
    return system.inputs.index("U"), load, system.output_names.index("x"), system.output_names.index("v")


def reduced_model(numeric: NumericStateSpace, column: int, output: int) -> tuple[float, float, float]:
    """Poles and gain of the two slowest modes of one input-to-output response.

    Returns ``(a1, a2, b)`` of ``b / (s^2 + a2 s + a1)``: modal residues of the
    two slowest modes that the output sees, combined into one second-order
    response (its DC gain matches the modes' share of the full model's).
    """
    eigenvalues, vectors = np.linalg.eig(numeric.A)
    left = np.linalg.inv(vectors)
    residues = (numeric.C[output] @ vectors) * (left @ numeric.B[:, column])
    significant = np.abs(residues) > 1e-9 * np.abs(residues).max()
    slow = [i for i in np.argsort(np.abs(eigenvalues)) if significant[i] and abs(eigenvalues[i]) > 1e-6][:2]
    if len(slow) < 2:
        raise EhspcsError("the velocity response has fewer than two modes: cannot design the sliding-mode controller")
    (l1, l2), (r1, r2) = eigenvalues[slow], residues[slow]
    return float((l1 * l2).real), float(-(l1 + l2).real), float(-(r1 * l2 + r2 * l1).real)


def design_controller(
    system: SymbolicSystem,
    numeric: NumericStateSpace,
    kind: str = "smc",
    h: float = 1e-4,
    u_max: float = 380.0,
    linear: bool = False,
) -> ControllerDesign:
    """The controller for a model with input ``U`` (and ``F``) and outputs ``x``, ``v``.

    For a ``linear`` plant the acceleration row ``C_v (A x + B u)`` is folded into
    fixed coefficients, so the C loop need not evaluate the right-hand side.
    """
    if kind not in KINDS:
        raise EhspcsError(f"unknown controller {kind!r}{did_you_mean(kind, KINDS)} (valid: {', '.join(KINDS)})")
    if not (np.isfinite(u_max) and u_max > 0):
        raise EhspcsError(f"voltage limit {u_max}: must be positive")
    input_u, input_load, output_x, output_v = plant_indices(system)
    a1, a2, b = reduced_model(numeric, input_u, output_v)
    b_load = reduced_model(numeric, input_load, output_v)[2] if input_load >= 0 else 0.0
    lam, phi = 20.0, 0.3
    row = numeric.C[output_v]
    return ControllerDesign(
        kind=kind, h=h, u_max=u_max, input_u=input_u, input_load=input_load, output_x=output_x, output_v=output_v,
        accel_row=tuple(float(c) for c in row), lam=lam, a1=a1, a2=a2, b=b, b_load=b_load,
        phi=phi, k0=60.0 * phi,
        accel_x=tuple(float(c) for c in row @ numeric.A) if linear else None,
        accel_u=tuple(float(c) for c in row @ numeric.B) if linear else None,
    )


class PythonController:
    """The controller of the generated ``_control``, in plain Python (the test oracle)."""

    def __init__(self, design: ControllerDesign, outputs, rhs):
        self.d, self.outputs, self.rhs = design, outputs, rhs
        self.integral = self.s_prev = 0.0
        self.started = False

    def fuzzy_gain(self, s: float, s_rate: float) -> float:
        d = self.d
        large = min(max(abs(s) / d.phi, 0.0), 1.0)
        leaving = min(max(0.5 + s * s_rate / (d.phi * d.phi * d.rate_scale), 0.0), 1.0)
        weights = [large * leaving, large * (1 - leaving), (1 - large) * leaving, (1 - large) * (1 - leaving)]
        gains = [d.gain_big, d.gain_medium, d.gain_medium, d.gain_small]
        total = sum(weights)
        return d.k0 * (sum(w * g for w, g in zip(weights, gains)) / total if total > 0 else d.gain_medium)

    def control(self, x: np.ndarray, u_held: np.ndarray, x_ref: float, load: float) -> float:
        d = self.d
        y = self.outputs(x, u_held)
        e, v = x_ref - y[d.output_x], y[d.output_v]
        if d.kind == "pi":
            u = d.kp * e + d.ki * self.integral
            if abs(u) < d.u_max or u * e < 0:
                self.integral += e * d.h
        else:
            a = float(np.dot(d.accel_row, self.rhs(x, u_held)))
            s = -a - 2 * d.lam * v + d.lam**2 * e
            s_rate = (s - self.s_prev) / d.h if self.started else 0.0
            u_eq = ((d.a2 - 2 * d.lam) * a + (d.a1 - d.lam**2) * v - d.b_load * load) / d.b
            u = u_eq + self.fuzzy_gain(s, s_rate) * min(max(s / d.phi, -1.0), 1.0) / d.b
            self.s_prev = s
        self.started = True
        return min(max(u, -d.u_max), d.u_max)


def python_closed_loop(system: SymbolicSystem, numeric: NumericStateSpace, design: ControllerDesign, scenario, step, samples=None) -> np.ndarray:
    """The closed loop in plain Python: :class:`PythonController` on the linear model, the plant advanced by
    ``step(x, u)``.  Returns the state at every sample of ``samples`` (default: the whole scenario)."""
    controller = PythonController(design, lambda x, u: numeric.C @ x + numeric.D @ u, lambda x, u: numeric.A @ x + numeric.B @ u)
    x, held, states = np.zeros(len(system.states)), np.zeros(len(system.inputs)), []
    command, loads = scenario.command(), scenario.loads()
    for k in range(scenario.samples) if samples is None else samples:
        states.append(x.copy())
        voltage = controller.control(x, held, command[k], loads[k])
        held = np.zeros(len(system.inputs))
        held[design.input_u] = voltage
        if design.input_load >= 0:
            held[design.input_load] = loads[k]
        x = step(x, held)
    return np.array(states)
