"""The controller's view of the plant, from the derived linear model: a reduced model, an observer, the drive.

Three things a position controller on a real drive can use, each taken from
the model's own modes for the parameter values it runs with:

* :func:`reduced_model`: the velocity's response to the voltage and to the
  load, ``v = b / (s^2 + a2 s + a1) U + b_load / (s^2 + a2 s + a1) F``,
  fitted to the full model's low-frequency behaviour (its first three
  moments at ``s = 0``, from the modal residues), so a complex oil-column
  resonance among the slow modes (``R_p`` above about 1e11) is no trap;
* :func:`acceleration_observer`: an extended-state observer of the
  reduced model, ``z = (v, a, d)`` with ``a = dv/dt`` and ``d`` the model
  error of ``da/dt``, driven by the measured velocity and the applied voltage;
  its three poles at ``-omega_o``;
* :func:`motor_current_model`: the winding's current law
  ``di/dt = -rho i - kappa omega + gamma U`` read from the rows of the
  measured current and speed, discretised exactly over one sample for the
  current limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm

from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.statespace import NumericStateSpace


class DesignError(EhspcsError):
    """The derived model does not give what the controller design needs."""


LOAD_GAIN_AGREEMENT = 0.25
"""The band-centre load gain is kept where it is within this fraction of the exact steady-state one (the paper
model: 4.7 %, the rig: 20 %); else (a PMSM-driven pump: the opposite sign) the steady state's is used."""
POOR_FIT = 0.25
"""The RMS relative error of the reduced voltage-to-velocity response over the band above which the design warns
(the paper model: 0.066 to 0.113 for R_p from 1e8 to 1e12; a PMSM-driven pump whose motor pole sits in the band: 0.52)."""


@dataclass(frozen=True)
class ReducedModel:
    """``x''' = -a2 x'' - a1 x' - a0 x + b U + b_load F``: the controller's model of the piston.

    ``fit_error``: the RMS over the band of ``|G_red(j w) / G(j w) - 1|`` of the voltage-to-velocity
    response, ``worst_error`` its largest value, at ``worst_omega`` [rad/s]; ``load_gain_source`` says how
    ``b_load`` was found (``"steady state"``, exact, or ``"band centre"``, the fit's).
    """

    a0: float
    a1: float
    a2: float
    b: float
    b_load: float
    fit_error: float = 0.0
    worst_error: float = 0.0
    worst_omega: float = 0.0
    load_gain_source: str = "steady state"

    def fit_warning(self, band: tuple[float, float] = (2.0, 200.0)) -> str:
        """One line when the fit is poor (:data:`POOR_FIT`), else ``""``."""
        if not self.fit_error > POOR_FIT:
            return ""
        return (f"the sliding-mode design's reduced model fits this plant poorly: its voltage-to-velocity response is "
                f"{100 * self.fit_error:.0f} % off the derived model's (RMS relative error over {band[0]:g}-{band[1]:g} "
                f"rad/s; {100 * self.worst_error:.0f} % at {self.worst_omega:.3g} rad/s), so its equivalent control and "
                f"observer may not hold the surface")


def modal_moments(numeric: NumericStateSpace, column: int, output: int, count: int = 3) -> np.ndarray:
    """``g_k`` of ``G(s) = g_0 + g_1 s + g_2 s^2 + ...`` for one input-to-output response.

    From the modal expansion ``G(s) = sum_i r_i / (s - lambda_i)`` (``D`` aside):
    ``g_k = -sum_i r_i / lambda_i^(k+1)``.  Modes the output does not see
    (residue below 1e-9 of the largest) are left out, so the conserved oil
    volume of the paper's model (an eigenvalue 0 with no residue) is no
    obstacle; a mode at 0 that the output does see is refused.
    """
    r, lam = seen_modes(numeric, column, output)
    return np.array([float(np.real(-(r / lam ** (k + 1)).sum())) for k in range(count)])


def seen_modes(numeric: NumericStateSpace, column: int, output: int) -> tuple[np.ndarray, np.ndarray]:
    """``(r_i, lambda_i)`` of the modes of one input-to-output response the output sees, as
    :func:`modal_moments` uses them (empty when the response is 0); :class:`DesignError` for a seen pole at 0."""
    eigenvalues, vectors = np.linalg.eig(numeric.A)
    left = np.linalg.inv(vectors)
    residues = (numeric.C[output] @ vectors) * (left @ numeric.B[:, column])
    scale = np.abs(residues).max()
    if scale == 0:
        return residues[:0], eigenvalues[:0]
    seen = np.abs(residues) > 1e-9 * scale
    if np.any(seen & (np.abs(eigenvalues) < 1e-9 * np.abs(eigenvalues).max())):
        raise DesignError(f"the response of output {numeric.outputs[output]} to input {numeric.inputs[column]} has "
                          "a pole at 0 (an integrator): no reduced model with a finite steady gain")
    return residues[seen], eigenvalues[seen]


def frequency_response(numeric: NumericStateSpace, column: int, output: int, omegas: np.ndarray) -> np.ndarray:
    """``G(j omega) = C (j omega I - A)^-1 B + D`` of one input-to-output pair, one solve per frequency (stacked);
    ``inf`` at a frequency where ``j omega I - A`` is exactly singular (an undamped mode there)."""
    n = numeric.A.shape[0]
    pencils = 1j * np.asarray(omegas, dtype=float)[:, None, None] * np.eye(n) - numeric.A
    b, c, d = numeric.B[:, column], numeric.C[output], numeric.D[output, column]
    try:
        return np.linalg.solve(pencils, b) @ c + d
    except np.linalg.LinAlgError:  # some pencil is singular: each frequency alone, inf on the pole
        response = np.empty(len(pencils), dtype=complex)
        for i, pencil in enumerate(pencils):
            try:
                response[i] = np.linalg.solve(pencil, b) @ c + d
            except np.linalg.LinAlgError:
                response[i] = math.inf
        return response


def reduced_model(numeric: NumericStateSpace, input_u: int, input_load: int, output_v: int,
                  band: tuple[float, float] = (2.0, 200.0), drive: str = "the input U [V]") -> ReducedModel:
    """The third-order position model fitted to the derived model's velocity response over the controller's band.

    ``v = b s / (s^3 + a2 s^2 + a1 s + a0) U``, i.e. ``x''' = -a2 x'' - a1 x' - a0 x + b U + b_load F``:
    the real coefficients of ``1/G(s) = (a0/s + a1 + a2 s + s^2) / b`` minimise
    ``sum |G(j w) (c_-1/(j w) + c_0 + c_1 j w + c_2 (j w)^2) - 1|^2`` (the relative
    error of ``G``) over 60 frequencies spaced logarithmically across ``band``
    [rad/s] (one decade either side of the sliding surface's 20 s^-1).  ``a0``
    is the stiffness a spring on the rod adds, fitted only when the derived model's
    velocity response falls with the frequency below the band (``|G(j w/100)| <
    0.3 |G(j w/10)|`` at its lower edge: the steady velocity under a constant
    voltage is 0; else ``a0 = 0``: the paper's
    leakage lets a constant voltage move the piston for ever).  ``b_load`` gives the
    load path the same poles and its response at the band's geometric centre,
    where that agrees with the derived model's own steady state
    (:func:`steady_load_gain`: the load-to-voltage ratio that holds the piston
    still, exact from ``A, B``) within :data:`LOAD_GAIN_AGREEMENT`; else the
    steady state's value (the fit's has the wrong sign or size: its ``1/G`` is
    not the plant's at the band centre).  The fit's error over the band is kept
    (:meth:`ReducedModel.fit_warning`).  ``drive`` names the input in the messages, in the model's own terms
    (its name and unit: ``the input U [N]`` of a force-driven mass).

    Raises
    ------
    DesignError
        When the voltage does not move the piston or the fit is not a damped
        response (``b <= 0`` or ``a2 <= 0``).
    """
    omegas = np.geomspace(*band, 60)
    response = frequency_response(numeric, input_u, output_v, omegas)
    low = np.abs(frequency_response(numeric, input_u, output_v, np.array([band[0] / 100, band[0] / 10])))
    on_pole = [w for w, g in zip([*omegas, band[0] / 100, band[0] / 10], [*response, *low]) if np.isinf(g)]
    if on_pole:
        raise DesignError(f"the velocity v's response to {drive} has a pole on the imaginary axis at {on_pole[0]:.6g} "
                          "rad/s (an undamped mode), where the controller's design samples it: add damping")
    if not np.all(np.isfinite(response)) or np.abs(response).max() == 0:
        raise DesignError(f"{drive} does not move the velocity v in the controller's band ({band[0]:g} to {band[1]:g} rad/s)")
    s = 1j * omegas
    spring = bool(low[0] < 0.3 * low[1])  # |G| falls with the frequency below the band: v settles to 0, a0 > 0
    terms = [1 / s] if spring else []
    basis = response[:, None] * np.column_stack([*terms, np.ones_like(s), s, s * s])
    rows = np.vstack([basis.real, basis.imag])
    target = np.concatenate([np.ones(len(s)), np.zeros(len(s))])
    coefficients, *_ = np.linalg.lstsq(rows, target, rcond=None)
    c_inv, c0, c1, c2 = coefficients if spring else (0.0, *coefficients)
    if not c2 > 0:
        centre = float(np.sqrt(band[0] * band[1]))
        second = abs(c2) * centre**2 < 1e-6 * (abs(c_inv) / centre + abs(c0) + abs(c1) * centre)
        raise DesignError(f"the velocity v's response to {drive} has no third-order fit v = b s U/(s^3 + a2 s^2 + a1 s + "
                          f"a0) with b > 0, the design's model of a drive (1/b = {c2:.3g}"
                          + (": v follows U as a second-order system, without a drive's lag between U and the motion)"
                             if second else ")"))
    b, a0, a1, a2 = 1 / c2, c_inv / c2, c0 / c2, c1 / c2
    if a2 <= 0:
        raise DesignError(f"the third-order fit of the velocity v's response to {drive} is not damped (a2 = {a2:.3g} 1/s)")
    b_load, source = 0.0, "steady state"
    if input_load >= 0:
        centre = np.sqrt(band[0] * band[1])
        sc = 1j * centre
        load_response = frequency_response(numeric, input_load, output_v, np.array([centre]))[0]
        fitted = float(np.real(load_response * (a0 / sc + a1 + a2 * sc + sc * sc)))
        steady = steady_load_gain(numeric, input_u, input_load, output_v, b, spring, band[0])
        if steady is not None and not abs(fitted - steady) <= LOAD_GAIN_AGREEMENT * abs(steady):
            b_load = steady  # the fit's value has the wrong sign or size: the derived model's own steady state
        else:
            b_load, source = fitted, "band centre"
    errors = np.abs(b * s / (s**3 + a2 * s**2 + a1 * s + a0) / response - 1)
    worst = int(np.argmax(errors))
    return ReducedModel(a0=float(a0), a1=float(a1), a2=float(a2), b=float(b), b_load=float(b_load),
                        fit_error=float(np.sqrt(np.mean(errors**2))), worst_error=float(errors[worst]),
                        worst_omega=float(omegas[worst]), load_gain_source=source)


def steady_load_gain(numeric: NumericStateSpace, input_u: int, input_load: int, output_v: int, b: float,
                     spring: bool, lowest: float) -> float | None:
    """``b_load = b G_F / G_U`` from the derived model's steady state, or None where it is not defined.

    The reduced model holds still (``v = a = 0``, ``x`` at rest) under a load ``F`` at
    ``dU = -b_load F / b`` (``a0 = 0``; with a spring the same ratio keeps ``x`` where it is).  The derived
    model's steady velocity is ``G_vU(0) U + G_vF(0) F`` (its DC gains, the first modal moments
    :func:`modal_moments`), so it holds still at ``dU = -G_vF(0) F / G_vU(0)``; with a spring (``G_v(0) = 0``)
    the position's DC gains, the velocity's next moments, give the ratio.  Not defined (None) when the
    voltage's moment is below 1e-6 of what the next one gives at ``lowest`` rad/s (no steady gain), or a seen
    pole at 0 refuses the moments.
    """
    k = 1 if spring else 0
    try:
        voltage, load = modal_moments(numeric, input_u, output_v, k + 2), modal_moments(numeric, input_load, output_v, k + 2)
    except DesignError:
        return None
    if not (np.all(np.isfinite(voltage)) and np.all(np.isfinite(load)) and abs(voltage[k]) > 1e-6 * abs(voltage[k + 1]) * lowest):
        return None
    return float(b * load[k] / voltage[k])


def observer_gains(model: ReducedModel, bandwidth: float) -> np.ndarray:
    """``L`` placing the observer's three poles at ``-bandwidth``.

    The error of ``z = (v, a, d)`` obeys ``A_r - L C`` with
    ``A_r = [[0, 1, 0], [-a1, -a2, 1], [0, 0, 0]]``, ``C = [1, 0, 0]``; its
    characteristic polynomial ``s^3 + (L1 + a2) s^2 + (a2 L1 + a1 + L2) s + L3``
    equals ``(s + w)^3`` for ``L1 = 3 w - a2``, ``L2 = 3 w^2 - a1 - a2 L1``,
    ``L3 = w^3``.
    """
    w = bandwidth
    l1 = 3 * w - model.a2
    return np.array([l1, 3 * w * w - model.a1 - model.a2 * l1, w**3])


def acceleration_observer(model: ReducedModel, bandwidth: float, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``(Phi, Gamma)`` of the sampled observer ``z_k = Phi z_(k-1) + Gamma (U, F, x, v)``.

    The continuous observer ``z' = A_r z + B_r (U, F, x) + L (v_meas - v)``
    with its inputs held over the sample (exact zero-order hold of the 3-state
    system, ``B_r = [[0, 0, 0], [b, b_load, -a0], [0, 0, 0]]``).  ``Phi`` has
    the eigenvalues ``exp(-bandwidth h)``.
    """
    gains = observer_gains(model, bandwidth)
    a_r = np.array([[0.0, 1.0, 0.0], [-model.a1, -model.a2, 1.0], [0.0, 0.0, 0.0]])
    generator = np.zeros((7, 7))
    generator[:3, :3] = a_r - np.outer(gains, [1.0, 0.0, 0.0])
    generator[1, 3], generator[1, 4], generator[1, 5] = model.b, model.b_load, -model.a0
    generator[:3, 6] = gains
    transition = expm(generator * h)
    return transition[:3, :3].copy(), transition[:3, 3:].copy()


@dataclass(frozen=True)
class CurrentModel:
    """One sample of the winding with the speed frozen: ``i_(k+1) = alpha i_k + gain (U - emf omega)``."""

    alpha: float
    gain: float
    emf: float


def motor_current_model(numeric: NumericStateSpace, input_u: int, output_i: int, output_omega: int, h: float) -> CurrentModel:
    """The current law of the drive from the rows of the measured current and speed.

    ``di/dt = C_i (A x + B u)``: ``gamma = C_i B_U`` (1/L), and ``C_i A = -rho C_i
    - kappa C_omega`` (``rho = R/L``, ``kappa = K/L``) solved by least squares and
    refused unless exact; then ``alpha = exp(-rho h)``, ``gain = gamma (1 - alpha) / rho``
    (``gamma h`` when ``rho = 0``), ``emf = kappa / gamma`` (the back-EMF constant).
    """
    row_i, row_w = numeric.C[output_i], numeric.C[output_omega]
    gamma = float(row_i @ numeric.B[:, input_u])
    target = row_i @ numeric.A
    basis = np.vstack([row_i, row_w]).T
    (p, q), *_ = np.linalg.lstsq(basis, target, rcond=None)
    if gamma <= 0 or np.abs(basis @ [p, q] - target).max() > 1e-9 * max(np.abs(target).max(), 1e-300):
        raise DesignError("the current limit needs di/dt = (U - R i - K omega)/L in the outputs i and omega; "
                          "this model's current depends on other states")
    rho, kappa = -float(p), -float(q)
    alpha = float(np.exp(-rho * h))
    gain = gamma * (h if rho * h < 1e-12 else -np.expm1(-rho * h) / rho)
    return CurrentModel(alpha=alpha, gain=float(gain), emf=kappa / gamma)
