"""Memory for the closed loop's logs: one block, in transparent huge pages where they pay.

The C loop writes every sample's states, inputs and outputs (``<prefix>_closed_loop``).  In a
new process each page of new memory costs a page fault at its first write, and a fault costs
the kernel far more than the loop's writes: measured on the project's machine (a virtual
machine, Linux 6.18, THP ``madvise``), about 1.6 us per 4 KiB page (0.4 ms per MiB), and
40 us to 230 us per 2 MiB huge page (0.02 to 0.12 ms per MiB: 40 us for a page the process
just freed, the upper figure for new memory; now and then a few ms, the kernel's or the
host's, in about one new process of ten).  The 2.2 MB of logs of the 2 s step (20,001
samples of 14 values) in 4 KiB pages are 547 faults, as long as the loop's whole arithmetic;
in one huge page and 35 small ones they cost about 0.25 ms (``benchmarks/bench_simulate.py``).

So the logs are one block, laid out as :func:`huge_part` says: its whole huge pages
(:data:`HUGE_PAGE`) start on a huge-page boundary, advised ``MADV_HUGEPAGE`` before anything
touches them, so each is one fault where the kernel gives huge pages to advised memory
(elsewhere the advice changes nothing); a rest shorter than :data:`HUGE_REST` stays in 4 KiB
pages, advised ``MADV_NOHUGEPAGE`` (numpy advises huge pages for every array from 4 MiB, and
one more huge page, zeroed whole by the kernel, costs more than up to 128 small faults).  The
block comes from numpy's allocator uninitialised, so memory a process freed is handed back to it
warm, without being cleared again: the loop writes every entry of every row it runs (rows after
a failed sample are cleared by :meth:`~ehspcs_sym.codegen.build.ClosedLoop.run`).
"""

from __future__ import annotations

import ctypes
import mmap

import numpy as np

HUGE_PAGE = 2 * 1024 * 1024
"""Bytes of a transparent huge page on x86-64."""

HUGE_REST = HUGE_PAGE // 4
"""The shortest rest of a block (beyond its whole huge pages) given a huge page of its own: 512 KiB
are 128 small faults, about the cost of one huge page's first fault measured here."""

SMALL_PAGE = 4096
"""Bytes of a base page (the granularity of ``madvise``)."""


def huge_part(size: int) -> int:
    """The bytes of a ``size``-byte block to put in huge pages: its whole huge pages, and one more
    for a rest of at least :data:`HUGE_REST`.  0 below one huge page: a smaller block stays plain
    ``np.empty`` in small pages, with no advice to give (the sweeps' 1 s runs, 1.1 MB, reuse the
    memory their process freed: given a huge page, such a run took 0.15-0.2 ms less fresh but 15 us
    more warm, 3.5 %, for its two calls to ``madvise``)."""
    whole = size // HUGE_PAGE * HUGE_PAGE
    return whole + (HUGE_PAGE if whole and size - whole >= HUGE_REST else 0)


def log_block(columns: tuple[int, ...], samples: int) -> tuple[np.ndarray, ...]:
    """Uninitialised float64 logs of ``samples`` rows and ``columns[k]`` columns each, consecutive in one block.

    Each log is C-contiguous (rows of one sample); the block lives as long as any of them.
    """
    count = samples * sum(columns)
    huge = huge_part(count * 8)
    if huge and _MADVISE is not None:
        # room for the whole huge part, and a huge page's slack for the alignment (untouched, never faulted)
        memory = np.empty(max(count, huge // 8) + HUGE_PAGE // 8)
        skip = -memory.ctypes.data % HUGE_PAGE // 8
        block = memory[skip:skip + count]
        _advise_pages(block.ctypes.data, count * 8, huge)
    else:
        block = np.empty(count)
    logs, start = [], 0
    for width in columns:
        logs.append(block[start:start + samples * width].reshape(samples, width))
        start += samples * width
    return tuple(logs)


def _madvise():
    """The C library's ``madvise`` (None where ``mmap`` knows no ``MADV_HUGEPAGE``: not Linux)."""
    if not hasattr(mmap, "MADV_HUGEPAGE"):
        return None
    function = ctypes.CDLL(None).madvise
    function.argtypes, function.restype = [ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int], ctypes.c_int
    return function


_MADVISE = _madvise()  # a constant of the process (the C library's entry point), resolved once at import


def _advise_pages(address: int, size: int, huge: int) -> None:
    """Advise the ``size`` bytes at the huge-page-aligned ``address``: ``MADV_HUGEPAGE`` on the first
    ``huge``, ``MADV_NOHUGEPAGE`` on the small pages of the rest.  A refusal (a kernel without huge
    pages) is harmless: the advice only chooses the size of the pages."""
    _MADVISE(address, huge, mmap.MADV_HUGEPAGE)
    if size > huge:
        end = -(-(address + size) // SMALL_PAGE) * SMALL_PAGE
        _MADVISE(address + huge, end - address - huge, mmap.MADV_NOHUGEPAGE)
