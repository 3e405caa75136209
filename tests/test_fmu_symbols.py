"""The FMU's shared library exports only the fmi2 functions, built by the tool or from its sources/.

The library holds the model's whole generated C (``<prefix>_rhs``,
``<prefix>_step``, ``<prefix>_params_update``, the runtime ...).  Exported,
those names bind at load time to the first definition in the process, so a
host holding another generated library of the same prefix (linked
``-rdynamic``, or loaded ``RTLD_GLOBAL``) made the FMU compute that other
model's numbers and return fmi2OK.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import zipfile
from pathlib import Path

import pytest

from ehspcs_sym.codegen.build import compile_shared, compiler
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.fmu import FmuOptions, build_fmu, fmi_headers
from tests.conftest import compile_text
from tests.test_textbook import QUARTER_CAR, RLC

PREFIX = "plant"


def exported(library: Path) -> set[str]:
    """The names of the functions and data a shared library defines in its dynamic symbol table."""
    listing = subprocess.run(["nm", "-D", "--defined-only", str(library)], capture_output=True, text=True, check=True).stdout
    return {line.split()[-1] for line in listing.splitlines() if line.strip()}


@pytest.fixture(scope="module")
def plant_fmu(tmp_path_factory) -> Path:
    """The quarter car as an FMU whose model identifier is ``plant``."""
    target = tmp_path_factory.mktemp("fmu") / "plant.fmu"
    return build_fmu(compile_text(QUARTER_CAR), target, FmuOptions(PREFIX))


def test_the_fmu_binary_exports_the_fmi2_functions_and_nothing_else(plant_fmu, tmp_path):
    with zipfile.ZipFile(plant_fmu) as archive:
        archive.extractall(tmp_path)
    names = exported(tmp_path / "binaries" / "linux64" / f"{PREFIX}.so")
    assert {"fmi2Instantiate", "fmi2DoStep", "fmi2GetDerivatives", "fmi2SetReal"} <= names
    assert sorted(n for n in names if not n.startswith("fmi2")) == []  # was 63 more: plant_rhs, plant_step, plant_rt_*, ...


def test_the_fmu_sources_built_as_an_importer_builds_them_export_the_same(plant_fmu, tmp_path):
    """FMI 2.0 source FMUs: an importer compiles sources/ with its own flags; the visibility is in the sources."""
    with zipfile.ZipFile(plant_fmu) as archive:
        archive.extractall(tmp_path)
    sources = sorted((tmp_path / "sources").glob("*.c"))
    rebuilt = tmp_path / "rebuilt.so"
    subprocess.run([*compiler(), "-std=c99", "-O2", "-fPIC", "-shared", "-I", str(fmi_headers()), "-I", str(tmp_path / "sources"),
                    *map(str, sources), "-o", str(rebuilt), "-lm"], check=True, capture_output=True)
    names = exported(rebuilt)
    assert "fmi2Instantiate" in names and sorted(n for n in names if not n.startswith("fmi2")) == []
    assert names == exported(tmp_path / "binaries" / "linux64" / f"{PREFIX}.so")


HOST = textwrap.dedent("""
    import ctypes, json, sys
    import numpy as np
    from fmpy import simulate_fmu

    fmu, other = sys.argv[1], sys.argv[2]
    road = np.array([(0.0, 0.5), (0.05, 0.5)], dtype=[("time", float), ("v_r", float)])

    def run():
        result = simulate_fmu(fmu, fmi_type="CoSimulation", input=road, stop_time=0.05, output_interval=1e-3)
        return [float(result[name][-1]) for name in result.dtype.names[1:]]

    alone = run()
    ctypes.CDLL(other, mode=ctypes.RTLD_GLOBAL)  # the host now holds another model's library of the same prefix
    print(json.dumps({"alone": alone, "beside": run()}))
""")


def test_an_fmu_in_a_host_holding_a_library_of_the_same_prefix_computes_its_own_model(plant_fmu, tmp_path):
    """The quarter car's outputs after 0.05 s of road speed 0.5 m/s are the same before and after the host loads
    the RLC circuit's library, also of prefix ``plant``, RTLD_GLOBAL (they were the RLC's numbers, with fmi2OK)."""
    other = compile_shared(render_library(compile_text(RLC), CLibraryOptions(PREFIX, "the host's own model")),
                           tmp_path / f"lib{PREFIX}.so")
    script = tmp_path / "host.py"
    script.write_text(HOST)
    run = subprocess.run([sys.executable, str(script), str(plant_fmu), str(other)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    outputs = json.loads(run.stdout.splitlines()[-1])
    assert any(abs(value) > 1e-6 for value in outputs["alone"])  # the road moves the car
    assert outputs["beside"] == outputs["alone"]
