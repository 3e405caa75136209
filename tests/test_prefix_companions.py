"""Prefixes whose files would be another prefix's, and the wording of the prefix refusals.

A tester generated ``--prefix pap`` and ``--prefix pap_loop``: the second library's main header is ``pap_loop.h``
with the include guard ``pap_loop_h_``, exactly the first one's loop header, so a program including both lost one
silently (``unknown type name 'pap_loop_params'``); ``generate`` now refuses such a prefix in one line.  The
refusals' advice read "... of another prefix or prefix (--prefix)"; each now ends "choose another model name or
prefix (--prefix)".
"""

from __future__ import annotations

import pytest

from ehspcs_sym.cli import main


@pytest.mark.parametrize("prefix, words", [
    ("pap_loop", "its pap_loop.h and pap_loop.c are the names (and include guard) of the loop files of the prefix 'pap'"),
    ("pap_part2", "its pap_part2.c is the name of a part file of the prefix 'pap'"),
    ("pap_parts", "its pap_parts.h is the name (and include guard) of the header of the part files of the prefix 'pap'"),
    ("pap_casadi", "contains '_casadi', the namespace of the runtime or the CasADi C of another prefix"),
    ("_pap", "begins with an underscore, which C reserves to the compiler and its library"),
])
def test_refused_in_one_line_with_the_option(tmp_path, capsys, prefix, words):
    out = tmp_path / "out"
    assert main(["generate", "--out", str(out), "--prefix", prefix]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and words in err, err
    assert err.rstrip().endswith("; choose another model name or prefix (--prefix)"), err
    assert not out.exists()


@pytest.mark.parametrize("prefix", ["pap_looper", "loop", "pap_fmu", "pap_part"])
def test_names_that_are_nobody_s_companion_are_taken(tmp_path, prefix):
    assert main(["generate", "--out", str(tmp_path / "out"), "--prefix", prefix]) == 0
    assert (tmp_path / "out" / f"{prefix}.h").exists()
