"""An oscillatory mode that the error-controlled Radau samples damp out unseen, said once per run.

``<prefix>_advance`` takes a sample of ``h`` in ``m`` equal Radau IIA steps and
keeps a count when its embedded estimate (``m <= 2``) or two successive counts
(``m/2`` and ``m``) agree.  Over one step of ``h/m`` a mode ``lambda = -a + i w``
is multiplied by the stability function ``R(z)`` of Radau IIA at
``z = lambda h/m``; on the imaginary axis

    ``|R(iy)|^2 = 1 / (1 + y^6 / (3600 (1 + 0.06 y^2 + y^4/400)))``,

so ``|R(iy)|`` is ``1 - y^6/7200`` for small ``y`` (the mode is kept) and
about ``3/y`` for large ``y`` (L-stability: 0.32 at ``y = 10``, 0.15 at 20).
A mode much faster than the sample and hardly damped is then all but removed
by every coarse count: the factor a sample of ``m`` steps keeps,
``D(m) = |R(i w h/m)|^m``, is 0.036, 0.0054, 5e-4 and 1.1e-4 for ``m = 1, 2, 4,
8`` at the built-in model's shaft mode (131 kHz, ``w h = 82`` at
``h = 1e-4``): counts 4 and 8 agree because both removed the mode, and neither
the estimate nor the doubling sees its ripple.  :func:`unfollowed_mode`
states this where some pair of counts ``(m/2, m)`` both keep at most
:data:`KEPT` (1e-3) of what the mode keeps of itself over the sample
(``exp(-a h)``): a ripple up to ``1/KEPT`` times the tolerance of a state can
then be damped out with the two counts agreeing (the pair's largest
``D``, ``min_m max(D(m/2), D(m))``, is 1e-3 at ``w h = 69.2``, 0.048 at 30, 0.48
at 10).  A mode that decays within the sample (a stiff mode, or one damped
well: ``exp(-a h)`` small too) is damped rightly by the L-stable steps and is
not said; nor is a mode slower than that.  The mode's own decay is taken over
a sample, not over the run: every step of the held input excites it again, and
a mode that outlives a sample shows its ripple in the sampled states however
long the run (the shaft mode: ``a t_end = 0.02`` over the 2 s step, 1e-6 over
a sample).

Where the run's counts are known (``kept``, from ``<prefix>_advance_counts``)
the statement is made only if they kept less than :data:`FOLLOWED` of the mode
over the run (:func:`run_fraction`): a ripple large beside the tolerance makes
the error control refine on its own (a lone 131 kHz oscillator stepped from
rest took 4096 steps in every sample after the step), and ``--min-substeps``
can ask for enough steps.  Samples in which the mode is not excited (that
oscillator's 10 samples at rest before its step, at 2 steps each) count as
damping it all the same: the line lists the counts kept, for the reader to judge.

The count that would follow the mode (:attr:`UnfollowedMode.substeps`): the
least power of two ``m`` whose steps keep at least :data:`FOLLOWED` (0.9) of
its amplitude over the run (``D(m)^N``, ``N`` samples, against the mode's own
``exp(-a h N)``).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.simulate.substeps import FINEST  # the most equal steps <prefix>_advance divides a sample into
KEPT = 1e-3
"""A mode is said when two successive counts both keep at most this of it over the sample (against its own decay)."""
FOLLOWED = 0.9
"""The fraction of the mode's amplitude over the run that the steps of a count that follows it keep."""
MOST_SUBSTEPS = 2 ** 30
"""The largest count :attr:`UnfollowedMode.substeps` is looked for up to (beyond it: reported as such)."""


def radau_factor(z: complex) -> complex:
    """The stability function of the 3-stage Radau IIA method,
    ``R(z) = (1 + 2z/5 + z^2/20) / (1 - 3z/5 + 3z^2/20 - z^3/60)``.

    Beyond ``|z| = 1`` it is evaluated in ``w = 1/z``, numerator and denominator multiplied by ``w^3`` (the same
    function in real arithmetic): ``R = (w/20 + 2w^2/5 + w^3) / (-1/60 + 3w/20 - 3w^2/5 + w^3)``, so no power of a
    large ``z`` is formed and ``w`` is factored out (``z**3`` overflowed above ``|z|`` = 1e103, ``|lambda| h`` of a spring of 1e220 N/m).
    As ``w -> 0`` the ratio tends to ``(w/20) / (-1/60) = -3w``: ``R(z) ~ -3/z`` (L-stability), which is 0 where
    ``w`` underflows.
    """
    z = complex(z)
    if abs(z) <= 1.0:
        return (1 + 2 * z / 5 + z * z / 20) / (1 - 3 * z / 5 + 3 * z * z / 20 - z * z * z / 60)
    w = 1 / z
    return w * ((1 / 20 + 2 * w / 5 + w * w) / (-1 / 60 + 3 * w / 20 - 3 * w * w / 5 + w * w * w))


def sample_factor(eigenvalue: complex, h: float, m: int) -> float:
    """``|R(eigenvalue h/m)|^m``: how much of a mode a sample of ``h`` in ``m`` Radau IIA steps keeps."""
    return abs(radau_factor(eigenvalue * h / m)) ** m


def _log_kept(eigenvalue: complex, h: float, m: int) -> float:
    """``ln`` of :func:`sample_factor` over the mode's own ``exp(Re(eigenvalue) h)`` (0: kept exactly)."""
    factor = abs(radau_factor(eigenvalue * h / m))
    return m * math.log(factor) - eigenvalue.real * h if factor > 0 else -math.inf


def _fraction(log_kept: float) -> float:
    """``exp(log_kept)``, the largest double where that overflows: a step that keeps far more of a heavily damped mode
    than its own decay (``Re(eigenvalue) h`` of -24500 for a 49 1/s mode over samples of 500 s) hides nothing."""
    return math.exp(min(log_kept, math.log(sys.float_info.max)))


def hiding_pair(eigenvalue: complex, h: float) -> tuple[int, float]:
    """The count ``m`` (2 ... 4096) whose pair ``(m/2, m)`` keeps least of the mode against its own decay over a
    sample of ``h``, and the larger of the two fractions they keep."""
    counts = [2 ** k for k in range(1, FINEST.bit_length())]
    kept = [max(_log_kept(eigenvalue, h, m // 2), _log_kept(eigenvalue, h, m)) for m in counts]
    best = int(np.argmin(kept))
    return counts[best], _fraction(kept[best])


def following_substeps(eigenvalue: complex, h: float, samples: int) -> int | None:
    """The least power of two ``m`` whose steps keep :data:`FOLLOWED` of the mode over ``samples`` samples of
    ``h`` (against its own decay); None beyond :data:`MOST_SUBSTEPS`."""
    m = 1
    while m <= MOST_SUBSTEPS:
        if samples * _log_kept(eigenvalue, h, m) >= math.log(FOLLOWED):
            return m
        m *= 2
    return None


@dataclass(frozen=True)
class UnfollowedMode:
    """The fastest mode of the run's start that its Radau samples of ``h`` damp out (:func:`unfollowed_mode`):
    ``eigenvalue`` (``Im > 0``), its frequency and damping ratio, ``states`` its two largest participation factors,
    ``pair`` the counts ``(m/2, m)`` that both keep only ``kept`` of it over a sample, ``substeps`` the count that
    would follow it over the run's ``samples`` (None: more than :data:`MOST_SUBSTEPS`)."""

    eigenvalue: complex
    frequency_Hz: float
    damping_ratio: float
    states: tuple[tuple[str, float], ...]
    h: float
    samples: int
    pair: int
    kept: float
    substeps: int | None
    run_kept: float | None = None
    """What the run's steps kept of the mode over the run, against its own decay (:func:`run_fraction`; None: not
    counted, the statement is of what the samples can do: the FMU's)."""
    counts: tuple[int, ...] = ()
    """The run's samples by the count they kept (``counts[k]``: ``2^k`` steps)."""

    @property
    def matters(self) -> bool:
        """Always: the mode's ripple is missing from the run's numbers (kept for the warnings' ``matters`` protocol)."""
        return True

    def _follow_text(self) -> str:
        if self.substeps is None:
            return f"no sample above h/{MOST_SUBSTEPS:.3g} follows it"
        if self.substeps > FINEST:
            return (f"a sample of {self.h / self.substeps:.2g} s (h/{self.substeps}, beyond the finest count {FINEST}) "
                    "would follow it")
        return f"a sample of {self.h / self.substeps:.2g} s (h/{self.substeps}) follows it"

    def sentence(self) -> str:
        """The statement, one sentence (the report's rig section; the warning line is :meth:`warning`)."""
        states = ", ".join(f"{name} ({share:.2f})" for name, share in self.states)
        pair = (f"counts {self.pair // 2} and {self.pair} keep at most {self.kept:.2g} of it over a sample, so they "
                "agree and neither the error estimate nor step doubling sees it")
        if self.run_kept is None:
            what = f"the L-stable Radau steps can damp it out unseen ({pair}), and its ripple is then not in the numbers"
        else:
            kept = ", ".join(f"{2 ** k} ({n})" for k, n in enumerate(self.counts) if n)
            share = f"{self.run_kept:.2g}" if self.run_kept > 0 else "nothing"
            what = (f"the L-stable Radau steps damped it out (over the run they keep {share} of it; the "
                    f"samples kept m = {kept} steps; {pair}), so its ripple is not in the run's numbers")
        return (f"the mode {self.eigenvalue.real:.3g} +- {self.eigenvalue.imag:.6g}j 1/s ({self.frequency_Hz:.4g} Hz, "
                f"damping ratio {self.damping_ratio:.2g}; {states}) is far faster than the sample of {self.h:g} s "
                f"(|lambda| h = {abs(self.eigenvalue) * self.h:.3g}) and hardly damped: {what}; "
                f"{self._follow_text()} over the run, and the exact zero-order hold (linear models) keeps it")

    def warning(self) -> str:
        """The run's one warning line: :meth:`sentence` and the option that follows the mode."""
        if self.substeps is None or self.substeps > FINEST:
            return self.sentence()
        return f"{self.sentence()} (--min-substeps {self.substeps} starts every sample at {self.substeps} steps)"

    def as_json(self) -> dict:
        return {"eigenvalue_re": self.eigenvalue.real, "eigenvalue_im": self.eigenvalue.imag,
                "natural_frequency_Hz": self.frequency_Hz, "damping_ratio": self.damping_ratio,
                "states": dict(self.states), "h_s": self.h, "lambda_h": abs(self.eigenvalue) * self.h,
                "agreeing_counts": [self.pair // 2, self.pair], "kept_per_sample": self.kept,
                "following_substeps": self.substeps, "run_kept": self.run_kept,
                "samples_by_count": {str(2 ** k): n for k, n in enumerate(self.counts) if n},
                "following_sample_s": None if self.substeps is None else self.h / self.substeps}


def run_fraction(eigenvalue: complex, h: float, kept: tuple[int, ...]) -> float:
    """What the samples counted in ``kept`` (``kept[k]``: those that kept the count ``2^k``,
    :attr:`~ehspcs_sym.codegen.build.AdvanceRecord.kept`) keep of the mode over the run, against its own decay:
    the product of their :func:`sample_factor` over ``exp(Re(eigenvalue) h)``."""
    return _fraction(sum(n * _log_kept(eigenvalue, h, 2 ** k) for k, n in enumerate(kept) if n))


def unfollowed_mode(numeric, h: float, samples: int, kept: tuple[int, ...] | None = None) -> UnfollowedMode | None:
    """The fastest oscillatory mode of ``numeric.A`` (the linearisation at a run's start) that samples of ``h`` by
    ``<prefix>_advance`` damp out unseen (module docstring: a pair of counts keeping at most :data:`KEPT` of it
    against its own decay over a sample), over a run of ``samples`` samples; None without one (or when the
    eigenvalues cannot be found: an unbalanceable ``A``).  ``kept``: the run's counts
    (:attr:`~ehspcs_sym.codegen.build.AdvanceRecord.kept`); given, a mode the run's steps kept :data:`FOLLOWED` of
    over the run (the error control refined on a large ripple, or ``--min-substeps``) is not said."""
    from ehspcs_sym.analysis.linear import AnalysisError, BalancedSystem, eigen

    if numeric.A.shape[0] == 0 or not np.isfinite(numeric.A).all():
        return None
    try:
        balanced = BalancedSystem.of(numeric)
    except AnalysisError:
        return None
    values, right, left = eigen(balanced)
    counts = kept
    weights = np.abs(right * left.T)
    found = None
    for i, value in enumerate(values):
        value = complex(value)
        if value.imag <= 0 or value.real > 0:
            continue
        pair, fraction = hiding_pair(value, h)
        if fraction > KEPT or (found is not None and abs(value) <= abs(found.eigenvalue)):
            continue
        total = weights[:, i].sum()
        shares = weights[:, i] / total if np.isfinite(total) and total > 0 else np.zeros(len(values))
        top = np.argsort(-shares, kind="stable")[:2]
        run_kept = None if counts is None else run_fraction(value, h, counts)
        if run_kept is not None and run_kept >= FOLLOWED:
            continue
        found = UnfollowedMode(value, abs(value) / (2 * math.pi), -value.real / abs(value),
                               tuple((numeric.states[j], float(shares[j])) for j in top if shares[j] > 0),
                               h, samples, pair, fraction, following_substeps(value, h, samples), run_kept,
                               tuple(counts or ()))
    return found
