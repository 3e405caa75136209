"""Linear analysis at an operating point: modes, frequency response, poles, zeros, DC gain.

Everything starts from the exact symbolic Jacobian of
:func:`ehspcs_sym.statespace.linearise` (eq. (16) of the paper for its model),
evaluated at the parameter values.  The EHSPCS is stiff (eigenvalues from
1e-2 to 3e6 and a lightly damped 131 kHz shaft mode; unscaled ``cond(A)``
about 6e20), so every computation here works in *balanced* state
coordinates ``x = T x_b`` with ``T = diag(t)`` the powers of two of LAPACK's
``gebal`` (exact, so the scaling adds no rounding), and on explicit
frequency grids:

* modes: eigenvalues and right/left eigenvectors of ``A_b = T^-1 A T``;
  participation factors ``p_ki = |v_ki w_ik| / sum_k |v_ki w_ik|`` do not
  depend on the diagonal scaling;
* frequency response: ``G(jw) = C (jwI - A)^-1 B + D`` with one linear solve
  per frequency in the balanced coordinates (never an inverse); infinite
  (``inf``) at a frequency where ``jwI - A_b`` is singular to working
  precision (LAPACK's estimate of its reciprocal condition number below
  eps, the rule of its expert drivers) and the pair sees the pole there,
  finite (the Drazin inverse, as for the DC gain) where it does not;
  for rational matrices the exact transfer function (rational arithmetic,
  :mod:`ehspcs_sym.analysis.exact_response`) where the solve is singular off
  every pole (a chain of integrators) or cancels (a double zero at 0);
* zeros: the finite generalised eigenvalues of the Rosenbrock pencil;
* DC gain: ``D - C A^D B`` (``A^D`` the inverse, or for a singular ``A`` with a
  semisimple zero eigenvalue the Drazin inverse ``(A + P)^-1 - P``, ``P`` the
  spectral projector on the null space); infinite when a pole at 0 is both
  controllable and observable from the pair;
* reduction (``--reduce N``): the ordered real Schur form of ``A_b``, block
  diagonalised by a Sylvester equation, then singular perturbation of the
  fast block (``dz_fast/dt = 0``), which keeps the DC gain exactly; the
  frequency-response error of the reduced model is reported.

Eigenvalues inside the numerical null space of ``A_b`` (singular values
below ``1e3 n eps |A_b|``) are reported as exactly 0.
"""

from __future__ import annotations

import cmath
import functools
import math
import warnings
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import scipy.linalg

from ehspcs_sym import errors
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.statespace import NumericStateSpace

if TYPE_CHECKING:
    from ehspcs_sym.analysis.zero_modes import ExactMatrices

_RANK_FACTOR = 1e3
_BASIS_CONDITION = 1e10  # cond(V) above which the eigenvectors are not used as a basis (V is not inverted)
_DEFECTIVE_OVERLAP = 1e-7  # |w_i^H v_i| of unit eigenvectors at or below which lambda_i is defective
AT_POLE = "infinite (a pole at this frequency, to working precision)"
"""How the text and the warnings call a response at a frequency on a pole the pair sees (JSON: null): with rational
matrices only where ``D(j w) = 0`` exactly at the double ``w``; without them where ``j w I - A_b`` is singular to
working precision."""


class AnalysisError(EhspcsError):
    """The requested analysis does not apply to this model or these options."""


class DefectiveZeroError(AnalysisError):
    """The zero eigenvalue of ``A`` is defective (a chain of integrators): ``A`` has no Drazin inverse of index 1."""


def did_you_mean(name: str, valid: Sequence[str], what: str) -> AnalysisError:
    """An error for an unknown ``what`` called ``name``, suggesting the closest valid ones."""
    return AnalysisError(f"unknown {what} {name!r}{errors.did_you_mean(name, valid)} (valid: {', '.join(valid) or 'none'})")


@contextmanager
def double_range(what: str):
    """Run a numeric analysis with overflow and invalid operations raised, refused in one line.

    At extreme parameter values (a compliance of 1e-300 puts 1e300 in ``A``)
    a norm or a product can overflow to ``inf`` and quietly change a result;
    inside this context it stops the analysis instead.
    """
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            yield
    except FloatingPointError as error:
        raise AnalysisError(f"{what} leaves the double range at these values ({error}): "
                            "look for a parameter with an extreme value") from None


MAX_DENSE_STATES = 2500
"""The most states the dense analyses take (``analyse``, ``sensitivity``, a model's ``report``): their
eigen-decomposition, SVDs and the zeros' QZ are O(n^3) in time and O(n^2) in memory (2001 states: 70 s
CPU and 791 MB for ``analyse --points 5``, 41 s for ``sensitivity``; 5000 states would take 15 times that
and over 4 GB)."""


def check_dense_size(states: int, what: str) -> None:
    """Refuse ``what`` for a model above :data:`MAX_DENSE_STATES` states, in one line.

    Raises
    ------
    AnalysisError
        Naming the count, the limit, and what to use instead.
    """
    if states > MAX_DENSE_STATES:
        raise AnalysisError(f"{what} of {states} states is refused: above {MAX_DENSE_STATES} states its dense "
                            "eigen-decompositions and SVDs (O(n^3)) take many minutes; use `inspect --json --sparse` "
                            "for A, B, C, D and `simulate --input` for a response")


@dataclass(frozen=True)
class BalancedSystem:
    """``A_b = T^-1 A T``, ``B_b = T^-1 B``, ``C_b = C T`` with ``T = diag(scaling)``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    scaling: np.ndarray

    @classmethod
    def of(cls, numeric: NumericStateSpace) -> "BalancedSystem":
        if numeric.A.shape[0] == 0:
            raise AnalysisError("the model has no states: there are no modes or dynamics to analyse")
        with warnings.catch_warnings(), np.errstate(invalid="ignore"):  # at extreme values scipy casts an unused
            warnings.simplefilter("ignore", RuntimeWarning)                  # permutation output to int: harmless
            _, (scaling, _) = scipy.linalg.matrix_balance(numeric.A, permute=False, separate=True)
        if not (np.isfinite(scaling).all() and (scaling > 0).all()):
            raise AnalysisError("A cannot be balanced at these values (its scaling overflows): look for a parameter with an extreme value")
        return cls(
            numeric.A * scaling[None, :] / scaling[:, None],
            numeric.B / scaling[:, None],
            numeric.C * scaling[None, :],
            numeric.D,
            scaling,
        )

    @functools.cached_property
    def singular_values(self) -> np.ndarray:
        """The singular values of ``A_b``, computed once (an SVD was made six times per analysis: 11 s of the
        1000-lump line's 15 s of ``--points 5`` beside the phase walk)."""
        return np.linalg.svd(self.A, compute_uv=False)

    @property
    def norm_2(self) -> float:
        """``||A_b||_2`` (``np.linalg.norm(A_b, 2)``: the same largest singular value)."""
        return float(self.singular_values.max())

    @property
    def rank_tolerance(self) -> float:
        n = self.A.shape[0]
        return _RANK_FACTOR * n * np.finfo(float).eps * max(self.norm_2, 1e-300)


DIGITS_AT_RISK = 5e-7
"""Relative error bound of a part of an eigenvalue above which its 6 printed digits are not all resolved."""


@dataclass(frozen=True)
class Mode:
    """One eigenvalue ``lambda`` of ``A`` and what it means.

    ``natural_frequency_Hz = |lambda| / 2 pi``; ``damping_ratio = -Re(lambda) / |lambda|``
    (None for lambda = 0); ``time_constant_s = 1 / |Re(lambda)|`` (None when the
    real part is 0); ``participation``: state name -> factor (sums to 1), None
    for a ``defective`` eigenvalue (fewer eigenvectors than its ``multiplicity``:
    a Jordan block, such as a critically damped pair, or a chain of integrators
    at 0), which has no eigenvector basis, and for a nearly defective one (its
    eigenvectors parallel in doubles, the eigenvalue simple at 60 and 90 digits).
    """

    eigenvalue: complex
    natural_frequency_Hz: float
    damping_ratio: float | None
    time_constant_s: float | None
    participation: dict[str, float] | None
    multiplicity: int = 1
    defective: bool = False
    error_bound: float = 0.0  # bound of the error of its smaller non-zero part, 1/s (first order; once refined its rounding)

    @property
    def digits_at_risk(self) -> bool:
        """Whether :attr:`error_bound` exceeds 5e-7 of a non-zero part: the 6 digits the text prints may be wrong."""
        from ehspcs_sym.analysis.refined_eigenvalues import smallest_part

        return self.eigenvalue != 0 and self.error_bound > DIGITS_AT_RISK * smallest_part(self.eigenvalue)

    def as_json(self) -> dict:
        return {
            "eigenvalue_re": float(self.eigenvalue.real),
            "eigenvalue_im": float(self.eigenvalue.imag),
            "natural_frequency_Hz": self.natural_frequency_Hz,
            "damping_ratio": self.damping_ratio,
            "time_constant_s": self.time_constant_s,
            "participation": self.participation,
        }


@dataclass(frozen=True)
class FrequencyResponse:
    """``G(j 2 pi f)`` of one input-output pair on an explicit grid."""

    input: str
    output: str
    frequency_Hz: np.ndarray
    response: np.ndarray  # complex

    @property
    def magnitude(self) -> np.ndarray:
        """``|G|``; ``inf`` at a frequency on a pole the pair sees (:attr:`at_pole`)."""
        return np.abs(self.response)

    @property
    def at_pole(self) -> np.ndarray:
        """Where the response is infinite: ``j w I - A`` is singular there and the pair sees the pole."""
        return ~np.isfinite(self.response)

    underflow_phase_rad: np.ndarray | None = None  # where |G| underflows: the phase of its leading term, NaN if unknown
    continuous_phase_rad: np.ndarray | None = None  # the phase continuous from the low-frequency asymptote (phase.py)

    @property
    def angle(self) -> np.ndarray:
        """The angle [rad] of ``G``; where ``|G|`` underflowed the angle of the rounded value (0) is not G's: the phase
        of the leading term ``M_r / (j w)^r`` (:func:`underflow_phase`) replaces it, NaN when unknown or at a pole."""
        angle = np.angle(self.response)
        if self.underflow_phase_rad is not None:
            angle = np.where(underflowed(self.response), self.underflow_phase_rad, angle)
        return np.where(self.at_pole, np.nan, angle)  # an infinite G has no phase

    @property
    def phase_deg(self) -> np.ndarray:
        """The phase [deg], continuous in frequency from its low-frequency asymptote (:attr:`continuous_phase_rad`,
        which the analysis gives: the same at a frequency whatever the grid); without it, :attr:`angle` unwrapped
        along this grid.  NaN (null in JSON) at a pole and where an underflowed value's phase is unknown."""
        angle = self.angle
        phase = np.full(angle.shape, np.nan)
        known = np.isfinite(angle)
        if self.continuous_phase_rad is not None:
            phase[known] = np.degrees(self.continuous_phase_rad[known])
        else:
            phase[known] = np.degrees(np.unwrap(angle[known]))
        return phase

    def null_phases(self) -> int:
        """How many phases are null: ``|G|`` underflowed and its leading term was not found (not at a pole)."""
        return int(np.sum(~np.isfinite(self.phase_deg) & ~self.at_pole))

    def as_json(self) -> dict:
        """The grid, ``|G|`` and the phase; both null at a pole (:attr:`at_pole`, named by the analysis' null reasons)."""
        at_pole = self.at_pole
        return {
            "input": self.input,
            "output": self.output,
            "frequency_Hz": self.frequency_Hz.tolist(),
            "magnitude": [None if pole else value for pole, value in zip(at_pole, self.magnitude.tolist())],
            "phase_deg": [None if pole else value for pole, value in zip(at_pole, self.phase_deg.tolist())],
        }


@dataclass(frozen=True)
class Reduction:
    """A reduced model kept to the ``order`` slowest modes, and its frequency-response error."""

    order: int
    numeric: NumericStateSpace
    max_abs_error: float
    max_rel_error: float

    def as_json(self) -> dict:
        return {"order": self.order, "max_abs_error": self.max_abs_error, "max_rel_error": self.max_rel_error,
                "kept_eigenvalues": [[float(z.real), float(z.imag)] for z in np.linalg.eigvals(self.numeric.A)]}


@dataclass(frozen=True)
class LinearAnalysis:
    """The ``analyse --json`` object: modes, a frequency response, poles, zeros and DC gain."""

    modes: tuple[Mode, ...]
    frequency_response: FrequencyResponse | None
    poles: np.ndarray
    zeros: np.ndarray
    dc_gain: float | None
    reduction: Reduction | None = None
    dc_gain_note: str | None = None  # why dc_gain is None
    identically_zero: bool = False  # G(s) = 0 at every s: no zero list (zeros empty, null in the JSON)
    path_note: str | None = None  # s = 0 decided in double precision, the exact polynomial over its budget (why)

    def zeros_text(self) -> str:
        """``3 finite zeros``, or for a response that is identically 0 why there is no count; zeros cancelled by
        poles (decoupling zeros: modes the pair does not see) are counted and named, with the minimal transfer
        function's counts."""
        if self.identically_zero:
            return IDENTICALLY_ZERO
        cancelled = cancelled_zeros(self.zeros, self.poles)
        text = f"{len(self.zeros)} finite zeros"
        if not cancelled:
            return text
        shown = ", ".join(_complex_shown(z) for z in cancelled[:4]) + (", ..." if len(cancelled) > 4 else "")
        return (f"{text} ({len(cancelled)} cancelled by poles, at {shown}: modes the pair does not see; the minimal "
                f"transfer function has {len(self.zeros) - len(cancelled)} finite zeros and "
                f"{len(self.poles) - len(cancelled)} poles)")

    def as_json(self) -> dict:
        result = {
            "modes": [m.as_json() for m in self.modes],
            "frequency_response": self.frequency_response.as_json() if self.frequency_response else None,
            "poles": [[float(p.real), float(p.imag)] for p in self.poles],
            "zeros": None if self.identically_zero else [[float(z.real), float(z.imag)] for z in self.zeros],
            "dc_gain": self.dc_gain,
        }
        if self.reduction is not None:
            result["reduction"] = self.reduction.as_json()
        if self.path_note is not None:
            result["zero_eigenvalues_path"] = "double precision"
        if self.precision_note is not None:
            result["eigenvalue_error_bounds"] = [m.error_bound for m in self.modes]
        return result

    @property
    def precision_note(self) -> str | None:
        """One line when an eigenvalue could not be recomputed at high precision and its doubles' error bound
        (:attr:`Mode.error_bound`) leaves some of its printed digits unresolved; the JSON then has
        ``eigenvalue_error_bounds`` (1/s, one per mode)."""
        risky = [i for i, m in enumerate(self.modes, 1) if m.digits_at_risk]
        if not risky:
            return None
        first = self.modes[risky[0] - 1]
        return (f"mode{'s' if len(risky) > 1 else ''} {', '.join(map(str, risky))}: the eigenvalue "
                f"{_complex_shown(first.eigenvalue)} is resolved in double precision only to within {first.error_bound:.2g} 1/s "
                "(its condition number times eps |A|; no exact matrices to recompute it at high precision, or more "
                "than 30 states): trust only its leading digits (JSON: eigenvalue_error_bounds)")

    @property
    def unstable_note(self) -> str | None:
        """One line when a mode grows (``Re lambda > 0`` beyond its error bound and 1e-9 of ``|lambda|``): the DC
        gain and the frequency response are then formal, values of ``G(s)`` on the imaginary axis that no step or
        sine reaches, since the response grows instead of settling (a saddle of a locally active ``--at``, a
        controller's unstable plant)."""
        growing = [i for i, m in enumerate(self.modes, 1)
                   if m.eigenvalue.real > max(m.error_bound, 1e-9 * abs(m.eigenvalue))]
        if not growing:
            return None
        first = self.modes[growing[0] - 1]
        return (f"the linearisation is unstable (mode{'s' if len(growing) > 1 else ''} {', '.join(map(str, growing))}: "
                f"eigenvalue {_complex_shown(first.eigenvalue)} 1/s grows): its DC gain and frequency response are "
                "formal, values of G(s) on the imaginary axis that no step or sine settles to")

    def null_reasons(self) -> list[str]:
        """Why a value of :meth:`as_json` is null where it is not obvious (the JSON keeps its keys; the CLI
        prints these as warnings): a defective eigenvalue's participation, an infinite or undecided DC gain."""
        reasons = []
        defective = [i for i, m in enumerate(self.modes, 1) if m.defective]
        if defective:
            first = self.modes[defective[0] - 1]
            reasons.append(f"modes {', '.join(map(str, defective))}: participation is null: the eigenvalue "
                           f"{first.eigenvalue.real:g} of multiplicity {first.multiplicity} is defective "
                           f"({defective_kind(first.eigenvalue)}): it has no eigenvector basis"
                           if len(defective) == first.multiplicity else
                           f"modes {', '.join(map(str, defective))}: participation is null: defective eigenvalues "
                           "(no eigenvector basis)")
        nearly = [i for i, m in enumerate(self.modes, 1) if m.participation is None and not m.defective]
        if nearly:
            reasons.append(f"modes {', '.join(map(str, nearly))}: participation is null: nearly defective (their "
                           "eigenvectors are parallel in double precision; the eigenvalues, distinct, are decided at "
                           "60 and 90 digits)")
        if self.frequency_response is not None and (poles := self.frequency_response.at_pole).any():
            shown = ", ".join(f"{f:.6g}" for f in self.frequency_response.frequency_Hz[poles][:6])
            reasons.append(f"frequency_response: magnitude and phase_deg are null at {int(poles.sum())} of the frequencies "
                           f"({shown}{', ...' if poles.sum() > 6 else ''} Hz): {AT_POLE}")
        if self.frequency_response is not None and (lost := self.frequency_response.null_phases()):
            reasons.append(f"frequency_response: {lost} phase_deg values are null: |G| underflows the double range there "
                           "and the phase of its leading high-frequency term is not known")
        if self.frequency_response is not None and self.dc_gain is None and self.dc_gain_note and (
                defective or not self.dc_gain_note.endswith("of order 1)")):  # a simple pole at 0: null says it
            reasons.append(f"dc_gain is null: {self.dc_gain_note}")
        if self.identically_zero:
            reasons.append(f"zeros is null: {IDENTICALLY_ZERO}")
        return reasons


def _complex_shown(z: complex) -> str:
    return f"{z.real:.6g}" if z.imag == 0 else f"{z.real:.6g} {z.imag:+.6g}j"


IDENTICALLY_ZERO = "the response is identically 0 (every s is a zero of G = 0: no list of zeros)"


@dataclass(frozen=True)
class AnalysisOptions:
    """What :func:`analyse_linear` computes.

    ``input``/``output`` default to the model's first; ``frequencies_Hz``
    (explicit) wins over the log grid ``fmin``..``fmax`` with ``points``
    points (defaults: a decade beyond the slowest and fastest non-zero modes).
    """

    input: str | None = None
    output: str | None = None
    frequencies_Hz: tuple[float, ...] | None = None
    fmin: float | None = None
    fmax: float | None = None
    points: int = 400
    reduce: int | None = None

    def __post_init__(self) -> None:
        count = len(self.frequencies_Hz) if self.frequencies_Hz is not None else self.points
        if count > MAX_FREQUENCY_POINTS:
            given = "--freq" if self.frequencies_Hz is not None else f"--points {self.points}"
            raise AnalysisError(f"{given}: {count} frequencies, more than the analysis takes (at most {MAX_FREQUENCY_POINTS})")


MAX_FREQUENCY_POINTS = 100_000
"""Most frequencies of one response: one complex solve of the model's size each (the paper's model:
about 26 microseconds and 0.6 kB a point, so 2.6 s and 60 MB here; ``--points 100000000`` ran for
minutes before this bound)."""


# -- modes ---------------------------------------------------------------------------
def eigen(balanced: BalancedSystem, zero_multiplicity: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lambda, V, W)`` of ``A_b``: ``W = V^-1`` when the eigenvectors are a basis; null-space eigenvalues set to 0.

    ``zero_multiplicity``: the algebraic multiplicity of 0 when it is known exactly
    (:func:`zero_multiplicity`), so that a chain of ``k`` integrators (a Jordan
    block, whose computed eigenvalues scatter by ``(eps |A|)^(1/k)``) gives ``k``
    zeros; otherwise the numerical nullity decides.  A defective eigenvalue has
    fewer eigenvectors than its multiplicity and ``V`` is singular: ``W`` is then
    made of the left eigenvectors scaled to ``w_i v_i = 1``, and its rows are NaN
    for the eigenvalues whose left and right eigenvectors are orthogonal (no
    eigenvector basis, no participation factors); ``V`` is never inverted then.
    """
    values, vectors = np.linalg.eig(balanced.A)
    nullity = int(np.sum(balanced.singular_values <= balanced.rank_tolerance))
    values = values.copy()
    if zero_multiplicity is not None:  # (0: A is regular, exactly; no eigenvalue is set to 0)
        values[np.argsort(np.abs(values))[:zero_multiplicity]] = 0.0
    elif nullity:
        smallest = np.argsort(np.abs(values))[:nullity]
        values[smallest[np.abs(values[smallest]) <= balanced.rank_tolerance]] = 0.0
    order = np.lexsort((values.imag, np.abs(values)))
    values, vectors = values[order], vectors[:, order]
    if np.linalg.cond(vectors) < _BASIS_CONDITION:
        return values, vectors, np.linalg.inv(vectors)
    # the left eigenvector of lambda_i: the left singular vector of A - lambda_i I of its smallest singular value
    identity = np.eye(len(values))
    left_vectors = np.column_stack([np.linalg.svd(balanced.A - value * identity)[0][:, -1] for value in values])
    overlap = np.einsum("ki,ki->i", left_vectors.conj(), vectors)  # w_i^H v_i of unit vectors
    defective = np.abs(overlap) <= _DEFECTIVE_OVERLAP
    left = left_vectors.conj().T / np.where(defective, 1.0, overlap)[:, None]
    left[defective] = np.nan
    return values, vectors, left


def resolved_eigenvalues(values: np.ndarray, balanced: BalancedSystem, exact: "ExactMatrices | None") -> np.ndarray:
    """``values`` with the real part of every complex eigenvalue that double precision cannot resolve
    (``|Re| <=`` the rank tolerance ``1e3 n eps |A_b|``: a damping ratio below about 1e-13) decided on the
    exact matrices at 60 and 90 digits (:func:`~ehspcs_sym.analysis.precise_gains.resolve_dampings`).

    Raises
    ------
    AnalysisError
        When such a real part is not 0 in doubles and no exact matrices can decide it (more than 30
        states), or the two precisions disagree: a number LAPACK cannot resolve is not printed
        (m = 1e30, k = 1e-30, b = 1e-30 gave Re = -6.2e-61 for the exact -5e-61).
    """
    suspects = [i for i, v in enumerate(values) if v.imag != 0 and abs(v.real) <= balanced.rank_tolerance]
    if not suspects:
        return values
    from ehspcs_sym.analysis.precise_gains import resolve_dampings

    resolved = resolve_dampings(values, suspects, exact, balanced.scaling)
    if resolved is None:
        unresolved = [values[i] for i in suspects if values[i].real != 0]
        if unresolved:
            z = unresolved[0]
            raise AnalysisError(f"the damping of the mode {z.real:.3g} {z.imag:+.6g}j is below what double precision resolves "
                                f"(|Re| within {balanced.rank_tolerance:.3g} 1/s of 0 beside |A| entries): look for a parameter "
                                "with an extreme value")
        return values
    values = values.copy()
    for i, value in resolved.items():
        values[i] = value
    return values


def refined_eigenvalues(values: np.ndarray, balanced: BalancedSystem, exact: "ExactMatrices | None",
                        bounds: np.ndarray | None = None, with_bounds: bool = False):
    """``values`` with the eigenvalues whose doubles are not resolved to the digits printed (error bound
    ``kappa_i eps ||A_b||`` above 1e-9 of a part) recomputed at 60 and 90 digits from the exact matrices
    (:mod:`~ehspcs_sym.analysis.refined_eigenvalues`; ``bounds`` in the order of ``values``, found here when None);
    unchanged without exact or precise matrices or above
    :data:`~ehspcs_sym.analysis.precise_gains.RESOLVE_MAX_STATES` states.  ``with_bounds``: ``(values, bounds)``,
    the bounds of the refined eigenvalues the rounding of their smaller part."""
    from ehspcs_sym.analysis.precise_gains import RESOLVE_MAX_STATES
    from ehspcs_sym.analysis import refined_eigenvalues as refinement

    if exact is None or not len(values) or len(values) > RESOLVE_MAX_STATES:
        return (values, bounds if bounds is not None else np.zeros(len(values))) if with_bounds else values
    if bounds is None:
        bounds = refinement.error_bounds(balanced, values)
    refined, bounds = refinement.refine(values, bounds, exact, balanced.scaling)
    return (refined, bounds) if with_bounds else refined


def _error_bounds(balanced: BalancedSystem, values: np.ndarray, right: np.ndarray, left: np.ndarray) -> np.ndarray:
    """``|w_i| |v_i| eps ||A_b||_2`` from :func:`eigen`'s vectors (``w_i v_i = 1``); inf without a left vector
    (a defective eigenvalue), 0 for an eigenvalue set to 0."""
    with np.errstate(invalid="ignore"):
        kappa = np.linalg.norm(left, axis=1) * np.linalg.norm(right, axis=0)
    bounds = np.where(np.isnan(kappa), np.inf, kappa * np.finfo(float).eps * balanced.norm_2)
    return np.where(values == 0, 0.0, bounds)


def zero_multiplicity(exact: "ExactMatrices | None") -> int | None:
    """The algebraic multiplicity of the eigenvalue 0 of the exact ``A`` (the lowest power of ``s`` in
    its characteristic polynomial); for matrices at 60 and 90 digits
    (:class:`~ehspcs_sym.analysis.precise_gains.PreciseMatrices`) their nullity, checked against the exact one
    (a defective zero eigenvalue then counts once per eigenvector, as the doubles' rule); None without either."""
    polynomial = getattr(exact, "characteristic_polynomial", None)
    if polynomial is None:
        return getattr(exact, "nullity", None)
    coefficients = polynomial()
    if coefficients is None:  # over the exact polynomial's budget: decided in double precision
        return None
    return next(i for i, c in enumerate(reversed(coefficients)) if c != 0)


def modes(numeric: NumericStateSpace, balanced: BalancedSystem | None = None,
          exact: "ExactMatrices | None" = None) -> tuple[Mode, ...]:
    """The modes of ``A``, slowest first (by ``|lambda|``); ``exact`` gives the multiplicity of 0 and decides
    dampings below double precision (:func:`resolved_eigenvalues`); a defective mode has no participation factors."""
    balanced = balanced or BalancedSystem.of(numeric)
    values, right, left = eigen(balanced, zero_multiplicity(exact))
    values = resolved_eigenvalues(values, balanced, exact)
    values, bounds = refined_eigenvalues(values, balanced, exact, _error_bounds(balanced, values, right, left),
                                         with_bounds=True)
    weights = np.abs(right * left.T)  # |v_ki w_ik|, column i per mode
    result = []
    for i, value in enumerate(values):
        modulus = abs(value)
        total = weights[:, i].sum()
        factors = weights[:, i] / total if total > 0 else weights[:, i]
        multiplicity = _multiplicity(values, i)
        unmeasured = bool(np.isnan(total))  # (no eigenvector basis in doubles)
        defective = unmeasured and multiplicity > 1  # (else nearly defective: distinct at 60 and 90 digits)
        result.append(Mode(
            eigenvalue=complex(value),
            natural_frequency_Hz=modulus / (2 * math.pi),
            damping_ratio=float(-value.real / modulus) + 0.0 if modulus > 0 else None,  # (+ 0.0: never -0)
            time_constant_s=float(1.0 / abs(value.real)) if value.real != 0 else None,
            participation=None if unmeasured else {name: float(f) for name, f in zip(numeric.states, factors)},
            multiplicity=multiplicity,
            defective=defective,
            error_bound=float(bounds[i]),
        ))
    return tuple(result)


def cancelled_zeros(zeros, poles, relative: float = 1e-9) -> list[complex]:
    """The zeros that a pole cancels (each pole once): equal to it, both exactly 0 or within ``relative`` of the
    larger modulus."""
    free = [complex(p) for p in poles]
    found = []
    for zero in (complex(z) for z in zeros):
        for k, pole in enumerate(free):
            if zero == pole or abs(zero - pole) <= relative * max(abs(zero), abs(pole)):
                found.append(zero)
                del free[k]
                break
    return found


def defective_kind(eigenvalue: complex) -> str:
    """What a defective eigenvalue is: a chain of integrators at 0, a Jordan block elsewhere (a critically damped
    oscillator's double real eigenvalue, say)."""
    if eigenvalue == 0:
        return "a chain of integrators"
    if eigenvalue.imag == 0 and eigenvalue.real < 0:
        return "a Jordan block: critically damped"
    return "a Jordan block"


def _multiplicity(values: np.ndarray, i: int) -> int:
    """How many eigenvalues equal ``values[i]`` (0 exactly; others to 1e-9 relative)."""
    if values[i] == 0:
        return int(np.sum(values == 0))
    return int(np.sum(np.abs(values - values[i]) <= 1e-9 * abs(values[i])))


# -- frequency response, zeros, DC gain ---------------------------------------------
def pair_index(numeric: NumericStateSpace, input: str | None, output: str | None) -> tuple[int, int]:
    """Indices of the chosen input and output (the first by default)."""
    if not numeric.inputs or not numeric.outputs:
        raise AnalysisError("the model needs an input and an output for a frequency response")
    input = numeric.inputs[0] if input is None else input
    output = numeric.outputs[0] if output is None else output
    if input not in numeric.inputs:
        raise did_you_mean(input, numeric.inputs, "input")
    if output not in numeric.outputs:
        raise did_you_mean(output, numeric.outputs, "output")
    return numeric.inputs.index(input), numeric.outputs.index(output)


def frequency_response(balanced: BalancedSystem, j: int, k: int, frequencies_Hz: np.ndarray,
                       exact: "ExactMatrices | None" = None) -> np.ndarray:
    """``G_kj(j 2 pi f) = C_k (j w I - A)^-1 B_j + D_kj``, one solve per frequency.

    Where ``j w I - A_b`` is singular to working precision (an exactly zero pivot, or LAPACK's estimate of the
    reciprocal condition number in the 1-norm below eps, as its expert drivers ``xGESVX`` report it), ``j w`` is
    a pole on the axis: :func:`_on_pole` gives ``inf`` or, when the pair does not see it, the finite value.
    Off it, however near, the solve stands: its relative error is about eps times that condition number.

    With ``exact`` (rational matrices, :meth:`~ehspcs_sym.analysis.zero_modes.ExactMatrices.transfer`) the exact
    ``N / D`` decides two cases the doubles cannot (:mod:`ehspcs_sym.analysis.exact_response`): a singular
    ``j w I - A_b`` where ``D(j w)`` is not 0 exactly (a chain of integrators, singular to working precision at
    1e-9 Hz though its poles are exactly at 0; an undamped pole one ulp from ``w``, where ``|G|`` is 1e15), and a value ``d + c z`` whose rounding
    ``eps (|d| + |c| |z|)`` exceeds ``1e-13 |G|``, a cancellation of more than 450 times (a double zero at 0:
    ``m s^2 / (m s^2 + b s + k)`` far below its mode).

    A large sparse ``A`` (:func:`~ehspcs_sym.analysis.sparse_response.is_sparse`: 100 states or more) is solved
    by sparse LU, O(n) a point on a line, each point it cannot decide handed to the dense solve
    (:class:`~ehspcs_sym.analysis.sparse_response.SparseResponse`).

    Raises
    ------
    AnalysisError
        Where the exact ``|G|`` is finite but beyond the double range, or where the rounding of the solve's value
        exceeds 1e-4 of it with no exact transfer function to decide it (the rig's ``U -> v``, exactly ``K s`` near 0,
        was 2.966e-21 at 1e-300 Hz for about 2e-304), naming the frequency.
    """
    from ehspcs_sym.analysis.exact_response import ResponseRangeError
    from ehspcs_sym.analysis.sparse_response import SparseResponse, is_sparse

    response = np.empty(len(frequencies_Hz), dtype=complex)
    evaluate = dense = _Evaluator(balanced, j, k, exact)
    if len(frequencies_Hz) >= _SPARSE_POINTS and is_sparse(balanced.A):  # a large line: O(n) a point, not O(n^3)
        evaluate = SparseResponse(balanced.A, dense.b, dense.c, dense.d, dense, _CANCELLED)
    for i, f in enumerate(frequencies_Hz):
        try:
            response[i] = evaluate(float(f))
        except ResponseRangeError as error:
            raise AnalysisError(f"frequency {float(f):g} Hz: the response there is finite but beyond the double range "
                                f"({error}): ask for frequencies where |G| is a double") from None
        except UnresolvedResponse as error:
            from ehspcs_sym.analysis.zero_modes import EXACT_GAIN_STATES

            raise AnalysisError(f"frequency {float(f):g} Hz: the response cancels there below what double precision "
                                f"resolves ({error}), and the exact transfer function needs rational matrices of at most "
                                f"{EXACT_GAIN_STATES} states: ask for frequencies nearer the model's modes") from None
    return response


_CANCELLED = 1e-13  # the solve's G = d + c z is replaced by the exact one where eps (|d| + |c| |z|) exceeds this of |G|


class _Evaluator:
    """``G(j w)`` at one frequency at a time: the solve in balanced coordinates, with the exact transfer function
    (built on first need) where the solve is singular off every pole or cancels (:func:`frequency_response`)."""

    def __init__(self, balanced: BalancedSystem, j: int, k: int, exact: "ExactMatrices | None"):
        self.balanced, self.j, self.k, self.exact = balanced, j, k, exact
        self.b, self.c, self.d = balanced.B[:, j], balanced.C[k, :], balanced.D[k, j]
        n = balanced.A.shape[0]
        self.identity = np.eye(n)
        self.getrf, self.gecon = scipy.linalg.get_lapack_funcs(("getrf", "gecon"), (self.identity.astype(complex),))
        self.off_diagonal = np.abs(balanced.A).sum(axis=0) - np.abs(np.diag(balanced.A))  # 1-norms of j w I - A
        self._transfer = None

    @property
    def transfer(self):
        """The exact ``N / D`` of the pair, or None without rational matrices (or above their size limit)."""
        if self._transfer is None and hasattr(self.exact, "transfer"):
            self._transfer = self.exact.transfer(self.j, self.k) or False
        return self._transfer or None

    def __call__(self, f: float) -> complex:
        """``G`` at ``f`` Hz (``w = 2 pi f`` as a double, the same ``w`` for the solve and the exact value)."""
        omega = 2 * math.pi * f
        matrix = 2j * math.pi * f * self.identity - self.balanced.A
        norm = float((self.off_diagonal + np.abs(1j * omega - np.diag(self.balanced.A))).max(initial=0.0))
        lu, _, info = self.getrf(matrix)  # the decision's factor; the value is numpy's solve, as before the check
        if info > 0 or self.gecon(lu, norm, norm="1")[0] < np.finfo(float).eps:
            if self.transfer is not None:  # the exact G at this double w: finite unless D(j w) is 0 exactly
                value = self.transfer.at(omega)  # (1e15 one ulp off an undamped pole, not 'a pole at this frequency')
                if value is not None:
                    return value
            value, terms = _on_pole(matrix, self.b, self.c)
            if not cmath.isfinite(value):
                return value
            value += self.d
        else:
            z = np.linalg.solve(matrix, self.b)
            value, terms = self.c @ z + self.d, float(np.abs(self.c) @ np.abs(z))
        rounding = np.finfo(float).eps * (abs(self.d) + terms)
        if rounding > _CANCELLED * abs(value) and self.transfer is not None:
            exact_value = self.transfer.at(omega)
            if exact_value is not None:
                return exact_value
        if rounding > _UNRESOLVED * abs(value):
            raise UnresolvedResponse(abs(value), rounding)
        return complex(value)


_UNRESOLVED = 1e-4  # without the exact N / D, a value whose rounding exceeds this of |G| (not its 4 shown digits) is refused


class UnresolvedResponse(ArithmeticError):
    """``G = d + c z`` cancels below what doubles resolve (its rounding ``eps (|d| + |c| |z|)`` above
    :data:`_UNRESOLVED` of ``|G|``) and there is no exact transfer function to decide it."""

    def __init__(self, magnitude: float, rounding: float):
        super().__init__(f"|G| = {magnitude:.3g} with a rounding of {rounding:.3g}")


def _on_pole(matrix: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[complex, float]:
    """``G - D`` where ``matrix = j w I - A_b`` is singular to working precision: ``j w`` is an eigenvalue of ``A``,
    whose eigenvectors are the singular vectors of the smallest singular value and of any others within
    ``n eps`` of the largest; and the size of the terms summed in it (``|c| |z| + |c| |P b|``, for the rounding).

    With ``P`` the spectral projector on those eigenvectors (as for the
    DC gain, :func:`drazin`) the pair sees the pole when the residue ``c P b`` is not 0 (below
    ``1e-9 |c| |b|``): ``inf``; when it does not, ``G`` is finite there, ``c ((M + P)^-1 - P) b``.  A defective
    eigenvalue on the axis (no eigenvector basis) is a pole of higher order: ``inf``.
    """
    n = matrix.shape[0]
    u, sigma, vh = np.linalg.svd(matrix)
    null = sigma <= n * np.finfo(float).eps * sigma[0]
    null[-1] = True
    right, left = vh[null].conj().T, u[:, null].conj().T  # matrix right = 0, left matrix = 0
    coupling = left @ right
    overlap = np.linalg.svd(coupling, compute_uv=False)
    if overlap[-1] <= 1e-8 * overlap[0]:  # cond(coupling) > 1e8, as drazin(): without dividing by an exact 0
        return complex(math.inf), math.inf
    projector = right @ np.linalg.solve(coupling, left)
    if abs(c @ projector @ b) > 1e-9 * _norm(c) * _norm(b):
        return complex(math.inf), math.inf
    solved, projected = np.linalg.solve(matrix + projector, b), projector @ b
    return complex(c @ (solved - projected)), float(np.abs(c) @ (np.abs(solved) + np.abs(projected)))


def underflowed(response: np.ndarray) -> np.ndarray:
    """Where ``|G|`` is 0 or subnormal: its rounded value keeps no reliable angle."""
    return np.abs(response) < np.finfo(float).tiny


def underflow_phase(balanced: BalancedSystem, j: int, k: int, frequencies_Hz: np.ndarray, response: np.ndarray) -> np.ndarray:
    """The phase [rad] of ``G_kj(j w)`` where its magnitude underflows, from its leading high-frequency term.

    Far above every mode ``G(s) = D + M_r s^-r (1 + O(rho(A)/|s|))`` (``M_r = C A^(r-1) B``, the first Markov
    parameter that is not zero), so its phase tends to ``arg M_r - r pi/2`` as ``1/w``: it is extrapolated from
    ``G`` computed at ``w_1 = 1e5 rho(A)`` and ``10 w_1``, which must agree on it (to 1e-3 rad) and differ by a
    whole power of ten (``|G(w_1)/G(10 w_1)| = 10^r``).  Where that fails, or the
    frequency is below ``w_1``, the phase is NaN (unknown): never the 0 of an underflowed value.
    """
    phase = np.full(len(frequencies_Hz), np.nan)
    lost = underflowed(response)
    if not lost.any():
        return phase
    radius = float(np.max(np.abs(np.linalg.eigvals(balanced.A))))
    w_1 = 1e5 * max(radius, 1.0)
    far = lost & (2 * math.pi * np.asarray(frequencies_Hz, dtype=float) >= w_1)
    near, beyond = frequency_response(balanced, j, k, np.array([w_1, 10 * w_1]) / (2 * math.pi))
    if not far.any() or underflowed(np.array([near, beyond])).any():
        return phase
    decades = math.log10(abs(near) / abs(beyond))
    turn = abs(math.remainder(math.atan2(beyond.imag, beyond.real) - math.atan2(near.imag, near.real), 2 * math.pi))
    if abs(decades - round(decades)) < 1e-3 and round(decades) >= 0 and turn < 1e-3:
        # the phase approaches its limit as 1/w: extrapolated from w_1 and 10 w_1 (Richardson), the rest is O(w^-2)
        angle = math.atan2(beyond.imag, beyond.real)
        phase[far] = angle + (angle - math.atan2(near.imag, near.real) - 2 * math.pi * round(
            (angle - math.atan2(near.imag, near.real)) / (2 * math.pi))) / 9
    return phase


def _underflow_angles(balanced: BalancedSystem, j: int, k: int, frequencies_Hz: np.ndarray, response: np.ndarray,
                      exact: "ExactMatrices | None") -> np.ndarray:
    """The angle [rad] where ``|G|`` underflows: of the exact ``N / D`` where there is one (at any frequency: a
    double zero at 0 at 1e-200 Hz), else of the leading high-frequency term (:func:`underflow_phase`)."""
    transfer = exact.transfer(j, k) if hasattr(exact, "transfer") else None
    if transfer is None or not underflowed(response).any():
        return underflow_phase(balanced, j, k, frequencies_Hz, response)
    return np.array([transfer.angle(2 * math.pi * float(f)) if lost else math.nan
                     for f, lost in zip(frequencies_Hz, underflowed(response))])


_SPARSE_POINTS = 8
"""From this many points of the phase walk on, ``G`` is evaluated by a sparse solve where ``A`` is sparse
(:class:`~ehspcs_sym.analysis.sparse_response.SparseResponse`), not by a dense solve at each."""


def phase_along(balanced: BalancedSystem, j: int, k: int, response: FrequencyResponse, poles: np.ndarray,
                pair_zeros: np.ndarray, exact: "ExactMatrices | None" = None) -> np.ndarray:
    """The phase [rad] of ``response`` continuous in frequency from its low-frequency asymptote, whatever the grid
    (:mod:`ehspcs_sym.analysis.phase`): ``G`` followed along an internal grid from below every pole and zero,
    evaluated as the response is (:func:`frequency_response`, with ``exact``)."""
    from ehspcs_sym.analysis.phase import PhaseGuide, continuous_phase
    from ehspcs_sym.analysis.sparse_response import SparseResponse, is_sparse

    guide = PhaseGuide(poles, pair_zeros, balanced.rank_tolerance, balanced.A.shape[0])
    omegas = 2 * math.pi * np.asarray(response.frequency_Hz, dtype=float)
    internal = guide.needed(guide.grid(float(omegas.min())), omegas)
    from ehspcs_sym.analysis.exact_response import ResponseRangeError

    evaluate = dense = _Evaluator(balanced, j, k, exact)
    if len(internal) >= _SPARSE_POINTS and is_sparse(balanced.A):
        evaluate = SparseResponse(balanced.A, dense.b, dense.c, dense.d, dense, _CANCELLED)  # O(n) a point on a line
    values = np.full(len(internal), np.nan, dtype=complex)
    with np.errstate(all="ignore"):  # a point of the walk that leaves the double range is skipped, not refused
        for i, omega in enumerate(internal):  # only the branch is taken from these; NaN where not a finite double
            if not math.isfinite(omega):  # (10 w_0 above the double range, for a grid asked at 1e306 Hz)
                continue
            try:
                values[i] = evaluate(omega / (2 * math.pi))
            except (np.linalg.LinAlgError, ResponseRangeError, UnresolvedResponse):
                pass
    return continuous_phase(guide, omegas, response.angle, internal, values)


def frequency_grid(values: np.ndarray, options: AnalysisOptions) -> np.ndarray:
    """The explicit grid of ``options``, or a log grid a decade beyond the non-zero modes."""
    if options.frequencies_Hz is not None:
        grid = np.asarray(options.frequencies_Hz, dtype=float)
    else:
        moduli = np.abs(values[values != 0]) / (2 * math.pi)
        fmin = options.fmin if options.fmin is not None else (moduli.min() / 10 if len(moduli) else 1e-2)
        fmax = options.fmax if options.fmax is not None else (moduli.max() * 10 if len(moduli) else 1e2)
        if options.points < 2:
            raise AnalysisError(f"--points {options.points}: need at least 2")
        if not (fmin > 0 and fmax > fmin and math.isfinite(fmax)):
            raise AnalysisError(f"frequency range {fmin:g}..{fmax:g} Hz: need 0 < fmin < fmax")
        _check_angular_range(np.array([fmin, fmax]))  # the range's ends named, not a point of its grid
        grid = np.geomspace(fmin, fmax, options.points)
    if len(grid) == 0 or not np.all(np.isfinite(grid)) or np.any(grid <= 0):
        bad = next((f for f in grid if not (f > 0 and math.isfinite(f))), None)
        raise AnalysisError(f"frequency {bad!r} Hz: frequencies must be finite and > 0")
    _check_angular_range(grid)
    return grid


HIGHEST_FREQUENCY_HZ = float(np.finfo(float).max) / (8 * math.pi)
"""The highest frequency analysed, about 7.15e306 Hz: ``w = 2 pi f`` at most a quarter of the largest double, so
``j w I - A`` and its norms stay finite for any ``A`` whose entries are far below the double range."""


def _check_angular_range(grid: np.ndarray) -> None:
    """Refuse a frequency whose ``w = 2 pi f`` is not a normal double, naming it (not a parameter: ``--freq
    1e308`` overflowed in ``2 pi f`` and was blamed on "a parameter with an extreme value").

    Raises
    ------
    AnalysisError
        For ``f`` above :data:`HIGHEST_FREQUENCY_HZ` or with ``2 pi f`` below the smallest normal double.
    """
    tiny = float(np.finfo(float).tiny)
    high, low = grid[grid > HIGHEST_FREQUENCY_HZ], grid[grid < tiny / (2 * math.pi)]
    if high.size:
        raise AnalysisError(f"frequency {high[0]:g} Hz: above the highest frequency the analysis takes, "
                            f"{HIGHEST_FREQUENCY_HZ:.4g} Hz (its 2 pi f must stay well inside the double range)")
    if low.size:
        raise AnalysisError(f"frequency {low[0]:g} Hz: its angular frequency 2 pi f is below the smallest normal "
                            f"double ({tiny:.3g} rad/s), where it keeps too few digits")


def zeros(balanced: BalancedSystem, j: int, k: int, exact: "ExactMatrices | None" = None) -> np.ndarray:
    """Invariant zeros of the pair ``(j, k)``: finite eigenvalues of ``[[A, B], [C, D]] - s [[I, 0], [0, 0]]``.

    A mode the pair does not see appears here and among the poles (nothing is cancelled).
    With the exact transfer function (``exact``, :meth:`~ehspcs_sym.analysis.zero_modes.ExactMatrices.transfer`)
    the ``m`` zeros nearest 0 are set to exactly 0, ``m`` the lowest power of ``s`` in its numerator (a double
    zero at 0 is computed as a pair near ``+-sqrt(eps |A|)``); otherwise a zero within the rank tolerance of 0
    is set to 0 only when ``s = 0`` is a zero of the matrices (60 and 90 digits: ``origin_is_zero``), and
    without them no zero is rounded.
    """
    n = balanced.A.shape[0]
    scale = max(balanced.norm_2, 1.0)
    b, c = balanced.B[:, [j]], balanced.C[[k], :]
    b = b / (_norm(b) or 1.0) * scale
    gain = _norm(c) or 1.0
    c = c / gain * scale
    d = balanced.D[k, j] / gain * scale / (_norm(balanced.B[:, j]) or 1.0) * scale
    pencil = np.block([[balanced.A, b], [c, np.array([[d]])]])
    mass = np.zeros((n + 1, n + 1))
    mass[:n, :n] = np.eye(n)
    (alpha, beta), _ = scipy.linalg.eig(pencil, mass, homogeneous_eigvals=True)
    finite = np.abs(beta) > 1e-9 * np.maximum(np.abs(alpha), np.abs(beta))
    result = alpha[finite] / beta[finite]
    transfer = exact.transfer(j, k) if hasattr(exact, "transfer") else None
    if transfer is not None:  # a multiple zero at 0 scatters by (eps |A|)^(1/m): m = 2 gave +-2.3e-8
        result[np.argsort(np.abs(result))[:transfer.origin_zeros or 0]] = 0.0
    elif exact is not None and exact.origin_is_zero(j, k):
        result[np.abs(result) <= balanced.rank_tolerance] = 0.0
    return result[np.lexsort((result.imag, np.abs(result)))]


def _norm(vector: np.ndarray) -> float:
    """The 2-norm without squaring overflow (entries near 1e300 at extreme parameter values)."""
    largest = float(np.abs(vector).max()) if vector.size else 0.0
    return largest * float(np.linalg.norm(vector / largest)) if 0 < largest < math.inf else largest


def drazin(balanced: BalancedSystem) -> tuple[np.ndarray, np.ndarray]:
    """``(A^D, P)`` of ``A_b``: its inverse and 0, or for a semisimple zero eigenvalue
    the Drazin inverse ``(A + P)^-1 - P`` and the spectral projector ``P`` on its null space."""
    A = balanced.A
    u, sigma, vt = np.linalg.svd(A)
    null = sigma <= balanced.rank_tolerance
    if not null.any():
        return np.linalg.inv(A), np.zeros_like(A)
    right, left = vt[null].T, u[:, null].T
    coupling = left @ right
    if np.linalg.cond(coupling) > 1e8:
        raise DefectiveZeroError("the zero eigenvalue of A is defective (a chain of integrators): no DC gain")
    projector = right @ np.linalg.solve(coupling, left)
    return np.linalg.inv(A + projector) - projector, projector


def dc_gain(balanced: BalancedSystem, j: int, k: int, exact: "ExactMatrices | None" = None) -> float | None:
    """``G_kj(0)``; None (infinite) when a pole at 0 is controllable and observable from the pair.

    Whether the pole at 0 is seen is decided on the exact matrices when there
    are (``exact``: an output row mixing 1/C = 1e9 with a gain of 0.5 sees the
    pole through the 0.5, which a relative test on ``c P b`` misses);
    otherwise, in doubles, the residue ``c P b`` counts as 0 below
    ``1e-9 |c| |b|`` (``P`` of a matrix with ``cond(A)`` near 1e20 is not
    accurate to much more).  A finite gain is solved on the exact matrices when
    there are (``D - C A^-1 B`` cancels: a resistor of 1e-12 ohm puts 1e12
    in both terms of a gain of 0.1), else in doubles.
    """
    inverse, projector = drazin(balanced)
    b, c = balanced.B[:, j], balanced.C[k, :]
    seen = exact.origin_pole_seen(j, k) if exact is not None else None
    if seen is None:
        seen = abs(c @ projector @ b) > 1e-9 * _norm(c) * _norm(b)
    if seen:
        return None
    exactly = exact.dc_gain(j, k) if exact is not None else None
    return exactly if exactly is not None else float(balanced.D[k, j] - c @ inverse @ b)


# -- model reduction -------------------------------------------------------------------
def reduce_model(numeric: NumericStateSpace, order: int, balanced: BalancedSystem | None = None) -> NumericStateSpace:
    """Keep the ``order`` slowest modes; residualise the others (``dz_fast/dt = 0``).

    Raises
    ------
    AnalysisError
        If ``order`` is out of range or would split modes of one ``|lambda|``
        (a complex pair, a repeated eigenvalue); the message lists the orders
        that keep whole modes, or says there are none.
    """
    balanced = balanced or BalancedSystem.of(numeric)
    n = balanced.A.shape[0]
    moduli = np.sort(np.abs(eigen(balanced)[0])) if n > 1 else np.zeros(n)
    possible = _whole_mode_orders(moduli)
    if not possible:
        raise AnalysisError(f"--reduce {order}: {_nothing_to_reduce(n)}")
    shown = ", ".join(map(str, possible[:8])) + (", ..." if len(possible) > 8 else "")
    if not 1 <= order < n:
        raise AnalysisError(f"--reduce {order}: the order must be between 1 and {n - 1} (the model has {n} states); "
                            f"orders that keep whole modes: {shown}")
    if order not in possible:
        raise AnalysisError(f"--reduce {order}: it would split modes of equal |lambda| (a complex pair or a repeated "
                            f"eigenvalue); orders that keep whole modes: {shown}")
    # between the kept and the cut |lambda| (halfway above a kept 0: the geometric mean would be 0 and keep nothing)
    threshold = math.sqrt(moduli[order - 1] * moduli[order]) if moduli[order - 1] > 0 else moduli[order] / 2
    schur, basis, kept = scipy.linalg.schur(balanced.A, output="real", sort=lambda re, im: abs(complex(re, im)) < threshold)
    if kept != order:
        raise AnalysisError(f"--reduce {order}: the Schur reordering kept {kept} modes (ill-conditioned separation)")
    slow, coupling, fast = schur[:order, :order], schur[:order, order:], schur[order:, order:]
    # z = [I X; 0 I] w block-diagonalises when slow X - X fast = -coupling
    shift = scipy.linalg.solve_sylvester(slow, -fast, -coupling)
    b = basis.T @ balanced.B
    c = balanced.C @ basis
    b_slow = b[:order] - shift @ b[order:]
    b_fast = b[order:]
    c_slow, c_fast = c[:, :order], c[:, order:] + c[:, :order] @ shift
    residual = np.linalg.solve(fast, b_fast)
    return NumericStateSpace(
        A=slow, B=b_slow, C=c_slow, D=balanced.D - c_fast @ residual,
        states=tuple(f"z{i + 1}" for i in range(order)), inputs=numeric.inputs, outputs=numeric.outputs,
    )


def _whole_mode_orders(moduli: np.ndarray) -> list[int]:
    """The orders ``1 <= k < n`` that keep whole modes: the k-th and (k+1)-th smallest ``|lambda|`` differ."""
    return [k for k in range(1, len(moduli)) if moduli[k] > moduli[k - 1] * (1 + 1e-9)]


def _nothing_to_reduce(n: int) -> str:
    """Why a model has no reduced order: one state, or all its modes of one ``|lambda|``."""
    if n <= 1:
        return f"the model has {n} state{'s' if n != 1 else ''}: nothing to reduce"
    return (f"the model's {n} states are modes of one |lambda| (such as one complex pair): it has one mode to keep "
            "and none to cut, so there is no smaller order")


def _reduction(numeric, balanced, order, j, k, grid, full) -> Reduction:
    reduced = reduce_model(numeric, order, balanced)
    plain = BalancedSystem(reduced.A, reduced.B, reduced.C, reduced.D, np.ones(order))
    finite = np.isfinite(full)  # compared where the full response is finite (not on its poles)
    error = np.abs(frequency_response(plain, j, k, grid[finite]) - full[finite])
    if not error.size:
        return Reduction(order, reduced, math.nan, math.nan)
    peak = np.abs(full[finite]).max()
    return Reduction(order, reduced, float(error.max()), float(error.max() / peak) if peak > 0 else math.inf)


def analyse_linear(numeric: NumericStateSpace, options: AnalysisOptions = AnalysisOptions(),
                   exact: "ExactMatrices | None" = None) -> LinearAnalysis:
    """Modes, the frequency response of one pair, poles, zeros, DC gain (and a reduction).

    ``exact``: the matrices over the rationals, which decide the zero and the
    pole at ``s = 0`` (:func:`zeros`, :func:`dc_gain`).

    Raises
    ------
    AnalysisError
        For a model without states or above :data:`MAX_DENSE_STATES` states, an
        unknown input or output (with a suggestion), a non-positive frequency or
        a bad reduction order, or values at which a step overflows the double range.
    """
    with double_range("the linear analysis"):
        return _analyse_linear(numeric, options, exact)


def _analyse_linear(numeric: NumericStateSpace, options: AnalysisOptions, exact) -> LinearAnalysis:
    check_dense_size(numeric.A.shape[0], "the linear analysis")
    balanced = BalancedSystem.of(numeric)
    found = modes(numeric, balanced, exact)
    poles = np.array([m.eigenvalue for m in found])
    grid = frequency_grid(poles, options)
    if not numeric.inputs or not numeric.outputs:
        if options.input or options.output:
            pair_index(numeric, options.input, options.output)
        return LinearAnalysis(found, None, poles, np.array([]), None,
                              path_note=exact.numeric_note() if hasattr(exact, "numeric_note") else None)
    j, k = pair_index(numeric, options.input, options.output)
    identically_zero = getattr(exact, "transfer_is_zero", None) is not None and exact.transfer_is_zero(j, k)
    # an identically 0 response, not its rounding noise (1e-17)
    response = np.zeros(len(grid), dtype=complex) if identically_zero else frequency_response(balanced, j, k, grid, exact)
    reduction = None if options.reduce is None else _reduction(numeric, balanced, options.reduce, j, k, grid, response)
    gain, note = origin_gain(balanced, j, k, exact)
    pair_zeros = np.array([], dtype=complex) if identically_zero else zeros(balanced, j, k, exact)
    result = FrequencyResponse(numeric.inputs[j], numeric.outputs[k], grid, response,
                               None if identically_zero else _underflow_angles(balanced, j, k, grid, response, exact))
    if not identically_zero:  # (all of a grid far enough out underflows to 0: its phase is still the leading term's)
        result = replace(result, continuous_phase_rad=phase_along(balanced, j, k, result, poles, pair_zeros, exact))
    return LinearAnalysis(
        modes=found,
        frequency_response=result,
        poles=poles,
        zeros=pair_zeros,
        dc_gain=gain,
        reduction=reduction,
        dc_gain_note=note,
        identically_zero=identically_zero,
        path_note=exact.numeric_note() if hasattr(exact, "numeric_note") else None,
    )


def origin_gain(balanced: BalancedSystem, j: int, k: int, exact: "ExactMatrices | None" = None) -> tuple[float | None, str | None]:
    """``G_kj(0)`` (:func:`dc_gain`) and, when it is None, why: the order of the pole at 0 comes from the
    exact transfer function where there is one (:meth:`~ehspcs_sym.analysis.zero_modes.ExactMatrices.origin_order`),
    which also gives the finite gain of a pair that does not see a chain of integrators."""
    origin = exact.origin_order(j, k) if hasattr(exact, "origin_order") else None
    if origin is not None and origin[0] > 0:
        return None, f"infinite (a pole at s = 0 of order {origin[0]})"
    try:
        gain = dc_gain(balanced, j, k, exact)
    except DefectiveZeroError as error:
        if origin is None:
            return None, f"undecided: {error} in double precision"
        return (float(origin[1]) if origin[0] == 0 else 0.0), None
    return gain, None if gain is not None else "infinite (a pole at s = 0 the pair sees)"
