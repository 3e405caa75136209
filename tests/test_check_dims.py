"""``check`` compares the dimension of every constant with its bond's, and blames the constant that is wrong.

Found by a tester: a constant effort source ``Se F0`` with ``F0`` in ``kg`` (or ``m``) on a force's bond
passed ``check`` ("no dimensional problems", exit 0) and ``inspect`` put 75 into the momentum equation; a
back-EMF constant in ``V*min`` (``V/(1/min)``, ``V/Hz``) was taken with no angle, 2*pi off if V/rpm was
meant (0.2 V/(1/min) is 12 V*s/rad, 0.2 V/rpm is 1.9099 V*s/rad).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from tests.test_angle_units import SPEED_SOURCE  # a speed source in rpm on a shaft

ROOT = Path(__file__).parent.parent
MODELS = ROOT / "tests" / "data" / "models"

CONSTANT_FORCE = """\
format = "ehspcs-bondgraph/1"
name = "se_const"
bonds = ["SF -> j", "SG -> j", "j -> M", "j -> c", "j -> K"]
[parameters]
m = { value = 1000.0, unit = "g" }
c = { value = 0.002, unit = "kN*s/m" }
k = { value = 0.001, unit = "N/mm" }
F0 = { value = 75.0, unit = "kN" }
[inputs]
F = { unit = "N" }
[elements]
SF = { kind = "Se", input = "F" }
SG = { kind = "Se", value = "F0" }
j = { kind = "1" }
M = { kind = "I", value = "m", state = "p" }
c = { kind = "R", value = "c" }
K = { kind = "C", value = "1/k", state = "x" }
[outputs]
x = "x"
"""

SHAFT_MOTOR = """\
format = "ehspcs-bondgraph/1"
name = "shaft_motor"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> j1", "j1 -> J1", "j1 -> B1", "j1 -> SL"]
[parameters]
R_a = { value = 2200.0, unit = "mohm" }
L_a = { value = 3.3, unit = "mH" }
K_e = { value = 50.0, unit = "V/krpm" }
J1 = { value = 12.0, unit = "kg*cm^2" }
B1 = { value = 0.002, unit = "N*m/(rad/s)" }
[inputs]
U = { unit = "V" }
T = { unit = "N*m" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R_a" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_e" }
j1 = { kind = "1" }
J1 = { kind = "I", value = "J1", state = "h1" }
B1 = { kind = "R", value = "B1" }
SL = { kind = "Se", input = "T" }
[outputs]
w = "f(j1)"
"""


def _model(tmp_path: Path, text: str, changes=(), name: str = "m.toml") -> Path:
    for old, new in changes:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def _check(capsys, path: Path) -> tuple[int, list[str], list[str]]:
    code = main(["check", str(path)])
    captured = capsys.readouterr()
    return code, captured.out.strip().splitlines(), captured.err.strip().splitlines()


def test_a_constant_force_source_in_newtons_is_clean(tmp_path, capsys):
    assert _check(capsys, _model(tmp_path, CONSTANT_FORCE))[:2] == (0, ["no dimensional problems"])


@pytest.mark.parametrize(("unit", "shown"), [("kg", "kg"), ("m", "m"), ("kg*rad", "kg")])
def test_a_constant_sources_dimension_is_checked(tmp_path, capsys, unit, shown):
    """F0 in kg (or m) on a force's bond: one line naming the parameter, the source and the unit wanted."""
    path = _model(tmp_path, CONSTANT_FORCE, [('unit = "kN" }', f'unit = "{unit}" }}')])
    assert _check(capsys, path)[:2] == (3, [
        f"{path}: parameter 'F0': unit '{unit}' [{shown}] given, N [kg*m*s^-2] expected (the effort of its source "
        "'SG' in the units of the model's other elements)"])


def test_a_speed_source_in_metres_is_a_dimension_problem_not_an_angle(tmp_path, capsys):
    """No "write 'rev*m'": the angle's advice assumes the dimension is right."""
    path = _model(tmp_path, SPEED_SOURCE, [('unit = "rpm"', 'unit = "m"')])
    assert _check(capsys, path)[:2] == (3, [
        f"{path}: parameter 'w0': unit 'm' [m] given, rad/s [s^-1] expected (the flow of its source 'W' in the "
        "units of the model's other elements)"])


def test_a_speed_source_expression_without_a_time_is_a_dimension_problem(tmp_path, capsys):
    path = _model(tmp_path, SPEED_SOURCE, [('unit = "rpm"', 'unit = "1"'), ('value = "w0"', 'value = "2*pi*w0/60"')])
    assert _check(capsys, path)[:2] == (3, [f"{path}: element 'W': flow pi*w0/30 is [1] but its bond needs rad/s [s^-1]"])


@pytest.mark.parametrize("unit", ["V*min", "mV*min", "V/(1/min)", "V/Hz"])
def test_a_gyrators_back_emf_constant_per_minute_is_refused(tmp_path, capsys, unit):
    """V*min is V/(1/min): a speed in 1/min has lost its revolution (V/rpm = V*min/rev)."""
    path = _model(tmp_path, SHAFT_MOTOR, [('unit = "V/krpm"', f'unit = "{unit}"')])
    code, lines, _ = _check(capsys, path)
    assert code == 3 and len(lines) == 1, lines
    assert lines[0].startswith(f"{path}: parameter 'K_e': '{unit}' holds the ")
    assert "V/rpm = V*min/rev, V*s/rad" in lines[0] and f"write '{unit}/rev'" in lines[0]


@pytest.mark.parametrize("unit", ["V/krpm", "V*s/rad", "N*m/A", "mV*min/rev"])
def test_a_gyrators_motor_constant_with_its_angle_or_none_is_clean(tmp_path, capsys, unit):
    path = _model(tmp_path, SHAFT_MOTOR, [('unit = "V/krpm"', f'unit = "{unit}"')])
    assert _check(capsys, path)[:2] == (0, ["no dimensional problems"])


@pytest.mark.parametrize("unit", ["V*min", "mV*min", "V/(1/min)", "V/Hz"])
def test_a_components_back_emf_constant_per_minute_is_refused(tmp_path, capsys, unit):
    text = (MODELS / "ehspcs_engineering_units.toml").read_text()
    path = _model(tmp_path, text, [('unit = "V/krpm"', f'unit = "{unit}"')])
    code, lines, err = _check(capsys, path)
    assert (code, lines, len(err)) == (2, [], 1), err
    assert f"parameter K_t = 'm': '{unit}' holds the " in err[0] and "V/rpm = V*min/rev, V*s/rad" in err[0]


TWO_INERTIA_SCREW = Path(__file__).parent / "data" / "check_dims" / "two_inertia_screw.toml"
PISTON = Path(__file__).parent / "data" / "check_dims" / "piston.toml"


def test_the_two_inertia_screw_and_the_piston_are_clean(capsys):
    assert _check(capsys, TWO_INERTIA_SCREW)[:2] == (0, ["no dimensional problems"])
    assert _check(capsys, PISTON)[:2] == (0, ["no dimensional problems"])


def test_a_gyrators_modulus_of_the_wrong_dimension_is_blamed_alone(tmp_path, capsys):
    """K_e in V/m: one line naming K_e (not 16 blaming J1, B1, Cs, J2, B2 and three angles beyond it)."""
    path = _model(tmp_path, TWO_INERTIA_SCREW.read_text(), [('unit = "V/krpm"', 'unit = "V/m"')])
    assert _check(capsys, path)[:2] == (3, [
        f"{path}: parameter 'K_e': unit 'V/m' [kg*m*s^-3*A^-1] given, N*m/A or V*s/rad [kg*m^2*s^-2*A^-1] expected "
        "(the modulus of GY 'K' in the units of its bonds)"])


def test_a_transformers_modulus_of_the_wrong_dimension_is_blamed_alone(tmp_path, capsys):
    """The piston's TF given Ap for 1/Ap: the TF is named, not the mass and the damper beyond it."""
    path = _model(tmp_path, PISTON.read_text(), [('value = "1/Ap"', 'value = "Ap"')])
    assert _check(capsys, path)[:2] == (3, [
        f"{path}: parameter 'Ap': unit 'cm^2' [m^2] given, m^-2 [m^-2] expected (the modulus of TF 'T' in the units "
        "of its bonds)"])
    path = _model(tmp_path, PISTON.read_text(), [('value = "1/Ap"', 'value = "2/Ap**2"')])
    assert _check(capsys, path)[:2] == (3, [
        f"{path}: element 'T': modulus 2/Ap**2 is [m^-4], but m^-2 [m^-2] is expected (the modulus of TF 'T' in the "
        "units of its bonds)"])


def test_one_wrong_element_beyond_a_modulus_is_blamed_not_the_modulus(tmp_path, capsys):
    """The mass in m (not kg) is the one thing wrong: it is named, the TF is not."""
    path = _model(tmp_path, PISTON.read_text(), [('unit = "kg"', 'unit = "m"')])
    code, lines, _ = _check(capsys, path)
    assert code == 3 and lines[0] == f"{path}: element 'M': inertance is [m] but its bond needs [kg]", lines
    assert not [line for line in lines if "modulus" in line]


MOTOR_PUMP = MODELS / "ehspcs_engineering_units.toml"


@pytest.mark.parametrize("value", ['"0"', '"0.0"', "0"])
def test_a_components_parameter_may_be_a_number_written_as_text(tmp_path, capsys, value):
    """k_ep = "0" is 0 in the parameter's SI unit (m^3/(s*Pa)), as k_ep = 0 is, not a dimensionless expression."""
    path = _model(tmp_path, MOTOR_PUMP.read_text(), [('k_ep = "k_ep"', f"k_ep = {value}")])
    assert _check(capsys, path)[:2] == (0, ["no dimensional problems"])


def test_a_components_parameter_written_as_a_negative_number_is_refused_by_its_sign(tmp_path, capsys):
    path = _model(tmp_path, MOTOR_PUMP.read_text(), [('k_ep = "k_ep"', 'k_ep = "-1"')])
    code, lines, err = _check(capsys, path)
    assert (code, lines, len(err)) == (2, [], 1)
    assert "must not be negative, got -1 m^3/(s*Pa)" in err[0]


@pytest.mark.parametrize("name", ["duffing.toml", "motor_stop.toml", "motor_screw_tanh.toml", "motor_screw_stop.toml"])
def test_the_models_of_the_tree_pass_check(capsys, name):
    """duffing.toml smoothed |v| with sqrt(v**2 + 0.01): a speed squared plus a number (0.01 is now v2 in m^2/s^2);
    the motor models gave their friction's Fc and vc (and the end stop's ks, d) no unit."""
    assert _check(capsys, MODELS / name)[:2] == (0, ["no dimensional problems"])


def test_every_model_of_the_tree_with_units_passes_check(capsys):
    """The others are written without units on purpose (SI as it stands): check says only that."""
    for path in sorted(MODELS.glob("*.toml")):
        code, lines, err = _check(capsys, path)
        rest = [line for line in lines if "has no unit" not in line and "no unit reaches it" not in line]
        assert (err, rest) == ([], [] if code else ["no dimensional problems"]), path


def test_a_zero_in_a_max_or_a_comparison_has_the_dimension_of_the_other_side():
    """k*x + ks*max(x - d, 0) is a force; d - x >= 0 compares two lengths (both were refused)."""
    import sympy

    from ehspcs_sym.units import dimension_of, parse_unit

    x, d, ks = sympy.symbols("x d ks")
    dims = {x: parse_unit("m"), d: parse_unit("mm"), ks: parse_unit("N/m")}
    assert dimension_of(ks * sympy.Max(x - d, 0), dims) == parse_unit("N")
    assert dimension_of(sympy.Piecewise((0, d - x >= 0), (ks * (x - d), True)), dims) == parse_unit("N")
    with pytest.raises(ValueError, match="differ in dimension"):
        dimension_of(sympy.Max(x - d, ks), dims)
    with pytest.raises(ValueError, match="differ in dimension"):
        dimension_of(sympy.Piecewise((x, d >= ks), (0, True)), dims)


@pytest.mark.parametrize(("name", "hint"), [
    ("Kg", "did you mean 'kg'?"), ("KG", "did you mean 'kg'?"), ("RPM", "did you mean 'rpm'?"), ("As", "did you mean 'A*s'?"),
    ("k", "'k' is an SI prefix: write it before a unit (kN, kPa)"),
    ("da", "'da' is an SI prefix: write it before a unit (daN, daPa)")])
def test_a_unit_in_the_wrong_case_is_told_its_case(name, hint):
    from ehspcs_sym.units import _suggestion

    assert _suggestion(name) == hint


@pytest.mark.parametrize("name", ["\u2126", "k", "da", "mΩx", "\u00b5x"])
def test_the_two_ohms_and_the_two_micros_are_suggested_once(name):
    """Ω (U+03A9) and Ω (U+2126), µ (micro sign) and μ (mu) look the same: 'kΩ' or 'kΩ' was said for 'k'."""
    import re
    import unicodedata

    from ehspcs_sym.units import _suggestion

    shown = [unicodedata.normalize("NFKC", text) for text in re.findall(r"'([^']*)'", _suggestion(name))]
    assert len(shown) == len(set(shown)), shown


VOLUME = """\
format = "ehspcs-bondgraph/1"
name = "vol"
bonds = ["Q -> n", "n -> C1", "n -> R1"]
[parameters]
C = { value = 0.1, unit = "cm^3/bar" }
R = { value = 1e9, unit = "Pa*s/m^3" }
[inputs]
Q = { unit = "m^3/s" }
[elements]
Q = { kind = "Sf", input = "Q" }
n = { kind = "0" }
C1 = { kind = "C", value = "C", state = "V1" }
R1 = { kind = "R", value = "R" }
[outputs]
p = "e(C1)"
"""


@pytest.mark.parametrize(("at", "line"), [
    ("V1=1mm", "--at 'V1=1mm': unit 'mm' is [m], but V1 is in m^3 [m^3] (and --at takes a value in SI units, without "
               "a unit)"),
    ("Q=1bar", "--at 'Q=1bar': unit 'bar' is [kg*m^-1*s^-2], but Q is in m^3/s [m^3*s^-1] (and --at takes a value in "
               "SI units, without a unit)"),
    ("V1=1cm^3", "--at 'V1=1cm^3': --at takes a state's or input's value in SI units, without a unit: 1cm^3 is "
                 "V1=1e-06 (in m^3)")])
def test_an_operating_point_with_a_unit_of_another_dimension_is_refused_as_such(tmp_path, capsys, at, line):
    """V1=1mm for a volume was told "1mm is V1=0.001 (in m)": a length given for a volume."""
    assert main(["inspect", str(_model(tmp_path, VOLUME)), "--at", at]) == 2
    captured = capsys.readouterr()
    assert (captured.out, captured.err) == ("", f"ehspcs-gen: error: {line}\n")


SPEED_PUMP = """format = "ehspcs-bondgraph/1"
name = "speed_pump"
bonds = ["SW -> P", "P -> j0", "j0 -> Ch", "j0 -> Rl", "j0 -> Acyl", "Acyl -> jx", "jx -> M", "jx -> b", "jx -> k", "jx -> SF"]
[parameters]
D = { value = 10.0, unit = "cm^3/rev" }
Ch = { value = 50.0, unit = "mm^3/bar" }
Rl = { value = 2000.0, unit = "bar*min/L" }
A = { value = 1256.0, unit = "mm^2" }
M = { value = 0.2, unit = "t" }
b = { value = 3.0, unit = "kN*s/m" }
k = { value = 5.0, unit = "kN/mm" }
w0 = { value = 1500.0, unit = "rpm" }
[inputs]
w = { unit = "rad/s" }
F = { unit = "N" }
[elements]
SW = { kind = "Sf", input = "w" }
P = { kind = "TF", value = "D" }
j0 = { kind = "0" }
Ch = { kind = "C", value = "Ch", state = "V" }
Rl = { kind = "R", value = "Rl" }
Acyl = { kind = "TF", value = "1/A" }
jx = { kind = "1" }
M = { kind = "I", value = "M", state = "pm" }
b = { kind = "R", value = "b" }
k = { kind = "C", value = "1/k", state = "x" }
SF = { kind = "Se", input = "F" }
[outputs]
p = "e(Ch)"
"""


@pytest.mark.parametrize("constant", [False, True])
@pytest.mark.parametrize(("unit", "dimension", "expected", "shown"),
                         [("kPa", "kg*m^-1*s^-2", "kg^-1*m^4*s", "kg^-1*m^4*s"), ("mm^2", "m^2", "m*s^-1", "m/s")])
def test_a_speed_source_alone_behind_a_wrong_displacement_names_the_displacement_too(tmp_path, capsys, constant, unit,
                                                                                     dimension, expected, shown):
    """The tester's pump: D in kPa (or mm^2) behind a speed source with nothing else on its side; check blamed
    only the speed ('rad/s' given, kg^-1*m^4*s expected: no unit a speed is written in) and exited 2 for an
    input; either may be wrong, so both are named, one line, exit 3."""
    changes = [('unit = "cm^3/rev"', f'unit = "{unit}"')]
    if constant:
        changes += [('SW = { kind = "Sf", input = "w" }', 'SW = { kind = "Sf", value = "w0" }'), ('w = { unit = "rad/s" }\n', '')]
    path = _model(tmp_path, SPEED_PUMP, changes)
    code, out, err = _check(capsys, path)
    source = "parameter 'w0': unit 'rpm'" if constant else "input 'w': unit 'rad/s'"
    given = "'w0' in 'rpm'" if constant else "'w' in 'rad/s'"
    assert (code, err) == (3, [])
    assert out == [f"{path}: {source} [s^-1] given, {shown} [{expected}] expected (the flow of its source 'SW' in "
                   f"the units of the model's other elements); or the modulus of TF 'P' between them is wrong: with "
                   f"{given}, its parameter 'D' (given '{unit}' [{dimension}]) would be m^3/rad [m^3]"]
    assert _check(capsys, _model(tmp_path, SPEED_PUMP, name="right.toml"))[:2] == (0, ["no dimensional problems"])


def test_two_moduli_between_a_source_and_the_rest_are_both_named_without_a_unit(tmp_path, capsys):
    """A gear before the pump (the tester's chain SW -> G -> P with D in kPa): the alternative named the gear
    alone, its ratio 'would be m^3/Pa/rad'; either modulus may be the wrong one, so both are named."""
    text = SPEED_PUMP.replace('"SW -> P"', '"SW -> G", "G -> P"').replace(
        'SW = { kind = "Sf", input = "w" }', 'SW = { kind = "Sf", input = "w" }\nG = { kind = "TF", value = "N_g" }').replace(
        'w0 = { value = 1500.0, unit = "rpm" }', 'w0 = { value = 1500.0, unit = "rpm" }\nN_g = { value = 0.5, unit = "1" }')
    path = _model(tmp_path, text, [('unit = "cm^3/rev"', 'unit = "kPa"')])
    code, out, err = _check(capsys, path)
    assert (code, err, len(out)) == (3, [], 1)
    assert out[0].endswith("; or a modulus between them is wrong (TF 'G' 'N_g', TF 'P' 'D')"), out
    assert _check(capsys, _model(tmp_path, text, name="right.toml"))[:2] == (0, ["no dimensional problems"])
