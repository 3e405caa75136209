"""Lazy imports stay lazy: the CLI module and the package import no heavy library until a command needs it."""

import json
import subprocess
import sys

import pytest

HEAVY = ("sympy", "numpy", "matplotlib", "casadi", "scipy", "jinja2", "pandas", "dask", "jsonschema")


def _imported_after(statement: str) -> set[str]:
    """The top-level modules present in a fresh interpreter after ``statement``."""
    code = f"import sys, json; {statement}; print(json.dumps(sorted({{m.split('.')[0] for m in sys.modules}})))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(json.loads(done.stdout))


@pytest.mark.parametrize("statement", [
    "import ehspcs_sym.cli",
    "import ehspcs_sym",
    "from ehspcs_sym.cli import build_parser; build_parser().parse_args(['inspect'])",
])
def test_the_cli_imports_no_heavy_library(statement):
    assert not _imported_after(statement) & set(HEAVY)


def test_the_probe_sees_a_heavy_import():
    """The oracle of the tests above: the same probe does report sympy once something needs it."""
    assert "sympy" in _imported_after("import ehspcs_sym; ehspcs_sym.compile_model")


def test_loading_a_model_skips_sympy_physics_units():
    code = ("import sys; from ehspcs_sym.pipeline import compile_model; compile_model(None, {}); "
            "print(any(m.startswith('sympy.physics.units') for m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def test_inspect_of_a_model_without_regularised_laws_runs_no_linear_analysis(tmp_path):
    """``inspect`` of the paper model (no regularised resistor: no eigenvalues to place) does not import the linear
    analyses (scipy.linalg, 0.12 s here; they made a fresh ``inspect`` 0.4 s slower), nor plotting or CasADi."""
    code = ("import sys, io, contextlib, json; sys.argv = ['ehspcs-gen', 'inspect']; import ehspcs_sym.cli as cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try: cli.main()\n"
            "    except SystemExit: pass\n"
            "print(json.dumps(sorted(sys.modules)))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                          env={**__import__("os").environ, "EHSPCS_CACHE": str(tmp_path)})
    modules = set(json.loads(done.stdout.splitlines()[-1]))
    assert "sympy" in modules  # the probe saw the derivation
    assert not modules & {"scipy.linalg", "ehspcs_sym.analysis.linear", "matplotlib", "casadi"}
