"""The hand-written C runtime (ehspcs_sym/runtime/) on its own: strict builds and C unit tests.

Each C test (tests/c/test_rt_*.c) checks one module against an independent
oracle: the LU against a solve known exactly, the Radau IIA step against the
exponential of a damped rotation (and its order of convergence), the
zero-order hold against the analytic response of first-order lags, the
controllers against rules worked out by hand, the FMI glue (sub-step counts,
refused steps and parameters) on a model of its own.  They run under
ASan/UBSan.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from ehspcs_sym.codegen.fmu import fmi_headers
from ehspcs_sym.codegen.runtime import LIBRARY_MODULES, NAMESPACE, render_runtime, runtime_dir, runtime_sources

TESTS = Path(__file__).parent / "c"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SANITIZE = ["-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]


def test_every_runtime_file_compiles_on_its_own(tmp_path):
    fmi = ["-I", str(fmi_headers())]  # the FMI glue compiles against the standard's headers
    for source in (p for p in runtime_sources() if p.suffix == ".c"):
        result = subprocess.run(["cc", *STRICT, *fmi, "-c", str(source), "-o", str(tmp_path / "unit.o")], capture_output=True, text=True)
        assert result.returncode == 0, result.stderr
    for header in (p for p in runtime_sources() if p.suffix == ".h"):  # each header stands alone
        (tmp_path / "one.c").write_text(f'#include "{header.name}"\nint main(void) {{ return 0; }}\n')
        result = subprocess.run(["cc", *STRICT, "-I", str(runtime_dir()), "-c", "one.c"], cwd=tmp_path, capture_output=True, text=True)
        assert result.returncode == 0, (header.name, result.stderr)


@pytest.mark.parametrize("module", ["lu", "radau", "zoh", "control", "fmi", "table"])
def test_runtime_unit_test_passes_under_sanitizers(module, tmp_path):
    """The FMI glue's test defines a model of its own (a first-order lag) for the glue to drive."""
    c_files = [str(p) for p in runtime_sources() if p.suffix == ".c" and (module == "fmi" or "fmi" not in p.name)]
    program = tmp_path / module
    include = ["-I", str(runtime_dir()), "-I", str(TESTS), "-I", str(fmi_headers())]
    build = ["cc", *STRICT, *SANITIZE, *include, str(TESTS / f"test_rt_{module}.c"), *c_files, "-o", str(program), "-lm"]
    subprocess.run(build, check=True, capture_output=True)
    result = subprocess.run([str(program)], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.strip().endswith(f"{module}: ok"), result.stdout + result.stderr


def test_the_runtime_is_spelled_for_each_prefix():
    """Every identifier, file name and guard of the copies carries the prefix, exactly."""
    files = render_runtime("RLC", LIBRARY_MODULES, "banner")
    assert sorted(files) == sorted(f"RLC_rt{'_' + m.value if m.value else ''}{s}" for m in LIBRARY_MODULES for s in (".c", ".h"))
    assert not any(NAMESPACE in text for text in files.values())
    assert "#ifndef RLC_rt_radau_h_" in files["RLC_rt_radau.h"]
    assert "int RLC_rt_radau_step(" in files["RLC_rt_radau.h"]
