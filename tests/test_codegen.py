"""Generated C, CasADi functions and sympy.lambdify agree; the C is strict, safe and linkable."""

from __future__ import annotations

import subprocess
import textwrap

import casadi
import numpy as np
import pytest
import sympy

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.casadi_functions import casadi_functions, render_casadi
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph, compile_model
from ehspcs_sym.statespace import sparse_jacobian
from tests import test_textbook as textbook

MODELS = {
    "rlc": textbook.RLC,
    "quarter_car": textbook.QUARTER_CAR,
    "dc_motor": textbook.DC_MOTOR,
    "rc_loop": textbook.RC_LOOP,
    "geared": textbook.GEARED_INERTIAS,
    "orifice": textbook.ORIFICE,
}
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic"]
CASADI_FLAGS = [*STRICT, "-Wno-unused-parameter"]  # CasADi's own C, as the README states


def write_sources(files, directory):
    """Write generated ``{name: text}`` into ``directory``; the names of the C files."""
    for file, text in files.items():
        (directory / file).write_text(text)
    return sorted(name for name in files if name.endswith(".c"))


def system_of(name):
    return compile_model() if name == "ehspcs" else compile_graph(parse_model(MODELS[name], f"{name}.toml"))


def reference_functions(system):
    """sympy.lambdify of the symbolic system: the third, independent evaluation."""
    x, u = system.state_symbols, system.input_symbols
    p = system.parameter_symbols
    nx = len(x)

    def dense(entries, rows, cols):
        matrix = sympy.zeros(rows, cols)
        for (r, c), v in entries.items():
            matrix[r, c] = v
        return list(matrix)

    power = [e * f for e, f in zip(system.efforts, system.flows)]
    exprs = {
        "rhs": list(system.rhs),
        "outputs": list(system.outputs),
        "jacobian_x": dense(sparse_jacobian(system.rhs, x), nx, nx),
        "jacobian_u": dense(sparse_jacobian(system.rhs, u), nx, len(u)),
        "bond_effort": list(system.efforts),
        "bond_flow": list(system.flows),
        "bond_power": power,
        "storage_energy": list(system.stored_energy),
        "dissipation": list(system.dissipation),
    }
    return {k: sympy.lambdify((x, u, p), v, "math") for k, v in exprs.items()}


def random_point(system, rng):
    x = rng.normal(size=len(system.states)) * rng.choice([1e-3, 1.0, 10.0], size=len(system.states))
    u = rng.normal(size=len(system.inputs)) * 50.0
    return x, u


@pytest.mark.parametrize("name", sorted(MODELS) + ["ehspcs"])
def test_c_casadi_and_lambdify_agree(name):
    system = system_of(name)
    compiled = build_library(system)
    prefix = system.graph.name
    functions = {f.name()[len(prefix) + len("_casadi_") :]: f for f in casadi_functions(system, prefix)}
    reference = reference_functions(system)
    p = np.array([system.graph.parameter_values[n] for n in system.parameters])
    rng = np.random.default_rng(11)
    for _ in range(10):
        x, u = random_point(system, rng)
        for quantity, lam in reference.items():
            expected = np.array(lam(x, u, p), dtype=float).ravel()
            from_c = np.ravel(getattr(compiled, quantity)(x, u) if quantity != "storage_energy" else compiled.storage_energy(x))
            args = (x, u, p) if quantity != "storage_energy" else (x, p)
            from_casadi = np.array(functions[quantity](*args)).ravel(order="F") if expected.size else np.zeros(0)
            if quantity.startswith("jacobian"):  # CasADi's matrices are column-major: compare as matrices
                shape = (len(x), len(x) if quantity == "jacobian_x" else len(u))
                from_casadi = np.array(functions[quantity](*args)).reshape(shape).ravel()
            np.testing.assert_allclose(from_c, expected, rtol=1e-12, atol=1e-300, err_msg=f"C {quantity}")
            np.testing.assert_allclose(from_casadi, expected, rtol=1e-12, atol=1e-300, err_msg=f"CasADi {quantity}")
        hamiltonian = float(functions["stored_energy"](x, p))
        assert compiled.stored_energy(x) == pytest.approx(hamiltonian, rel=1e-12)


@pytest.mark.parametrize("name", sorted(MODELS) + ["ehspcs"])
def test_generated_c_compiles_with_strict_warnings(name, tmp_path):
    system = system_of(name)
    prefix = system.graph.name
    files = render_library(system, CLibraryOptions(prefix, "test"))
    files.update({k: v for k, v in render_casadi(system, prefix, "test").items() if k.endswith((".c", ".h"))})
    for source in write_sources(files, tmp_path):
        flags = CASADI_FLAGS if source == f"{prefix}_casadi.c" else STRICT
        result = subprocess.run(["cc", *flags, "-c", source], cwd=tmp_path, capture_output=True, text=True)
        assert result.returncode == 0, result.stderr


DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "PREFIX.h"
int main(void)
{
    PREFIX_params p;
    double x[PREFIX_NX + 1] = {0}, u[PREFIX_NU + 1] = {0}, out[64 * 64];
    PREFIX_workspace *w = malloc(sizeof *w);
    int k, i;
    PREFIX_params_default(&p);
    for (i = 0; i < PREFIX_NU; ++i) u[i] = 1.0;
    PREFIX_rhs(x, u, &p, out);
    PREFIX_outputs(x, u, &p, out);
    PREFIX_jacobian_x(x, u, &p, out);
    PREFIX_jacobian_u(x, u, &p, out);
    PREFIX_bond_effort(x, u, &p, out);
    PREFIX_bond_flow(x, u, &p, out);
    PREFIX_bond_power(x, u, &p, out);
    PREFIX_storage_energy(x, &p, out);
    PREFIX_dissipation(x, u, &p, out);
    PREFIX_step_init(w, 1e-4);
    for (k = 0; k < 200; ++k) {
        if (PREFIX_step(w, &p, x, u) != 0) return 3;
    }
    printf("%.17g\n", PREFIX_stored_energy(x, &p));
    for (i = 0; PREFIX_state_name(i); ++i) printf("%s\n", PREFIX_state_name(i));
    free(w);
    return 0;
}
"""


@pytest.mark.parametrize("name", sorted(MODELS) + ["ehspcs"])
def test_driver_runs_clean_under_sanitizers(name, tmp_path):
    system = system_of(name)
    prefix = system.graph.name
    sources = write_sources(render_library(system, CLibraryOptions(prefix, "test")), tmp_path)
    (tmp_path / "main.c").write_text(DRIVER.replace("PREFIX", prefix))
    flags = [*STRICT, "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    subprocess.run(["cc", *flags, "main.c", *sources, "-o", "driver", "-lm"], cwd=tmp_path, check=True, capture_output=True)
    result = subprocess.run(["./driver"], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "runtime error" not in result.stderr and "AddressSanitizer" not in result.stderr
    assert result.stdout.splitlines()[1:] == [s.name for s in system.states]


LOOP_DRIVER = r"""
#include <stdio.h>
#include <stdlib.h>
#include "ehspcs_loop.h"
int main(void)
{
    enum { N = 3000 };
    ehspcs_params p;
    static ehspcs_loop c;          /* zero-initialised */
    static ehspcs_loop_state st;
    ehspcs_workspace *w = malloc(sizeof *w);
    double x[ehspcs_NX] = {0}, *refs = calloc(N, sizeof(double)), *loads = calloc(N, sizeof(double));
    double *xs = malloc(N * ehspcs_NX * sizeof(double)), *us = malloc(N * ehspcs_NU * sizeof(double)), *ys = malloc(N * ehspcs_NY * sizeof(double));
    long k, done;
    ehspcs_params_default(&p);
    for (k = 0; k < N; ++k) refs[k] = k > 10 ? 3e-3 : 0.0;
    c.kind = ehspcs_CONTROL_SMC; c.h = 1e-4; c.u_max = 380.0; c.input_u = 0; c.input_load = 1; c.output_x = 1; c.output_v = 0;
    c.output_i = -1; c.output_omega = -1;
    for (k = 0; k < 9; k += 4) c.observer_phi[k] = 1.0; /* an observer that holds its estimate: a = 0 */
    c.lambda = 20.0; c.a1 = 7.388; c.a2 = 5.720; c.b = 0.0803; c.b_load = -0.023;
    c.phi = 0.3; c.k0 = 18.0; c.gain_small = 0.6; c.gain_medium = 1.0; c.gain_big = 1.6; c.rate_scale = 60.0;
    ehspcs_step_init(w, c.h);
    done = ehspcs_closed_loop(&c, &st, &p, w, x, N, refs, loads, xs, us, ys);
    printf("%ld %.9g\n", done, ys[(N - 1) * ehspcs_NY + 1]);
    free(w); free(refs); free(loads); free(xs); free(us); free(ys);
    return done == N ? 0 : 4;
}
"""


def test_closed_loop_runs_clean_under_sanitizers(tmp_path):
    """The generated closed loop (Radau plant, SMC) in C alone, with ASan and UBSan watching."""
    sources = write_sources(render_library(compile_model(), CLibraryOptions("ehspcs", "test")), tmp_path)
    (tmp_path / "main.c").write_text(LOOP_DRIVER)
    flags = [*STRICT, "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    subprocess.run(["cc", *flags, "main.c", *sources, "-o", "loop", "-lm"], cwd=tmp_path, check=True, capture_output=True)
    result = subprocess.run(["./loop"], cwd=tmp_path, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    done, position = result.stdout.split()
    assert int(done) == 3000 and 0.0 < float(position) < 3.5e-3  # moving towards the 3 mm command


def test_two_models_with_different_prefixes_link_into_one_program(tmp_path):
    first, second = compile_model(), system_of("rlc")
    sources = {}
    sources.update(render_library(first, CLibraryOptions("plant_a", "a")))
    sources.update(render_library(second, CLibraryOptions("plant_b", "b")))
    sources["main.c"] = textwrap.dedent(
        """
        #include <stdio.h>
        #include "plant_a.h"
        #include "plant_b.h"
        int main(void)
        {
            plant_a_params pa; plant_b_params pb;
            double xa[plant_a_NX] = {0}, ua[plant_a_NU] = {1.0, 0.0}, da[plant_a_NX];
            double xb[plant_b_NX] = {0}, ub[plant_b_NU] = {1.0}, db[plant_b_NX];
            plant_a_params_default(&pa); plant_b_params_default(&pb);
            plant_a_rhs(xa, ua, &pa, da); plant_b_rhs(xb, ub, &pb, db);
            printf("%g %g\\n", da[0], db[0]);
            return 0;
        }
        """
    )
    c_files = write_sources(sources, tmp_path)
    subprocess.run(["cc", *STRICT, *c_files, "-o", "both", "-lm"], cwd=tmp_path, check=True, capture_output=True)
    out = subprocess.run(["./both"], cwd=tmp_path, capture_output=True, text=True, check=True).stdout.split()
    assert [float(v) for v in out] == [1.0, 1.0]  # dP1/dt = U and dp_L/dt = E at rest


def test_radau_step_matches_the_exact_zero_order_hold_solution():
    """0.2 s of open-loop response to 380 V: the generated step at 1e-4 s vs the exact
    solution of the linear model (matrix exponential of [[A, B u], [0, 0]] h, scipy)."""
    from scipy.linalg import expm

    from ehspcs_sym.statespace import linearise

    system = compile_model()
    compiled = build_library(system)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    u = np.array([380.0, 0.0])
    n, h = len(system.states), 1e-4
    augmented = np.zeros((n + 1, n + 1))
    augmented[:n, :n], augmented[:n, n] = numeric.A, numeric.B @ u
    transition = expm(augmented * h)
    x = reference = np.zeros(n)
    for _ in range(2000):
        x = compiled.step(x, u, h)
        reference = transition[:n, :n] @ reference + transition[:n, n]
    np.testing.assert_allclose(x, reference, rtol=1e-7, atol=1e-9 * np.abs(reference).max())


def test_nonlinear_step_converges_and_follows_the_orifice_law():
    """Orifice line under constant pressure: the flow settles where P = k Q|Q|."""
    system = system_of("orifice")
    compiled = build_library(system)
    k, L = 4e9, 2e8
    x = np.zeros(1)
    for _ in range(400):
        x = compiled.step(x, [1e6], 0.1)
    assert x[0] / L == pytest.approx(np.sqrt(1e6 / k), rel=1e-9)


def test_casadi_functions_load_from_their_saved_files(tmp_path):
    system = compile_model()
    files = render_casadi(system, "ehspcs", "test")
    path = tmp_path / "rhs.casadi"
    path.write_bytes(files["casadi/ehspcs_rhs.casadi"])
    loaded = casadi.Function.load(str(path))
    p = [system.graph.parameter_values[n] for n in system.parameters]
    assert float(loaded(np.zeros(10), [5.0, 0.0], p)[0]) == 5.0


LINK_RUN = r"""
static int run_PREFIX(void)
{
    PREFIX_params p;
    const double x[] = XV, u[] = UV, pv[] = PV;
    double from_library[PREFIX_NX], from_casadi[PREFIX_NX];
    const casadi_real *arg[3];
    casadi_real *res[1];
    casadi_int iw[PREFIX_casadi_rhs_SZ_IW + 1];
    casadi_real w[PREFIX_casadi_rhs_SZ_W + 1];
    int i;
    PREFIX_params_default(&p);
    if (PREFIX_params_check(&p) != -1) return 2;
    PREFIX_rhs(x, u, &p, from_library);
    arg[0] = x; arg[1] = u; arg[2] = pv; res[0] = from_casadi;
    if (PREFIX_casadi_rhs(arg, res, iw, w, 0) != 0) return 3;
    for (i = 0; i < PREFIX_NX; ++i) printf("PREFIX %.17g %.17g\n", from_library[i], from_casadi[i]);
    return 0;
}
"""


def _c_array(values):
    return "{" + ", ".join(repr(float(v)) for v in values) + "}"


def test_library_and_casadi_c_of_two_prefixes_link_into_one_program(tmp_path):
    """Every generated header of two models (the paper's and an RLC circuit, prefixes plant_a and
    plant_b) in one translation unit; the library and CasADi's C of both in one program, whose
    right-hand sides agree with sympy.lambdify at a random point."""
    rng = np.random.default_rng(5)
    cases = []
    sources = {}
    for prefix, system in (("plant_a", compile_model()), ("plant_b", system_of("rlc"))):
        sources.update(render_library(system, CLibraryOptions(prefix, prefix)))
        sources.update({k: v for k, v in render_casadi(system, prefix, prefix).items() if k.endswith((".c", ".h"))})
        x, u = random_point(system, rng)
        p = [system.graph.parameter_values[n] for n in system.parameters]
        expected = reference_functions(system)["rhs"](x, u, p)
        cases.append((prefix, x, u, p, np.array(expected, dtype=float)))
    headers = sorted(name for name in sources if name.endswith(".h"))
    runs = [
        LINK_RUN.replace("PREFIX", prefix).replace("PV", _c_array(p)).replace("XV", _c_array(x)).replace("UV", _c_array(u))
        for prefix, x, u, p, _ in cases
    ]
    calls = " || ".join(f"run_{prefix}()" for prefix, *_ in cases)
    sources["main.c"] = "#include <stdio.h>\n" + "".join(f'#include "{h}"\n' for h in headers) + "".join(runs) + (
        f"int main(void)\n{{\n    return ({calls}) ? 1 : 0;\n}}\n"
    )
    c_files = write_sources(sources, tmp_path)
    for source in c_files:
        flags = CASADI_FLAGS if source.endswith("_casadi.c") else STRICT
        result = subprocess.run(["cc", *flags, "-c", source], cwd=tmp_path, capture_output=True, text=True)
        assert result.returncode == 0, (source, result.stderr)
    objects = [name[:-2] + ".o" for name in c_files]
    subprocess.run(["cc", *objects, "-o", "both", "-lm"], cwd=tmp_path, check=True, capture_output=True)
    lines = subprocess.run(["./both"], cwd=tmp_path, capture_output=True, text=True, check=True).stdout.splitlines()
    for prefix, _, _, _, expected in cases:
        rows = np.array([[float(v) for v in line.split()[1:]] for line in lines if line.split()[0] == prefix])
        np.testing.assert_allclose(rows[:, 0], expected, rtol=1e-12, atol=1e-300, err_msg=f"{prefix} library")
        np.testing.assert_allclose(rows[:, 1], expected, rtol=1e-12, atol=1e-300, err_msg=f"{prefix} CasADi")


NO_STATES = """
format = "ehspcs-bondgraph/1"
name = "divider"
bonds = ["E -> j", "j -> R1", "j -> R2"]
[parameters]
R1 = 10.0
R2 = 5.0
[inputs]
E = { unit = "V" }
[elements]
E  = { kind = "Se", input = "E" }
j  = { kind = "1" }
R1 = { kind = "R", value = "R1" }
R2 = { kind = "R", value = "R2" }
[outputs]
i = "f(R1)"
"""


def _corpus():
    from pathlib import Path

    data = Path(__file__).parent / "data"
    yield "no_states", parse_model(NO_STATES, "divider.toml")
    from benchmarks.lumped_line import lumped_line_model

    yield "line_1000", parse_model(lumped_line_model(250), "line.toml")  # 250 lumps of 4 elements: 1000+ elements
    for path in sorted((data / "models").glob("*.toml")):
        yield path.stem, parse_model(path.read_text(), path.name)


@pytest.mark.parametrize("name, graph", list(_corpus()), ids=lambda v: v if isinstance(v, str) else "")
def test_odd_models_compile_strictly(name, graph, tmp_path):
    """No states, 1000 elements and the models of tests/data: every generated file, strict C99."""
    system = compile_graph(graph)
    if name == "line_1000":
        assert len(graph.elements) >= 1000 and len(system.states) == 500
    prefix = graph.name
    files = render_library(system, CLibraryOptions(prefix, "test"))
    for source in write_sources(files, tmp_path):
        result = subprocess.run(["cc", *STRICT, "-c", source], cwd=tmp_path, capture_output=True, text=True)
        assert result.returncode == 0, (source, result.stderr[:2000])


def test_binding_refuses_parameters_the_c_cannot_use_and_keeps_the_old_values():
    """RLC: L and C divide (di/dt = (E - R i - q/C)/L...), so they must be positive; R sets its effort (e = R i), so
    it may be 0, and as --set it must not be negative (a resistor that generates power)."""
    from ehspcs_sym.errors import CodegenError

    compiled = build_library(system_of("rlc"))
    before = compiled.parameter_values
    for name, value, fragment in (("C", 0.0, "capacitance of C1"), ("L", -0.5, "inertance of L1"), ("C", float("nan"), "not finite")):
        with pytest.raises(CodegenError, match=fragment) as refused:
            compiled.set_parameters(**{name: value})
        assert name in str(refused.value)
        assert compiled.parameter_values == before
    with pytest.raises(CodegenError, match="'R' = -1.0 .*resistance of R1"):  # was taken: --set refuses it
        compiled.set_parameters(R=-1.0)
    compiled.set_parameters(R=0.0)
    assert compiled.parameter_values["R"] == 0.0


def test_params_check_returns_the_first_unusable_parameter_in_struct_order():
    """The paper's model: I_w comes before C_b in the struct, R_p divides (leakage flow P/R_p)."""
    from ehspcs_sym.errors import CodegenError

    system = compile_model()
    compiled = build_library(system)
    with pytest.raises(CodegenError, match="'I_w'"):
        compiled.set_parameters(C_b=0.0, I_w=0.0)
    with pytest.raises(CodegenError, match="'R_p' = 0.0 .*non-zero"):
        compiled.set_parameters(R_p=0.0)
    with pytest.raises(CodegenError, match=r"'R_p' = -1000000000.0 .*1/R_p must be not negative \(internal leakage"):  # --set too
        compiled.set_parameters(R_p=-1e9)
    compiled.set_parameters(R_p=1e9)


@pytest.mark.parametrize("state, h, fragment", [
    ([float("nan"), 0.0, 0.0], 1e-3, "not finite"),
    ([0.0, float("inf"), 0.0], 1e-3, "not finite"),
    ([0.0, 0.0, 0.0], float("nan"), "step size"),
    ([0.0, 0.0, 0.0], -1e-3, "step size"),
])
def test_generated_step_fails_loudly(state, h, fragment):
    from ehspcs_sym.errors import CodegenError

    compiled = build_library(system_of("rlc"))
    with pytest.raises(CodegenError, match=fragment):
        compiled.step(state, [1.0], h)
    with pytest.raises(CodegenError, match="not finite"):
        compiled.step([0.0, 0.0, 0.0], [float("nan")], 1e-3)
