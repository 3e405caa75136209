"""The generated step from a caller's point of view: a workspace from malloc, and parameters it cannot use.

``<prefix>_step_init`` must define every byte the first step reads (valgrind
flagged the linear model's copy of the parameters, compared by the first
step, in a workspace from ``malloc``, as ``examples/embed_c`` allocates it),
and a parameter value that makes the Jacobian NaN or infinite at finite x and
u is reported as not finite (-3), not as a singular Newton matrix (-2).
"""

from __future__ import annotations

import shutil
import subprocess
import textwrap

import pytest

from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from tests.conftest import compile_text
from tests.test_textbook import ORIFICE, RLC

HOST = textwrap.dedent("""
    #include <math.h>
    #include <stdio.h>
    #include <stdlib.h>
    #include "{p}.h"

    int main(int argc, char **argv)
    {{
        {p}_params p;
        {p}_workspace *w = malloc(sizeof *w);
        double x[{p}_NX] = {{0}}, u[{p}_NU];
        int k, status = 0;
        (void)argv;
        for (k = 0; k < {p}_NU; ++k) u[k] = 1.0;
        {p}_params_default(&p);
        if (argc > 1) p.{name} = strtod(argv[1], NULL); /* a value params_check is not asked about */
        {p}_params_update(&p);
        if (!w || {p}_step_init(w, 1e-3) != 0) return 3;
        for (k = 0; k < 5 && status == 0; ++k) status = {p}_step(w, &p, x, u);
        printf("step %d sample %ld\\n", status, {p}_step_sample(w, &p, x, u));
        free(w);
        return 0;
    }}
""")


def _host(text: str, prefix: str, name: str, tmp_path):
    files = render_library(compile_text(text), CLibraryOptions(prefix, "test"))
    for file, content in files.items():
        (tmp_path / file).write_text(content)
    (tmp_path / "host.c").write_text(HOST.format(p=prefix, name=name))
    sources = sorted(str(tmp_path / f) for f in files if f.endswith(".c"))
    program = tmp_path / "host"
    subprocess.run(["cc", "-std=c99", "-g", "-O0", "-Wall", "-Wextra", "-Werror", "-I", str(tmp_path), str(tmp_path / "host.c"),
                    *sources, "-o", str(program), "-lm"], check=True, capture_output=True, text=True)
    return program


@pytest.mark.skipif(shutil.which("valgrind") is None, reason="needs valgrind")
@pytest.mark.parametrize(("text", "prefix"), [pytest.param(RLC, "rlc", id="rlc"), pytest.param(ORIFICE, "orifice", id="orifice")])
def test_a_workspace_from_malloc_is_fully_defined_by_step_init(text, prefix, tmp_path):
    """valgrind's memcheck over the first steps of a linear (factors kept) and a nonlinear model."""
    program = _host(text, prefix, "L", tmp_path)
    run = subprocess.run(["valgrind", "-q", "--error-exitcode=9", str(program)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-1500:]  # was 9 for rlc: "Conditional jump ... uninitialised value(s)" in bcmp
    assert run.stdout.split() == ["step", "0", "sample", "1"]


UNUSABLE = [pytest.param(text, prefix, name, value, id=f"{prefix}-{name}={value}") for text, prefix, name, value in (
    (RLC, "rlc", "L", "nan"), (RLC, "rlc", "L", "1e-320"), (RLC, "rlc", "C", "1e-320"),
    (ORIFICE, "orifice", "k", "nan"), (ORIFICE, "orifice", "k", "inf"))]


@pytest.mark.parametrize(("text", "prefix", "name", "value"), UNUSABLE)
def test_a_parameter_the_functions_cannot_use_gives_not_finite(text, prefix, name, value, tmp_path):
    """1/L or 1/C NaN or infinite (a subnormal L or C: 1/L overflows), the orifice's k NaN or infinite (k * 0): the Jacobian
    is not finite at x = 0, u = 1, so the step returns -3 and the sample too (both were -2, "the Newton matrix is
    singular")."""
    run = subprocess.run([str(_host(text, prefix, name, tmp_path)), value], capture_output=True, text=True, check=True)
    assert run.stdout.split() == ["step", "-3", "sample", "-3"]
