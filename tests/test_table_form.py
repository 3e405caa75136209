"""The table form of the generated C (large models) gives the numbers of the straight-line form.

Oracles: the straight-line form of the same model, the numeric A, B, C, D of
``StateSpace.numeric_sparse`` (scipy, no C) and sympy.lambdify of the
symbolic system.  The two forms sum a row's terms in different orders, so
they agree to rounding, not to the bit: a row of n terms is exact to about
n eps times the sum of the absolute values of its terms (Higham, *Accuracy
and Stability of Numerical Algorithms*, sec. 4.2), and the rows of the line
cancel (dV/dt = G_(k-1)/I - G_k/I), so every comparison of a linear row is
against that scale, not against the row's value.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
import sympy
from scipy.integrate import solve_ivp

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.codegen.build import CompiledModel, compile_shared
from ehspcs_sym.codegen.c_library import CLibraryOptions, render_library
from ehspcs_sym.codegen.tables import TABLE_LIMIT, CodeForm
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise, sparse_jacobian
from tests.test_codegen import MODELS, random_point, reference_functions, system_of

EPS = np.finfo(float).eps
LUMPS = 51  # 102 states: just above TABLE_LIMIT


def _line(lumps: int = LUMPS):
    return compile_graph(parse_model(lumped_line_model(lumps), "line.toml"))


def _libraries(systems_forms_prefixes, directory) -> list[CompiledModel]:
    """The libraries of several (system, form, prefix), compiled into one shared object (the prefixes keep them apart)."""
    files = {}
    for system, form, prefix in systems_forms_prefixes:
        files.update(render_library(system, CLibraryOptions(prefix, "test", {}, form)))
    shared = compile_shared(files, directory / "libtables.so")
    return [CompiledModel(system, shared, prefix) for system, _, prefix in systems_forms_prefixes]


@pytest.fixture(scope="module")
def line(tmp_path_factory):
    """The 51-lump line and its libraries in table and straight-line form."""
    system = _line()
    tables, straight = _libraries([(system, CodeForm.TABLES, "line_t"), (system, CodeForm.STRAIGHT, "line_s")],
                                  tmp_path_factory.mktemp("line"))
    return system, tables, straight


def _term_scale(expressions, variables, parameters, point: np.ndarray) -> np.ndarray:
    """sum_j |a_ij v_j| per row of linear expressions: the size of the terms the row sums."""
    scale = np.zeros(len(expressions))
    for (r, c), coefficient in sparse_jacobian(expressions, variables).items():
        scale[r] += abs(float(coefficient.xreplace(parameters)) * point[c])
    return scale


def test_the_line_in_table_form_equals_the_straight_line_form_and_the_numeric_matrices(line):
    """102 states, 20 random points with random parameter values: RHS, outputs, both Jacobians, bond
    efforts, flows and powers, storage energies, dissipation and the Hamiltonian of the two forms agree
    to rounding (8 eps of the terms' scale, 1e-15 relative for a single coefficient), and the RHS and
    outputs equal A x + B u and C x + D u of numeric_sparse, the Jacobians A and B entry by entry."""
    system, tables, straight = line
    assert len(system.states) > TABLE_LIMIT
    space = linearise(system)
    x_symbols, u_symbols = system.state_symbols, system.input_symbols
    rng = np.random.default_rng(5)
    for trial in range(20):
        values = {n: v * rng.uniform(0.5, 2.0) for n, v in system.graph.parameter_values.items()}
        tables.set_parameters(**values)
        straight.set_parameters(**values)
        numeric = space.numeric_sparse(values)
        x = rng.normal(size=len(system.states)) * rng.choice([1e-9, 1e-3, 1.0], size=len(system.states))
        u = rng.normal(size=1)
        # linear rows against the numeric matrices, to the scale of their terms
        for name, (M, N) in {"rhs": (numeric.A, numeric.B), "outputs": (numeric.C, numeric.D)}.items():
            expected = M @ x + N @ u
            scale = abs(M) @ abs(x) + abs(N) @ abs(u)
            for library in (tables, straight):
                assert np.all(np.abs(getattr(library, name)(x, u) - expected) <= 8 * EPS * scale + 1e-300), (name, trial)
        # the Jacobians: each value one derived coefficient, as numeric_sparse evaluates it
        for which, M in (("x", numeric.A), ("u", numeric.B)):
            for library in (tables, straight):
                J = getattr(library, f"jacobian_{which}_csc")(x, u)
                assert (J != 0).sum() == M.nnz
                np.testing.assert_allclose(J.toarray(), M.toarray(), rtol=1e-15, atol=0)
        parameters = {make_symbol(n): sympy.Float(v) for n, v in values.items()}
        point = np.concatenate([x, u])
        efforts, flows = {}, {}
        for name, expressions, found in (("bond_effort", system.efforts, efforts), ("bond_flow", system.flows, flows)):
            scale = _term_scale(expressions, (*x_symbols, *u_symbols), parameters, point)
            found["t"], found["s"] = getattr(tables, name)(x, u), getattr(straight, name)(x, u)
            found["scale"] = scale
            assert np.all(np.abs(found["t"] - found["s"]) <= 16 * EPS * scale + 1e-300), (name, trial)
        power_bound = 16 * EPS * (efforts["scale"] * np.abs(flows["s"]) + flows["scale"] * np.abs(efforts["s"])) + 1e-300
        assert np.all(np.abs(tables.bond_power(x, u) - straight.bond_power(x, u)) <= power_bound), trial
        assert np.all(np.abs(tables.bond_power(x, u) - efforts["s"] * flows["s"]) <= power_bound), trial
        # sums of positive terms (q^2/(2C), p^2/(2I), R f^2): relative to the value itself
        np.testing.assert_allclose(tables.storage_energy(x), straight.storage_energy(x), rtol=4 * EPS, atol=0)
        np.testing.assert_allclose(tables.dissipation(x, u), straight.dissipation(x, u), rtol=8 * EPS, atol=0)
        n = len(system.states)
        assert tables.stored_energy(x) == pytest.approx(straight.stored_energy(x), rel=2 * n * EPS, abs=0)


def test_a_step_in_table_form_follows_the_straight_line_form(line):
    """Twenty banded Radau steps under a unit inflow: the two forms' states agree to 1e-12 of their largest
    value (the step solves with the same Newton matrix; only the RHS's rounding differs)."""
    system, tables, straight = line
    xt = xs = np.zeros(len(system.states))
    for _ in range(20):
        xt, xs = tables.step(xt, [1.0], 1e-4), straight.step(xs, [1.0], 1e-4)
    assert np.abs(xs).max() > 0
    np.testing.assert_allclose(xt, xs, rtol=0, atol=1e-12 * np.abs(xs).max())


def test_models_in_table_form_agree_with_lambdify(tmp_path):
    """The table form forced on small models, linear (the quarter car, the paper's model) and nonlinear
    (the orifice: its RHS stays straight-line, the bond variables of its line are tables), against
    sympy.lambdify at random points, as the straight-line form is in test_codegen."""
    names = ("orifice", "quarter_car", "ehspcs")
    systems = [system_of(name) for name in names]
    libraries = _libraries([(s, CodeForm.TABLES, s.graph.name) for s in systems], tmp_path)
    rng = np.random.default_rng(3)
    for name, system, library in zip(names, systems, libraries):
        reference = reference_functions(system)
        p = np.array([system.graph.parameter_values[n] for n in system.parameters])
        for _ in range(10):
            x, u = random_point(system, rng)
            for quantity, lam in reference.items():
                expected = np.array(lam(x, u, p), dtype=float).ravel()
                got = np.ravel(getattr(library, quantity)(x, u) if quantity != "storage_energy" else library.storage_energy(x))
                np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-300, err_msg=f"{name} {quantity}")
    orifice = systems[0]
    source = render_library(orifice, CLibraryOptions("orifice", "test", {}, CodeForm.TABLES))["orifice.c"]
    assert "orifice_rhs_table" not in source and "orifice_bond_flow_table" in source and "orifice_rhs(" in source


def test_the_form_is_chosen_by_size_and_no_array_above_the_limit_is_nx_by_nx():
    """At TABLE_LIMIT states and below the C is straight-line; above, tables, and none of the generated
    C holds an array of NX x NX (the workspace's Newton matrix is banded)."""
    assert CodeForm.for_states(TABLE_LIMIT) is CodeForm.STRAIGHT and CodeForm.for_states(TABLE_LIMIT + 1) is CodeForm.TABLES
    assert "_rt_rows_evaluate" not in render_library(system_of("quarter_car"), CLibraryOptions("car", "test"))["car.c"]
    large = _line(TABLE_LIMIT // 2 + 1)
    files = render_library(large, CLibraryOptions("line", "test"))
    assert "line_rt_rows_evaluate(&line_rhs_table" in files["line.c"]
    nx = len(large.states)
    sizes = [int(n) for text in files.values() for n in re.findall(r"\[(\d+)\]", text)]
    assert max(sizes) < nx * nx


def test_a_large_nonlinear_model_mixes_tables_and_straight_line_rows(tmp_path):
    """The 51-lump line draining through a turbulent orifice (e = k f|f|) instead of a linear resistor:
    by default (102 states) its affine rows are tables and the orifice's rows straight-line; the C
    agrees with sympy.lambdify at random points, and 200 of its banded Radau steps (the transformed
    stages, Newton iterating) under a constant inflow agree with scipy's adaptive Radau (rtol 1e-8) on
    the same, just checked, RHS and Jacobian to 1e-5 of the largest state (they agree to 3e-7)."""
    text = lumped_line_model(LUMPS).replace('R_tank = { kind = "R", value = "R_t" }',
                                            'R_tank = { kind = "R", effort = "R_t*f(R_tank)*abs(f(R_tank))" }')
    system = compile_graph(parse_model(text.replace("R_t = 1e9", "R_t = 1e17"), "orifice_line.toml"))
    (library,) = _libraries([(system, None, "oline")], tmp_path)
    source = render_library(system, CLibraryOptions("oline", "test"))["oline.c"]
    assert "oline_rhs_table" in source and "fabs(" in source  # tables, and the orifice's |f| straight-line
    reference = reference_functions(system)
    p = np.array([system.graph.parameter_values[n] for n in system.parameters])
    rng = np.random.default_rng(8)
    for _ in range(5):
        x, u = random_point(system, rng)
        for quantity in ("rhs", "bond_effort", "bond_flow", "bond_power", "dissipation"):
            expected = np.array(reference[quantity](x, u, p), dtype=float).ravel()
            np.testing.assert_allclose(getattr(library, quantity)(x, u), expected, rtol=1e-12, atol=1e-300, err_msg=quantity)
        np.testing.assert_allclose(library.jacobian_x_csc(x, u).toarray().ravel(), reference["jacobian_x"](x, u, p),
                                   rtol=1e-12, atol=1e-300)
    n, held = len(system.states), np.array([1e-6])
    exact = solve_ivp(lambda t, y: library.rhs(y, held), (0.0, 0.02), np.zeros(n), method="Radau", rtol=1e-8, atol=1e-16,
                      jac=lambda t, y: library.jacobian_x_csc(y, held)).y[:, -1]
    x = np.zeros(n)
    for _ in range(200):
        x = library.step(x, held, 1e-4)
    assert np.abs(exact).max() > 0
    np.testing.assert_allclose(x, exact, rtol=0, atol=1e-5 * np.abs(exact).max())
