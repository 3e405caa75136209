"""The reserved-name policy of generated C (ehspcs_sym/codegen/names.py), against the compiler itself."""

from __future__ import annotations

import re
import subprocess
import textwrap

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.codegen.c_library import CLibraryOptions, check_identifiers, render_library
from ehspcs_sym.codegen.fmu import fmi_headers
from ehspcs_sym.codegen.names import parameter_name_problem
from ehspcs_sym.errors import CodegenError
from tests.conftest import compile_text

HEADERS = ["math.h", "stddef.h", "float.h", "string.h", "stdio.h", "errno.h", "fmi2Functions.h"]

RLC_WITH = """
format = "ehspcs-bondgraph/1"
name = "named"
bonds = ["E -> j", "j -> R1", "j -> L1", "j -> C1"]
[parameters]
{name} = 10.0
L = 0.5
C = 1e-3
[inputs]
E = {{ unit = "V" }}
[elements]
E  = {{ kind = "Se", input = "E" }}
j  = {{ kind = "1" }}
R1 = {{ kind = "R", value = "{name}" }}
L1 = {{ kind = "I", value = "L", state = "p_L" }}
C1 = {{ kind = "C", value = "C", state = "q_C" }}
"""


def compiler_macros(tmp_path) -> set[str]:
    """Every macro gcc defines in GNU mode with the headers generated C (and errno) include."""
    source = tmp_path / "headers.c"
    source.write_text("".join(f"#include <{h}>\n" for h in HEADERS))
    command = ["cc", "-std=gnu99", "-D_GNU_SOURCE", "-I", str(fmi_headers()), "-dM", "-E", str(source)]
    output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return {m.group(1) for m in re.finditer(r"^#define (\w+)", output, re.M)}


def test_every_macro_the_compiler_defines_is_refused_as_a_parameter(tmp_path):
    """The oracle is this machine's compiler, not the list in names.py."""
    macros = compiler_macros(tmp_path)
    assert {"FP_ILOGB0", "M_PI", "HUGE_VAL", "INFINITY", "EDOM", "ERANGE", "unix", "linux"} <= macros
    accepted = sorted(m for m in macros if parameter_name_problem(m) is None)
    assert accepted == []


@pytest.mark.parametrize("name", ["FP_ILOGB0", "M_PI", "HUGE_VAL", "INFINITY", "EDOM", "unix", "linux", "errno", "_R", "fmi2True"])
def test_reserved_parameter_names_are_refused_in_one_line(name, tmp_path, capsys):
    model = tmp_path / "named.toml"
    model.write_text(RLC_WITH.format(name=name))
    assert main(["generate", str(model), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"parameter {name!r}" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_ordinary_names_near_reserved_ones_compile(tmp_path):
    """M_P, EI, FP, Unix: not macros, so accepted, and the library compiles strictly with them."""
    for name in ("M_P", "EI", "FP", "Unix", "linux_R"):
        system = compile_text(RLC_WITH.format(name=name))
        files = render_library(system, CLibraryOptions("named", "test"))
        for file, text in files.items():
            (tmp_path / file).write_text(text)
        c_files = sorted(f for f in files if f.endswith(".c"))
        result = subprocess.run(["cc", "-std=gnu99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-c", *c_files], cwd=tmp_path, capture_output=True, text=True)
        assert result.returncode == 0, (name, result.stderr)


@pytest.mark.parametrize("prefix", ["M", "FP", "E", "unix", "linux", "NAN", "INT"])
def test_prefixes_that_look_like_macros_still_compile_in_gnu_mode(prefix, tmp_path):
    """Every generated identifier is <prefix>_<fixed name>, so even these prefixes are safe."""
    system = compile_text(RLC_WITH.format(name="R"))
    check_identifiers(system, prefix)
    files = render_library(system, CLibraryOptions(prefix, "test"))
    for file, text in files.items():
        (tmp_path / file).write_text(text)
    c_files = sorted(f for f in files if f.endswith(".c"))
    result = subprocess.run(["cc", "-std=gnu99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-I.", "-c", *c_files], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


@pytest.mark.parametrize("prefix", ["math", "stddef", "fmi2Functions", "FMI2FUNCTIONTYPES", "Math", "features", "plant_rt", "a_casadi", "_p"])
def test_prefixes_that_would_shadow_or_collide_are_refused(prefix):
    system = compile_text(RLC_WITH.format(name="R"))
    with pytest.raises(CodegenError) as refused:
        check_identifiers(system, prefix)
    assert len(str(refused.value).splitlines()) == 1


def test_header_guards_spell_the_prefix_exactly():
    system = compile_text(RLC_WITH.format(name="R"))
    lower, upper = (render_library(system, CLibraryOptions(p, "test")) for p in ("rlc", "RLC"))
    guards = lambda files: {m for text in files.values() for m in re.findall(r"#ifndef (\w+_h_)", text)}
    assert "rlc_h_" in guards(lower) and "RLC_h_" in guards(upper)
    assert not guards(lower) & guards(upper)


PREFIX_CANDIDATES = ["x__y", "a_", "rlc__series", "rlc_", "a_b", "ab", "A1", "a1_b2_c3", "x___y", "a__", "null", "jac", "hess", "Z"]


@pytest.mark.parametrize("prefix", PREFIX_CANDIDATES)
def test_a_prefix_is_accepted_exactly_when_casadi_accepts_its_function_names(prefix):
    """The oracle is casadi.Function.check_name on the names render_casadi gives its functions."""
    import casadi

    from ehspcs_sym.codegen.names import prefix_problem

    casadi_ok = all(casadi.Function.check_name(f"{prefix}_casadi_{q}") for q in ("rhs", "outputs", "jacobian_x"))
    assert (prefix_problem(prefix, (prefix,)) is None) == casadi_ok


@pytest.mark.parametrize(("argv_tail", "model_name"), [
    (["--prefix", "x__y"], "named"), (["--prefix", "a_"], "named"), ([], "rlc__series"), ([], "rlc_"),
])
@pytest.mark.parametrize("command", ["generate", "fmu"])
def test_prefixes_casadi_refuses_are_refused_in_one_line(command, argv_tail, model_name, tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(RLC_WITH.format(name="R").replace('name = "named"', f'name = "{model_name}"'))
    out = tmp_path / "out"
    assert main([command, str(model), "--out", str(out), *argv_tail]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err and "CasADi" in err
    assert not out.exists()


def test_simulate_refuses_a_model_name_casadi_refuses(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(RLC_WITH.format(name="R").replace('name = "named"', 'name = "rlc__series"'))
    assert main(["simulate", str(model), "--t-end", "0.001", "--csv", str(tmp_path / "r.csv")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "rlc__series" in err
    assert not (tmp_path / "r.csv").exists()


def test_every_macro_the_generated_casadi_header_defines_is_refused_as_a_parameter(tmp_path):
    """The oracle is the header the installed CasADi writes, read for every #define outside the function names."""
    import casadi

    x = casadi.SX.sym("x", 2)
    generator = casadi.CodeGenerator("probe_casadi.c", {"with_header": True})
    generator.add(casadi.Function("probe_casadi_rhs", [x], [x * 2]))
    generator.generate(str(tmp_path) + "/")
    header = (tmp_path / "probe_casadi.h").read_text()
    macros = {m for m in re.findall(r"^\s*#\s*define\s+(\w+)", header, re.M) if not m.startswith("probe_casadi_")}
    assert {"casadi_real", "casadi_int"} <= macros
    assert sorted(m for m in macros if parameter_name_problem(m) is None) == []


@pytest.mark.parametrize("name", ["casadi_real", "casadi_int"])
def test_casadi_header_macros_are_refused_in_one_line(name, tmp_path, capsys):
    model = tmp_path / "named.toml"
    model.write_text(RLC_WITH.format(name=name))
    assert main(["generate", str(model), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"parameter {name!r}" in err and "CasADi" in err


def _header_names(prefix: str) -> set[str]:
    """The ``<name>`` of every ``<prefix>_<name>`` identifier in the generated headers of a linear and a nonlinear model."""
    from tests.test_textbook import ORIFICE

    names = set()
    for text in (RLC_WITH.format(name="R"), ORIFICE):
        files = render_library(compile_text(text), CLibraryOptions(prefix, "test"))
        for header in (t for f, t in files.items() if f.endswith(".h")):
            names |= {m[len(prefix) + 1:] for m in re.findall(rf"\b{prefix}_\w+", header)}
    return names


def test_no_two_accepted_prefixes_share_a_header_identifier_except_p_and_p_loop():
    """Prefix P writes P_<a>; prefix Q = P_<s> writes Q_<b>: they clash when a = s_b.  Every such Q must be refused,
    but P_loop (documented: its files are P's loop files); P_closed was accepted (P_closed_loop: P's closed-loop
    function, P_closed's loop type)."""
    from ehspcs_sym.codegen.c_library import header_stems
    from ehspcs_sym.codegen.names import prefix_problem

    prefix = "rlc"
    names = _header_names(prefix)
    assert {"closed_loop", "loop", "params", "rhs"} <= names
    clashing = set()
    for name in names:
        parts = name.split("_")
        for k in range(1, len(parts)):
            other = f"{prefix}_{'_'.join(parts[:k])}"
            if "_".join(parts[k:]) in names and prefix_problem(other, header_stems(other)) is None:
                clashing.add(other)
    assert clashing == {"rlc_loop"}


@pytest.mark.parametrize("command", ["generate", "fmu"])
def test_a_prefix_ending_in_closed_is_refused_in_one_line(command, tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(RLC_WITH.format(name="R"))
    out = tmp_path / ("out.fmu" if command == "fmu" else "out")
    assert main([command, str(model), "--out", str(out), "--prefix", "named_closed"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'_closed'" in err and "named_closed_loop" in err
    assert not out.exists()
    assert main(["generate", str(model), "--out", str(tmp_path / "near"), "--prefix", "named_closed_x"]) == 0


CANDIDATES = """new this delete template operator private public protected namespace virtual using typename throw
    try catch mutable explicit friend nullptr export decltype noexcept concept requires co_await co_return co_yield
    char8_t char16_t char32_t wchar_t const_cast dynamic_cast reinterpret_cast static_cast typeid consteval
    constinit alignas alignof asm static_assert thread_local constexpr typeof typeof_unqual class bool true false
    and and_eq bitand bitor compl not not_eq or or_eq xor xor_eq final override import module news thisone
    newton operators templates typed""".split()
"""Words a C++ or GNU C compiler may take as keywords (and some near them that are not)."""


def _compiles(compiler: list[str], name: str, tmp_path, suffix: str) -> bool:
    source = tmp_path / f"field_{name}{suffix}"
    source.write_text(f"#include <iso646.h>\nstruct fields {{ double {name}; }};\nint main(void) {{ return 0; }}\n")
    done = subprocess.run([*compiler, "-fsyntax-only", str(source)], capture_output=True, text=True)
    return done.returncode == 0


@pytest.mark.parametrize("compiler, suffix", [(["c++", "-std=c++20"], ".cpp"), (["cc", "-std=gnu17"], ".c"),
                                              (["cc", "-std=gnu99"], ".c")])
def test_every_name_a_cpp_or_gnu_compiler_refuses_as_a_field_is_refused(compiler, suffix, tmp_path):
    """The headers are ``extern "C"`` for C++, and an FMU's sources may be rebuilt in gcc's default (GNU) mode:
    ``new``, ``this``, ``typeof``, ``asm`` were taken as parameters and the header did not compile there.  The
    oracle is the compiler: each candidate it does not take as a struct field must be refused by the model's
    name check (and the ones it takes are not all refused: ``final``, ``news``)."""
    from ehspcs_sym.model.checks import check_name

    refused_by_compiler = [name for name in CANDIDATES if not _compiles(compiler, name, tmp_path, suffix)]
    assert "new" in refused_by_compiler or suffix == ".c"
    missed = [name for name in refused_by_compiler if check_name(name, "parameter") is None]
    assert not missed, missed
    assert check_name("final", "parameter") is None and check_name("news", "parameter") is None


def test_a_cpp_keyword_parameter_is_refused_in_one_line(tmp_path, capsys):
    model = tmp_path / "named.toml"
    model.write_text(RLC_WITH.format(name="new"))
    assert main(["generate", str(model), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "'new' is a C, C++ or Python keyword" in err, err
    assert not (tmp_path / "out").exists()


def test_a_refused_element_name_is_one_line_not_also_its_bonds(tmp_path, capsys):
    """``double`` as an element name: the name's line, and then a false ``bond 1 ('j -> double'): names no element
    'double'``; ``main`` was called a keyword (it is reserved, not a keyword)."""
    text = RLC_WITH.format(name="R").replace('"j -> R1"', '"j -> NAME"').replace("R1 = ", "NAME = ")
    for name, said in (("double", "is a C, C++ or Python keyword"), ("main", "is reserved in C (the program's entry point)")):
        model = tmp_path / f"{name}.toml"
        model.write_text(text.replace("NAME", name))
        assert main(["inspect", str(model)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"element name {name!r} {said}" in err[0], err
