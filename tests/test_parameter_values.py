"""Parameter values are run-time data: the compiled library is keyed by structure, values are pushed.

The physics checked: a ``--set`` run gives the same trajectory and energy
figures whichever run filled the compiled-library cache before it (the
library's code is the same for every value set; only the struct differs),
and the library evaluated with pushed values equals the numeric state space
``A x + B u`` at those values, which does not go through the C at all.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.build import build_library, library_key, structure_digest
from ehspcs_sym.errors import CodegenError, ModelError
from ehspcs_sym.pipeline import compile_model, with_parameter_values
from ehspcs_sym.statespace import linearise

OVERRIDE = ["--set", "I_c=50", "--set", "R_w=2.5"]
SCENARIO = ["--scenario", "hold", "--load", "900", "--t-end", "0.15"]


def _cli(cache: Path, *argv: str) -> subprocess.CompletedProcess:
    """One fresh ``python -m ehspcs_sym.cli`` process on the cache folder ``cache``."""
    env = {**os.environ, "EHSPCS_CACHE": str(cache)}
    result = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *argv], capture_output=True, text=True, env=env)
    assert result.returncode == 0, result.stderr
    return result


def _simulate(cache: Path, out: Path, *overrides: str) -> str:
    _cli(cache, "simulate", *SCENARIO, *overrides, "--csv", str(out))
    return out.read_text()


def _energy(cache: Path, out: Path, *overrides: str) -> tuple[str, str]:
    result = _cli(cache, "energy", *SCENARIO, *overrides, "--json", "--csv", str(out))
    return result.stdout, out.read_text()


def _warm(monkeypatch, cache: Path, values: dict[str, float]) -> None:
    """Fill ``cache`` as a run of the model with ``values`` does: build its library there."""
    monkeypatch.setenv("EHSPCS_CACHE", str(cache))
    build_library(with_parameter_values(compile_model(), values))
    monkeypatch.undo()


def test_set_results_do_not_depend_on_the_cache(tmp_path, monkeypatch, capsys):
    """The same --set simulation and energy analysis against an empty cache, a cache warmed by the default
    model and a cache used after other overrides: byte-identical CSV and JSON; and the default run after
    override runs equals the default run on an empty cache."""
    caches = {name: tmp_path / name for name in ("empty_sim", "empty_energy", "default", "other", "reference")}
    for folder in caches.values():
        folder.mkdir(mode=0o700)
    _warm(monkeypatch, caches["default"], {})
    _warm(monkeypatch, caches["other"], {"I_c": 20.0, "R_p": 5e8})

    def empty():
        return {"sim": _simulate(caches["empty_sim"], tmp_path / "e.csv", *OVERRIDE),
                "energy": _energy(caches["empty_energy"], tmp_path / "e_energy.csv", *OVERRIDE)}

    def warmed_by_default():
        return {"sim": _simulate(caches["default"], tmp_path / "d.csv", *OVERRIDE),
                "energy": _energy(caches["default"], tmp_path / "d_energy.csv", *OVERRIDE)}

    def after_other_overrides():
        found = {"sim": _simulate(caches["other"], tmp_path / "o.csv", *OVERRIDE),
                 "energy": _energy(caches["other"], tmp_path / "o_energy.csv", *OVERRIDE)}
        found["default"] = _simulate(caches["other"], tmp_path / "o_default.csv")  # the reverse order
        return found

    with ThreadPoolExecutor(3) as pool:
        runs = [pool.submit(job) for job in (empty, warmed_by_default, after_other_overrides)]
        cold, warm, other = (run.result() for run in runs)
    monkeypatch.setenv("EHSPCS_CACHE", str(caches["reference"]))  # the default model on an empty cache
    assert main(["simulate", *SCENARIO, "--csv", str(tmp_path / "reference.csv")]) == 0
    capsys.readouterr()
    reference = (tmp_path / "reference.csv").read_text()
    assert cold["sim"] == warm["sim"] == other["sim"]
    assert cold["energy"] == warm["energy"] == other["energy"]
    assert other["default"] == reference
    assert cold["sim"] != reference  # the override shows: values baked into a cached library would be seen
    assert json.loads(cold["energy"][0])["energy_in_J"] > 0
    # one library per structure: every cache holds the same single file, whatever values filled it
    libraries = [sorted(folder.rglob("*.so")) for folder in caches.values()]
    assert all(len(found) == 1 for found in libraries)
    assert len({found[0].read_bytes() for found in libraries}) == 1


def test_pushed_values_reach_the_library():
    """rhs from the C with pushed values equals A x + B u at those values (the linear paper model)."""
    system = compile_model()
    changed = with_parameter_values(system, {"R_w": 3.0, "I_c": 40.0, "R_p": 7e8})
    default_lib, changed_lib = build_library(system), build_library(changed)
    assert default_lib.path == changed_lib.path  # one structure, one library
    rng = np.random.default_rng(7)
    x, u = rng.normal(size=10), np.array([120.0, 3e3])
    for compiled, model in ((default_lib, system), (changed_lib, changed)):
        numeric = linearise(model).numeric(model.graph.parameter_values)
        expected = numeric.A @ x + numeric.B @ u
        np.testing.assert_allclose(compiled.rhs(x, u), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    assert changed_lib.parameter_values["R_w"] == 3.0 and default_lib.parameter_values["R_w"] == 1.5
    assert not np.allclose(default_lib.rhs(x, u), changed_lib.rhs(x, u))
    default_lib.set_parameters(R_w=3.0, I_c=40.0, R_p=7e8)
    np.testing.assert_array_equal(default_lib.rhs(x, u), changed_lib.rhs(x, u))
    with pytest.raises(CodegenError, match="not finite"):
        default_lib.set_parameters(R_w=float("nan"))


def test_cache_key_ignores_values_and_sees_structure():
    system = compile_model()
    key = library_key(system, "ehspcs")
    assert library_key(with_parameter_values(system, {"R_w": 9.0}), "ehspcs") == key
    assert library_key(system, "other_prefix") != key
    plain = compile_model(Path(__file__).parent / "data" / "models" / "ehspcs_eq15_plain.toml")
    assert structure_digest(plain.graph) != structure_digest(system.graph)


def test_with_parameter_values_matches_a_fresh_derivation_and_checks_values():
    system = compile_model()
    shortcut = with_parameter_values(system, {"R_w": 2.0})
    fresh = compile_model(parameters={"R_w": 2.0})
    a = linearise(shortcut).numeric(shortcut.graph.parameter_values)
    b = linearise(fresh).numeric(fresh.graph.parameter_values)
    np.testing.assert_array_equal(a.A, b.A)
    assert shortcut.causal.graph.parameter_values["R_w"] == 2.0
    assert system.graph.parameter_values["R_w"] == 1.5  # the original is untouched
    with pytest.raises(ModelError, match="'C_k' .*torsional compliance.* must be positive"):
        with_parameter_values(system, {"C_k": 0.0})


def test_the_binding_vets_values_with_params_check():
    """set_parameters bypasses the reader's checks; the library's own <prefix>_params_check refuses C_k <= 0."""
    compiled = build_library(compile_model())
    before = compiled.parameter_values
    with pytest.raises(CodegenError, match=r"parameter .C_k. = -1.0 is not usable"):
        compiled.set_parameters(R_w=2.0, C_k=-1.0)
    assert compiled.parameter_values == before  # nothing half-applied
    compiled.set_parameters(R_w=2.0)
    assert compiled.parameter_values["R_w"] == 2.0
