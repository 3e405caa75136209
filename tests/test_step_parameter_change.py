"""A C caller that changes a parameter between steps gets the numbers of the new values.

The generated header tells a caller to call ``<prefix>_params_update`` after
changing a parameter field. For a linear model the Radau step keeps the LU
factors of its Newton matrix ``I - h (A kron J)`` between steps; ``J`` depends
on the parameters, so factors kept across a change would give a Newton
correction of the old matrix: for the paper model a position 1e-3 relative
off after 1000 steps, with no error. The oracle is a library built with the
new values from the start (a fresh workspace, factored with them), called
through the ctypes binding.
"""

from __future__ import annotations

import os
import shlex
import subprocess
from pathlib import Path

import numpy as np

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.pipeline import compile_model, with_parameter_values

GENERATED = Path(__file__).resolve().parents[1] / "generated" / "ehspcs"
STEPS = 300

PROGRAM = r"""
#include <stdio.h>
#include <stdlib.h>
#include "ehspcs.h"
int main(void)
{
    ehspcs_params p;
    ehspcs_workspace *w = malloc(sizeof *w);
    double x[ehspcs_NX] = {0}, u[ehspcs_NU] = {100.0, 0.0};
    int i, k;
    if (!w) return 1;
    ehspcs_params_default(&p);
    if (ehspcs_step_init(w, 1e-4) != 0 || ehspcs_step(w, &p, x, u) != 0) return 1; /* factored with the defaults */
    for (i = 0; i < ehspcs_NX; ++i) x[i] = 0.0;
    p.R_w = 5.0;
    p.C_a = 3.0 * p.C_a;
    ehspcs_params_update(&p); /* what the header asks for; no new _step_init */
    for (k = 0; k < %(steps)d; ++k) {
        if (ehspcs_step(w, &p, x, u) != 0) return 1;
    }
    for (i = 0; i < ehspcs_NX; ++i) printf("%%.17g\n", x[i]);
    free(w);
    return 0;
}
"""


def test_a_parameter_changed_between_steps_is_stepped_with_its_new_value(tmp_path):
    source = tmp_path / "main.c"
    source.write_text(PROGRAM % {"steps": STEPS})
    program = tmp_path / "main"
    compiler = shlex.split(os.environ.get("CC", "cc"))
    sources = [str(source), str(GENERATED / "ehspcs.c"), *sorted(str(p) for p in GENERATED.glob("ehspcs_rt*.c"))]
    subprocess.run([*compiler, "-std=c99", "-O1", f"-I{GENERATED}", *sources, "-lm", "-o", str(program)],
                   check=True, capture_output=True, timeout=120)
    run = subprocess.run([str(program)], check=True, capture_output=True, text=True, timeout=60)
    stepped = np.array([float(line) for line in run.stdout.split()])

    system = compile_model()
    default_c_a = system.graph.parameter_values["C_a"]
    fresh = build_library(with_parameter_values(system, {"R_w": 5.0, "C_a": 3.0 * default_c_a}))
    x = np.zeros(len(system.states))
    for _ in range(STEPS):
        x = fresh.step(x, [100.0, 0.0], 1e-4)
    assert np.all(np.abs(x) > 0)  # every state has moved, so the comparison means something
    np.testing.assert_allclose(stepped, x, rtol=1e-12, atol=0)
