"""The closed loop's log block: layout, and the page advice the kernel recorded for it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.codegen.log_block import HUGE_PAGE, HUGE_REST, SMALL_PAGE, huge_part, log_block

MIB = 1024 * 1024


@pytest.mark.parametrize(("size", "expected"), [
    (0, 0), (HUGE_REST, 0), (2 * MIB - 8, 0), (2 * MIB, 2 * MIB), (2 * MIB + HUGE_REST - 8, 2 * MIB),
    (20001 * 14 * 8, 2 * MIB),  # the 2 s step of the paper model: 2,240,112 bytes, a rest of 139.6 KiB in small pages
    (2 * MIB + HUGE_REST, 4 * MIB), (4 * MIB + HUGE_REST - 8, 4 * MIB), (5 * MIB, 6 * MIB),
])
def test_huge_part_is_the_whole_huge_pages_and_a_rest_of_a_quarter_beside_them(size, expected):
    assert huge_part(size) == expected


@pytest.mark.parametrize("samples", [1, 7, 20001, 40000])
def test_logs_are_consecutive_rows_of_one_block(samples):
    columns = (10, 2, 3)
    logs = log_block(columns, samples)
    assert [log.shape for log in logs] == [(samples, width) for width in columns]
    assert all(log.flags.c_contiguous and log.flags.writeable and log.dtype == np.float64 for log in logs)
    for before, after in zip(logs, logs[1:]):  # each log starts where the one before it ends
        assert after.ctypes.data == before.ctypes.data + before.nbytes
    for value, log in enumerate(logs):
        log[...] = value
    assert [float(log.min()) for log in logs] == [float(log.max()) for log in logs] == [0.0, 1.0, 2.0]
    if huge_part(sum(log.nbytes for log in logs)):
        assert logs[0].ctypes.data % HUGE_PAGE == 0


def _vma_flags(address: int) -> set[str]:
    """The ``VmFlags`` of the mapping of this process that holds ``address`` (/proc/self/smaps)."""
    inside = False
    for line in Path("/proc/self/smaps").read_text().splitlines():
        head = line.split()[0]
        if "-" in head and not head.endswith(":"):
            start, end = (int(part, 16) for part in head.split("-"))
            inside = start <= address < end
        elif inside and head == "VmFlags:":
            return set(line.split()[1:])
    raise AssertionError(f"no mapping of this process holds {address:#x}")


@pytest.mark.parametrize("samples", [20001, 30000])
def test_whole_huge_pages_are_advised_huge_and_the_short_rest_small(samples):
    """hg (MADV_HUGEPAGE) on every huge page of the block, nh (MADV_NOHUGEPAGE) on the small pages of its rest,
    as the kernel lists them; 30,000 samples of 14 columns are 3.2 MiB: a rest of 1.2 MiB in a huge page too."""
    logs = log_block((10, 2, 2), samples)
    start, size = logs[0].ctypes.data, sum(log.nbytes for log in logs)
    huge = huge_part(size)
    for page in range(start, start + huge, HUGE_PAGE):
        assert "hg" in _vma_flags(page) and "nh" not in _vma_flags(page + HUGE_PAGE - SMALL_PAGE)
    for page in range(start + huge, start + size, SMALL_PAGE):
        assert "nh" in _vma_flags(page)
    assert (huge < size) == (samples == 20001)
