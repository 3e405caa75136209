"""The translation units of a large model: ``<prefix>_part<k>.c`` and the internal header ``<prefix>_parts.h``.

A tester compiled ``nl300_part0.c`` (a 300-lump nonlinear line) with ``-Wmissing-prototypes``: "no previous
prototype for 'nl300_rhs_part0'" (and every other part function), since the parts' prototypes were only in
``nl300.c``, so a part and its caller could disagree undiagnosed.  They are now ``<prefix>_parts.h``, included
by every part file and by ``<prefix>.c``; every generated C file of the library compiles clean under the strict
flags below.  40 lumps is the smallest such line that splits (35 does not).
"""

from __future__ import annotations

import json
import re
import subprocess

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from tests.conftest import compile_text

STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-Wmissing-prototypes", "-Wstrict-prototypes",
          "-Wshadow", "-Wcast-qual", "-Wundef", "-Wdouble-promotion", "-Wformat=2", "-Wvla"]
LUMPS = 40


def nonlinear_line(lumps: int) -> str:
    """A line of ``lumps`` lumps, each with its own C, I, R, a cubic capacitance and a quadratic resistance."""
    bonds, elements = ['"Q -> z1"'], ['Q = { kind = "Sf", input = "Q_in" }']
    parameters = ["Cq = 1e-33", "kq = 1e13", "R_t = 1e9"]
    for k in range(1, lumps + 1):
        after = f"z{k + 1}" if k < lumps else "R_tank"
        bonds += [f'"z{k} -> C{k}"', f'"z{k} -> o{k}"', f'"o{k} -> I{k}"', f'"o{k} -> R{k}"', f'"o{k} -> {after}"']
        parameters += [f"Cp{k} = {1e-13 * (1 + 0.001 * k)!r}", f"Ip{k} = {5e6 * (1 + 0.002 * k)!r}",
                       f"Rp{k} = {1e8 * (1 + 0.003 * k)!r}"]
        elements += [f'z{k} = {{ kind = "0" }}',
                     f'C{k} = {{ kind = "C", effort = "V{k}/Cp{k} + V{k}**3/Cq", state = "V{k}" }}',
                     f'o{k} = {{ kind = "1" }}', f'I{k} = {{ kind = "I", value = "Ip{k}", state = "G{k}" }}',
                     f'R{k} = {{ kind = "R", effort = "Rp{k}*f(R{k}) + kq*f(R{k})*abs(f(R{k}))" }}']
    elements.append('R_tank = { kind = "R", value = "R_t" }')
    return "\n".join(['format = "ehspcs-bondgraph/1"', f'name = "nlline_{lumps}"', "bonds = [" + ", ".join(bonds) + "]",
                      "[parameters]", *parameters, "[inputs]", 'Q_in = { unit = "m^3/s" }', "[elements]", *elements,
                      "[outputs]", f'p_end = "e(z{lumps})"']) + "\n"


def test_every_file_of_a_split_library_compiles_under_the_strict_flags(tmp_path):
    files = render_library(compile_text(nonlinear_line(LUMPS)), CLibraryOptions("nl", "nl"))
    units = sorted(name for name in files if re.fullmatch(r"nl_part\d+\.c", name))
    assert units and "nl_parts.h" in files
    header = files["nl_parts.h"]
    for unit in units:
        assert '#include "nl_parts.h"' in files[unit]
        for name in re.findall(r"^void (nl_\w+_part\d+)\(", files[unit], re.M):
            assert re.search(rf"^void {name}\(.*\);$", header, re.M), name  # each part declared in the header
            assert not re.search(rf"^void {name}\(.*\);", files["nl.c"], re.M), name  # and only there
    assert '#include "nl_parts.h"' in files["nl.c"]
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    sources = sorted(name for name in files if name.endswith(".c"))
    for source in sources:
        result = subprocess.run(["cc", *STRICT, "-c", source], cwd=tmp_path, capture_output=True, text=True)
        assert result.returncode == 0, (source, result.stderr)
    result = subprocess.run(["cc", *STRICT, "-fPIC", "-shared", *sources, "-o", "libnl.so", "-lm"], cwd=tmp_path,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_generate_lists_the_part_header_and_refuses_the_prefix_that_would_write_it(tmp_path, capsys):
    model = tmp_path / "nl.toml"
    model.write_text(nonlinear_line(LUMPS))
    assert main(["generate", str(model), "--out", str(tmp_path / "out"), "--prefix", "nl"]) == 0
    listed = json.loads((tmp_path / "out" / "ehspcs-manifest.json").read_text())["files"]
    assert "nl_parts.h" in listed and "nl_part0.c" in listed
    capsys.readouterr()
    assert main(["generate", "--out", str(tmp_path / "other"), "--prefix", "nl_parts"]) == 2
    err = capsys.readouterr().err
    assert "its nl_parts.h is the name (and include guard) of the header of the part files of the prefix 'nl'" in err, err
