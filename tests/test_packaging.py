"""The installed package (``pip install .``, not editable) carries every module, template and data file."""

from __future__ import annotations

import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed_for_installation():
    config = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(config["packages"])
    present = {
        ".".join(path.parent.relative_to(REPO).parts)
        for path in (REPO / "ehspcs_sym").rglob("__init__.py")
    }
    assert present <= listed, f"not installed: {sorted(present - listed)}"
    assert config["package-dir"]["ehspcs_sym.templates"] == "templates"
    assert all(path.suffix == ".j2" for path in (REPO / "templates").iterdir() if path.name != "README.md")


def test_the_wheel_carries_templates_components_and_the_model(tmp_path):
    """Build the wheel as `pip install .` does (setuptools from the package index, as in CI) and look inside."""
    import subprocess
    import sys
    import zipfile

    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(tmp_path), str(REPO)],
        check=True, capture_output=True,
    )
    (wheel,) = tmp_path.glob("ehspcs_sym-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("ehspcs_sym/templates/model.c.j2", "ehspcs_sym/templates/closed_loop.c.j2", "ehspcs_sym/templates/fmu.c.j2",
                   "ehspcs_sym/templates/modelDescription.xml.j2", "ehspcs_sym/data/ehspcs.toml",
                   "ehspcs_sym/components/pmsm.py", "ehspcs_sym/simulate/run.py", "ehspcs_sym/codegen/fmu.py"):
        assert needed in names, needed
    # the shipped inspect output is installed, and the installed package's key is the checkout's: it answers there
    from ehspcs_sym import shipped_output

    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site, [name for name in names if name.startswith("ehspcs_sym/")])
    installed = site / "ehspcs_sym"
    assert shipped_output.artifact_path(installed) == installed / "shipped" / shipped_output.ARTIFACT
    assert (installed / "shipped" / shipped_output.ARTIFACT).read_bytes() == (REPO / "generated" / "ehspcs" / shipped_output.ARTIFACT).read_bytes()
    assert shipped_output.read_artifact(installed / "shipped" / shipped_output.ARTIFACT)["key"] == shipped_output.shipped_key(installed)
