"""The report's result cache: the very files computed, never for another installation, environment or entry.

Oracle: the files the computing function returned (the report is deterministic to the byte, which the
report test in test_energy.py and the landing comparison check on the real report).
"""

from __future__ import annotations

import json
import os

import pytest

from ehspcs_sym import output_cache
from ehspcs_sym.report import result_cache

FILES = {"report.md": "# a report\n\n| 70 kN | 6.51 W |\n", "step_energy.png": bytes(range(256)) * 3, "empty.csv": ""}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o700)
    monkeypatch.setenv("EHSPCS_CACHE", str(folder))
    return folder


def _counting(files):
    calls = []

    def compute():
        calls.append(1)
        return dict(files)

    return compute, calls


def test_a_repeated_report_is_answered_with_the_very_files(cache):
    compute, calls = _counting(FILES)
    first, cached = result_cache.cached_report(compute)
    assert (first, cached, len(calls)) == (FILES, False, 1)
    again, cached = result_cache.cached_report(compute)
    assert again == FILES and cached and len(calls) == 1  # bytes stay bytes, text stays text
    assert isinstance(again["step_energy.png"], bytes) and isinstance(again["report.md"], str)
    fresh, cached = result_cache.cached_report(compute, enabled=False)  # --no-cache
    assert fresh == FILES and not cached and len(calls) == 2


@pytest.mark.parametrize("variable, value", [("EHSPCS_TEST_SWAP", "inplace"), ("OPENBLAS_NUM_THREADS", "2"), ("CC", "gcc -O0")])
def test_another_environment_is_computed_again(cache, monkeypatch, variable, value):
    compute, calls = _counting(FILES)
    result_cache.cached_report(compute)
    monkeypatch.setenv(variable, value)  # the thread count orders BLAS sums; the compiler builds the library
    assert result_cache.cached_report(compute) == (FILES, False) and len(calls) == 2


def test_the_key_covers_the_package_and_the_machine(monkeypatch):
    key = result_cache.report_key()
    monkeypatch.setattr(result_cache, "package_digest", lambda: "another package")
    assert result_cache.report_key() != key
    monkeypatch.undo()
    monkeypatch.setattr(result_cache, "_cpu", lambda: "model name : another CPU")
    assert result_cache.report_key() != key


def test_a_damaged_or_foreign_entry_is_never_served(cache):
    compute, calls = _counting(FILES)
    result_cache.cached_report(compute)
    (entry,) = cache.glob("report-*.json")
    data = json.loads(entry.read_text())
    data["body"]["files"]["report.md"][1] = "# another report\n"  # the checksum no longer matches
    entry.write_text(json.dumps(data))
    os.chmod(entry, 0o600)
    assert result_cache.cached_report(compute) == (FILES, False) and len(calls) == 2
    entry.write_bytes(b"\x00not json")
    assert result_cache.cached_report(compute) == (FILES, False) and len(calls) == 3


def test_an_upgraded_library_is_a_miss(cache, tmp_path, monkeypatch):
    module = tmp_path / "fake_numpy.py"
    module.write_text("x = 1\n")
    status = module.stat()
    monkeypatch.setattr(output_cache, "_imported_modules", lambda: {"fake_numpy": [str(module), status.st_size, status.st_mtime_ns]})
    compute, calls = _counting(FILES)
    result_cache.cached_report(compute)
    assert result_cache.cached_report(compute)[1] and len(calls) == 1
    module.write_text("x = 22\n")  # another size: the module the run imported was replaced
    assert result_cache.cached_report(compute) == (FILES, False) and len(calls) == 2
