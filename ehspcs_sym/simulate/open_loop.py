"""Open-loop simulation of any model: inputs given as signals, no controller.

Each input is sampled at ``t_k = k h`` and held over ``[t_k, t_k+1)``
(inputs not given are zero).  A linear model of at most
:data:`~ehspcs_sym.codegen.c_functions.DENSE_LIMIT` states advances by its exact
zero-order-hold transition ``x+ = Phi x + Gamma u``
(:func:`ehspcs_sym.simulate.integrators.zero_order_hold`, on the balanced
generator), an affine one (constant sources and output offsets,
:mod:`ehspcs_sym.simulate.affine`) by ``x+ = Phi x + Gamma u + c_h`` with
``y = C x + D u + d`` (:func:`~ehspcs_sym.simulate.integrators.affine_hold`),
so for inputs that are constant between samples (a step on the
sample grid) the states at the samples are exact (where ``auto`` chose the
hold and doubles cannot form it at the values given, its balancing or
squarings overflowing or needing more than
:data:`~ehspcs_sym.simulate.integrators.MAX_DOUBLINGS` squarings, the run
takes the Radau step below, with one warning; ``--integrator zoh`` is refused
there); a nonlinear one of at most
that size by the generated Radau IIA step of its C library, error-controlled
as the closed loop's samples are (``<prefix>_advance``: each sample in
``m`` equal steps, ``m`` doubled until two counts agree within 1e-9 of the
states, up to 4096; a sample that fails so is taken again in halves,
``<prefix>_advance_halved``, as the FMU's are), and a larger one by one
Radau IIA step per sample (a sample whose Newton iteration fails is taken again in halves, down to
``h/1024``), whose Newton matrix is banded (reverse Cuthill-McKee order), so
no dense ``NX x NX`` matrix is formed: there ``h`` sets the accuracy, and each
step's embedded error estimate is taken so that the run warns when ``h`` is too
coarse (:mod:`~ehspcs_sym.simulate.one_step`).  On the
error-controlled Radau path the same C call integrates, sample by sample, every
power of the energy balance (:func:`~ehspcs_sym.power_balance.balance_powers`:
supplied, absorbed, every R, every stage) by the quadrature of the steps it kept
on their own stages (``<prefix>_advance_energy``, as the closed loop does;
:mod:`~ehspcs_sym.analysis.energy_states`): ``interval_energies``, which sees what
happens inside a sample and the samples' trapezoid misses.  Parameter values are run-time
data: the matrices are evaluated, and the library's parameters set, at the
values given.  A run whose samples would exceed the memory budget
(:func:`~ehspcs_sym.simulate.budget.check_run_memory`: the time, states,
inputs and outputs of every sample, and its CSV text when asked for) is
refused before any work.
"""

from __future__ import annotations

import csv
import io
import logging
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ehspcs_sym.codegen.c_functions import DENSE_LIMIT
from ehspcs_sym.codegen.c_library import ADVANCE_HALVINGS
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.power_balance import power_count
from ehspcs_sym.simulate.affine import ConstantVectors, constant_terms, plant_integrator
from ehspcs_sym.simulate.budget import check_run_memory, open_loop_columns
from ehspcs_sym.simulate.fast_modes import UnfollowedMode, unfollowed_mode
from ehspcs_sym.simulate.one_step import EstimateTally, OneStepEstimate, state_quantities
from ehspcs_sym.simulate.signals import Signal, warn_aliased
from ehspcs_sym.simulate.substeps import UnmetSubsteps, unmet_substeps
from ehspcs_sym.simulate.stuck_steps import held_stick, refuse_diverged_step, refuse_stuck_steps, step_resistors
from ehspcs_sym.statespace import linearise

INTEGRATORS = ("auto", "zoh", "radau")
logger = logging.getLogger(__name__)
CSV_BLOCK_ROWS = 4096
"""Rows of the CSV turned into text at a time: the per-value strings of a block only, never of the whole run."""


@dataclass(frozen=True)
class OpenLoopOptions:
    """Duration and sample time [s] and the integrator (``auto``: zoh if linear, affine or not, else radau);
    ``csv``: the run's CSV text will be made (its size counted in the memory budget)."""

    t_end: float = 2.0
    h: float = 1e-4
    integrator: str = "auto"
    csv: bool = False

    @property
    def samples(self) -> int:
        return int(round(self.t_end / self.h)) + 1


@dataclass(frozen=True)
class OpenLoopTrajectory:
    """One row per sample: states at ``t_k``, inputs held over ``[t_k, t_k+1)``, outputs at ``t_k``."""

    integrator: str
    t: np.ndarray
    states: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    state_names: tuple[str, ...]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    interval_energies: np.ndarray | None = None
    """``(samples - 1, NPOWERS)``: row ``k`` the integral over ``[t_k, t_k+1)`` of every power of the energy
    balance (:func:`~ehspcs_sym.power_balance.balance_powers` order) by the Radau quadrature of the steps kept;
    None on the exact hold and on the one-step-a-sample path of a large model."""
    unmet: UnmetSubsteps | None = None
    """The samples that ended at ``h/4096`` without meeting the tolerance (:mod:`~ehspcs_sym.simulate.substeps`)."""
    one_step: OneStepEstimate | None = None
    """The one-step-a-sample path's largest embedded error estimate (:mod:`~ehspcs_sym.simulate.one_step`)."""
    unfollowed: UnfollowedMode | None = None
    """A fast, hardly damped mode of the linearisation at rest that the error-controlled Radau samples damp out
    (:mod:`~ehspcs_sym.simulate.fast_modes`; None on the exact hold and on the one-step-a-sample path)."""

    @property
    def warnings(self) -> tuple[str, ...]:
        """The run's warning lines (``ehspcs-gen: warning: ...`` on stderr)."""
        said = (self.unmet, self.one_step, self.unfollowed)
        return tuple(entry.warning() for entry in said if entry is not None and entry.matters)

    def output(self, name: str) -> np.ndarray:
        return self.outputs[:, self.output_names.index(name)]

    def csv(self) -> str:
        """Header ``t, states..., inputs..., outputs...`` (an output named like a state appears once)."""
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        kept = [k for k, name in enumerate(self.output_names) if name not in self.state_names]
        writer.writerow(["t", *self.state_names, *self.input_names, *(self.output_names[k] for k in kept)])
        table = np.column_stack([self.t, self.states, self.inputs, self.outputs[:, kept]])
        for start in range(0, len(table), CSV_BLOCK_ROWS):  # numbers need no quoting: the rows csv.writer would write
            buffer.write("".join(",".join(map(repr, row)) + "\n" for row in table[start:start + CSV_BLOCK_ROWS].tolist()))
        return buffer.getvalue()


def _check(options: OpenLoopOptions) -> None:
    from ehspcs_sym.simulate.scenarios import check_run_times

    check_run_times(options.t_end, options.h)
    if options.integrator not in INTEGRATORS:
        raise EhspcsError(f"unknown integrator {options.integrator!r} (valid: {', '.join(INTEGRATORS)})")


def input_samples(system: SymbolicSystem, signals: Mapping[str, Signal], t: np.ndarray) -> np.ndarray:
    """The inputs at the sample times, one column per model input (zero when not given)."""
    samples = np.zeros((len(t), len(system.inputs)))
    for j, name in enumerate(system.inputs):
        if name in signals:
            with np.errstate(all="ignore"):  # a value beyond a double is refused below, in one line
                samples[:, j] = signals[name].at(t, float(t[-1]) if len(t) > 1 else 1.0)
            if not np.isfinite(samples[:, j]).all():
                k = int(np.argmin(np.isfinite(samples[:, j])))
                raise EhspcsError(f"--input {name}={signals[name].text}: the signal is not a finite number at t = {t[k]:.15g} s "
                                  f"(its arguments' product is beyond a double)")
    return samples


def simulate_open_loop(
    system: SymbolicSystem,
    signals: Mapping[str, Signal],
    parameters: Mapping[str, float],
    options: OpenLoopOptions = OpenLoopOptions(),
) -> OpenLoopTrajectory:
    """Run ``system`` from rest (x = 0) under the input ``signals``.

    Raises
    ------
    EhspcsError
        For bad times, an unknown integrator, zoh on a nonlinear model, a run
        over the memory budget, or a run that diverges (naming the time).
    """
    _check(options)
    unknown = sorted(set(signals) - set(system.inputs))
    if unknown:
        raise EhspcsError(f"--input {unknown[0]}: not an input (valid: {', '.join(system.inputs)})")
    columns = open_loop_columns(system)
    check_run_memory(options.t_end, options.h, columns, "simulate", columns if options.csv else 0)
    space = linearise(system)
    small = len(system.states) <= DENSE_LIMIT
    integrator = plant_integrator(options.integrator, space.linear and small)
    if integrator == "zoh" and not space.linear:
        raise EhspcsError("the exact zero-order-hold transition needs a linear model; use --integrator radau")
    if integrator == "zoh" and not small:
        raise EhspcsError(f"--integrator zoh is for models of at most {DENSE_LIMIT} states (the dense limit); this one has "
                          f"{len(system.states)}: use --integrator radau (banded)")
    t = np.arange(options.samples) * options.h
    warn_aliased(signals, options.h)
    u = input_samples(system, signals, t)
    energies, unmet, one_step, unfollowed = None, None, None, None
    if integrator == "zoh":
        constants = constant_terms(system).at(system, {**system.graph.parameter_values, **parameters})
        numeric = space.numeric(dict(parameters))
        try:
            hold = _hold(numeric, constants, options.h) if numeric.A.shape[0] else None
        except HoldRefusal as refused:
            if options.integrator != "auto":
                raise
            logger.warning("%s; --integrator auto takes the Radau step instead", refused.reason)
            integrator = "radau"
    if integrator == "zoh":
        states, outputs = _run_zoh(numeric, constants, hold, u, options.h)
    else:
        if small:  # the energy log of the error-controlled step: one row of every balance power per interval
            check_run_memory(options.t_end, options.h, columns + power_count(system),
                             "simulate",
                             columns if options.csv else 0)
        states, outputs, energies, record = _run_radau(system, parameters, u, t, options.h)
        names = tuple(s.name for s in system.states)
        if isinstance(record, EstimateTally):
            one_step = record.result(options.h, names, state_quantities(system))
        else:
            unmet = unmet_substeps(record, options.h, names, states)
            unfollowed = _unfollowed(space, {**system.graph.parameter_values, **parameters}, options, record.kept)
    _finite_outputs(system, states, outputs, t)
    return OpenLoopTrajectory(integrator, t, states, u, outputs, tuple(s.name for s in system.states),
                              system.inputs, system.output_names, energies, unmet, one_step, unfollowed)


def _unfollowed(space, values: Mapping[str, float], options: OpenLoopOptions, kept: tuple[int, ...]) -> UnfollowedMode | None:
    """:func:`~ehspcs_sym.simulate.fast_modes.unfollowed_mode` of the linearisation at rest (the run's start);
    None where its matrices are not finite there (a law singular at 0: nothing is said, the run is not refused)."""
    with np.errstate(all="ignore"):
        try:
            numeric = space.numeric(dict(values))
        except (ArithmeticError, ValueError, EhspcsError):
            return None
    return unfollowed_mode(numeric, options.h, options.samples, kept)


class HoldRefusal(EhspcsError):
    """The exact hold cannot be formed in doubles at these values (``reason``: why, without the advice); the
    Radau step has no such limit, so ``auto`` takes it instead."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(f"{reason}; check the parameter values, or use --integrator radau")


def _hold(numeric, constants: ConstantVectors, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(Phi, Gamma, c_h or None)`` of the exact hold over ``h`` (None for a model without states' constants).

    Raises
    ------
    HoldRefusal
        Where doubles cannot form it: the balancing or the squarings overflow, more than
        :data:`~ehspcs_sym.simulate.integrators.MAX_DOUBLINGS` squarings would be needed, or the result is not finite.
    """
    from ehspcs_sym.simulate.integrators import affine_hold, zero_order_hold

    largest = f"the largest |A| entry is {np.abs(numeric.A).max():.3g}"
    with np.errstate(over="raise", invalid="raise", divide="raise"):  # never numpy's warnings on stderr
        try:
            if constants.has_rates:
                phi, gamma, offset = affine_hold(numeric, constants.rates, h)
            else:
                (phi, gamma), offset = zero_order_hold(numeric, h), None
        except FloatingPointError as exc:
            raise HoldRefusal(f"the exact zero-order-hold transition overflows or goes non-finite ({exc}) for these "
                              f"values ({largest})") from None
        except EhspcsError as exc:  # the balancing overflowed
            raise HoldRefusal(f"the balancing of the zero-order-hold generator overflows at these values ({largest})") from None
    if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(gamma)) and (offset is None or np.all(np.isfinite(offset)))):
        raise HoldRefusal(f"the exact zero-order-hold transition is not finite for these values ({largest})")
    return phi, gamma, offset


def _run_zoh(numeric, constants: ConstantVectors, hold, u: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """States by ``x+ = Phi x + Gamma u (+ c_h)`` (``hold``: :func:`_hold`'s, or None without states), outputs
    ``C x + D u (+ d)``: the exact hold of an affine model too."""
    n = numeric.A.shape[0]
    states = np.zeros((len(u), n))
    if n:
        phi, gamma, offset = hold
        with np.errstate(over="ignore", invalid="ignore"):  # a state that overflows is refused below, by its time
            held = [gamma @ row for row in u[:-1]]  # the same products, before the loop
            for k in range(1, len(u)):
                states[k] = phi @ states[k - 1] + held[k - 1]
                if offset is not None:
                    states[k] += offset
    _finite(states, h)
    with np.errstate(over="ignore", invalid="ignore"):  # finite states, huge C entries: refused by _finite_outputs
        outputs = states @ numeric.C.T
        outputs += u @ numeric.D.T
        outputs += constants.outputs
    return states, outputs


def _run_radau(system: SymbolicSystem, parameters, u: np.ndarray, t: np.ndarray, h: float):
    """States, outputs and (error-controlled path only, else None) the interval energies of the Radau run and
    what its samples recorded (:meth:`~ehspcs_sym.codegen.build.CompiledModel.advance_record`; on the one-step
    path the :class:`~ehspcs_sym.simulate.one_step.EstimateTally` of each step's embedded error estimate)."""
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.errors import CodegenError

    library = build_library(system)
    library.set_parameters(**dict(parameters))
    states = np.zeros((len(u), len(system.states)))
    # error-controlled where the model is small (as the closed loop's samples are), one step a sample above
    small = len(system.states) <= DENSE_LIMIT
    energies = np.zeros((max(len(u) - 1, 0), library.npowers)) if small else None
    finest = 4096 if small else 1024
    tally = None if small else EstimateTally(len(system.states))
    library.reset_advance_record()  # the samples of this run only
    for k in range(1, len(u)):
        try:
            if small:
                states[k] = library.advance_halved(states[k - 1], u[k - 1], h, energies[k - 1])[0]
            else:
                states[k], _, error = library.sample_estimated(states[k - 1], u[k - 1], h)
                tally.add(k - 1, states[k], error)
        except CodegenError:
            held = held_stick(system, library, states[k - 1], u[k - 1], float(t[k - 1]), h,
                              energies[k - 1] if small else None)
            if held is not None:
                states[k] = held
                continue
            refuse_diverged_step(system, library, states[k - 1], u[k - 1], float(t[k - 1]), h)
            raise EhspcsError(f"simulation diverged at t = {t[k - 1]:.6g} s (the generated Radau step did not converge, "
                              f"also in steps of {h / finest:g} s{_halved(small)})") from None
        if not np.all(np.isfinite(states[k])):
            _finite(states[: k + 1], h)
    if step_resistors(system):
        refuse_stuck_steps(system, library.bond_flow_rows(states, u), states, lambda k: library.rhs(states[k], u[k]), t)
    outputs = np.zeros((len(u), len(system.outputs)))  # filled row by row: no array object kept per sample
    for k in range(len(u)):
        outputs[k] = library.outputs(states[k], u[k])
    return states, outputs, energies, library.advance_record() if small else tally


def _halved(small: bool) -> str:
    return f", the sample in {ADVANCE_HALVINGS} halvings" if small else ""


def _finite_outputs(system: SymbolicSystem, states: np.ndarray, outputs: np.ndarray, t: np.ndarray) -> None:
    """Refuse a run whose outputs leave the finite numbers (``log(e(C1))`` of a negative voltage, ``p_L/q_C``
    at an empty capacitor): the first such sample, the output, its value and the state there, never a CSV or a
    summary of ``nan``."""
    bad = np.argwhere(~np.isfinite(outputs))
    if not len(bad):
        return
    k, j = bad[0]
    state = ", ".join(f"{s.name} = {v:.6g}" for s, v in list(zip(system.states, states[k]))[:6])
    more = ", ..." if len(system.states) > 6 else ""
    raise EhspcsError(f"output {system.output_names[j]!r} is {outputs[k, j]} at t = {t[k]:.6g} s: its expression "
                      f"{str(system.outputs[j])[:60]} is not a finite number at the state reached ({state}{more})")


def _finite(states: np.ndarray, h: float) -> None:
    bad = np.argwhere(~np.isfinite(states))
    if len(bad):
        raise EhspcsError(f"simulation diverged at t = {bad[0][0] * h:.6g} s (state {bad[0][1]} is no longer finite)")


def run_open_loop(model, inputs: list[str], parameters: Mapping[str, float], options: OpenLoopOptions,
                  plot: bool = False, plotted: list[str] | None = None) -> tuple[str, OpenLoopTrajectory, bytes | None]:
    """``simulate MODEL --input NAME=SIGNAL...``: derive, run, plot; returns a one-line summary, the run
    and (with ``plot``) the PNG of the chosen outputs.

    Parameter overrides are validated and applied at run time (the matrices
    and the library's parameters), not compiled in.
    """
    from ehspcs_sym.analysis.linear import did_you_mean
    from ehspcs_sym.analysis.operating_point import as_system, parameter_values
    from ehspcs_sym.simulate.signals import parse_inputs

    system = as_system(model, parameters)
    signals = parse_inputs(inputs, system.inputs)
    if "U" in system.inputs and {"x", "v"} <= set(system.output_names) and "U" not in signals:
        raise EhspcsError("this model runs in closed loop on U (load: --load); give --input U=SIGNAL for an open-loop run")
    values = parameter_values(system, parameters)
    chosen = list(system.output_names) if plotted is None else plotted
    for name in chosen:
        if name not in system.output_names:
            raise did_you_mean(name, system.output_names, "output")
    trajectory = simulate_open_loop(system, signals, values, options)
    png = None
    if plot:
        from ehspcs_sym.report.plots import open_loop_png

        png = open_loop_png(system.graph.name, trajectory, chosen)
    finals = ", ".join(f"{n} = {v:.6g}" for n, v in zip(trajectory.output_names, trajectory.outputs[-1]))
    driven = ", ".join(f"{n} = {s.text}" for n, s in signals.items()) or ("no inputs" if not system.inputs else "inputs zero")
    return (f"{system.graph.name}: open loop, {driven}; {options.samples} samples of {options.h:g} s, "
            f"{trajectory.integrator} plant; at t = {trajectory.t[-1]:g} s: {finals or 'no outputs'}"), trajectory, png
