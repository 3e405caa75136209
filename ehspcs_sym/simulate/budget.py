"""Memory budget of a run, checked before anything is allocated (issue 11.8).

A run keeps one row per controller sample of every logged column (time,
states, inputs, outputs, the position command, the load), and the energy
analysis adds the bond efforts, flows and powers of every sample.  The
estimate is ``samples x columns x 8 bytes x 2``.  The logs themselves exist
once: one block made before the run, which the C loop's chunks write in place
(:func:`~ehspcs_sym.codegen.log_block.log_block`; its huge pages may round it
up by less than 2 MiB).  The factor 2 is room for one table of the same size
built from them, such as the one ``Trajectory.csv`` stacks every column into
before writing; the CSV's text (its Python strings, several times the 8
bytes of each value) is not counted in the closed loop.

An open-loop run (:mod:`~ehspcs_sym.simulate.open_loop`) logs the time, its
states, inputs and outputs (:func:`open_loop_columns`) under the same rule;
its ``--csv`` text is written in blocks of rows, so only the text itself
remains, counted at :data:`CSV_TEXT_BYTES` a value (``text_columns``).
"""

from __future__ import annotations

import math

from ehspcs_sym.errors import EhspcsError

MEMORY_LIMIT_BYTES = 2 * 1024**3
"""The largest estimated memory a simulate, energy or sweep run may take: 2 GiB."""

CSV_TEXT_BYTES = 50
"""Bytes a value of a run's CSV text takes at the peak: ``repr`` of a float and its separator (at most 25
characters) held twice, as the text and as its encoded bytes (measured: a mass-spring-damper's 14e6 values
average 17.7 characters, and its run with ``--csv`` peaks 0.71 GB above its start, 0.92 GB estimated)."""


class BudgetError(EhspcsError):
    """A run would need more memory than the documented limit."""


def run_samples(t_end: float, h: float) -> float:
    """The number of samples of a run of ``t_end`` seconds at step ``h``, as a float (never overflows)."""
    return t_end / h + 1.0


def check_run_memory(t_end: float, h: float, columns: int, what: str = "the run", text_columns: int = 0) -> int:
    """Refuse a run whose logged samples would exceed :data:`MEMORY_LIMIT_BYTES`; return the sample count.

    Parameters
    ----------
    t_end, h
        Duration and sample time [s] (positive, finite).
    columns
        Logged values per sample.
    what
        Named in the refusal (e.g. ``"simulate"``).
    text_columns
        Of them, the values also written as CSV text (:data:`CSV_TEXT_BYTES` each; 0: none counted).

    Raises
    ------
    BudgetError
        One line with the estimate, the limit, and what to change.
    """
    samples = run_samples(t_end, h)
    estimate = samples * (max(columns, 1) * 8.0 * 2.0 + text_columns * CSV_TEXT_BYTES)
    if not math.isfinite(estimate) or estimate > MEMORY_LIMIT_BYTES:
        text = "" if not text_columns else " and their CSV text" if text_columns == columns else f" and the CSV text of {text_columns}"
        raise BudgetError(
            f"{what}: {samples:.3g} samples of {columns} columns{text} (t_end {t_end:g} s / h {h:g} s) need about "
            f"{estimate / 1024**3:.3g} GiB, over the limit of {MEMORY_LIMIT_BYTES / 1024**3:g} GiB: a shorter or coarser run fits",
            advice=[("--t-end", "; shorten --t-end"), ("--h", " or lengthen --h")],
        )
    return int(round(t_end / h)) + 1


def logged_columns(system, energy: bool = False) -> int:
    """Columns a run of ``system`` logs per sample (with the energy analysis' bond quantities if ``energy``)."""
    base = 3 + len(system.states) + len(system.inputs) + len(system.outputs)
    return base + (3 * len(system.graph.bonds) + len(system.graph.elements) if energy else 0)


def open_loop_columns(system) -> int:
    """Columns an open-loop run of ``system`` holds per sample: the time, the states, the inputs and the outputs."""
    return 1 + len(system.states) + len(system.inputs) + len(system.outputs)
