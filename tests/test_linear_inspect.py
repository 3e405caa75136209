"""``inspect`` by the linear fast path (ehspcs_sym/linear_inspect.py) against the general path it stands in for.

Oracle: the general path itself (the sympy equations, their law checks and
their Jacobians), run in the same process on the same model and options by
the CLI's own function with the fast path turned off.  The outputs (standard
output and warnings) must be the same bytes, and a refusal the same type and
words, for every form of ``inspect``, with and without ``--set``.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import ehspcs_sym.pipeline
import ehspcs_sym.statespace
from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym import cli
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.laws import constants_proved
from ehspcs_sym.linear_inspect import linear_inspect_output
from ehspcs_sym.pipeline import load_graph

ROOT = Path(__file__).parents[1]
FILES = sorted((ROOT / "tests" / "data" / "models").glob("*.toml")) + sorted((ROOT / "ehspcs_sym" / "data").glob("*.toml"))
FORMS = ((), ("--json",), ("--json", "--sparse"), ("--latex",))
IN_CLASS = {"ehspcs_eq15_plain.toml", "flow_source_line.toml"}  # the files of the fast path's class (the others have zero-valued R, leakage laws)
STEP_AT_REST = {"clutch_friction.toml", "coast_friction.toml", "coulomb_damper.toml", "gear_stop_friction.toml",
                "stop_friction_mass.toml", "two_mass_friction.toml"}
"""Files whose Coulomb friction ``F_c*sign(f)`` steps at rest: inspect refuses to linearise there (tests/test_law_kinks.py)."""


def _run(argv: list[str], fast: bool):
    """``(stdout, stderr lines)`` of ``inspect`` in this process, or ``(type, problems)`` of its refusal."""
    args = cli.build_parser().parse_args(["inspect", *argv])
    try:
        output = cli._inspect_output(args, cli._inspect_options(args), fast=fast)
    except EhspcsError as refusal:
        return type(refusal), refusal.problems
    return output.stdout, output.stderr


def _assert_same(argv: list[str]):
    general, fast = _run(argv, fast=False), _run(argv, fast=True)
    assert fast == general, argv
    return general


def _no_general_derivation(monkeypatch):
    """Make the general path's equations and Jacobians unusable: what still runs took the fast path."""
    def refuse(*_):
        raise AssertionError("the general path ran")

    monkeypatch.setattr(ehspcs_sym.pipeline, "derive_equations", refuse)
    monkeypatch.setattr(ehspcs_sym.statespace, "linearise", refuse)


@pytest.fixture(scope="module")
def lines(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lines")
    paths = []
    for lumps in (1, 4, 30):
        path = folder / f"line_{lumps}.toml"
        path.write_text(lumped_line_model(lumps))
        paths.append(path)
    return paths


CASES = [(p, f) for p in FILES for f in (FORMS if p.name in IN_CLASS else FORMS[1:2])]


@pytest.mark.parametrize(("path", "form"), CASES, ids=[f"{p.name}-{' '.join(f) or 'text'}" for p, f in CASES])
def test_every_model_file_prints_the_same_bytes(path, form):
    """Each file in every form the fast path could take (a file outside the class: once, to see it declines)."""
    output = _assert_same([str(path), *form])
    if path.name in STEP_AT_REST:
        assert output[0] is ehspcs_sym.statespace.NonSmoothError and "it steps there" in output[1][0]
    else:
        assert isinstance(output[0], str) and output[0]
    taken = linear_inspect_output(load_graph(path), cli._inspect_options(cli.build_parser().parse_args(["inspect", str(path), *form])))
    assert (taken is not None) == (path.name in IN_CLASS and bool(form))


def test_the_built_in_model_is_outside_the_class_and_unchanged():
    assert _assert_same(["--json"]) == _run(["--json"], fast=False)
    assert linear_inspect_output(load_graph(None), {"set": {}, "at": {}, "json": True, "latex": False, "sparse": False,
                                                    "two_ports": False, "energy": False}) is None


@pytest.mark.parametrize("form", FORMS, ids=["text", "json", "sparse", "latex"])
def test_lines_print_the_same_bytes_with_and_without_set(lines, form):
    for path in lines:
        for values in ([], ["--set", "R_l=2.5e8"], ["--set", "C_l=3e-12", "--set", "R_t=7"]):
            output = _assert_same([str(path), *form, *values])
            assert isinstance(output[0], str)


def test_the_fast_path_derives_no_sympy_equations(lines, monkeypatch):
    """Oracle for 'the fast path was taken': with the general derivation disabled the same bytes still come out."""
    expected = {(str(p), f): _run([str(p), *f], fast=False) for p in lines for f in FORMS[1:]}
    _no_general_derivation(monkeypatch)
    for (path, form), general in expected.items():
        assert _run([path, *form], fast=True) == general


@pytest.mark.parametrize("values", [["C_a=0"], ["R_p=-1"], ["A=0"], ["D_p=0"], ["C_a=5e-324"], ["I_c=1e-320"],
                                    ["R_p=1e-320"], ["A=1e-200"], ["C_k=1e-30", "I_m=1e30"], ["nonsense=1"]])
@pytest.mark.parametrize("form", FORMS[1:], ids=["json", "sparse", "latex"])
def test_refusals_and_edge_values_keep_their_words(values, form):
    plain = str(ROOT / "tests" / "data" / "models" / "ehspcs_eq15_plain.toml")
    _assert_same([plain, *form, *(a for v in values for a in ("--set", v))])


def test_values_not_proved_exactly_go_through_the_general_checks_and_agree():
    """C_a = 1e-305 (a normal double, but below the proof's margin of 2**-1000; a subnormal is refused as a value),
    D_p = 1e10: the exact proof declines, the 60-digit checks pass it, the matrices refuse -D_p/C_a = -1e315."""
    plain = ROOT / "tests" / "data" / "models" / "ehspcs_eq15_plain.toml"
    graph = load_graph(plain, {"C_a": 1e-305, "D_p": 1e10})
    assert not constants_proved(graph, graph.parameter_values)
    refusal = _assert_same([str(plain), "--json", "--set", "C_a=1e-305", "--set", "D_p=1e10"])
    assert refusal[0] is not str and "matrix entry A[P3, V2] = -1.0e+315 overflows the double range" in refusal[1][0]


@pytest.mark.parametrize("extra", [["--at", "P1=0"], ["--at", "P1=1.5"], ["--energy"], ["--two-ports"]])
def test_options_the_fast_path_does_not_take_are_the_general_paths(extra, monkeypatch):
    plain = str(ROOT / "tests" / "data" / "models" / "ehspcs_eq15_plain.toml")
    general = _run([plain, "--json", *extra], fast=False)
    assert isinstance(general[0], str) and general[0]
    assert _run([plain, "--json", *extra], fast=True) == general
    if extra != ["--two-ports"]:  # (the two-port matrices are derived elsewhere)
        _no_general_derivation(monkeypatch)
        with pytest.raises(AssertionError, match="the general path ran"):
            _run([plain, "--json", *extra], fast=True)
