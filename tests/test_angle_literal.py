"""A literal pi in a constant on a shaft is the revolution it converts: 1 rev = 2*pi rad.

``check`` took a literal ``2*pi`` as angle-free: the motor TF ``2*pi/Vm`` with ``Vm`` = 45 in ``cm^3``
(right: A[V, hL] = -45e-6/(2*pi)/0.35 = -2.04628e-05) was refused ("holds no angle ... write e.g.
'rev/mm'") and the same with ``Vm`` in ``cm^3/rev`` (2*pi off: A[V, hL] = -3.25675e-06) said "no
dimensional problems"; a speed source ``2*pi*n_p`` alike (``n_p`` in ``1/min`` refused though right,
c[V] = 7e-4; in ``rev/min`` taken, c[V] = 0.00439823).  Now the literal's power of pi supplies the angle
where the parameters' units hold none, and a literal that converts a second time is reported (exit 3).
The oracles are written out by hand.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import sympy

from ehspcs_sym.angle_check import literal_factor, pi_power
from ehspcs_sym.cli import main

HST = """\
format = "ehspcs-bondgraph/1"
name = "hst"
bonds = ["SW -> P", "P -> j0", "j0 -> Ch", "j0 -> Rl", "j0 -> HM", "HM -> jL", "jL -> JL", "jL -> BL", "jL -> SL",
         "jL -> G", "G -> jo", "jo -> Ko", "jo -> TL"]
[parameters]
n_p = { value = 1500.0, unit = "rpm" }
Dp = { value = 28.0, unit = "cm^3/rev" }
Dm = { value = 45.0, unit = "cm^3/rev" }
Vh = { value = 0.8, unit = "L" }
beta = { value = 14000.0, unit = "bar" }
kl = { value = 0.15, unit = "L/(min*bar)" }
JL = { value = 0.35, unit = "kg*m^2" }
BL = { value = 0.05, unit = "N*m/(rad/s)" }
i_g = { value = 4.0, unit = "1" }
Kt = { value = 20.0, unit = "kN*m/rad" }
[inputs]
T = { unit = "N*m" }
[elements]
SW = { kind = "Sf", value = "n_p" }
P = { kind = "TF", value = "Dp" }
j0 = { kind = "0" }
Ch = { kind = "C", value = "Vh/beta", state = "V" }
Rl = { kind = "R", value = "1/kl" }
HM = { kind = "TF", value = "1/Dm" }
jL = { kind = "1" }
JL = { kind = "I", value = "JL", state = "hL" }
BL = { kind = "R", value = "BL" }
G = { kind = "TF", value = "1/i_g" }
jo = { kind = "0" }
Ko = { kind = "C", value = "1/Kt", state = "th" }
TL = { kind = "Sf", value = "0" }
SL = { kind = "Se", input = "T" }
[outputs]
p = "e(Ch)"
w = "f(jL)"
"""

MOTOR = -45e-6 / (2 * math.pi) / 0.35  # A[V, hL] = -Dm/JL, Dm = 45 cm^3/rev in m^3/rad
FLOW = 28e-6 / (2 * math.pi) * (1500 * 2 * math.pi / 60)  # c[V] = Dp*omega = 7e-4 m^3/s
TWICE = ("converts the revolution twice: its parameters' units hold rad (from {p} in {u!r}), as {a} on a shaft's "
         "bond takes, and the literal 2*pi converts again (1 rev = 2*pi rad), so it is 2*pi off: drop the literal or "
         "write the unit without its angle")


def _model(tmp_path: Path, changes) -> Path:
    text = HST
    for old, new in changes:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / "hst.toml"
    path.write_text(text)
    return path


def _check(capsys, path: Path) -> tuple[int, list[str]]:
    code = main(["check", str(path)])
    return code, capsys.readouterr().out.strip().splitlines()


def _inspect(capsys, path: Path) -> tuple[float, float]:
    """A[V, hL] and c[V]."""
    assert main(["inspect", str(path), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    names = [state["name"] for state in report["states"]]
    return report["A"][names.index("V")][names.index("hL")], report["c"][names.index("V")]


def _motor(unit: str, value: str):
    return [('Dm = { value = 45.0, unit = "cm^3/rev" }', f'Vm = {{ value = 45.0, unit = "{unit}" }}'),
            ('value = "1/Dm"', f'value = "{value}"')]


def _speed(unit: str, value: str):
    return [('value = 1500.0, unit = "rpm"', f'value = 1500.0, unit = "{unit}"'),
            ('value = "n_p"', f'value = "{value}"')]


def test_the_reference_is_clean(tmp_path, capsys):
    path = _model(tmp_path, [])
    assert _check(capsys, path) == (0, ["no dimensional problems"])
    assert _inspect(capsys, path) == pytest.approx((MOTOR, FLOW), rel=1e-12)


def test_a_literal_2pi_over_a_displacement_written_without_its_revolution_is_taken(tmp_path, capsys):
    """2*pi/Vm with Vm = 45 cm^3 (per revolution): the 2*pi is the revolution, the value the reference's."""
    path = _model(tmp_path, _motor("cm^3", "2*pi/Vm"))
    assert _check(capsys, path) == (0, ["no dimensional problems"])
    assert _inspect(capsys, path)[0] == pytest.approx(MOTOR, rel=1e-12)


def test_a_literal_2pi_over_a_displacement_per_revolution_is_reported(tmp_path, capsys):
    """Vm in cm^3/rev already holds the revolution: 2*pi/Vm converts it again, A[V, hL] 2*pi too small."""
    path = _model(tmp_path, _motor("cm^3/rev", "2*pi/Vm"))
    assert _check(capsys, path) == (3, [
        f"{path}: element 'HM': modulus 2*pi/Vm " + TWICE.format(p="Vm", u="cm^3/rev", a="a TF")])
    assert _inspect(capsys, path)[0] == pytest.approx(MOTOR / (2 * math.pi), rel=1e-12)


def test_a_literal_2pi_times_a_speed_in_1_per_min_is_taken(tmp_path, capsys):
    path = _model(tmp_path, _speed("1/min", "2*pi*n_p"))
    assert _check(capsys, path) == (0, ["no dimensional problems"])
    assert _inspect(capsys, path)[1] == pytest.approx(FLOW, rel=1e-12)
    assert FLOW == pytest.approx(7e-4, rel=1e-12)


def test_a_literal_2pi_times_a_speed_in_rev_per_min_is_reported(tmp_path, capsys):
    path = _model(tmp_path, _speed("rev/min", "2*pi*n_p"))
    assert _check(capsys, path) == (3, [
        f"{path}: element 'SW': flow 2*pi*n_p " + TWICE.format(p="n_p", u="rev/min", a="an Sf")])
    assert _inspect(capsys, path)[1] == pytest.approx(FLOW * 2 * math.pi, rel=1e-12)  # 0.00439823


def test_a_pump_displacement_over_2pi_from_the_shaft_is_taken(tmp_path, capsys):
    """Dp/(2*pi), Dp in cm^3: per radian from the shaft (pi's power -1 is the -1 wanted)."""
    path = _model(tmp_path, [('Dp = { value = 28.0, unit = "cm^3/rev" }', 'Dp = { value = 28.0, unit = "cm^3" }'),
                             ('value = "Dp"', 'value = "Dp/(2*pi)"')])
    assert _check(capsys, path) == (0, ["no dimensional problems"])
    assert _inspect(capsys, path)[1] == pytest.approx(FLOW, rel=1e-12)


@pytest.mark.parametrize("value", ["1/(2*pi*Vm)", "1/Vm"])
def test_a_literal_pi_that_does_not_supply_the_angle_is_still_reported(tmp_path, capsys, value):
    """1/(2*pi*Vm), Vm in cm^3: pi's power -1 where rad is wanted; no pi at all: as before."""
    path = _model(tmp_path, _motor("cm^3", value))
    assert _check(capsys, path) == (3, [
        f"{path}: element 'HM': modulus {value} holds no angle in its parameters' units, but a TF on a shaft's bond "
        "needs in radians per unit of the other port (write e.g. 'rev/mm')"])


def test_an_area_from_diameters_off_a_shaft_is_no_angle(tmp_path, capsys):
    """pi*(Dc**2 - dr**2)/4 on a piston's TF: the pi is no revolution, off a shaft nothing changes."""
    text = HST.replace('"HM -> jL"', '"HM -> jL", "j0 -> Acyl", "Acyl -> jx", "jx -> M", "jx -> SF"').replace(
        "[inputs]", 'Dc = { value = 63.0, unit = "mm" }\ndr = { value = 36.0, unit = "mm" }\n'
                    'M = { value = 200.0, unit = "kg" }\n[inputs]\nF = { unit = "N" }').replace(
        "[outputs]", 'Acyl = { kind = "TF", value = "4/(pi*(Dc**2 - dr**2))" }\njx = { kind = "1" }\n'
                     'M = { kind = "I", value = "M", state = "pm" }\nSF = { kind = "Se", input = "F" }\n[outputs]')
    path = tmp_path / "piston.toml"
    path.write_text(text)
    assert _check(capsys, path) == (0, ["no dimensional problems"])


def test_pi_power_and_literal_factor():
    Vm, D, d, t, a, b = sympy.symbols("Vm D d t a b")
    assert pi_power(2 * sympy.pi / Vm) == 1
    assert pi_power(D / (2 * sympy.pi)) == -1
    assert pi_power(sympy.pi * (D**2 - d**2) / 4) == 1
    assert pi_power(sympy.sin(sympy.pi * t)) == 0
    assert pi_power(sympy.pi * a + b) is None
    assert literal_factor(2 * sympy.pi / Vm) == 2 * sympy.pi
    assert literal_factor(sympy.sympify("2*pi*n/60")) == sympy.pi / 30


SPEED_INPUT = [('n_p = { value = 1500.0, unit = "rpm" }\n', ''), ('[inputs]\n', '[inputs]\nn = { unit = "UNIT" }\n'),
               ('SW = { kind = "Sf", value = "n_p" }', 'SW = { kind = "Sf", input = "n" }')]


@pytest.mark.parametrize(("unit", "written"), [("Hz", "'rev/s' or 'rad/s'"), ("1/s", "'rev/s' or 'rad/s'")])
def test_a_speed_input_without_its_revolution_is_reported(tmp_path, capsys, unit, written):
    """An input in Hz driving a shaft's Sf passed, while the same unit as the source's constant was refused.

    (An input is in SI units: rpm or 1/min is refused at reading, exit 2.)
    """
    changes = [(old, new.replace("UNIT", unit)) for old, new in SPEED_INPUT]
    path = _model(tmp_path, changes)
    assert _check(capsys, path) == (3, [
        f"{path}: input 'n': {unit!r} has no angle; the flow of Sf 'SW', on a shaft's bond, is in revolutions or "
        f"radians (rad/s): write {written}"])
    constant = _model(tmp_path, _speed(unit, "n_p"))
    assert _check(capsys, constant)[0] == 3


@pytest.mark.parametrize("unit", ["rad/s", "rad*s^-1"])
def test_a_speed_input_with_its_angle_is_taken(tmp_path, capsys, unit):
    path = _model(tmp_path, [(old, new.replace("UNIT", unit)) for old, new in SPEED_INPUT])
    assert _check(capsys, path) == (0, ["no dimensional problems"])


def _damping(unit: str):
    return [('BL = { value = 0.05, unit = "N*m/(rad/s)" }', f'BL = {{ value = 0.05, unit = "{unit}" }}')]


@pytest.mark.parametrize(("unit", "clock", "written"), [("N*m*min", "minute", "'N*m*min/rev' or 'N*m*min/rad'"),
                                                         ("N*m/Hz", "hertz", "'N*m/Hz/rev' or 'N*m/Hz/rad'")])
def test_a_shaft_damping_per_minute_without_its_revolution_is_reported(tmp_path, capsys, unit, clock, written):
    """N*m*min is a torque per speed in 1/min: 2*pi off if N*m/rpm was meant, as a GY in V*min is refused."""
    path = _model(tmp_path, _damping(unit))
    assert _check(capsys, path) == (3, [
        f"{path}: parameter 'BL': {unit!r} holds the {clock} but no angle (a speed in 1/min or Hz without its "
        f"revolution, 2*pi off); the resistance of R 'BL', on a shaft's bond, is per revolution or per radian "
        f"(N*m*s/rad): write {written}"])


@pytest.mark.parametrize("unit", ["N*m*s", "N*m/rpm", "N*m*min/rev", "N*m*s/rad^2"])
def test_a_shaft_damping_with_its_angle_or_in_seconds_is_taken(tmp_path, capsys, unit):
    assert _check(capsys, _model(tmp_path, _damping(unit))) == (0, ["no dimensional problems"])


def test_the_damping_numbers_by_hand(tmp_path, capsys):
    """A[hL, hL] = -BL/JL: 0.05 N*m*min is 3 N*m*s (rad: 1), 0.05 N*m/rpm = 0.05*60/(2*pi) N*m*s/rad."""
    def a(unit):
        assert main(["inspect", str(_model(tmp_path, _damping(unit))), "--json"]) == 0
        report = json.loads(capsys.readouterr().out)
        names = [state["name"] for state in report["states"]]
        return report["A"][names.index("hL")][names.index("hL")]
    assert a("N*m*min") == pytest.approx(-3 / 0.35, rel=1e-12)
    assert a("N*m/rpm") == pytest.approx(-3 / (2 * math.pi) / 0.35, rel=1e-12)
