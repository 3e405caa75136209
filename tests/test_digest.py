"""The content hash covers exactly what determines the generated output, and ``generate`` is exact and fast.

Oracles: a copy of the package in which one file is edited (the hash must
move for a generator module, a template or the C runtime, and must not for
the report or the analyses), the reader's own hash of a model file, and a
fresh process in which an up-to-date ``generate`` must not even import
sympy or casadi.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path
from unittest import mock

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.codegen import digest, output
from ehspcs_sym.codegen.templates import templates_dir
from ehspcs_sym.model.format import default_model_path, load_model

PACKAGE = Path(digest.__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory):
    """A copy of the package and its templates, laid out as in the repository."""
    root = tmp_path_factory.mktemp("copy")
    shutil.copytree(PACKAGE, root / "ehspcs_sym", ignore=shutil.ignore_patterns("__pycache__"))
    if not (root / "ehspcs_sym" / "templates" / "model.c.j2").is_file():
        shutil.copytree(templates_dir(), root / "templates")
    return root / "ehspcs_sym"


VERSIONS = {"sympy": "1.14.0", "casadi": "3.8.2", "jinja2": "3.1.6"}


def _digest_after(package: Path, relative: str, edit) -> str:
    path = package / relative if not relative.startswith("../") else package.parent / relative[3:]
    original = path.read_bytes() if path.exists() else None
    try:
        edit(path)
        return digest.generator_digest(package, VERSIONS)
    finally:
        if original is None:
            path.unlink()
        else:
            path.write_bytes(original)


def _docstring(path: Path) -> None:
    path.write_text('"""An edited docstring."""\n' + path.read_text())


@pytest.mark.parametrize("relative, counts", [
    ("report/report.py", False), ("analysis/energy.py", False), ("analysis/fit.py", False), ("cli.py", False),
    ("simulate/run.py", False), ("sweep/api.py", False), ("codegen/build.py", True),
    ("codegen/printer.py", True), ("codegen/c_library.py", True), ("codegen/output.py", True), ("codegen/fmu.py", True),
    ("equations.py", True), ("model/format.py", True), ("graph.py", True), ("pipeline.py", True), ("__init__.py", True),
])
def test_only_what_determines_the_output_moves_the_hash(package_copy, relative, counts):
    before = digest.generator_digest(package_copy, VERSIONS)
    assert before == digest.generator_digest(package_copy, VERSIONS)  # deterministic
    after = _digest_after(package_copy, relative, _docstring)
    assert (after != before) is counts


def test_templates_runtime_and_versions_move_the_hash(package_copy):
    before = digest.generator_digest(package_copy, VERSIONS)
    template = next(p for p in (package_copy / "templates", package_copy.parent / "templates") if (p / "model.c.j2").is_file())
    relative = "../templates/model.c.j2" if template.parent == package_copy.parent else "templates/model.c.j2"
    assert _digest_after(package_copy, relative, lambda p: p.write_text(p.read_text() + "\n")) != before
    (package_copy / "runtime").mkdir(exist_ok=True)
    assert _digest_after(package_copy, "runtime/ehspcs_rt_extra.c", lambda p: p.write_text("int x;\n")) != before
    assert digest.generator_digest(package_copy, {**VERSIONS, "sympy": "1.13.3"}) != before


def test_the_closure_reads_imports_without_importing(package_copy):
    names = {str(p.relative_to(package_copy)) for p in digest.generator_modules(package_copy)}
    assert {"__init__.py", "pipeline.py", "codegen/output.py", "codegen/printer.py", "equations.py", "model/format.py"} <= names
    assert not names & {"cli.py", "report/report.py", "analysis/energy.py", "simulate/run.py"}


def test_the_light_module_agrees_with_the_reader(tmp_path):
    assert digest.default_model_file() == default_model_path()
    assert digest._templates_dir(PACKAGE) == templates_dir()
    crlf = tmp_path / "crlf.toml"
    crlf.write_bytes(default_model_path().read_bytes().replace(b"\n", b"\r\n"))
    for path in (default_model_path(), crlf):
        assert digest.model_text_digest(path.read_bytes()) == load_model(path).content_hash
    versions = digest.library_versions()
    assert set(versions) == set(VERSIONS)
    with mock.patch("importlib.util.find_spec", return_value=None):  # no usual site layout: the metadata fallback
        assert digest.library_versions() == versions


def test_generate_notices_edited_and_missing_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["generate", "--out", str(out)]) == 0
    assert digest.unchanged_output(None, {}, None, out) == out
    assert digest.unchanged_output(None, {"R_w": 2.0}, None, out) is None
    assert main(["generate", "--out", str(out)]) == 0 and "up to date" in capsys.readouterr().out
    original = (out / "ehspcs.c").read_bytes()
    (out / "ehspcs.c").write_bytes(original.replace(b"p->R_w", b"p->R_x", 1))
    assert digest.unchanged_output(None, {}, None, out) is None
    assert main(["generate", "--out", str(out)]) == 0 and "written" in capsys.readouterr().out
    assert (out / "ehspcs.c").read_bytes() == original
    (out / "ehspcs_casadi.h").unlink()
    assert main(["generate", "--out", str(out)]) == 0 and "written" in capsys.readouterr().out
    assert digest.unchanged_output(None, {}, None, out) == out


def test_an_up_to_date_generate_derives_nothing_in_a_fresh_process(tmp_path):
    out = tmp_path / "out"
    assert main(["generate", "--out", str(out)]) == 0
    probe = (
        "import sys\nfrom ehspcs_sym.cli import main\n"
        f"code = main(['generate', '--out', {str(out)!r}])\n"
        "heavy = sorted(m for m in ('sympy', 'casadi', 'numpy', 'jinja2') if m in sys.modules)\n"
        "print('heavy:', heavy)\nsys.exit(code)\n"
    )
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "up to date" in result.stdout and "heavy: []" in result.stdout


def test_check_under_other_versions_says_so(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    assert main(["generate", "--out", str(out)]) == 0
    assert main(["generate", "--check", "--out", str(out)]) == 0
    capsys.readouterr()
    assert digest.versions_on_disk(out, "ehspcs") == digest.library_versions()
    other = {**digest.library_versions(), "sympy": "0.0.1"}
    monkeypatch.setattr(output, "library_versions", lambda: other)
    assert main(["generate", "--check", "--out", str(out)]) == 3
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert "printed by sympy" in captured.err and "sympy 0.0.1" in captured.err and "constraints.txt" in captured.err
