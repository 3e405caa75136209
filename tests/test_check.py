"""``ehspcs-gen check``: the default model is dimensionally clean; crafted mistakes are found where they are."""

from __future__ import annotations

import sympy

from ehspcs_sym.check import _Propagation, check_matrix, check_units, state_dimensions, symbol_dimensions
from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from tests.conftest import compile_text, symbols
from tests.test_bad_models import GOOD

UNITS = GOOD.replace("R = 10.0", 'R = { value = 10.0, unit = "ohm" }').replace("L = 0.5", 'L = { value = 0.5, unit = "H" }').replace(
    "C = 1e-3", 'C = { value = 1e-3, unit = "F" }'
)


def test_default_model_is_clean(capsys):
    assert main(["check"]) == 0
    assert "no dimensional problems" in capsys.readouterr().out


def test_capacitance_in_henries_is_flagged_at_that_element(tmp_path, capsys):
    path = tmp_path / "bad_unit.toml"
    path.write_text(UNITS.replace('unit = "F"', 'unit = "H"'))
    code = main(["check", str(path)])
    lines = capsys.readouterr().out.strip().splitlines()
    assert code == 3 and len(lines) >= 1  # 3: problems found (0: clean, 2: bad input)
    assert "element 'C1': capacitance is" in lines[0]
    assert all("element 'R1'" not in line and "element 'L1'" not in line for line in lines)


def test_a_clean_textbook_model_and_unparsable_units(tmp_path, capsys):
    assert check_units(compile_text(UNITS)) == []
    for unit, fragment in [("ohm**", "unit 'ohm**': cannot parse"), ("furlong", "unknown name 'furlong'")]:
        path = tmp_path / "unit.toml"
        path.write_text(UNITS.replace('unit = "ohm"', f'unit = "{unit}"'))
        assert main(["check", str(path)]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and "parameter 'R'" in err and fragment in err, err


def test_missing_units_are_reported_once_each():
    problems = check_units(compile_text(GOOD))
    assert sorted(problems) == sorted(f"test.toml: parameter {n!r}: has no unit" for n in ("R", "L", "C"))


def test_eq16_as_printed_is_flagged_at_exactly_its_v4_and_v5_diagonal_entries():
    """The paper's printed A(t) of eq. (16), entered as data: two diagonal entries lack an R_p / R_g2."""
    R_w, I_w, m, I_m, C_k, I_p, D_p, C_a, R_g1, R_p = symbols("R_w I_w m I_m C_k I_p D_p C_a R_g1 R_p")
    C_c1, R_c, A, I_c, C_c2, R_g2, C_b = symbols("C_c1 R_c A I_c C_c2 R_g2 C_b")
    z = 0
    printed = [
        [-R_w / I_w, -m / I_m, z, z, z, z, z, z, z],
        [m / I_w, z, -1 / C_k, z, z, z, z, z, z],
        [z, 1 / I_m, z, -1 / I_p, z, z, z, z, z],
        [z, z, 1 / C_k, z, -D_p / C_a, z, z, D_p / C_b, z],
        [z, z, z, D_p / I_p, -(R_g1 + R_p) / (C_a * R_g1 * R_p), 1 / (C_c1 * R_g1), z, 1 / (C_b * R_p), z],
        [z, z, z, z, 1 / (C_a * R_g1), -(R_c + R_g1) / (C_c1 * R_g1 * R_c), -A / I_c, z, 1 / (C_c2 * R_c)],
        [z, z, z, z, z, A / C_c1, z, z, -A / C_c2],
        [z, z, z, -D_p / I_p, 1 / (C_a * R_p), z, z, -(R_p + R_g2) / (C_b * R_g2), 1 / (C_c2 * R_g2)],
        [z, z, z, z, z, 1 / (C_c1 * R_c), A / I_c, 1 / (C_b * R_g2), -(R_g2 + R_c) / (C_c2 * R_c)],
    ]
    system = compile_model()
    problems: list[str] = []
    dims = symbol_dimensions(system.graph, problems)
    units = _Propagation(system.graph, dims, problems).run()
    states = state_dimensions(system, units, dims)
    rows = [(s.name, states[s.symbol]) for s in system.states[:9]]
    entries = {(r, c): sympy.sympify(v) for r, row in enumerate(printed) for c, v in enumerate(row) if v != 0}
    flagged = check_matrix("A", entries, rows, rows, {**dims, **states}, per_time=True)
    assert problems == []
    assert [line.split(" = ")[0] for line in flagged] == ["A[V4, V4]", "A[V5, V5]"]


SHAFT_TF = """format = "ehspcs-bondgraph/1"
name = "shaft"
bonds = ["T0 -> jm", "jm -> J", "jm -> T", "T -> jp", "jp -> M", "jp -> F"]
[parameters]
J_m = { value = 0.01, unit = "kg*m^2" }
r = { value = 2, unit = "m" }
m = { value = 50, unit = "kg" }
[inputs]
tau = { unit = "N*m" }
F = { unit = "N" }
[elements]
T0 = { kind = "Se", input = "tau" }
jm = { kind = "1" }
J = { kind = "I", value = "J_m", state = "h" }
T = { kind = "TF", value = "1/r" }
jp = { kind = "1" }
M = { kind = "I", value = "m", state = "pm" }
F = { kind = "Se", input = "F" }
[outputs]
v = "f(M)"
"""


def test_a_unit_conflict_at_a_two_port_is_reported_once(tmp_path, capsys):
    """A TF of modulus 1/r (r in m) turning a torque into a torque-times-metre-squared effort where the
    piston's force is: the conflict is found from both of the TF's bonds but said once."""
    path = tmp_path / "shaft.toml"
    path.write_text(SHAFT_TF)
    assert main(["check", str(path)]) == 3  # problems found
    captured = capsys.readouterr()
    lines = captured.err.splitlines() + captured.out.splitlines()
    conflicts = [line for line in lines if "conflicts with" in line]
    assert len(conflicts) == 1 and "element 'T'" in conflicts[0], lines


TANK = """format = "ehspcs-bondgraph/1"
name = "tank"
bonds = ["Q -> tank", "tank -> C1", "tank -> R1"]
[parameters]
C = { value = 2e-12, unit = "m^3/Pa" }
R = { value = 1e10, unit = "Pa*s/m^3" }
[inputs]
Q_in = { unit = "m^3/s" }
[elements]
Q = { kind = "Sf", input = "Q_in" }
tank = { kind = "0" }
C1 = { kind = "C", value = "C", state = "V" }
R1 = { kind = "R", value = "R" }
[outputs]
p = "e(C1)"
"""


def test_an_input_in_the_wrong_unit_is_named_with_the_units_expected_and_given(tmp_path, capsys):
    """An effort input in m/s where volts are meant, a flow input in N: the input is named (not the storages
    its unit reaches), with the unit its source's bond has by the other elements; one line on stdout, exit 3 (a
    dimensional problem, as a parameter's wrong unit)."""
    cases = [
        (UNITS.replace('E = { unit = "V" }', 'E = { unit = "m/s" }'),
         "input 'E': unit 'm/s' [m*s^-1] given, V [kg*m^2*s^-3*A^-1] expected (the effort of its source 'E'"),
        (TANK.replace('unit = "m^3/s"', 'unit = "N"'),
         "input 'Q_in': unit 'N' [kg*m*s^-2] given, m^3/s [m^3*s^-1] expected (the flow of its source 'Q'"),
    ]
    for text, fragment in cases:
        path = tmp_path / "wrong_input.toml"
        path.write_text(text)
        assert main(["check", str(path)]) == 3
        captured = capsys.readouterr()
        lines = captured.out.strip().splitlines()
        assert captured.err == "" and len(lines) == 1 and fragment in lines[0], lines
        assert all(word not in lines[0] for word in ("'C1'", "'L1'", "'R1'", "A[", "B["))
    assert check_units(compile_text(TANK)) == []


def test_a_wrong_storage_beside_a_right_input_is_not_blamed_on_the_input():
    """The other elements disagree among themselves (a capacitance in henries, a TF modulus in metres): the
    input is not named, the problems stay where they are found (exit 3)."""
    problems = check_units(compile_text(UNITS.replace('unit = "F"', 'unit = "H"')))
    assert problems and all("input" not in p for p in problems)
    problems = check_units(compile_text(SHAFT_TF))
    assert any("conflicts with" in p for p in problems) and all("input" not in p for p in problems)
