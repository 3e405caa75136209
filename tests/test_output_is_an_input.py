"""An output file that is one of the run's own input files is refused before any work, and the input is left
as it was (a tester's ``simulate v.toml --csv v.toml`` replaced the model with the CSV, ``draw m.svg --out
m.svg`` with the drawing, exit 0)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

MODEL = Path(__file__).parent / "data" / "models" / "friction_mass.toml"


def _run(*arguments: str, cwd: Path) -> subprocess.CompletedProcess:
    source = str(Path(__file__).resolve().parents[1])  # this tree, whether installed or not, from another folder
    path = os.pathsep.join(p for p in (source, os.environ.get("PYTHONPATH", "")) if p)
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", *arguments], cwd=cwd, capture_output=True, text=True,
                          timeout=300, env={**os.environ, "PYTHONPATH": path})


def _refused(done: subprocess.CompletedProcess, option: str) -> None:
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and option in lines[0] and "which this run reads" in lines[0], done.stderr
    assert "Traceback" not in done.stderr and done.stdout == ""


@pytest.mark.parametrize("name, command", [
    ("model.toml", ["simulate", "model.toml", "--input", "F=1", "--t-end", "0.01", "--csv", "model.toml"]),
    ("model.svg", ["draw", "model.svg", "--out", "model.svg"]),
    ("model.png", ["analyse", "model.png", "--plot", "model.png"]),
    ("model.toml", ["simulate", "model.toml", "--input", "F=1", "--t-end", "0.01", "--csv", "./sub/../model.toml"]),
])
def test_an_output_naming_the_model_file_is_refused(tmp_path, name, command):
    (tmp_path / "sub").mkdir()
    model = tmp_path / name
    model.write_bytes(MODEL.read_bytes())
    _refused(_run(*command, cwd=tmp_path), "--")
    assert model.read_bytes() == MODEL.read_bytes()


def test_a_hard_link_or_symbolic_link_to_the_model_is_refused(tmp_path):
    model = tmp_path / "model.toml"
    model.write_bytes(MODEL.read_bytes())
    os.link(model, tmp_path / "linked.csv")
    (tmp_path / "pointing.csv").symlink_to(model)
    for target in ("linked.csv", "pointing.csv"):
        _refused(_run("simulate", "model.toml", "--input", "F=1", "--t-end", "0.01", "--csv", target, cwd=tmp_path), "--csv")
        assert model.read_bytes() == MODEL.read_bytes()


def test_an_output_naming_an_input_table_is_refused_and_another_file_written(tmp_path):
    (tmp_path / "model.toml").write_bytes(MODEL.read_bytes())
    table = tmp_path / "force.csv"
    table.write_text("t,value\n0,0\n0.01,1\n")
    before = table.read_bytes()
    _refused(_run("simulate", "model.toml", "--input", "F=table(force.csv, held)", "--t-end", "0.01", "--csv", "force.csv",
                  cwd=tmp_path), "--csv")
    assert table.read_bytes() == before
    done = _run("simulate", "model.toml", "--input", "F=table(force.csv)", "--t-end", "0.01", "--csv", "run.csv", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "run.csv").read_text().startswith("t,")


@pytest.mark.parametrize("model", [[], ["ehspcs"], ["ehspcs_rig"]])
def test_an_output_naming_a_built_in_models_file_is_refused(tmp_path, model):
    """The built-in model given by name or by default is read from the package's data folder: an output there
    replaced the package's model (every later run of it failed)."""
    from ehspcs_sym.model.builtin import builtin_models

    path = builtin_models()[model[0] if model else "ehspcs"]
    before = path.read_bytes()
    try:
        done = _run("simulate", *model, "--input", "U=1", "--t-end", "0.001", "--csv", str(path), cwd=tmp_path)
        replaced = path.read_bytes() != before
    finally:  # a regression must not leave the package's model replaced for every later test
        if path.read_bytes() != before:
            path.write_bytes(before)
    _refused(done, "--csv")
    assert "built-in model" in done.stderr and not replaced


@pytest.mark.parametrize("target", ["data/ehspcs_rig.toml", "data/new_output.csv", "cli.py"])
def test_an_output_inside_the_installed_package_is_refused(tmp_path, target):
    """A sibling built-in model (the run reads ehspcs, the output names ehspcs_rig's file), a new file in the
    package's data folder (it would be listed as a built-in model if it ended in .toml), a module: the rig's file
    was replaced by a CSV, exit 0, and the rig no longer loaded."""
    from importlib import resources

    path = Path(str(resources.files("ehspcs_sym"))) / target
    before = path.read_bytes() if path.exists() else None
    try:
        done = _run("simulate", "--t-end", "0.001", "--csv", str(path), cwd=tmp_path)
        changed = (path.read_bytes() if path.exists() else None) != before
    finally:
        if before is None:
            path.unlink(missing_ok=True)
        elif path.read_bytes() != before:
            path.write_bytes(before)
    assert done.returncode == 2 and "inside the installed package" in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not changed
