"""Messages a tester found wrong or unclear: each is one line, exit 2, naming the file and the user's own name.

Oracles: Python's doubles (``float("1e-400")`` is 0.0 and ``float("1e-310")`` is subnormal, below
``sys.float_info.min``), so a value the user wrote must be refused as out of range, never as a 0 or an
overflowing matrix entry it turns into later.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from tests.test_value_range import _refusal  # exit 2, nothing on stdout, one line on stderr

REPO = Path(__file__).resolve().parents[1]
RLC = (REPO / "tests" / "data" / "textbook" / "rlc.toml").read_text()
BUILTIN = (REPO / "ehspcs_sym" / "data" / "ehspcs.toml").read_text()


def _rlc(tmp_path, capacitance: str) -> Path:
    path = tmp_path / "rlc.toml"
    path.write_text(RLC.replace('C = { value = 1e-3, unit = "F" }', f"C = {capacitance}"))
    return path


@pytest.mark.parametrize("capacitance, words", [
    ('{ value = 1e-400, unit = "F" }', "value 1e-400 underflows the double range"),
    ("1e-400", "value 1e-400 underflows the double range"),
    ('{ value = 1e-310, unit = "F" }', "value 1e-310 underflows the double range"),
    ("1e-310", "value 1e-310 underflows the double range"),
    ('{ value = 1e-310, unit = "pF" }', "value 1e-310 underflows the double range"),
    ('{ value = 1e-300, unit = "pF" }', "value 1e-300 pF is 1e-312 in SI, which underflows the double range"),
    ('{ value = 1e400, unit = "F" }', "value 1e400 overflows the double range"),  # said by the schema check
])
def test_a_file_value_outside_the_normal_double_range_names_the_file_and_parameter(tmp_path, capsys, capacitance, words):
    assert float("1e-400") == 0.0 and 0 < float("1e-310") < sys.float_info.min  # what float() makes of them
    path = _rlc(tmp_path, capacitance)
    line = _refusal(capsys, ["inspect", str(path)])
    named = (f"{path}: parameter 'C': {words}", f"{path}: parameters.C.value: {words}")  # the reader's, the schema's
    assert line.startswith(tuple(f"ehspcs-gen: error: {where}" for where in named)), line
    assert "got 0" not in line and "matrix entry" not in line


@pytest.mark.parametrize("assignment, words", [
    ("C=1e-400", "--set C: '1e-400' underflows the double range"),
    ("C=1e-310", "--set C: '1e-310' underflows the double range"),
    ("R=1e400", "--set R: '1e400' overflows the double range"),
])
def test_a_set_value_outside_the_normal_double_range_names_the_parameter(tmp_path, capsys, assignment, words):
    path = _rlc(tmp_path, '{ value = 1e-3, unit = "F" }')
    line = _refusal(capsys, ["inspect", str(path), "--set", assignment])
    assert line.startswith(f"ehspcs-gen: error: {words}"), line


def test_zero_and_the_smallest_normal_double_are_still_values(tmp_path, capsys):
    """0 is a value the model may write (B_m = 0 of the built-in model); 2.3e-308 is a normal double."""
    path = tmp_path / "m.toml"
    path.write_text(BUILTIN.replace('B_m  = { value = 0.0,', 'B_m  = { value = 2.3e-308,'))
    assert main(["inspect", str(path), "--json"]) == 0
    assert main(["inspect", "ehspcs", "--json", "--set", "B_m=0"]) == 0
    capsys.readouterr()


def test_a_component_expression_with_a_unit_is_one_line_in_the_users_names(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(BUILTIN.replace('type = "hydraulic_cylinder", A = "A"', 'type = "hydraulic_cylinder", A = "1256*mm"'))
    line = _refusal(capsys, ["inspect", str(path)])
    assert f"{path}: component 'cylinder': parameter A = '1256*mm': unknown name 'mm'" in line
    assert "'mm' is meant as a unit" in line and "cylinder_area" not in line


@pytest.mark.parametrize("order", ["0", "1", "2"])
def test_reduce_on_one_complex_pair_says_there_is_no_order_rather_than_advising_refused_ones(capsys, order):
    """The RLC's two states are one complex pair (R = 10 < 2 sqrt(L/C) = 44.7): no order keeps whole modes."""
    line = _refusal(capsys, ["analyse", str(REPO / "tests" / "data" / "textbook" / "rlc.toml"), "--reduce", order])
    assert "no smaller order" in line and "try" not in line and "between 1 and 1" not in line


def test_reduce_lists_the_orders_that_keep_whole_modes_and_keeps_two_zero_modes():
    """The paper model's |lambda|: 0, 0, 1.97, 3.75, 597, 6.2e4, a pair at 8.2e5, 2.8e6, 2.9e6 (FACTS.md):
    order 1 splits the zeros and 7 the pair; order 2 keeps exactly the two zero modes (it used to keep none:
    the geometric mean of 0 and 1.97 is 0)."""
    from ehspcs_sym.analysis.linear import AnalysisError, reduce_model
    from ehspcs_sym.analysis.operating_point import linearise_at

    numeric = linearise_at(None).numeric
    for order in (1, 7):
        with pytest.raises(AnalysisError, match=r"orders that keep whole modes: 2, 3, 4, 5, 6, 8, 9\Z"):
            reduce_model(numeric, order)
    reduced = reduce_model(numeric, 2)
    assert reduced.A.shape == (2, 2)
    assert np.allclose(np.linalg.eigvals(reduced.A), 0, atol=1e-9)


def test_analyse_of_a_static_model_names_the_file_and_gives_its_gains(tmp_path, capsys):
    """E across two resistors R = 2 in series: i = E / (2 R) = 0.25 E, u2 = E / 2 (a divider), D = the gains."""
    path = tmp_path / "divider.toml"
    path.write_text('format = "ehspcs-bondgraph/1"\nname = "divider"\nbonds = ["E -> j", "j -> R1", "j -> R2"]\n'
                    '[parameters]\nR = 2.0\n[inputs]\nE = {}\n[elements]\nE = { kind = "Se", input = "E" }\n'
                    'j = { kind = "1" }\nR1 = { kind = "R", value = "R" }\nR2 = { kind = "R", value = "R" }\n'
                    '[outputs]\ni = "f(R1)"\nu2 = "e(R2)"\n')
    line = _refusal(capsys, ["analyse", str(path)])
    assert line.startswith(f"ehspcs-gen: error: {path}: the model has no states")
    assert line.endswith("(E -> i: 0.25; E -> u2: 0.5)")


@pytest.mark.parametrize("bond, element, article", [
    ("L1 -> loop", "L1", "an I"), ("R1 -> loop", "R1", "an R"), ("C1 -> loop", "C1", "a C"),
])
def test_element_kinds_take_the_article_their_spoken_letter_takes(tmp_path, capsys, bond, element, article):
    path = tmp_path / "rlc.toml"
    path.write_text(RLC.replace(f'"loop -> {element}"', f'"{bond}"'))
    line = _refusal(capsys, ["inspect", str(path)])
    assert f"element {element!r}: the bond of {article} must point into it" in line


def test_with_article_covers_every_kind():
    from ehspcs_sym.graph import ElementKind
    from ehspcs_sym.model.checks import with_article

    spoken = {"Se": "an", "Sf": "an", "C": "a", "I": "an", "R": "an", "TF": "a", "GY": "a", "MTF": "an",
              "MGY": "an", "0": "a", "1": "a"}
    assert {kind.value: with_article(kind).split()[0] for kind in ElementKind} == spoken


def test_inspect_prints_a_structural_entry_that_is_0_at_the_values_as_0(capsys):
    """The built-in model's B_m = 0 (eq. (15) has no rotor damping): A[P2, P2] = -B_m/I_m is -0.0 in doubles."""
    assert main(["inspect"]) == 0
    out = capsys.readouterr().out
    assert "structurally non-zero entries" in out
    assert "  A[P2, P2] = -B_m/I_m = 0\n" in out
    assert not [line for line in out.splitlines() if line.endswith("= -0")]


def test_a_ramp_is_exactly_0_up_to_t0_on_a_float_grid():
    """On the grid t_k = k h with h = 3e-4 the sample of t0 = 0.0015 (k = 5) is 5 * 3e-4, just below 0.0015
    (k (t - t0) was a tiny negative number there).  The ramp is exactly 0 (not -0)
    at every sample up to t0's and positive after it."""
    from ehspcs_sym.simulate.signals import parse_signal

    h, t = 3e-4, np.arange(400) * 3e-4
    t0s = {k: float(repr(round(k * h, 12))) for k in range(1, 400)}
    below = [k for k, t0 in t0s.items() if t[k] < t0]
    assert 5 in below  # rounding puts t0's sample below t0
    for k in sorted(set(below[:20]) | set(range(1, 400, 13))):
        values = parse_signal(f"ramp({t0s[k]!r}, 3)").at(t, 1.0)
        assert (values[: k + 1] == 0).all() and not np.signbit(values[: k + 1]).any(), k
        assert (values[k + 1:] > 0).all() and values[-1] == pytest.approx(3 * (t[-1] - t0s[k]), rel=1e-12)


@pytest.mark.parametrize("signal, aliased", [
    ("sine(1, 7000)", True), ("sine(1, 5000)", True), ("sine(1, 4999)", False),
    ("chirp(1, 10, 6000)", True), ("chirp(1, 10, 4000)", False), ("step(0, 1)", False),
])
def test_an_input_above_the_nyquist_frequency_of_the_step_is_warned_in_one_line(capsys, caplog, signal, aliased):
    """h = 1e-4 s samples at 10 kHz: Nyquist is 5 kHz; a 7 kHz sine on it reads as a 3 kHz one."""
    rlc = str(REPO / "tests" / "data" / "textbook" / "rlc.toml")
    with caplog.at_level("WARNING"):
        assert main(["simulate", rlc, "--input", f"E={signal}", "--h", "1e-4", "--t-end", "0.002"]) == 0
    capsys.readouterr()
    warned = [r.getMessage() for r in caplog.records if "Nyquist" in r.getMessage()]
    if aliased:
        assert warned == [f"input E = {signal}: {signal.split('(')[0]} at {warned[0].split(' at ')[1].split(' is')[0]} "
                          "is at or above the Nyquist frequency 5000 Hz of the step 0.0001 s: it is aliased"]
    else:
        assert warned == []


def test_a_component_number_outside_the_double_range_is_named_by_the_component(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(BUILTIN.replace('type = "hydraulic_cylinder", A = "A"', 'type = "hydraulic_cylinder", A = 1e-400'))
    line = _refusal(capsys, ["inspect", str(path)])
    assert f"{path}: component 'cylinder': parameter A = 1e-400 underflows the double range" in line
    assert "cylinder_A" not in line


@pytest.mark.parametrize("value", ["1e-400", '"1e-400"', '"C*(1 - 1e-400)"'])
def test_an_element_literal_that_underflows_to_0_is_refused_as_written(tmp_path, capsys, value):
    """Python and TOML read 1e-400 as 0.0; the value was not a 0 the user wrote (C*(1 - 1e-400) is not C)."""
    path = tmp_path / "rlc.toml"
    path.write_text(RLC.replace('C1 = { kind = "C", value = "C"', f'C1 = {{ kind = "C", value = {value}'))
    line = _refusal(capsys, ["inspect", str(path)])
    assert f"{path}: element 'C1': value: number 1e-400 underflows the double range" in line


def test_the_aliasing_warning_reads_like_the_tools_other_warnings(tmp_path):
    """In a new process the line on stderr starts ``ehspcs-gen: warning:``, not with the logger's module name."""
    rlc = str(REPO / "tests" / "data" / "textbook" / "rlc.toml")
    done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", rlc, "--input", "E=sine(1, 7000)",
                           "--h", "1e-4", "--t-end", "0.002", "--csv", str(tmp_path / "out.csv")],
                          capture_output=True, text=True, cwd=tmp_path, env={**os.environ, "EHSPCS_CACHE": str(tmp_path / "c")})
    assert done.returncode == 0, done.stderr
    lines = done.stderr.splitlines()
    assert [line for line in lines if "Nyquist" in line] == [
        "ehspcs-gen: warning: input E = sine(1, 7000): sine at 7000 Hz is at or above the Nyquist frequency 5000 Hz "
        "of the step 0.0001 s: it is aliased"], lines


def test_a_zero_is_written_without_a_sign_in_json(capsys):
    """A[P2, P2] = -B_m/I_m is -0.0 in doubles at B_m = 0; the JSON says 0.0 (the text form already says 0)."""
    from ehspcs_sym.files import json_text
    assert json_text({"a": [-0.0, np.float64(-0.0), 0.0, -1e-300]}, indent=None)[0] == '{"a": [0.0, 0.0, 0.0, -1e-300]}\n'
    assert main(["inspect", "--json"]) == 0
    text = capsys.readouterr().out
    assert "-0.0," not in text and "-0.0\n" not in text and '"P2"' in text


def test_a_model_saved_with_a_byte_order_mark_reads_as_without_and_hashes_its_bytes(tmp_path, capsys):
    """A UTF-8 BOM (as editors on Windows write it) is accepted: the same graph and the same inspect output, while the
    content hash (which keys the generated code) stays the file's bytes, so the two files are two inputs."""
    import hashlib
    from dataclasses import replace

    from ehspcs_sym.codegen.digest import unchanged_output
    from ehspcs_sym.model.format import load_model
    from ehspcs_sym.two_ports import model_two_ports

    plain, marked = tmp_path / "plain.toml", tmp_path / "marked.toml"
    plain.write_text(BUILTIN, encoding="utf-8")
    marked.write_bytes(b"\xef\xbb\xbf" + BUILTIN.encode("utf-8"))
    with_mark, without = load_model(marked), load_model(plain)
    assert replace(with_mark, source=without.source) == without  # the content hash is not compared
    assert with_mark.content_hash == hashlib.sha256(marked.read_bytes()).hexdigest() != without.content_hash
    assert len(model_two_ports(marked)) == len(model_two_ports(plain)) == 3
    assert main(["inspect", str(plain)]) == 0
    said = capsys.readouterr().out
    assert main(["inspect", str(marked)]) == 0
    assert capsys.readouterr().out == said.replace("plain.toml", "marked.toml")
    out = tmp_path / "out"
    assert main(["generate", str(marked), "--out", str(out)]) == 0
    capsys.readouterr()
    assert unchanged_output(marked, {}, None, out) == out and unchanged_output(plain, {}, None, out) is None
    marked.write_bytes(b"\xef\xbb\xbf" + BUILTIN.replace('format = "', 'format = ', 1).encode("utf-8"))
    assert "(at line" in _refusal(capsys, ["inspect", str(marked)])  # positions still those an editor shows


@pytest.mark.parametrize("name, said", [
    ("ehspcs_rgi", "(did you mean 'ehspcs_rig'?) (built-in: ehspcs, ehspcs_rig)"),
    ("EHSPCS", "(did you mean 'ehspcs'?) (built-in: ehspcs, ehspcs_rig)"),
    ("zzz", "no built-in model of that name (built-in: ehspcs, ehspcs_rig)"),
])
def test_an_unknown_built_in_model_name_gets_a_did_you_mean(name, said, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    line = _refusal(capsys, ["inspect", name])
    assert line.startswith(f"ehspcs-gen: error: {name}: no such model file and no built-in model of that name")
    assert line.endswith(said)


def test_two_ambiguous_references_are_said_once_each_in_one_order(tmp_path):
    """A stage ``e(S)*f(S)`` of a transformer names two ambiguous ports: two lines, e before f, in every new
    process (the order came from a set, so it changed with the hash seed), and no line twice."""
    import subprocess
    import sys

    text = (Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text()
    text = text.replace('bonds = ["E -> loop", "loop -> R1", "loop -> L1", "loop -> C1"]',
                        'bonds = ["E -> loop", "loop -> R1", "loop -> L1", "loop -> T", "T -> j2", "j2 -> C1"]')
    text = text.replace('C1 = { kind = "C", value = "C", state = "charge" }',
                        'C1 = { kind = "C", value = "C", state = "charge" }\nT = { kind = "TF", value = "2" }\nj2 = { kind = "1" }')
    model = tmp_path / "tf.toml"
    model.write_text(text + '[stages]\nratio = "e(T)*f(T)"\n')
    seen = set()
    for seed in ("1", "2", "3", "4"):
        run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "check", str(model)], capture_output=True, text=True,
                             env={**os.environ, "PYTHONHASHSEED": seed})
        assert run.returncode == 2
        lines = run.stderr.splitlines()
        assert len(lines) == 2 and "e(T) is ambiguous" in lines[0] and "f(T) is ambiguous" in lines[1], run.stderr
        seen.add(run.stderr)
    assert len(seen) == 1


def test_an_error_never_prints_the_same_line_twice():
    from ehspcs_sym.errors import ModelError

    assert ModelError(["m.toml: a", "m.toml: b", "m.toml: a"]).lines() == ("m.toml: a", "m.toml: b")
