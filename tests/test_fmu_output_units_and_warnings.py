"""Small labels of an FMU: an output of a user's law with ``max(..., 0)`` has its unit, and the warning for several
inputs stepped to 1 SI names the option for each.

Before, ``hyd_relief_orifice``'s output ``qrv = f(rv)`` (``rv``'s flow law ``Gl*e(rv) + Kr*max(e(rv) - ps, 0)``)
was ``<Real/>`` with no unit (the literal 0 of ``max`` counted as dimensionless against a pressure), and the
input-nominal warning for Q and Qx ended "give --nominal Q=VALUE with each one's typical magnitude".
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree

import sympy

from ehspcs_sym.cli import main
from ehspcs_sym.units import dimension_of, parse_unit_text

MODELS = Path(__file__).resolve().parent / "data" / "models"


def test_max_with_zero_has_the_other_arguments_dimension():
    p, p_s = sympy.symbols("p p_s")
    pressure = parse_unit_text("Pa").dimension
    assert dimension_of(sympy.Max(p - p_s, 0), {p: pressure, p_s: pressure}) == pressure
    assert dimension_of(sympy.Min(0, p), {p: pressure}) == pressure


def test_user_flow_law_output_has_its_unit_and_the_warning_names_each_input(tmp_path, capsys):
    path = tmp_path / "hyd.fmu"
    assert main(["fmu", str(MODELS / "hyd_relief_orifice.toml"), "--out", str(path)]) == 0
    err = capsys.readouterr().err
    assert "give --nominal Q=VALUE --nominal Qx=VALUE with each one's typical magnitude in SI" in err
    with zipfile.ZipFile(path) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    units = {v.get("name"): v.find("Real").get("unit") for v in root.iter("ScalarVariable")}
    assert units["qrv"] == "m^3/s" and units["p1"] == "Pa"  # Gl [m^3/(s Pa)] * e(rv) [Pa]
