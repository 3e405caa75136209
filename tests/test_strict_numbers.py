"""Every number a user writes is read by one strict reader (ehspcs_sym/numbers.py): ASCII decimal only.

The oracles: Python's own ``float``/``int`` (which accept what is refused here, so each refusal below is a
value the old reading took silently) and ``unicodedata`` for the set of digits that are not ASCII.
"""

from __future__ import annotations

import sys
import unicodedata

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.errors import EhspcsError
from ehspcs_sym.numbers import read_count, read_number
from tests.test_bad_models import GOOD

RLC = GOOD.replace('value = "R"', 'value = "{value}"')


def test_every_non_ascii_decimal_digit_is_refused_though_float_reads_it():
    digits = [chr(c) for c in range(sys.maxunicode + 1) if unicodedata.decimal(chr(c), None) is not None and c > 127]
    assert len(digits) > 500
    for digit in digits:
        assert float(digit) == unicodedata.decimal(digit)
        with pytest.raises(EhspcsError):
            read_number(digit)
        with pytest.raises(EhspcsError):
            read_count(digit)


@pytest.mark.parametrize("text", ["1_5", "1_0.5", " 1", "1 ", "inf", "nan", "Infinity", "0x10", "1e400", "1e-400", "", "1.5.", "+", "e3"])
def test_what_float_reads_too_readily_is_refused(text):
    with pytest.raises(EhspcsError) as refused:
        read_number(text, "--t-end")
    assert "--t-end" in str(refused.value) and repr(text) in str(refused.value)


@pytest.mark.parametrize(("text", "value"), [("1.5", 1.5), ("-2e-3", -2e-3), (".5", 0.5), ("7.", 7.0), ("+3E2", 300.0), ("0", 0.0)])
def test_ascii_decimals_are_read_as_float_reads_them(text, value):
    assert read_number(text) == float(text) == value


@pytest.mark.parametrize("text", ["1_0", "-1", "+1", "1.0", " 1", "١٠"])
def test_counts_are_ascii_digits_only(text):
    with pytest.raises(EhspcsError):
        read_count(text)
    assert read_count("400") == 400


@pytest.fixture
def rlc(tmp_path):
    path = tmp_path / "rlc.toml"
    path.write_text(RLC.replace("{value}", "R"), encoding="utf-8")
    (tmp_path / "table.csv").write_text("t,value\n0,1\n0.001,1_0\n", encoding="utf-8")
    return path


CASES = [
    (["inspect", "--set", "R_w=٣"], "٣"),
    (["inspect", "--set", "R_w=１.５"], "１.５"),
    (["inspect", "--at", "x=1_0"], "1_0"),
    (["simulate", "--t-end", "０.０１"], "０.０１"),
    (["analyse", "--points", "1_0"], "1_0"),
    (["analyse", "--points", "١٠"], "١٠"),
    (["capability", "--u-max", "3_80"], "3_80"),
    (["sweep", "--grid", "R_w=1_5,2", "--out", "{tmp}/s.csv"], "1_5"),
    (["sweep", "--grid", "R_w=1:2:1_0", "--out", "{tmp}/s.csv"], "1_0"),
    (["sweep", "--sample", "3", "--dist", "R_w=uniform(1_0,2_0)", "--out", "{tmp}/s.csv"], "1_0"),
    (["sweep", "--sample", "2", "--dist", "R_w=uniform(1,2)", "--seed", "٧", "--out", "{tmp}/s.csv"], "٧"),
    (["sweep", "--sample", "３", "--dist", "R_w=uniform(1,2)", "--out", "{tmp}/s.csv"], "３"),
    (["simulate", "{rlc}", "--input", "E=1_0", "--t-end", "0.001"], "1_0"),
    (["simulate", "{rlc}", "--input", "E=step(0,1_0)", "--t-end", "0.001"], "1_0"),
    (["simulate", "{rlc}", "--input", "E=table({tmp}/table.csv)", "--t-end", "0.001"], "1_0"),
]


@pytest.mark.parametrize(("argv", "text"), CASES, ids=[" ".join(a[:3]) for a, _ in CASES])
def test_each_place_a_number_is_written_refuses_in_one_line(argv, text, rlc, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)).replace("{rlc}", str(rlc)) for a in argv]
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse refuses a bad option value
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err and text in err, err
    if "--input" in argv:
        assert "--input E" in err
    assert not (tmp_path / "s.csv").exists()


@pytest.mark.parametrize("value", ["1_0", "0x10", "0b11"])
def test_a_model_expression_literal_is_a_decimal(value, tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(RLC.replace("{value}", value), encoding="utf-8")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and repr(value) in err


@pytest.mark.parametrize("spec", ["lognormal(1000,1)", "lognormal(-1000,1)", "lognormal(0,100)", "uniform(-1e308,1e308)", "normal(1e308,1e307)"])
def test_a_distribution_whose_samples_are_not_finite_doubles_is_refused_before_sampling(spec, tmp_path, capsys):
    """The oracle: numpy's own draws at the extremes of its uniform generator, mapped by the distribution."""
    import numpy as np
    from scipy.special import ndtri

    kind, args = spec.split("(")
    a, b = (float(x) for x in args.rstrip(")").split(","))
    w = np.array([2.0**-53, 1 - 2.0**-53])
    with np.errstate(all="ignore"):
        drawn = a + (b - a) * w if kind == "uniform" else a + b * ndtri(w)
        drawn = np.exp(drawn) if kind == "lognormal" else drawn
    assert not np.all(np.isfinite(drawn) & (np.abs(drawn) >= np.finfo(float).tiny))
    code = main(["sweep", "--sample", "2", "--dist", f"R_w={spec}", "--out", str(tmp_path / "s.csv")])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and f"--dist 'R_w={spec}'" in err and "Warning" not in err, err
    assert not (tmp_path / "s.csv").exists()


def test_a_unit_exponent_in_non_ascii_digits_is_refused(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(RLC.replace("{value}", "R").replace("R = 10.0", 'R = { value = 10.0, unit = "V*s^٢" }'), encoding="utf-8")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'V*s^٢'" in err
