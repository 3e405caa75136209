"""An angle in the constant of any element, told from its bonds: none off a shaft, the shaft's on one.

SI has ``rad = 1``, so the dimensional check took a piston area in ``mm^2/rev`` (2*pi smaller in SI than
``mm^2``), a mass in ``g*rad^2`` and a damping in ``kN*s/(m*deg)`` (57.3 times ``kN*s/m``) on a
translational bond as clean: ``check`` said "no dimensional problems" (exit 0) and ``inspect`` printed
A[pM, V] = 1.95311e+07 for 1.22718e+08 and A[pM, pM] = -6875.49 for -120.  Those constants are now
reported by ``check`` (exit 3), as a TF's modulus on a shaft is.  The oracles are written out by hand:
1 rev = 2*pi rad, 1 deg = pi/180 rad.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import pytest

from ehspcs_sym.check import check_units
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model

ROOT = Path(__file__).parent.parent

MOTOR_PUMP_CYLINDER = """\
format = "ehspcs-bondgraph/1"
name = "m1_motor_pump_cyl"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> Bm", "jm -> P",
         "P -> n0", "n0 -> Ch", "n0 -> Rl", "n0 -> Ro", "n0 -> Acyl", "Acyl -> jx", "jx -> M", "jx -> cx", "jx -> Ks",
         "jx -> SF"]
[parameters]
R_a = { value = 850, unit = "mohm" }
L_a = { value = 3.2, unit = "mH" }
K_e = { value = 60, unit = "V/krpm" }
J = { value = 250, unit = "g*cm^2" }
B_r = { value = 0.02, unit = "mN*m/rpm" }
D = { value = 2.5, unit = "cm^3/rev" }
Ch = { value = 0.4, unit = "cm^3/bar" }
R_l = { value = 20, unit = "bar*min/L" }
Kq = { value = 0.5, unit = "L/(min*bar^(1/2))" }
pc = { value = 2, unit = "bar" }
A_p = { value = 490.87, unit = "mm^2" }
M = { value = 12500, unit = "g" }
c = { value = 1.5, unit = "kN*s/m" }
k = { value = 25, unit = "kN/mm" }
[inputs]
U = { unit = "V" }
F = { unit = "N" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R_a" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_e" }
jm = { kind = "1" }
Jm = { kind = "I", value = "J", state = "h" }
Bm = { kind = "R", value = "B_r" }
P = { kind = "TF", value = "D" }
n0 = { kind = "0" }
Ch = { kind = "C", value = "Ch", state = "V" }
Rl = { kind = "R", value = "R_l" }
Ro = { kind = "R", flow = "Kq*e(Ro)/(e(Ro)**2 + pc**2)**(1/4)" }
Acyl = { kind = "TF", value = "1/A_p" }
jx = { kind = "1" }
M = { kind = "I", value = "M", state = "pM" }
cx = { kind = "R", value = "c" }
Ks = { kind = "C", value = "1/k", state = "xs" }
SF = { kind = "Se", input = "F" }
[outputs]
v = "f(jx)"
p = "e(Ch)"
i = "f(je)"
"""

AREA_PER_REV = [('unit = "mm^2"', 'unit = "mm^2/rev"')]
MASS_AND_DAMPING_WITH_ANGLES = [('value = 12500, unit = "g"', 'value = 12500, unit = "g*rad^2"'),
                                ('value = 1.5, unit = "kN*s/m"', 'value = 1.5, unit = "kN*s/(m*deg)"')]
SHAFT = "a shaft's (a shaft's bond carries a torque in N*m and a speed in rad/s)"


def _model(tmp_path: Path, changes=(), text: str = MOTOR_PUMP_CYLINDER, name: str = "m.toml") -> Path:
    for old, new in changes:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / name
    path.write_text(text)
    return path


def _check(capsys, path: Path) -> tuple[int, list[str]]:
    code = main(["check", str(path)])
    return code, capsys.readouterr().out.strip().splitlines()


def _a(capsys, path: Path, row: str, column: str) -> float:
    assert main(["inspect", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    names = [state["name"] for state in report["states"]]
    return report["A"][names.index(row)][names.index(column)]


def test_the_model_in_engineering_units_is_clean(tmp_path, capsys):
    path = _model(tmp_path)
    assert _check(capsys, path) == (0, ["no dimensional problems"])
    assert _a(capsys, path, "pM", "V") == pytest.approx(490.87e-6 / (0.4e-6 / 1e5), rel=1e-12)  # A_p/Ch
    assert _a(capsys, path, "pM", "pM") == pytest.approx(-1500 / 12.5, rel=1e-12)  # -c/M = -120


def test_a_piston_area_per_revolution_is_reported(tmp_path, capsys):
    """mm^2/rev was taken silently: A[pM, V] 2*pi too small (1.95311e+07 for 1.22718e+08)."""
    path = _model(tmp_path, AREA_PER_REV)
    assert _a(capsys, path, "pM", "V") == pytest.approx(490.87e-6 / (2 * math.pi) / (0.4e-6 / 1e5), rel=1e-12)
    code, lines = _check(capsys, path)
    assert code == 3
    assert lines == [f"{path}: element 'Acyl': modulus 1/A_p holds rad in its parameters' units (from A_p in "
                     f"'mm^2/rev'), but a TF on bonds that are not {SHAFT} takes no angle"]


def test_a_mass_and_a_damping_holding_angles_are_reported(tmp_path, capsys):
    """g*rad^2 and kN*s/(m*deg) on the rod were taken silently: A[pM, pM] = -6875.49 for -120 (180/pi)."""
    path = _model(tmp_path, MASS_AND_DAMPING_WITH_ANGLES)
    assert _a(capsys, path, "pM", "pM") == pytest.approx(-120 * 180 / math.pi, rel=1e-12)
    code, lines = _check(capsys, path)
    assert code == 3
    where = f"on a bond that is not {SHAFT},"
    assert lines == [
        f"{path}: parameter 'M': 'g*rad^2' holds an angle (rad^2), but the inertance of I 'M', {where} has none (kg): "
        "write its unit without rad, rev, deg or rpm",
        f"{path}: parameter 'c': 'kN*s/(m*deg)' holds an angle (rad^-1), but the resistance of R 'cx', {where} has "
        "none (N*s/m): write its unit without rad, rev, deg or rpm",
    ]


@pytest.mark.parametrize(("old", "new", "element"), [
    ('unit = "cm^3/bar"', 'unit = "cm^3/(bar*rad)"', "'Ch'"),  # a C's single parameter
    ('unit = "bar*min/L"', 'unit = "bar*min/(L*rev)"', "'R_l'"),
    ('unit = "kN/mm"', 'unit = "kN/(mm*deg)"', "'Ks': capacitance 1/k holds rad"),  # an expression
    ('unit = "L/(min*bar^(1/2))"', 'unit = "L/(min*bar^(1/2)*rev)"', "'Ro': its flow law"),  # a law's parameter
    ('unit = "L/(min*bar^(1/2))"', 'unit = "L/bar^(1/2)*rpm"', "'Ro': its flow law"),  # rpm holds rev
    ('unit = "bar" }', 'unit = "bar*rad" }', "'Ro': the angles of its flow law"),  # e^2 + pc^2 do not add up
])
def test_each_constant_off_a_shaft_holding_an_angle_is_reported(tmp_path, capsys, old, new, element):
    code, lines = _check(capsys, _model(tmp_path, [(old, new)]))
    assert code == 3 and len(lines) == 1
    assert element in lines[0] and f"not {SHAFT}" in lines[0], lines


@pytest.mark.parametrize("unit", ["g*cm^2", "g*cm^2/rad", "g*cm^2/rad^2", "kg*m^2*rev/rad"])
def test_a_rotor_inertia_may_hold_no_angle_its_bonds_or_its_energys(tmp_path, capsys, unit):
    """kg*m^2 as datasheets write it, kg*m^2/rad as p/omega, kg*m^2/rad^2 from J*omega^2/2."""
    assert _check(capsys, _model(tmp_path, [('unit = "g*cm^2"', f'unit = "{unit}"')]))[0] == 0


@pytest.mark.parametrize("unit", ["N*m*s", "N*m*s/rad", "mN*m/rpm", "N*m*s/rad^2"])
def test_a_rotary_damping_may_hold_no_angle_its_bonds_or_its_powers(tmp_path, capsys, unit):
    assert _check(capsys, _model(tmp_path, [('unit = "mN*m/rpm"', f'unit = "{unit}"')]))[0] == 0


@pytest.mark.parametrize(("old", "new", "line"), [
    ('unit = "g*cm^2"', 'unit = "g*cm^2*rad"',
     "element 'Jm': inertance J holds rad in its parameters' units (from J in 'g*cm^2*rad'), but an I on a shaft's "
     "bond takes no angle (kg*m^2), rad^-1 (kg*m^2/rad) or rad^-2 (kg*m^2*rad^-2)"),
    ('unit = "mN*m/rpm"', 'unit = "mN*m*s*rad"',
     "element 'Bm': resistance B_r holds rad in its parameters' units (from B_r in 'mN*m*s*rad'), but an R on a "
     "shaft's bond takes no angle (N*m*s), rad^-1 (N*m*s/rad) or rad^-2 (N*m*s*rad^-2)"),
])
def test_a_rotary_constant_holding_another_angle_is_reported(tmp_path, capsys, old, new, line):
    path = _model(tmp_path, [(old, new)])
    assert _check(capsys, path) == (3, [f"{path}: {line}"])


INCLINE = """\
format = "ehspcs-bondgraph/1"
name = "incline"
bonds = ["G -> j", "j -> M", "j -> b", "F -> j"]
[parameters]
m = { value = 12, unit = "kg" }
g = { value = 9.81, unit = "m/s^2" }
alpha = { value = 30, unit = "deg" }
b = { value = 50, unit = "N*s/m" }
[inputs]
F = { unit = "N" }
[elements]
G = { kind = "Se", value = "m*g*sin(alpha)" }
F = { kind = "Se", input = "F" }
j = { kind = "1" }
M = { kind = "I", value = "m", state = "p" }
b = { kind = "R", value = "b" }
[outputs]
v = "f(M)"
"""


def test_an_angle_in_a_sine_is_no_stray_angle(tmp_path, capsys):
    """The weight along a 30 deg slope, m*g*sin(alpha), holds no angle; m*g*alpha holds one."""
    assert _check(capsys, _model(tmp_path, text=INCLINE))[0] == 0
    path = _model(tmp_path, [("m*g*sin(alpha)", "m*g*alpha")], text=INCLINE)
    assert _check(capsys, path) == (3, [
        f"{path}: element 'G': effort alpha*g*m holds rad in its parameters' units (from alpha in 'deg'), but an Se "
        f"on a bond that is not {SHAFT} takes no angle (N)"])


SPEED_SOURCE = """\
format = "ehspcs-bondgraph/1"
name = "shaft_speed"
bonds = ["W -> j", "j -> Ck", "T -> j", "j -> Bl"]
[parameters]
w0 = { value = 1500, unit = "rpm" }
k = { value = 200, unit = "N*m/rad" }
B = { value = 0.1, unit = "N*m*s/rad" }
[inputs]
T = { unit = "N*m" }
[elements]
W = { kind = "Sf", value = "w0" }
T = { kind = "Se", input = "T" }
j = { kind = "1" }
Ck = { kind = "C", value = "1/k", state = "th" }
Bl = { kind = "R", value = "B" }
[outputs]
tq = "e(Ck)"
"""


def test_a_shafts_speed_source_holds_its_angle(tmp_path, capsys):
    """1500 in 1/min is 2*pi from 1500 rpm: refused as omega_max in 1/min is."""
    assert _check(capsys, _model(tmp_path, text=SPEED_SOURCE))[0] == 0
    path = _model(tmp_path, [('unit = "rpm"', 'unit = "1/min"')], text=SPEED_SOURCE)
    assert _check(capsys, path) == (3, [
        f"{path}: parameter 'w0': '1/min' has no angle; the flow of Sf 'W', on a shaft's bond, is in revolutions or "
        "radians (rad/s): write 'rev/min' or 'rad/min'"])


def _models() -> list[Path]:
    """Every model of the repository that is not one of the refusals (bad, hostile), and the README's."""
    data = ROOT / "tests" / "data"
    refusals = {data / "bad", data / "hostile"}
    paths = [p for p in sorted(data.rglob("*.toml")) if not refusals & set(p.parents)]
    paths += sorted((ROOT / "ehspcs_sym" / "data").glob("*.toml")) + sorted((ROOT / "examples").rglob("*.toml"))
    return paths


def test_no_model_of_the_repository_has_a_stray_angle(tmp_path):
    """The check of every model gives no angle problem (none did before it covered C, I, R and sources)."""
    readme = re.findall(r"```toml\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    blocks = [_model(tmp_path, text=b, name=f"readme{i}.toml") for i, b in enumerate(readme) if "[elements]" in b]
    models = _models() + blocks
    assert len(models) > 50
    for path in models:
        try:
            system = compile_model(path)
        except Exception:  # noqa: BLE001 - a model the check cannot compile is refused before its angles
            continue
        problems = [line.removeprefix(f"{system.graph.source}: ") for line in check_units(system)]
        assert not [problem for problem in problems if "angle" in problem], path


CUBIC_SHAFT_SPRING = """\
format = "ehspcs-bondgraph/1"
name = "cubic_shaft_spring"
bonds = ["T -> j", "j -> Ck", "j -> Bl", "j -> Jr"]
[parameters]
k = { value = 200, unit = "N*m/rad^3" }
B = { value = 0.1, unit = "N*m*s/rad" }
J = { value = 0.01, unit = "kg*m^2" }
[inputs]
T = { unit = "N*m" }
[elements]
T = { kind = "Se", input = "T" }
j = { kind = "1" }
Ck = { kind = "C", effort = "k*th**3", state = "th" }
Bl = { kind = "R", value = "B" }
Jr = { kind = "I", value = "J", state = "h" }
[outputs]
tq = "e(Ck)"
"""


@pytest.mark.parametrize(("unit", "code"), [("N*m/rad^3", 0), ("N*m", 0), ("N*m*rad", 3)])
def test_a_law_on_a_shaft_is_checked_where_its_parameters_hold_an_angle(tmp_path, capsys, unit, code):
    """k*th**3: k in N*m/rad^3 holds the angles of th; in N*m none is written (SI's convention); N*m*rad is neither."""
    path = _model(tmp_path, [('unit = "N*m/rad^3"', f'unit = "{unit}"')], text=CUBIC_SHAFT_SPRING)
    result, lines = _check(capsys, path)
    assert result == code, lines
    if code:
        assert lines == [f"{path}: element 'Ck': its effort law k*th**3 holds rad^-3 as a capacitance in its parameters' "
                         "units (from k in 'N*m*rad'), but a C on a shaft's bond takes no angle (kg^-1*m^-2*s^2), rad "
                         "(kg^-1*m^-2*s^2*rad) or rad^2 (kg^-1*m^-2*s^2*rad^2)"]


def test_a_speed_source_that_is_a_number_is_not_checked(tmp_path, capsys):
    path = _model(tmp_path, [('value = "w0"', 'value = "150"')], text=SPEED_SOURCE)
    assert _check(capsys, path)[0] == 0
