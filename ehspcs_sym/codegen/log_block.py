"""Memory for the closed loop's logs: one block, in transparent huge pages where it spans one.

The C loop writes every sample's states, inputs and outputs (``<prefix>_closed_loop``).  In a
new process each 4 KiB page of new memory costs a page fault at its first write: the 2.2 MB of
logs of the 2 s step (20,001 samples of 14 values) are 547 faults, measured at about 1.8 us each
on the project's machine, as long as the loop's whole arithmetic.  So the logs are one block,
and a block that spans a huge page (:data:`HUGE_PAGE`, 2 MiB) starts on a huge-page boundary
with its whole huge pages advised ``MADV_HUGEPAGE`` before anything touches them: each is faulted
in once (where the kernel gives huge pages to advised memory; elsewhere the advice changes
nothing).  The block comes from numpy's allocator uninitialised, so memory a process freed is
handed back to it warm, without being cleared again: the loop writes every entry of every row it
runs (rows after a failed sample are cleared by :meth:`~ehspcs_sym.codegen.build.ClosedLoop.run`).
"""

from __future__ import annotations

import ctypes
import mmap

import numpy as np

HUGE_PAGE = 2 * 1024 * 1024
"""Bytes of a transparent huge page on x86-64 (the smallest block aligned and advised)."""


def log_block(columns: tuple[int, ...], samples: int) -> tuple[np.ndarray, ...]:
    """Uninitialised float64 logs of ``samples`` rows and ``columns[k]`` columns each, consecutive in one block.

    Each log is C-contiguous (rows of one sample); the block lives as long as any of them.
    """
    count = samples * sum(columns)
    if count * 8 >= HUGE_PAGE and _MADVISE is not None:
        memory = np.empty(count + HUGE_PAGE // 8)  # a huge page's slack for the alignment: untouched, never faulted
        skip = -memory.ctypes.data % HUGE_PAGE // 8
        block = memory[skip:skip + count]
        _advise_huge_pages(block.ctypes.data, count * 8 // HUGE_PAGE * HUGE_PAGE)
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


def _advise_huge_pages(address: int, length: int) -> None:
    """``madvise(address, length, MADV_HUGEPAGE)``; a refusal (a kernel without huge pages) is harmless."""
    _MADVISE(address, length, mmap.MADV_HUGEPAGE)
