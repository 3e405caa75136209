"""Angles in units: dimensionless in SI, but a displacement per revolution is not one per radian.

SI has ``rad = 1``, so ``cm^3`` and ``cm^3/rad`` have one dimension and one SI
value, and a datasheet's "8 cc" (per revolution) given as ``cm^3`` where the
pump wants m^3/rad was taken 2*pi too large, silently.  The units keep the
power of the angle beside the dimension, and a value whose unit holds another
angle than the one its component parameter (or drive limit) is declared with
is refused in one line, saying what to write.  The oracles are written out by
hand here: 1 rev = 2*pi rad, 1 rpm = 2*pi/60 rad/s, 1 deg = pi/180 rad.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.errors import ModelError
from ehspcs_sym.pipeline import load_graph
from ehspcs_sym.units import parse_unit_text

DATA = Path(__file__).parent / "data" / "models"
ENGINEERING = DATA / "ehspcs_engineering_units.toml"
RIG = Path(__file__).parent.parent / "ehspcs_sym" / "data" / "ehspcs_rig.toml"
SCREW = DATA / "motor_screw_free.toml"

# unit: (power of the angle, factor to SI by hand)
ANGLES = {
    "cm^3/rev": (-1, 1e-6 / (2 * math.pi)),
    "cm^3/rad": (-1, 1e-6),
    "cm^3": (0, 1e-6),
    "mL/rev": (-1, 1e-6 / (2 * math.pi)),
    "rpm": (1, 2 * math.pi / 60),
    "krpm": (1, 2000 * math.pi / 60),
    "rev/min": (1, 2 * math.pi / 60),
    "min^-1": (0, 1 / 60),
    "1/min": (0, 1 / 60),
    "Hz": (0, 1.0),
    "rev/s": (1, 2 * math.pi),
    "deg/s": (1, math.pi / 180),
    "mrad": (1, 1e-3),
    "V/krpm": (-1, 60 / (2000 * math.pi)),
    "N*m*s/rad": (-1, 1.0),
    "mN*m/rpm": (-1, 1e-3 * 60 / (2 * math.pi)),
    "deg/(kN*m)": (1, math.pi / 180 / 1000),
    "(rev/s)^2": (2, (2 * math.pi) ** 2),
    "1": (0, 1.0),
}


@pytest.mark.parametrize("text", ANGLES)
def test_each_unit_carries_the_power_of_its_angle(text):
    unit = parse_unit_text(text)
    angle, factor = ANGLES[text]
    assert unit.angle == angle
    assert unit.scale == pytest.approx(factor, rel=1e-15)


def _with(path: Path, tmp_path: Path, pattern: str, replacement: str, name: str = "m.toml") -> Path:
    text = path.read_text()
    changed, count = re.subn(pattern, replacement, text)
    assert count == 1, pattern
    target = tmp_path / name
    target.write_text(changed)
    return target


def _refusal(capsys, *argv) -> str:
    assert main(list(argv)) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


DP = r'D_p  = \{ value = 18\.84955592153876,   unit = "cm\^3/rev"'


@pytest.mark.parametrize("unit", ["cm^3", "mL", "m^3"])
def test_a_displacement_without_its_angle_is_refused(tmp_path, capsys, unit):
    """'8 cc' as cm^3 was 2*pi too large (the tester's capability: 2447.75 N against 1328.19 N)."""
    path = _with(ENGINEERING, tmp_path, DP, f'D_p = {{ value = 18.849555921538762, unit = "{unit}"')
    err = _refusal(capsys, "check", str(path))
    assert f"parameter D_p = 'D_p': '{unit}' has no angle; the displacement is per revolution or per radian " \
           f"(m^3/rad): write '{unit}/rev' or '{unit}/rad'" in err


def test_a_displacement_per_revolution_and_per_radian_are_2_pi_apart(tmp_path):
    per_rev = load_graph(ENGINEERING).parameter_values["D_p"]
    per_rad = load_graph(_with(ENGINEERING, tmp_path, DP, 'D_p = { value = 18.849555921538762, unit = "cm^3/rad"')
                         ).parameter_values["D_p"]
    assert per_rev == pytest.approx(18.84955592153876e-6 / (2 * math.pi), rel=1e-15)  # 3e-6 m^3/rad
    assert per_rev == pytest.approx(3e-6, rel=1e-14)
    assert per_rad == pytest.approx(18.849555921538762e-6, rel=1e-15)


def test_a_motor_constant_is_a_torque_constant_or_a_back_emf_constant(tmp_path, capsys):
    """K_t in N*m/A (no angle) and in V/krpm or V*s/rad (per radian) are both that constant; rad/A is neither."""
    line = r'm    = \{ value = 20\.943951023931955,  unit = "V/krpm"'
    as_torque = _with(ENGINEERING, tmp_path, line, 'm = { value = 0.2, unit = "N*m/A"', "a.toml")
    as_emf = _with(ENGINEERING, tmp_path, line, 'm = { value = 0.2, unit = "V*s/rad"', "b.toml")
    assert load_graph(as_torque).parameter_values["m"] == load_graph(as_emf).parameter_values["m"] == 0.2
    assert load_graph(ENGINEERING).parameter_values["m"] == pytest.approx(20.943951023931955 * 60 / (2000 * math.pi))
    wrong = _with(ENGINEERING, tmp_path, line, 'm = { value = 0.2, unit = "N*m*rad/A"', "c.toml")
    assert "'N*m*rad/A' holds rad, but the torque and back-EMF constant K_e*p (N*m/A) holds no angle or rad^-1" \
        in _refusal(capsys, "check", str(wrong))


ORIFICE = """\
format = "ehspcs-bondgraph/1"
name = "tank"
bonds = ["Q -> node", "node -> tank.port", "node -> orif.a", "orif.b -> drain"]
[parameters]
C_d = {{ value = {value}, unit = "{unit}" }}
A_o = {{ value = 2.0, unit = "mm^2" }}
rho = {{ value = 850.0, unit = "kg/m^3" }}
p_cr = {{ value = 0.5, unit = "bar" }}
[inputs]
Q_in = {{ unit = "m^3/s" }}
[elements]
Q = {{ kind = "Sf", input = "Q_in" }}
node = {{ kind = "0" }}
drain = {{ kind = "Se", value = "0" }}
[components]
tank = {{ type = "accumulator", p_0 = 2e6, V_0 = 5e-4, n = 1.4, states = {{ volume = "V" }} }}
orif = {{ type = "orifice", C_d = "C_d", A_o = "A_o", rho = "rho", p_cr = "p_cr" }}
"""


@pytest.mark.parametrize("unit", ["deg", "rev", "mrad", "rad"])
def test_a_ratio_takes_no_angle(tmp_path, capsys, unit):
    """C_d in deg was scaled by pi/180, in rev by 2*pi, silently."""
    path = tmp_path / "o.toml"
    path.write_text(ORIFICE.format(value=0.6, unit=unit))
    err = _refusal(capsys, "check", str(path))
    assert f"parameter C_d = 'C_d': '{unit}' holds an angle (rad), but the discharge coefficient" in err
    path.write_text(ORIFICE.format(value=0.6, unit="1"))
    assert load_graph(path).parameter_values["C_d"] == 0.6


LIMIT = r'omega_max = \{ value = 1571\.0, unit = "rad/s"'
CURRENT = r'i_max    = \{ value = 100\.0,   unit = "A"'


@pytest.mark.parametrize(("value", "unit", "written"), [
    (4500, "min^-1", "'rev/min' or 'rad/min'"), (4500, "1/min", "'rev/min' or 'rad/min'"),
    (75, "Hz", "'rev/s' or 'rad/s'"), (471.24, "1/s", "'rev/s' or 'rad/s'"), (471.24, "s^-1", "'rev/s' or 'rad/s'"),
])
def test_a_speed_limit_without_its_angle_is_refused(tmp_path, capsys, value, unit, written):
    """4500 min^-1 was 75 rad/s (not 471.24), 75 Hz was 75 rad/s."""
    path = _with(RIG, tmp_path, LIMIT, f'omega_max = {{ value = {value}, unit = "{unit}"')
    err = _refusal(capsys, "inspect", str(path))
    assert f"parameter 'omega_max': '{unit}' has no angle; the speed limit is in revolutions or radians (rad/s): " \
           f"write {written}" in err


@pytest.mark.parametrize(("value", "unit", "si"), [
    (4500, "rpm", 4500 * 2 * math.pi / 60), (4.5, "krpm", 4500 * 2 * math.pi / 60), (75, "rev/s", 75 * 2 * math.pi),
    (27000, "deg/s", 27000 * math.pi / 180), (471.24, "rad/s", 471.24),
])
def test_a_speed_limit_with_its_angle_is_converted(tmp_path, value, unit, si):
    path = _with(RIG, tmp_path, LIMIT, f'omega_max = {{ value = {value}, unit = "{unit}"')
    assert load_graph(path).parameter_values["omega_max"] == pytest.approx(si, rel=1e-15)


@pytest.mark.parametrize(("pattern", "line", "message"), [
    (CURRENT, 'i_max = { value = 60, unit = "bar"',
     "parameter 'i_max': unit 'bar' is [kg*m^-1*s^-2], but the current limit i_max is in A [A]"),
    (CURRENT, 'i_max = { value = 60, unit = "V"',
     "parameter 'i_max': unit 'V' is [kg*m^2*s^-3*A^-1], but the current limit i_max is in A [A]"),
    (LIMIT, 'omega_max = { value = 471.24, unit = "m/s"',
     "parameter 'omega_max': unit 'm/s' is [m*s^-1], but the speed limit omega_max is in rad/s [s^-1]"),
])
def test_a_drive_limit_in_another_dimension_is_refused(tmp_path, capsys, pattern, line, message):
    """i_max = 60 bar was taken as 6e+06 A."""
    assert message in _refusal(capsys, "inspect", str(_with(RIG, tmp_path, pattern, line)))


def test_a_current_limit_in_ma_is_converted(tmp_path):
    path = _with(RIG, tmp_path, CURRENT, 'i_max = { value = 60000, unit = "mA"')
    assert load_graph(path).parameter_values["i_max"] == pytest.approx(60.0, rel=1e-15)


@pytest.mark.parametrize("argv", [
    ["capability", "ehspcs_rig", "--set", "omega_max=-1571"],
    ["capability", "ehspcs_rig", "--set", "i_max=0"],
    ["inspect", "ehspcs_rig", "--set", "i_max=-100"],
    ["generate", "ehspcs_rig", "--set", "i_max=-100", "--out", "{tmp}/g"],
    ["simulate", "ehspcs_rig", "--set", "i_max=0"],
])
def test_a_drive_limit_is_positive_for_every_command(tmp_path, capsys, argv):
    """capability printed 'omega <= -1571 rad/s' and computed with +1571; i_max=0 gave a 7.1e-14 N hold."""
    err = _refusal(capsys, *[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert "a drive limit must be positive and finite" in err
    assert not (tmp_path / "g").exists()


def test_a_sweep_point_with_a_nonpositive_drive_limit_is_refused():
    """A sweep's fast value check proved i_max = -1 good (its constants are the C, I, R and moduli only)."""
    from ehspcs_sym.sweep.values import compile_value_check

    check = compile_value_check(load_graph(RIG))
    assert check.accepts({"i_max": 60.0, "omega_max": 471.24})
    for values in ({"i_max": -1.0}, {"i_max": 0.0}, {"omega_max": -1571.0}):
        assert not check.accepts(values)
        with pytest.raises(ModelError, match="a drive limit must be positive and finite"):
            check.apply(values)


def test_a_drive_limit_in_the_file_is_positive(tmp_path, capsys):
    path = _with(RIG, tmp_path, CURRENT, 'i_max = { value = -100.0, unit = "A"')
    assert "parameter 'i_max' = -100.0: a drive limit must be positive and finite" in _refusal(capsys, "inspect", str(path))


DRIVE = """\
format = "ehspcs-bondgraph/1"
name = "drive"
bonds = ["S -> j", "j -> R", "j -> L"]
[parameters]
R = { value = 1.0, unit = "ohm" }
L = { value = 1.0, unit = "mH" }
i_max = { value = 10.0, unit = "A" }
[inputs]
U = { unit = "V" }
[elements]
S = { kind = "Se", input = "U" }
j = { kind = "1" }
R = { kind = "R", value = "R" }
L = { kind = "I", value = "L", state = "lam" }
[outputs]
i = "f(j)"
"""


def test_the_generated_params_check_refuses_a_nonpositive_drive_limit(tmp_path):
    """generate --set i_max=-100 wrote it, and the generated params_check took it."""
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.codegen.parameter_rules import parameter_rules
    from ehspcs_sym.errors import CodegenError
    from ehspcs_sym.pipeline import compile_model

    path = tmp_path / "drive.toml"
    path.write_text(DRIVE)
    system = compile_model(path)
    rules = [rule.describe(tuple(system.parameters)) for rule in parameter_rules(system)]
    assert "i_max must be positive (a drive limit); charged to i_max" in rules
    compiled = build_library(system)
    for value in (0.0, -100.0, math.inf):
        with pytest.raises(CodegenError):
            compiled.set_parameters(i_max=value)
    compiled.set_parameters(i_max=60.0)


def test_a_nonzero_value_that_is_0_in_si_is_refused(tmp_path, capsys):
    """1e-290 yN*s/Ym is 1e-290 * 1e-24 / 1e24 = 1e-338 N*s/m: below the doubles, it became B = 0.0."""
    with pytest.raises(ModelError, match=r"value 1e-290 yN\*s/Ym is 0\.0 in SI, which underflows"):
        parse_unit_text("yN*s/Ym").to_si(1e-290)
    assert parse_unit_text("yN*s/Ym").to_si(0.0) == 0.0
    assert parse_unit_text("yN*s/Ym").to_si(1e-250) == pytest.approx(1e-298, rel=1e-15)
    path = _with(ENGINEERING, tmp_path, r'B    = \{ value = 0\.0,                 unit = "kN\*s/m"',
                 'B = { value = 1e-290, unit = "yN*s/Ym"')
    assert "parameter 'B': value 1e-290 yN*s/Ym is 0.0 in SI, which underflows" in _refusal(capsys, "inspect", str(path))


def test_a_screw_lead_of_a_model_without_components_is_checked(tmp_path, capsys):
    """A TF from a shaft to a rod: its lead per revolution; in mm (no angle) check says what to write."""
    assert main(["check", str(SCREW)]) == 0
    capsys.readouterr()
    path = _with(SCREW, tmp_path, r'unit = "mm/rev"', 'unit = "mm"')
    assert main(["check", str(path)]) == 3
    assert ("parameter 'lead': 'mm' has no angle; the modulus of TF 'S' from a shaft is per revolution or per radian "
            "(m/rad): write 'mm/rev' or 'mm/rad'") in capsys.readouterr().out
    assert load_graph(SCREW).parameter_values["lead"] == pytest.approx(5e-3 / (2 * math.pi), rel=1e-15)


@pytest.mark.parametrize(("text", "hint"), [
    ("cc", "did you mean 'cm^3/rev' (a displacement, per revolution) or 'cm^3' (a volume)?"),
    ("cc/rev", "did you mean 'cm^3'? 'cc' is the cm^3"),
    ("r/min", "did you mean 'rev/min' or 'rpm'?"),
    ("U/min", "did you mean 'rev/min' or 'rpm'?"),
    ("kg.m", "did you mean 'kg*m'? a product is written with '*'"),
    ("N.m", "did you mean 'N*m'? a product is written with '*'"),
    ("\u00b0C", "give the value in K"),
    ("\u00b0/s", "an angle in degrees is written 'deg', e.g. 'deg/s'"),
    ("m^13", "exponent 13 is larger than 12"),
    ("m^(-26/2)", "exponent -26/2 (= -13) is larger than 12"),
    ("m^(1/24)", "exponent 1/24 has a denominator larger than 12"),
])
def test_the_hints(text, hint):
    with pytest.raises(ModelError) as caught:
        parse_unit_text(text)
    assert hint in str(caught.value)


@pytest.mark.parametrize(("text", "factor", "dimension"), [
    ("m^(26/13)", 1.0, "m^2"), ("m^00000000000002", 1.0, "m^2"), ("mm^(24/12)", 1e-6, "m^2"),
    ("\u2126", 1.0, "kg*m^2*s^-3*A^-2"), ("k\u2126", 1e3, "kg*m^2*s^-3*A^-2"), ("m\u2126", 1e-3, "kg*m^2*s^-3*A^-2"),
])
def test_exponents_in_lowest_terms_and_the_ohm_sign_are_read(text, factor, dimension):
    """m^(26/13) was 'exponent 2 is larger than 12'; the ohm sign U+2126 was unknown beside the Greek omega."""
    unit = parse_unit_text(text)
    assert unit.scale == pytest.approx(factor, rel=1e-15)
    assert str(unit.dimension) == dimension


@pytest.mark.parametrize(("argv", "message"), [
    (["inspect", "ehspcs", "--set", "A=12.56cm^2"],
     "--set takes a parameter's value in SI units, without a unit: 12.56cm^2 is A=0.001256 (in m^2"),
    (["inspect", "ehspcs", "--at", "x=3mm"],
     "--at takes a state's or input's value in SI units, without a unit: 3mm is x=0.003 (in m)"),
    (["inspect", "ehspcs", "--at", "x=abc"], "(such as x=0.003)"),
    (["inspect", "ehspcs", "--set", "A=abc"], "(such as R_w=1.5)"),
])
def test_set_and_at_say_they_take_si_values_without_units(capsys, argv, message):
    assert message in _refusal(capsys, *argv)


def test_every_shipped_and_test_model_loads_with_its_values(capsys):
    """No model of the repository relies on a missing angle: each loads, with the SI values by hand where angles are."""
    models = sorted(DATA.glob("*.toml")) + sorted((Path(__file__).parent.parent / "ehspcs_sym" / "data").glob("*.toml"))
    assert len(models) > 20
    for path in models:
        load_graph(path)
    rig = load_graph(RIG).parameter_values
    assert rig["omega_max"] == 1571.0 and rig["D_p"] == 3e-6
    limits = load_graph(DATA / "pump_cylinder_limits.toml").parameter_values
    assert limits["omega_max"] == pytest.approx(3000 * 2 * math.pi / 60, rel=1e-15)
