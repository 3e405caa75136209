"""``ehspcs-gen inspect``: the readable default, the JSON contract, LaTeX, and bad flags."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from ehspcs_sym.cli import main
from tests.entry_points import console_command


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_contract_on_the_default_model(capsys):
    code, out, _ = run(capsys, "inspect", "--json")
    assert code == 0
    data = json.loads(out)
    assert [s["name"] for s in data["states"]] == ["P1", "P2", "V1", "P3", "V2", "V3", "P4", "V4", "V5", "x"]
    assert data["states"][0] == {"name": "P1", "element": "motor_L", "kind": "I"}
    assert data["states"][-1] == {"name": "x", "element": None, "kind": "integrator"}
    assert data["inputs"] == ["U", "F"] and data["outputs"] == ["v", "x"]
    assert data["parameters"]["R_g1"] == 9.17e6
    A, B, C, D = (np.array(data[k]) for k in "ABCD")
    assert A.shape == (10, 10) and B.shape == (10, 2) and C.shape == (2, 10) and D.shape == (2, 2)
    assert A[0, 0] == pytest.approx(-1.5 / 0.0025)
    assert data["symbolic"]["A"][0][0] == "-R_w/I_w"
    assert data["symbolic"]["B"][6][1] == "-1"
    assert data["merged"] == [] and data["algebraic_loops"] == []


def test_sparse_json_lists_only_non_zeros(capsys):
    _, dense_out, _ = run(capsys, "inspect", "--json")
    _, sparse_out, _ = run(capsys, "inspect", "--json", "--sparse")
    dense, sparse = json.loads(dense_out), json.loads(sparse_out)
    for name in "ABCD":
        matrix = sparse[name]
        assert set(matrix) == {"shape", "row", "col", "val"}
        rebuilt = np.zeros(matrix["shape"])
        rebuilt[matrix["row"], matrix["col"]] = matrix["val"]
        assert np.array_equal(rebuilt, np.array(dense[name]))
        symbolic = sparse["symbolic"][name]
        assert (symbolic["row"], symbolic["col"]) == (matrix["row"], matrix["col"])  # one structural pattern
        assert len(symbolic["val"]) >= np.count_nonzero(rebuilt)  # B_m/I_m is structural, zero by default
        assert all(isinstance(v, str) for v in symbolic["val"])
    assert sparse["symbolic"]["A"]["val"][0] == "-R_w/I_w"


def test_set_and_at_reach_the_matrices(capsys):
    _, out, _ = run(capsys, "inspect", "--json", "--set", "R_w=3", "--at", "U=10")
    data = json.loads(out)
    assert data["parameters"]["R_w"] == 3.0
    assert data["A"][0][0] == pytest.approx(-3 / 0.0025)
    assert data["operating_point"] == {"U": 10.0}


def test_readable_default_and_latex(capsys):
    code, out, _ = run(capsys, "inspect")
    assert code == 0
    assert "dP1/dt = U - P1*R_w/I_w - P2*m/I_m" in out
    assert "A[V3, V3] = -1/(C_c1*R_g1) - 1/(C_c1*R_c)" in out
    code, out, _ = run(capsys, "inspect", "--latex")
    assert code == 0 and out.startswith("A = \\begin{bmatrix}") and "\\frac{R_{w}}{I_{w}}" in out


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["inspect", "--set", "R_w"], "expected NAME=VALUE"),
        (["inspect", "--set", "R_w=abc"], "expected NAME=VALUE"),
        (["inspect", "--set", "R_w=nan"], "expected NAME=VALUE"),
        (["inspect", "--set", "nope=1"], "--set nope: not a parameter"),
        (["inspect", "--set", "C_k=0"], "parameter 'C_k' (compliant_shaft 'shaft': torsional compliance) must be positive"),
        (["inspect", "--at", "nope=1"], "--at nope: not a state or input"),
        (["inspect", "missing.toml"], "missing.toml: cannot read model file"),
        (["inspect", "--sparse"], "--sparse needs --json"),
        (["inspect", "--json", "--latex"], "not allowed with argument"),
        (["frobnicate"], "invalid choice"),
    ],
)
def test_bad_flags_exit_2_with_one_line(capsys, argv, fragment):
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and fragment in err


def test_console_script_reports_errors_without_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('format = "ehspcs-bondgraph/1"\nname = "x"\nbonds = [')
    result = subprocess.run([*console_command("ehspcs-gen"), "inspect", str(bad)], capture_output=True, text=True)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    result = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", "--json"], capture_output=True, text=True)
    assert result.returncode == 0 and json.loads(result.stdout)["model"] == "ehspcs"


# ---------------------------------------------------------------- exit codes, strict numbers, options that do not apply


def usage(capsys, *argv):
    """Exit code, stdout and stderr of a run that may end in argparse's own SystemExit."""
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["inspect", "--set", "R_w=1_5"], "expected NAME=VALUE"),  # float() would read 15
        (["inspect", "--set", "R_w= 1.5e400"], "--set R_w: '1.5e400' overflows the double range"),
        (["inspect", "--set", "R_w=0x10"], "expected NAME=VALUE"),
        (["inspect", "--at", "U=infinity"], "expected NAME=VALUE"),
        (["simulate", "--load", "1_000"], "expected a decimal number"),
        (["simulate", "--t-end", "nan"], "expected a decimal number"),
        (["simulate", "--h", "1e-300"], "over the limit of 2 GiB"),
        (["simulate", "--h", "1e-9"], "over the limit of 2 GiB"),
        (["simulate", "--t-end", "1e9"], "over the limit of 2 GiB"),
        (["energy", "--t-end", "1e9"], "over the limit of 2 GiB"),
        (["simulate", "--scenario", "stpe"], "did you mean 'step'?"),
        (["inspect", "--set", "R_ww=1"], "did you mean 'R_w'?"),
        (["inspect", "--at", "P11=1"], "did you mean 'P1'?"),
        (["generate", "--check", "--force"], "--force does not apply with --check"),
        (["inspect", "--two-ports", "--json"], "--json does not apply with --two-ports"),
        (["inspect", "--energy", "--at", "U=1"], "--at does not apply with --energy"),
        (["simulate", "--set", "C_c1=1e-300"], "at t = 0 s"),
    ],
)
def test_bad_numbers_and_inapplicable_options_exit_2_with_one_line(capsys, argv, fragment):
    code, out, err = usage(capsys, *argv)
    assert code == 2 and out == "", err
    assert len(err.strip().splitlines()) == 1 and fragment in err, err


NO_LOAD = """
format = "ehspcs-bondgraph/1"
name = "no_load"
bonds = ["E -> j", "j -> R", "j -> M"]
[parameters]
R = 2.0
m = 1.0
[inputs]
U = { unit = "N" }
[elements]
E = { kind = "Se", input = "U" }
j = { kind = "1" }
R = { kind = "R", value = "R" }
M = { kind = "I", value = "m", state = "p" }
[integrators]
x = "f(M)"
[outputs]
v = "f(M)"
x = "x"
"""


def test_load_is_refused_on_a_model_without_a_load_input(tmp_path, capsys):
    """A force-driven mass: input U, outputs x and v, but no load input F that --load could drive."""
    model = tmp_path / "noload.toml"
    model.write_text(NO_LOAD)
    for extra in (["--load", "100"], ["--scenario", "hold"]):
        code, out, err = usage(capsys, "simulate", str(model), "--t-end", "0.01", *extra)
        assert code == 2 and "does not apply: the model has no load input F" in err, err


def test_check_exit_codes_and_every_problem_on_its_own_line(tmp_path, capsys):
    from tests.test_check import UNITS

    assert usage(capsys, "check")[0] == 0
    bad = tmp_path / "bad_unit.toml"
    bad.write_text(UNITS.replace('unit = "F"', 'unit = "H"'))
    code, out, _ = usage(capsys, "check", str(bad))
    assert code == 3 and len(out.strip().splitlines()) >= 2
    broken = tmp_path / "broken.toml"
    broken.write_text('format = "ehspcs-bondgraph/1"\nname = "x"\nbonds = [')
    assert usage(capsys, "check", str(broken))[0] == 2


def test_several_problems_are_each_printed(capsys):
    code, _, err = usage(capsys, "inspect", "--set", "nope=1", "--set", "alsonot=2")
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 2 and "and 1 more" not in err
    assert "--set nope" in lines[0] and "--set alsonot" in lines[1]


def test_version_and_help_give_every_default(capsys):
    import ehspcs_sym

    code, out, _ = usage(capsys, "--version")
    assert code == 0 and out.strip() == f"ehspcs-gen {ehspcs_sym.__version__}"
    code, out, _ = usage(capsys, "simulate", "--help")
    text = " ".join(out.split())
    for default in ("(default: step)", "(default: smc)", "(default: 380.0)", "(default: auto)", "(default: 1e-4)", "(default: 2)"):
        assert default in text, default
    code, out, _ = usage(capsys, "report", "--help")
    assert "(default: report)" in " ".join(out.split())


def test_json_never_holds_nan_or_infinity():
    from ehspcs_sym.files import json_text

    text, warnings = json_text({"ok": 1.5, "bad": [float("nan"), 2.0, float("-inf")], "deep": {"x": np.float64("inf")}})
    assert json.loads(text) == {"ok": 1.5, "bad": [None, 2.0, None], "deep": {"x": None}}
    assert "NaN" not in text and "Infinity" not in text
    assert warnings == ["bad[0] is nan; written as null", "bad[2] is -inf; written as null", "deep.x is inf; written as null"]


def test_options_are_not_abbreviated(tmp_path):
    """``simulate --out F`` would be read as ``--outputs F`` by argparse's prefix matching: it is refused instead."""
    done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", "--out", str(tmp_path / "x.csv")],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "unrecognized arguments: --out" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "x.csv").exists()


@pytest.mark.parametrize("extra", [["--t-end", "1e-5"], ["--t-end", "1.5e-4"], ["--h", "3e-4"]])
def test_a_run_ends_at_the_time_asked_or_is_refused(extra, capsys):
    """A run is a whole number of samples: --t-end 1.5e-4 at h = 1e-4 would end at 2e-4 s, --h 3e-4 at 2 s at 2.0001 s."""
    assert main(["simulate", *extra]) == 2
    err = capsys.readouterr().err
    assert "must be a whole number (at least 1) of samples" in err and len(err.strip().splitlines()) == 1


def test_a_sensitivity_parameter_given_twice_is_refused(capsys):
    assert main(["sensitivity", "--wrt", "R_w,R_w"]) == 2
    assert "--wrt R_w: given twice" in capsys.readouterr().err
