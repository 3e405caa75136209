"""Units carry their scale: every unit string is converted to SI with its factor, and refused when it is not a unit.

The oracles are written out by hand here (decimal factors of the SI
brochure, pi for the angles), independent of sympy.physics.units, which the
code uses to compute them.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.errors import ModelError
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.statespace import linearise
from ehspcs_sym.units import SI_PREFIXES, UNITS, Dimension, _prefixed, parse_unit_text, resolve_name
from tests.test_bad_models import GOOD

ENGINEERING = Path(__file__).parent / "data" / "models" / "ehspcs_engineering_units.toml"

# unit: (factor to SI, SI unit, the same dimension as this SI unit)
FACTORS = {
    "mm^2": (1e-6, "m^2", "m^2"),
    "mH": (1e-3, "H", "H"),
    "bar": (1e5, "Pa", "Pa"),
    "mbar": (1e2, "Pa", "Pa"),
    "L": (1e-3, "m^3", "m^3"),
    "mL": (1e-6, "m^3", "m^3"),
    "cm^3": (1e-6, "m^3", "m^3"),
    "min": (60.0, "s", "s"),
    "h": (3600.0, "s", "s"),
    "rpm": (2 * math.pi / 60, "rad/s", "1/s"),
    "rev": (2 * math.pi, "rad", "1"),
    "deg": (math.pi / 180, "rad", "1"),
    "t": (1e3, "kg", "kg"),
    "kN": (1e3, "N", "N"),
    "MPa": (1e6, "Pa", "Pa"),
    "µF": (1e-6, "F", "F"),  # micro sign U+00B5
    "μF": (1e-6, "F", "F"),  # Greek mu U+03BC
    "uF": (1e-6, "F", "F"),
    "mohm": (1e-3, "ohm", "ohm"),
    "Mohm": (1e6, "ohm", "ohm"),
    "kΩ": (1e3, "ohm", "ohm"),
    "bar*s/L": (1e8, "Pa*s/m^3", "Pa*s/m^3"),
    "mm^3/kPa": (1e-12, "m^3/Pa", "m^3/Pa"),
    "kg*cm^2": (1e-4, "kg*m^2", "kg*m^2"),
    "cm^3/rad": (1e-6, "m^3/rad", "m^3"),
    "cm^3/rev": (1e-6 / (2 * math.pi), "m^3/rad", "m^3"),
    "L/min": (1e-3 / 60, "m^3/s", "m^3/s"),
    "V/krpm": (1 / (1000 * 2 * math.pi / 60), "V/(rad/s)", "V*s"),
    "N*m/rpm": (60 / (2 * math.pi), "N*m/(rad/s)", "N*m*s"),
    "g": (1e-3, "kg", "kg"),
    "kg": (1.0, "kg", "kg"),
    "1/s": (1.0, "1/s", "Hz"),
    "m^-1": (1.0, "m^-1", "1/m"),
    "m^(1/2)": (1.0, "m^(1/2)", "m^(1/2)"),
    "km^(-2)": (1e-6, "m^(-2)", "1/m^2"),
    "(mm*s)^2": (1e-6, "(m*s)^2", "m^2*s^2"),
    "mm**3": (1e-9, "m^3", "m^3"),
    "N·m": (1.0, "N*m", "N*m"),
    "Pa*s/m^3": (1.0, "Pa*s/m^3", "Pa*s/m^3"),
    "hPa": (1e2, "Pa", "Pa"),
    "dam": (10.0, "m", "m"),
    "kt": (1e6, "kg", "kg"),
}

PREFIX_VALUES = {
    "Y": 1e24, "Z": 1e21, "E": 1e18, "P": 1e15, "T": 1e12, "G": 1e9, "M": 1e6, "k": 1e3, "h": 1e2, "da": 1e1,
    "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6, "µ": 1e-6, "μ": 1e-6, "n": 1e-9, "p": 1e-12, "f": 1e-15,
    "a": 1e-18, "z": 1e-21, "y": 1e-24,
}
UNPREFIXED = {"m": 1.0, "g": 1e-3, "s": 1.0, "A": 1.0, "N": 1.0, "Pa": 1.0, "V": 1.0, "ohm": 1.0, "H": 1.0,
              "F": 1.0, "C": 1.0, "W": 1.0, "J": 1.0, "Hz": 1.0, "L": 1e-3, "bar": 1e5, "rad": 1.0, "T": 1.0}


@pytest.mark.parametrize("text", sorted(FACTORS))
def test_factor_si_unit_and_dimension(text):
    factor, si, same_as = FACTORS[text]
    unit = parse_unit_text(text)
    assert unit.scale == pytest.approx(factor, rel=1e-15)
    assert unit.si == si
    assert unit.dimension == parse_unit_text(same_as).dimension
    assert parse_unit_text(si).scale == 1.0 and parse_unit_text(si).dimension == unit.dimension


@pytest.mark.parametrize("prefix", sorted(PREFIX_VALUES))
def test_every_si_prefix_on_every_unit_that_takes_one(prefix):
    for name, scale in UNPREFIXED.items():
        unit = parse_unit_text(prefix + name)
        assert unit.scale == pytest.approx(PREFIX_VALUES[prefix] * scale, rel=1e-15), prefix + name
        assert unit.dimension == parse_unit_text(name).dimension


def test_prefixes_never_make_a_name_ambiguous():
    """A name is a unit, or exactly one prefix + unit split: no other reading can give another value."""
    assert set(PREFIX_VALUES) == set(SI_PREFIXES)
    for name, (_, _, allowed) in UNITS.items():
        for prefix in SI_PREFIXES:
            if allowed != "all" and prefix not in allowed:
                continue
            text = prefix + name
            readings = {(resolve_name(text).factor, resolve_name(text).dimension)}
            readings |= {(SI_PREFIXES[p] * resolve_name(rest).factor, resolve_name(rest).dimension) for p, rest in _prefixed(text)}
            if text in UNITS:
                readings.add((resolve_name(text).factor, resolve_name(text).dimension))
            assert len(readings) == 1 or text in UNITS, text


@pytest.mark.parametrize(("text", "meaning"), [
    ("min", 60.0), ("cd", 1.0), ("Pa", 1.0), ("T", 1.0), ("h", 3600.0), ("ms", 1e-3), ("mm", 1e-3),
])
def test_a_whole_unit_name_wins_over_a_prefix_split(text, meaning):
    assert parse_unit_text(text).scale == meaning


@pytest.mark.parametrize(("text", "fragment"), [
    ("m + s", "'+' is not allowed"),
    ("min(m, s)", "min(...) is a function call"),
    ("2**m", "the number 2 is not a unit"),
    ("sin(m)", "sin(...) is a function call"),
    ("exp(s)", "exp(...) is a function call"),
    ("m**m", "an exponent must be an integer"),
    ("Nm", "did you mean 'N*m'?"),
    ("Bar", "did you mean 'bar'?"),
    ("sec", "did you mean 's'?"),
    ("mm\u00b2", "unknown name 'mm\u00b2' (did you mean 'mm^2'? an exponent is written with '^')"),  # was 'mm'
    ("cm\u00b3/rev", "(did you mean 'cm^3'? an exponent"),
    ("kg\u00b7m\u00b2", "unknown name 'm\u00b2' (did you mean 'm^2'?"),
    ("N*m\u207b\u00b2", "unexpected '\u207b' (did you mean 'N*m^-2'?"),
    ("mm2", "(did you mean 'mm^2'?"),  # not 'mm', the nearest name
    ("xyz\u00b2", "an exponent is written with '^'"),  # no 'xyz^2': xyz is no unit
    ("ft", "not supported"),  # not a femtotonne: the tonne takes k, M, G only
    ("pt", "unknown name 'pt'"),
    ("mdeg", "unknown name 'mdeg'"),  # deg, rev, min, h take no prefix
    ("ohm**", "cannot parse"),
    ("m^0.5", "got '0.5'"),
    ("(m", "is not closed"),
    ("", "is not a unit string"),
])
def test_what_is_not_a_product_of_powers_of_units_is_refused_in_one_line(text, fragment):
    with pytest.raises(ModelError) as info:
        parse_unit_text(text)
    message = str(info.value)
    assert fragment in message and "\n" not in message, message


def test_the_engineering_file_gives_the_si_matrices_to_1e_12():
    si, engineering = compile_model(), compile_model(ENGINEERING)
    written = {p.name: p.unit for p in engineering.graph.parameters}
    scaled = [name for name, unit in written.items() if parse_unit_text(unit).scale != 1.0]
    assert len(scaled) == len(written) == 21  # every parameter is in a scaled unit
    a = linearise(si).numeric(si.graph.parameter_values)
    b = linearise(engineering).numeric(engineering.graph.parameter_values)
    for name in "ABCD":
        x, y = getattr(a, name), getattr(b, name)
        assert ((x == 0) == (y == 0)).all()
        np.testing.assert_allclose(y, x, rtol=1e-12, atol=0, err_msg=name)


def test_an_area_in_mm2_gives_the_issue_s_a_p4_v3(tmp_path, capsys):
    """A[P4, V3] = A/C_c1 = 1.256e-3/8.97e-14 = 1.40e10 (it was 1.4e16 when mm^2 was taken as m^2)."""
    text = ENGINEERING.read_text(encoding="utf-8")
    assert main(["inspect", str(ENGINEERING), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    names = [s["name"] for s in report["states"]]
    assert report["A"][names.index("P4")][names.index("V3")] == pytest.approx(1.256e-3 / 8.97e-14, rel=1e-12)
    assert "1256.0" in text and '"mm^2"' in text


def test_inspect_json_shows_each_parameter_in_si_with_its_units(capsys):
    assert main(["inspect", str(ENGINEERING), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    area = report["parameter_units"]["A"]
    assert area == {"value": pytest.approx(1.256e-3, rel=1e-15), "unit": "mm^2", "si_unit": "m^2", "factor": 1e-6}
    assert report["parameters"]["A"] == area["value"]  # the old entry is unchanged: SI numbers
    assert report["parameter_units"]["D_p"]["si_unit"] == "m^3/rad"
    assert report["parameter_units"]["R_p"]["unit"] == "bar*min/L"
    assert set(report["parameter_units"]) == set(report["parameters"])


def test_a_parameter_without_unit_is_shown_with_nulls(tmp_path, capsys):
    path = tmp_path / "rlc.toml"
    path.write_text(GOOD)
    assert main(["inspect", str(path), "--json"]) == 0
    entry = json.loads(capsys.readouterr().out)["parameter_units"]["R"]
    assert entry == {"value": 10.0, "unit": None, "si_unit": None, "factor": None}


def test_units_check_accepts_the_engineering_file(capsys):
    assert main(["check", str(ENGINEERING)]) == 0
    assert "no dimensional problems" in capsys.readouterr().out


def test_a_scaled_value_that_leaves_the_double_range_is_refused(tmp_path, capsys):
    path = tmp_path / "tiny.toml"
    path.write_text(GOOD.replace("C = 1e-3", 'C = { value = 1e-300, unit = "pF" }'))
    assert main(["inspect", str(path)]) == 2
    assert "value 1e-300 pF is 1e-312 in SI, which underflows the double range" in capsys.readouterr().err


def test_the_generated_c_comments_give_the_si_unit_of_the_si_default():
    from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library

    system = compile_model(ENGINEERING)
    header = render_library(system, CLibraryOptions("eng", "banner"))["eng.h"]
    assert "double A; /* effective area of the cylinder (Table 1) [m^2] */" in header
    assert "mm^2" not in header


def test_dimension_of_a_fractional_power_prints():
    assert str(parse_unit_text("m^(1/2)").dimension) == "m^1/2"
    assert isinstance(parse_unit_text("kg").dimension, Dimension)


def test_the_fmu_declares_si_units_and_the_written_ones_as_display_units(tmp_path):
    """UnitDefinitions: one Unit per SI unit with its base exponents; parameters show the unit they were written in."""
    import xml.etree.ElementTree as ET
    import zipfile

    from fmpy.validation import validate_fmu

    target = tmp_path / "eng.fmu"
    assert main(["fmu", str(ENGINEERING), "--out", str(target)]) == 0
    assert validate_fmu(str(target)) == []
    root = ET.fromstring(zipfile.ZipFile(target).read("modelDescription.xml"))
    units = {u.get("name"): u for u in root.iter("Unit")}
    real = {v.get("name"): v.find("Real") for v in root.iter("ScalarVariable")}
    area = real["A"]
    assert area.get("unit") == "m^2" and area.get("displayUnit") == "mm^2"
    assert float(area.get("start")) == pytest.approx(1.256e-3, rel=1e-15)
    display = {d.get("name"): float(d.get("factor")) for d in units["m^2"].iter("DisplayUnit")}
    assert display["mm^2"] == pytest.approx(1e6, rel=1e-15)
    assert units["m^2"].find("BaseUnit").attrib == {"m": "2"}
    assert units["Pa*s/m^3"].find("BaseUnit").attrib == {"kg": "1", "m": "-4", "s": "-1"}
    assert real["U"].get("unit") == "V" and real["U"].get("displayUnit") is None
    # states from the bond units: P2 is an angular momentum (N*m*s), V3 a volume, x a length
    assert dict(units[real["P2"].get("unit")].find("BaseUnit").attrib) == {"kg": "1", "m": "2", "s": "-1"}
    assert dict(units[real["V3"].get("unit")].find("BaseUnit").attrib) == {"m": "3"}
    assert dict(units[real["der(V3)"].get("unit")].find("BaseUnit").attrib) == {"m": "3", "s": "-1"}
    assert dict(units[real["x"].get("unit")].find("BaseUnit").attrib) == {"m": "1"}
    assert dict(units[real["v"].get("unit")].find("BaseUnit").attrib) == {"m": "1", "s": "-1"}
    for variable in real.values():
        assert variable.get("unit") is None or variable.get("unit") in units


def test_an_fmu_of_a_model_without_units_labels_nothing_but_its_input():
    import xml.etree.ElementTree as ET

    from ehspcs_sym.codegen.fmu import FmuOptions, render_fmu_sources
    from tests.conftest import compile_text

    root = ET.fromstring(render_fmu_sources(compile_text(GOOD), FmuOptions("rlc"))["modelDescription.xml"])
    assert [u.get("name") for u in root.iter("Unit")] == ["V"]  # only the input E has a unit
    with_units = {v.get("name") for v in root.iter("ScalarVariable") if v.find("Real").get("unit") is not None}
    assert with_units == {"E"}  # no state or output unit is guessed from an incomplete model


def test_the_written_unit_table_is_sympy_physics_units():
    """The factors, dimensions and prefixes written out in units.py (so loading a model skips
    sympy.physics.units) are exactly what sympy.physics.units derives, prefixes in the same order."""
    from ehspcs_sym.units import _FACTORS_AND_DIMENSIONS, units_from_sympy

    table, prefixes = units_from_sympy()
    assert set(table) == set(UNITS) == set(_FACTORS_AND_DIMENSIONS)
    for name, (factor, dimension) in table.items():
        assert _FACTORS_AND_DIMENSIONS[name] == (factor, dimension), name
    assert list(prefixes.items()) == list(SI_PREFIXES.items())
