"""Values beyond the double range are refused in one line naming the file and the element or entry, and a
``state_order`` lists the states the derived system has (a storage merged away has none).

The oracle for the range is Python's own doubles: ``1e200 ** 2`` is ``inf`` and ``(1e-120) ** 3`` is ``0.0``,
while the exact values (1e400, 1e-360) are neither; the refusal must say which happened, never print ``inf``.
"""

from __future__ import annotations

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.statespace import linearise

RC = """\
format = "ehspcs-bondgraph/1"
name = "rc"
bonds = ["E -> r", "r -> R1", "r -> C1"{bonds}]
{top}
[parameters]
R = {{ value = {R}, unit = "ohm" }}
C = {{ value = {C}, unit = "F" }}
[inputs]
E = {{ unit = "V" }}
[elements]
E = {{ kind = "Se", input = "E" }}
r = {{ kind = "1" }}
R1 = {{ kind = "R", value = "{resistance}" }}
C1 = {{ kind = "C", value = "{capacitance}", state = "q1" }}
{extra}
[outputs]
u = "e(C1)"
"""


def _model(tmp_path, R="10.0", C="1e-3", resistance="R", capacitance="C", bonds="", top="", extra=""):
    path = tmp_path / "range.toml"
    path.write_text(RC.format(R=R, C=C, resistance=resistance, capacitance=capacitance, bonds=bonds, top=top, extra=extra))
    return path


def _refusal(capsys, args) -> str:
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and "Traceback" not in err, (code, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


COMMANDS = (["inspect"], ["inspect", "--json"], ["analyse"], ["sensitivity", "--wrt", "R"],
            ["simulate", "--input", "E=step(0,1)", "--t-end", "0.01"])


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c[:2]))
def test_a_value_that_overflows_says_so_and_prints_no_inf(tmp_path, capsys, command):
    assert 1e200 * 1e200 == float("inf")
    path = _model(tmp_path, R="1e200", resistance="R*R")
    line = _refusal(capsys, [command[0], str(path), *command[1:]])
    assert f"{path}: element 'R1': value R**2 = 1.0e+400 overflows the double range" in line
    assert "inf" not in line.replace("1.8e308", "")


@pytest.mark.parametrize("command", COMMANDS[:3], ids=lambda c: " ".join(c[:2]))
def test_a_value_that_underflows_is_not_called_a_zero_the_user_wrote(tmp_path, capsys, command):
    assert 1e-120 * 1e-120 * 1e-120 == 0.0
    path = _model(tmp_path, C="1e-120", capacitance="C**3")
    line = _refusal(capsys, [command[0], str(path), *command[1:]])
    assert "element 'C1': value C**3 = 1.0e-360 underflows to 0 in double precision" in line
    assert "got 0" not in line


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c[:2]))
def test_matrix_entries_beyond_the_double_range_name_the_file_and_the_entry(tmp_path, capsys, command):
    """dq1/dt = (E - q1/C)/R: A[q1, q1] = -1/(R C).  R C = 1e-400 overflows it; R C = 1e400 underflows it to a 0
    in doubles (1/inf), which would make the mode an integrator (eigenvalue 0 instead of -1e-400)."""
    for R, C, words in (("1e-200", "1e-200", "= -1.0e+400 overflows the double range"),
                        ("1e200", "1e200", "= -1.0e-400 underflows to 0 in double precision")):
        assert float(R) * float(C) in (0.0, float("inf"))  # (doubles: 1e-400 -> 0, 1e400 -> inf)
        path = _model(tmp_path, R=R, C=C)
        line = _refusal(capsys, [command[0], str(path), *command[1:]])
        assert f"{path}: matrix entry A[q1, q1] {words}" in line, line


def test_an_entry_that_is_zero_at_the_values_is_still_a_zero(tmp_path):
    """R1 - R2 with R1 = R2 is an exact 0 (sympy says so): not refused as an underflow."""
    path = _model(tmp_path, resistance="R", extra='[integrators]\nz = "(R - R)*f(R1)/R + f(R1)"')
    system = compile_model(path)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    assert numeric.A.shape == (2, 2)


PARALLEL = {"bonds": ', "r -> n", "n -> C2"', "extra": 'n = { kind = "0" }\nC2 = { kind = "C", value = "C", state = "q2" }'}


def _parallel(tmp_path, order):
    """E - R - (C1 || C2): C2 takes derivative causality and is merged into C1 (one state, 2C)."""
    text = RC.format(R="10.0", C="1e-3", resistance="R", capacitance="C", bonds=PARALLEL["bonds"],
                     top=f"state_order = {order}" if order else "", extra=PARALLEL["extra"])
    text = text.replace('bonds = ["E -> r", "r -> R1", "r -> C1", "r -> n", "n -> C2"]',
                        'bonds = ["E -> r", "r -> R1", "r -> n", "n -> C1", "n -> C2"]')
    path = tmp_path / f"parallel{len(order)}.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("order", ['["q1"]', '["q2", "q1"]'])
def test_state_order_may_leave_out_a_storage_merged_away(tmp_path, order):
    plain = compile_model(_parallel(tmp_path, ""))
    ordered = compile_model(_parallel(tmp_path, order))
    assert [s.name for s in ordered.states] == [s.name for s in plain.states] == ["q1"]
    values = plain.graph.parameter_values
    A = linearise(ordered).numeric(values).A
    assert np.allclose(A, [[-1 / (10.0 * 2e-3)]], rtol=1e-15)  # one C of 2C through R: -1/(2RC)


def test_state_order_must_still_list_every_state_that_remains(tmp_path, capsys):
    path = _parallel(tmp_path, '["q2"]')
    line = _refusal(capsys, ["inspect", str(path)])
    assert line == (f"ehspcs-gen: error: {path}: state_order: must list every state once (missing: q1); "
                    "'q2' of C2 is not a state: merged away (derivative causality)")
    path = _parallel(tmp_path, '["q1", "q1"]')
    assert "state_order: must list every state once (repeated: q1)" in _refusal(capsys, ["inspect", str(path)])
