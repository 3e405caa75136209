"""The sweep's compiled value checks decide every point exactly as ``--set`` (``override_parameters``) does.

A refusal's words are ``--set``'s but for where the values came from: a point's are its ``--grid``/``--sample``
values (:data:`~ehspcs_sym.sweep.values.POINT`).

The oracle is ``override_parameters`` itself, the sympy substitution the CLI
runs: at random points with signs, zeros, non-finite values and values at
the ends of the double range, the compiled check must give the same graph
or the same refusal, word for word.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.errors import ModelError
from ehspcs_sym.model.checks import override_parameters
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_model
from ehspcs_sym.sweep.values import POINT, compile_value_check

RLC = (Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text()
STRANGE = [0.0, -0.0, -1.0, 1e-310, -1e-310, 1e305, 1e-305, float("inf"), float("nan"), 3.0, 2.5e8, -7e-3]


def _outcome(function, graph, values):
    try:
        return "ok", function(values).parameter_values
    except ModelError as exc:
        return "refused", str(exc)


def _agree(check, graph, points) -> int:
    accepted = 0
    for values in points:
        exact = _outcome(lambda v: override_parameters(graph, v, given=POINT), graph, values)
        assert _outcome(check.apply, graph, values) == exact, values
        accepted += check.accepts(values)
    return accepted


def _random_points(names, count, seed):
    rng = np.random.default_rng(seed)
    points = []
    for _ in range(count):
        chosen = rng.choice(names, size=rng.integers(1, 4), replace=False)
        points.append({str(n): float(rng.choice(STRANGE)) if rng.random() < 0.5 else float(rng.lognormal(0, 3))
                       for n in chosen})
    return points


def test_the_paper_model_compiles_to_the_fast_path_and_agrees_with_set_everywhere():
    graph = compile_model().graph
    check = compile_value_check(graph)
    assert check.function is not None  # every constant of the paper model is a monomial (1/A included)
    names = [p.name for p in graph.parameters]
    points = _random_points(names, 300, seed=3) + [{"A": 0.0}, {"R_w": -1.0}, {"R_w": 1.7, "I_c": 160.0}, {"nope": 1.0}]
    accepted = _agree(check, graph, points)
    assert 20 < accepted < len(points)  # both paths were exercised


def test_a_constant_that_is_not_a_monomial_takes_the_exact_check():
    """R1 = R_a - R_b can cancel: its sign is not safe in floating point, so sympy decides every point."""
    text = RLC.replace('R = { value = 10.0, unit = "ohm" }',
                       'R = { value = 10.0, unit = "ohm" }\nR_b = { value = 4.0, unit = "ohm" }')
    text = text.replace('R1 = { kind = "R", value = "R" }', 'R1 = { kind = "R", value = "R - R_b" }')
    graph = parse_model(text, "difference.toml")
    check = compile_value_check(graph)
    assert check.function is None
    points = [{"R": 4.0}, {"R": 4.0 + 1e-15}, {"R_b": 11.0}, {"L": 2.0}]
    assert _agree(check, graph, points) == 0
    assert _outcome(check.apply, graph, {"R": 3.0})[0] == "refused"  # R1 = -1
    assert _outcome(check.apply, graph, {"R": 4.0})[0] == "ok"  # R1 = 0 in resistance causality (e = R*f): lossless


def test_a_root_of_a_negative_value_is_refused_as_set_refuses_it():
    text = RLC.replace('value = "C",', 'value = "sqrt(C)*L",')
    graph = parse_model(text, "root.toml")
    check = compile_value_check(graph)
    assert check.function is not None
    assert _agree(check, graph, [{"C": -1e-3}, {"C": 4e-3}, {"L": -0.5}, {"C": 0.0}]) == 1


@pytest.mark.parametrize("values", [{"R": 1e-301}, {"R": 1e301}, {"L": 1e-200, "C": 1e-200}, {"L": 1e200, "C": 1e200}])
def test_values_at_the_ends_of_the_double_range_are_left_to_the_exact_check(values):
    """A product that under- or overflows in floating point (C1 = L*C here) is decided by sympy."""
    graph = parse_model(RLC.replace('value = "C",', 'value = "L*C",'), "product.toml")
    check = compile_value_check(graph)
    assert not check.accepts(values)
    _agree(check, graph, [values])


# --- the law checks (check_laws, as compile_graph runs it for --set) -------------------------------

PARALLEL_RC = """
format = "ehspcs-bondgraph/1"
name = "parallel_rc"
bonds = ["J -> node", "node -> R1", "node -> C1"]
[parameters]
R = { value = 10.0, unit = "ohm" }
C = { value = 1e-3, unit = "F" }
[inputs]
J = { unit = "A" }
[elements]
J = { kind = "Sf", input = "J" }
node = { kind = "0" }
R1 = { kind = "R", effort = "R*f(R1)" }
C1 = { kind = "C", value = "C", state = "charge" }
[outputs]
u = "e(C1)"
"""


def _law_outcome(function):
    try:
        function()
        return "ok"
    except ModelError as exc:
        return str(exc)


def _laws_agree(system, points) -> int:
    """Each point through the compiled check and through check_laws: the same outcome, word for word."""
    from ehspcs_sym.laws import check_laws
    from ehspcs_sym.sweep.values import compile_law_check

    check = compile_law_check(system)
    accepted = 0
    for values in points:
        try:
            override_parameters(system.graph, values)
        except ModelError:
            continue  # refused before the laws are looked at, by both
        exact = _law_outcome(lambda: check_laws(system, values))
        assert _law_outcome(lambda: check.check(values)) == exact, values
        if check.accepts(values):
            assert exact == "ok", values
            accepted += 1
    return accepted


def test_the_paper_models_laws_are_decided_as_check_laws_decides_them():
    """B_m, B_p, B, k_ep < 0 generate power (refused); R_p = 0 divides by zero; B_m = 0 is allowed."""
    system = compile_model()
    from ehspcs_sym.sweep.values import compile_law_check

    assert compile_law_check(system).nonzero is not None
    names = ["B_m", "B_p", "B", "k_ep", "R_p", "R_c", "R_w", "C_k"]
    points = _random_points(names, 120, seed=5) + [{"B_m": -1e3}, {"B_m": 0.0}, {"k_ep": -1e-12}, {"B_p": -0.0}]
    accepted = _laws_agree(system, points)
    assert accepted > 10


def test_a_solved_law_that_would_divide_by_zero_is_refused_as_check_laws_refuses_it():
    """R1's law effort = R*f is solved for f = e/R by causality: R = 0 divides by zero in the derived equations."""
    from ehspcs_sym.pipeline import compile_graph
    from ehspcs_sym.sweep.values import compile_law_check

    system = compile_graph(parse_model(PARALLEL_RC, "parallel_rc.toml"))
    assert compile_law_check(system).nonzero is not None
    assert _laws_agree(system, [{"R": 0.0}, {"R": 5.0}, {"R": -1.0}, {"R": 1e-320}, {"C": 2e-3}]) == 2
    assert "divides by zero" in _law_outcome(lambda: compile_law_check(system).check({"R": 0.0}))


def test_a_model_the_fast_law_path_cannot_decide_runs_check_laws_itself():
    """Two inertias on a rigid shaft merge: their sum divides, which no sign pattern decides."""
    from ehspcs_sym.sweep.values import compile_law_check

    system = compile_model(Path(__file__).parent / "data" / "models" / "rigid_ehspcs.toml")
    assert compile_law_check(system).nonzero is None
    assert _laws_agree(system, [{"B_m": -1.0}, {"B_m": 2.0}]) == 0


SATURATING_MOTOR = """format = "ehspcs-bondgraph/1"
name = "sat_motor"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> K", "K -> jm", "jm -> Jm", "jm -> Bm", "jm -> Ks", "jm -> SF"]
[parameters]
R_a = { value = 0.8, unit = "ohm" }
L_a = { value = 2e-3, unit = "H" }
K_t = { value = 0.3, unit = "N*m/A" }
J_m = { value = 0.01, unit = "kg*m^2" }
B_m = { value = 0.02, unit = "N*m*s/rad" }
kk = { value = 5.0, unit = "N*m/rad" }
x0 = { value = 0.001, unit = "rad" }
c = { value = 100.0, unit = "N*m/rad^3" }
[inputs]
U = { unit = "V" }
F = { unit = "N*m" }
[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R_a" }
La = { kind = "I", value = "L_a", state = "lam" }
K = { kind = "GY", value = "K_t" }
jm = { kind = "1" }
Jm = { kind = "I", value = "J_m", state = "h" }
Bm = { kind = "R", value = "B_m" }
Ks = { kind = "C", effort = "kk*max(-x0, min(th, x0)) + 0.1*kk*th", energy = "kk*(min(abs(th), x0)**2/2 + x0*max(abs(th) - x0, 0)) + 0.05*kk*th**2", state = "th" }
Kc = { kind = "C", effort = "kk*y + c*y**3", energy = "kk*y**2/2 + abs(c)*y**4/4", state = "y" }
SF = { kind = "Se", input = "F" }
[integrators]
x = "f(jm)"
[outputs]
x = "x"
v = "f(jm)"
[stages]
electric_input = "e(SU)*f(SU)"
""".replace('"jm -> SF"]', '"jm -> Kc", "jm -> SF"]')


def test_a_point_whose_stated_energy_is_no_longer_the_laws_integral_is_refused_as_set_refuses_it():
    """x0 < 0 or c < 0: the stated energies are the laws' integrals no more (the law's slope is fine, so only
    ``stated_energy_problems`` sees it); the fast path, whose constants are all monomials, must not accept."""
    graph = parse_model(SATURATING_MOTOR, "sat_motor.toml")
    check = compile_value_check(graph)
    assert check.function is not None and check.stated == {"kk", "x0", "c"}
    points = [{"x0": -0.001}, {"c": -100.0}, {"x0": 0.002}, {"c": 50.0, "R_a": 2.0}, {"R_a": 2.0}, {"kk": 10.0}]
    assert [_outcome(check.apply, graph, p)[0] for p in points] == ["refused", "refused", "ok", "ok", "ok", "ok"]
    assert _agree(check, graph, points) == 1  # only R_a, which no stated energy holds, takes the fast path
    assert "its derivative -0.005 differs from the law 0.005" in _outcome(check.apply, graph, points[0])[1]


def test_a_sweep_point_with_a_wrong_stated_energy_is_an_error_row_in_the_words_of_energy_set(tmp_path, capsys):
    from ehspcs_sym.cli import main
    from ehspcs_sym.simulate.scenarios import scenario
    from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, prepare

    model = tmp_path / "sat_motor.toml"
    model.write_text(SATURATING_MOTOR)
    prepared = prepare(ModelSpec.from_file(model).system())
    settings = RunSettings(scenario("step").with_options(t_end=0.02))
    assert evaluate_point(prepared, {"x0": 0.002}, settings)["status"] == "ok"
    for values in ({"x0": -0.001}, {"c": -2000.0}):
        row = evaluate_point(prepared, values, settings)
        assert row["status"] == "error" and np.isnan(row["balance_residual"]), values
        (name, value), = values.items()
        assert main(["energy", str(model), "--set", f"{name}={value}", "--t-end", "0.02"]) == 2
        assert capsys.readouterr().err == f"ehspcs-gen: error: {row['message']}\n"


def test_an_output_that_divides_by_a_swept_parameter_is_refused_as_check_laws_refuses_it():
    """y = e(C1)/K: law_problems checks the derived denominators of a model whose own outputs divide; the fast
    law path checked only the laws, and accepted K = 0."""
    from ehspcs_sym.pipeline import compile_graph
    from ehspcs_sym.sweep.values import compile_law_check

    text = RLC.replace('C = { value = 1e-3, unit = "F" }', 'C = { value = 1e-3, unit = "F" }\nK = { value = 2.0, unit = "1" }')
    system = compile_graph(parse_model(text.replace('i = "f(L1)"', 'i = "f(L1)"\ny = "e(C1)/K"'), "own.toml"))
    assert _laws_agree(system, [{"K": 0.0}, {"K": 3.0}, {"R": 0.5}]) == 0
    assert _law_outcome(lambda: compile_law_check(system).check({"K": 0.0})) == "own.toml: output 'y' divides by zero: K is 0"


def test_a_refused_point_names_its_grid_or_sample_values_not_set(tmp_path):
    """The row of a point refused by a value check said ``--set: parameter 'I_m' ... must be positive`` for a
    ``--grid I_m=-1,...`` the user never gave as ``--set``."""
    from ehspcs_sym.simulate.scenarios import scenario
    from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, prepare

    prepared = prepare(ModelSpec.from_file().system())
    row = evaluate_point(prepared, {"I_m": -1.0}, RunSettings(scenario("step").with_options(t_end=0.01)))
    assert row["status"] == "error"
    assert row["message"].startswith("ehspcs.toml: this point's --grid/--sample values: parameter 'I_m' "), row["message"]
    assert "--set" not in row["message"]
