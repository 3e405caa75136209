"""The linear fast path (ehspcs_sym/linear.py) against the general sympy path it stands in for.

Oracle: the general path itself, run on the same graph: the law checks that
evaluate every law, energy and denominator at 60 digits, and the state-space
matrices from the sympy equations by differentiation.  The fast path may
only ever say "proved" where the general path finds nothing, and must give
the same matrices, entry by entry, exactly.
"""

from __future__ import annotations

import math
from fractions import Fraction
from pathlib import Path

import pytest
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.causality import assign_causality
from ehspcs_sym.equations import derive_equations
from ehspcs_sym.errors import ModelError
from ehspcs_sym.laws import _evaluated_problems, law_problems, passes_exactly, proved_storages
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.linear import ExactStateSpace, linear_state_space, monomial_is_safe, monomial_of
from ehspcs_sym.model.format import load_model, parse_model
from ehspcs_sym.pipeline import compile_graph, exact_state_space
from ehspcs_sym.statespace import linearise

MODELS = Path(__file__).parent / "data" / "models"
PLAIN = MODELS / "ehspcs_eq15_plain.toml"


def _system(text: str, name: str = "m.toml"):
    return derive_equations(assign_causality(parse_model(text, name)))


@pytest.fixture(scope="module")
def plain():
    return derive_equations(assign_causality(load_model(PLAIN)))


# -- exact law checks ----------------------------------------------------------------------
def _value_sets(names, rng):
    """Parameter sets that pass, and ones near and beyond the edges of a double."""
    sets = [{n: rng.choice([1.0, 2.5, 1e-13, 7e8, 3e-3]) for n in names} for _ in range(6)]
    for extreme in (1e-160, 1e160, 1e-300, 1e300, 5e-324):
        sets.append({n: extreme for n in names})
    sets.append({n: (1e-200 if k % 2 else 1e200) for k, n in enumerate(names)})
    for bad in (0.0, -1.0, math.inf, -math.inf, math.nan):
        sets.append({**{n: 1.0 for n in names}, names[rng.randrange(len(names))]: bad})
    return sets


@pytest.mark.parametrize("model", ["paper", "line"])
def test_a_proved_check_is_one_the_general_check_passes(plain, model):
    import random

    system = plain if model == "paper" else _system(lumped_line_model(4))
    rng = random.Random(15)
    names = list(system.graph.parameter_values)
    proved = refused = 0
    for values in _value_sets(names, rng):
        general = _evaluated_problems(system, values, None)
        if passes_exactly(system, values):
            proved += 1
            assert general == [], (values, general)
        else:
            refused += not not general
        assert law_problems(system, values) == general  # the same answer, word for word, either way
    # the line's segment resistances (R_l) set their efforts (e = R*f): a 0 there is a lossless line, accepted
    assert proved >= 6 and refused >= (5 if model == "paper" else 4)


def test_the_paper_model_is_proved_and_its_refusals_keep_their_words(plain):
    values = plain.graph.parameter_values
    assert passes_exactly(plain, values)
    assert not passes_exactly(plain, values, at={"P1": 1.0})  # away from zero the laws are evaluated
    for name, value, words in (("C_a", 0.0, "capacitance must be positive, got 0"),
                               ("R_p", -2.0, "resistance must be positive, got -2"),
                               ("A", 0.0, "value 1/A divides by zero")):
        problems = law_problems(plain, {name: value})
        assert not passes_exactly(plain, {**values, name: value})
        assert any(words in p for p in problems), problems
        with pytest.raises(ModelError) as caught:
            from ehspcs_sym.laws import check_laws

            check_laws(plain, {name: value})
        assert caught.value.problems == tuple(problems)


@pytest.mark.parametrize("path", [None, MODELS / "rigid_ehspcs.toml", MODELS / "ehspcs_engineering_units.toml",
                                  Path(__file__).parents[1] / "ehspcs_sym" / "data" / "ehspcs_rig.toml"],
                         ids=["builtin", "rigid", "engineering", "rig"])
def test_proved_storages_in_any_model_change_no_check(path):
    """Skipping the proved linear storages gives the same problems as evaluating every law, word for word."""
    import random

    system = compile_graph(load_model(path))
    rng = random.Random(8)
    names = list(system.graph.parameter_values)
    storages = [e for e in system.graph.storages if e.state and e.state in {s.name for s in system.states}]
    points = [None, {storages[0].state: 1e300}, {storages[-1].state: 2.0, **({system.inputs[0]: 5.0} if system.inputs else {})}]
    skipped = refused = 0
    for moved in (None, 0.0, -1.0, 1e-320, 1e300):  # one value moved: to zero, negative, tiny, huge
        values = dict(system.graph.parameter_values)
        if moved is not None:
            values[rng.choice(names)] = moved
        for at in points:
            skipped += len(proved_storages(system, values, at))
            problems = law_problems(system, values, at)
            assert problems == _evaluated_problems(system, values, at, frozenset())
            refused += bool(problems)
    assert skipped > 0 and refused > 0


def test_models_outside_the_class_take_the_general_check():
    rigid = compile_graph(load_model(MODELS / "rigid_ehspcs.toml"))  # a merged inertia
    builtin = compile_graph(load_model(None))  # nonlinear components
    for system in (rigid, builtin):
        assert not passes_exactly(system, system.graph.parameter_values)


def test_a_product_of_powers_is_safe_only_when_its_sign_and_size_are_certain():
    parameters = frozenset({"a", "b"})
    a, b = sympy.symbols("a b", real=True)
    c, m = monomial_of(2 * a / b**3, parameters)
    assert (c, m) == (2, (("a", 1), ("b", -3)))
    assert monomial_of(a + b, parameters) is None and monomial_of(2.5 * a, parameters) is None
    assert monomial_is_safe(c, m, {"a": 1.0, "b": 2.0}, positive=True)
    assert not monomial_is_safe(c, m, {"a": 1.0, "b": -2.0}, positive=True)  # negative
    assert monomial_is_safe(c, m, {"a": 1.0, "b": -2.0}, positive=False)  # a modulus may be negative
    assert not monomial_is_safe(c, m, {"a": 1.0, "b": 0.0}, positive=False)  # a division by zero
    assert not monomial_is_safe(c, m, {"a": 1.0, "b": 1e-120}, positive=True)  # 2e360 overflows a double
    value = 2 * 1e150 / 1e-50**3
    assert math.isinf(value) or value > 1e300  # the check above is not vacuous


# -- exact A, B, C, D ----------------------------------------------------------------------
def _assert_same_matrices(graph):
    """The fast path's A, B, C, D equal the general path's, entry by entry, exactly."""
    exact = exact_state_space(graph)
    assert exact is not None
    general = linearise(compile_graph(graph))
    assert (exact.states, exact.inputs, exact.outputs) == (general.states, general.inputs, general.outputs)
    converted = exact.to_sympy()
    for name in "ABCD":
        assert converted[name].keys() == general.entries[name].keys(), name
        for key, entry in converted[name].items():
            assert sympy.expand(entry - general.entries[name][key]) == 0, (name, key, entry, general.entries[name][key])
    return exact


def _line(lumps: int):
    return parse_model(lumped_line_model(lumps), f"line_{lumps}.toml")


@pytest.mark.parametrize("lumps", [1, 2, 5, 30])
def test_the_line_has_the_general_paths_matrices(lumps):
    _assert_same_matrices(_line(lumps))


def test_the_paper_model_has_the_general_paths_matrices():
    exact = _assert_same_matrices(load_model(PLAIN))
    assert len(exact.entries["A"]) == 28 and exact.states[:3] == ("P1", "P2", "V1")


def test_the_line_of_100_lumps_equals_its_hand_derivation_by_the_fast_path():
    from tests.test_lumped_line import _by_hand

    exact = exact_state_space(_line(100))
    converted = exact.to_sympy()
    rows = {"A": exact.states, "B": exact.states, "C": exact.outputs, "D": exact.outputs}
    cols = {"A": exact.states, "B": exact.inputs, "C": exact.states, "D": exact.inputs}
    expected = _by_hand(100)
    for name in "ABCD":
        derived = {(rows[name][r], cols[name][c]): v for (r, c), v in converted[name].items()}
        assert derived.keys() == expected[name].keys(), name
        for key, value in derived.items():
            assert sympy.expand(value - expected[name][key]) == 0, (name, key, value)


def test_every_test_model_takes_the_fast_path_only_when_it_is_linear():
    inside = {"ehspcs_eq15_plain", "flow_source_line"}
    for path in sorted(MODELS.glob("*.toml")) + [None]:
        graph = load_model(path)
        exact = linear_state_space(assign_causality(graph))
        if path is not None and path.stem in inside:
            _assert_same_matrices(graph)
        else:  # a merged inertia, float constants of unit conversions, nonlinear components
            assert exact is None, path


def test_the_sympy_entries_are_canonical_as_sympy_builds_them():
    exact = exact_state_space(_line(3))
    a, b = sympy.symbols("a b", real=True)
    parameters = frozenset({"a", "b"})
    polynomials = [{(("a", 1), ("b", -2)): Fraction(-3, 2), (): 1, (("b", 1),): -1}, {(("a", -1),): 1},
                   {(): Fraction(5, 7)}, {(("a", 2), ("b", 1)): -1, (("a", 1),): 2}]
    entries = {**{k: p for k, p in exact.entries["A"].items()}, **{(9, k): p for k, p in enumerate(polynomials)}}
    space = ExactStateSpace({"A": entries, "B": {}, "C": {}, "D": {}}, exact.states, exact.inputs, exact.outputs)
    for key, entry in space.to_sympy()["A"].items():
        built = sympy.Add(*(sympy.Mul(sympy.Rational(c.numerator, c.denominator) if isinstance(c, Fraction) else c,
                                      *(make_symbol(n) ** k for n, k in m)) for m, c in entries[key].items()))
        assert entry == built and entry.args == built.args and hash(entry) == hash(built), (entry, built)
    assert parameters and a != b


RLC = """\
format = "ehspcs-bondgraph/1"
name = "rlc"
{top}
bonds = ["E -> j", "j -> R1", "j -> L1", "j -> C1"{bonds}]
[parameters]
R = 10.0
L = 0.5
C = 1e-3
[inputs]
E = {{ unit = "V" }}
[elements]
E  = {{ kind = "Se", {source} }}
j  = {{ kind = "1" }}
R1 = {{ kind = "R", {resistor} }}
L1 = {{ kind = "I", value = "L", state = "p_L" }}
C1 = {{ kind = "C", value = "{capacitance}", state = "q_C" }}
{elements}
[outputs]
i = "{output}"
{extra}
"""


def _rlc(**changes) -> str:
    fields = {"bonds": "", "source": 'input = "E"', "resistor": 'value = "R"', "capacitance": "C",
              "elements": "", "output": "f(L1)", "extra": "", "top": ""}
    return RLC.format(**{**fields, **changes})


def test_the_small_circuit_and_its_variants_in_the_class_match_the_general_path():
    for text in (_rlc(), _rlc(capacitance="2*C/L**2"), _rlc(capacitance="0.5*C"),  # a decimal literal is exact: 1/2 _rlc(output="3*e(C1)/R - f(L1)"),
                 _rlc(extra='[integrators]\ncharge = "f(L1)"', output="charge"),
                 _rlc(top='state_order = ["q_C", "p_L"]'),
                 _rlc(top='state_order = ["charge", "q_C", "p_L"]', extra='[integrators]\ncharge = "2*f(L1)/R"')):
        _assert_same_matrices(parse_model(text, "rlc.toml"))


@pytest.mark.parametrize("changes", [
    {"bonds": ', "S2 -> j"', "elements": 'S2 = { kind = "Se", value = "1.5" }'},  # a constant source: an affine term
    {"resistor": 'effort = "R*f(R1)"'},  # a law given as an expression
    {"resistor": 'effort = "R*f(R1)**3"'},  # a nonlinear law
    {"capacitance": "C + L"},  # not a monomial
    {"output": "e(R1)*f(R1)"},  # a power, not linear
    {"output": "f(L1) + 1"},  # affine
    {"bonds": ', "j -> L2"', "elements": 'L2 = { kind = "I", value = "L", state = "p_2" }'},  # derivative causality
])
def test_models_outside_the_class_take_the_general_path(changes):
    graph = parse_model(_rlc(**changes), "rlc.toml")
    assert exact_state_space(graph) is None
    compile_graph(graph)  # and the general path derives them


def test_a_row_beyond_the_budget_bound_takes_the_general_path():
    resistors = [f"R{k}" for k in range(450)]
    text = _rlc(capacitance="C*L**2*R", bonds="".join(f', "j -> {r}x"' for r in resistors),
                elements="\n".join(f'{r}x = {{ kind = "R", value = "R" }}' for r in resistors))
    graph = parse_model(text, "rlc.toml")
    assert linear_state_space(assign_causality(graph)) is None


def test_an_algebraic_loop_takes_the_general_path():
    text = """\
format = "ehspcs-bondgraph/1"
name = "loop"
bonds = ["E -> j", "j -> R1", "j -> k", "k -> R2", "k -> R3", "j -> L1"]
[parameters]
R = 10.0
L = 0.5
[inputs]
E = { unit = "V" }
[elements]
E  = { kind = "Se", input = "E" }
j  = { kind = "1" }
k  = { kind = "0" }
R1 = { kind = "R", value = "R" }
R2 = { kind = "R", value = "R" }
R3 = { kind = "R", value = "R" }
L1 = { kind = "I", value = "L", state = "p_L" }
[outputs]
i = "f(L1)"
"""
    graph = parse_model(text, "loop.toml")
    system = compile_graph(graph)
    assert exact_state_space(graph) is None or not system.algebraic_loops
    if system.algebraic_loops:
        assert linear_state_space(system.causal) is None
    else:
        _assert_same_matrices(graph)


def test_a_refusal_of_the_fast_path_is_the_general_paths_word_for_word():
    graph = load_model(PLAIN)
    for name, value in (("C_a", 0.0), ("R_p", -1.0), ("A", 0.0), ("D_p", math.inf)):
        bad = graph.with_parameter_values({name: value})
        with pytest.raises(ModelError) as general:
            compile_graph(bad)
        with pytest.raises(ModelError) as fast:
            exact_state_space(bad)
        assert fast.value.problems == general.value.problems
    for tiny in ({"C_a": 5e-324}, {"I_c": 1e-320}):  # not proved, but the general checks pass them
        assert not passes_exactly(compile_graph(graph.with_parameter_values(tiny)), {**graph.parameter_values, **tiny})
        assert _assert_same_matrices(graph.with_parameter_values(tiny)) is not None


# -- random linear bond graphs ---------------------------------------------------------------
def _random_model(rng, size: int) -> str:
    """A random linear bond graph of the fast path's class (causality may still put it outside)."""
    parameters = ["a", "b", "c"]

    def monomial() -> str:
        factors = [f"{rng.choice([1, 2, 3])}/{rng.choice([1, 2, 5])}"]
        factors += [f"{p}**{k}" for p in parameters if (k := rng.choice([-2, -1, 0, 0, 1, 2]))]
        return "*".join(factors)

    bonds, elements, one_ports, used_states = ['"U1 -> j0"'], ['U1 = { kind = "Se", input = "u1" }', 'j0 = { kind = "1" }'], [], []
    junctions = ["j0"]
    for k in range(size):
        at = rng.choice(junctions)
        kind = rng.choice(["C", "I", "R", "C", "I", "R", "TF", "GY", "Sf"] if k else ["I", "C"])
        name = f"{kind}{k}"
        if kind in ("TF", "GY"):
            other = f"j{len(junctions)}"
            junctions.append(other)
            end = rng.choice(["C", "I", "R"])
            elements += [f'{name} = {{ kind = "{kind}", value = "{monomial()}" }}', f'{other} = {{ kind = "{rng.choice("01")}" }}',
                         f'{end}{k}e = {{ kind = "{end}", value = "{monomial()}"' + (f', state = "x{k}e" }}' if end != "R" else " }")]
            bonds += [f'"{at} -> {name}"', f'"{name} -> {other}"', f'"{other} -> {end}{k}e"']
            one_ports.append(f"{end}{k}e")
            continue
        if kind == "Sf":
            elements.append(f'{name} = {{ kind = "Sf", input = "u{k}" }}')
            bonds.append(f'"{name} -> {at}"')
            continue
        state = f', state = "x{k}"' if kind in ("C", "I") else ""
        elements.append(f'{name} = {{ kind = "{kind}", value = "{monomial()}"{state} }}')
        bonds.append(f'"{at} -> {name}"')
        one_ports.append(name)
    if rng.random() < 0.25:  # a bond between two junctions: loops
        first, second = rng.sample(junctions, 2) if len(junctions) > 1 else (None, None)
        if first:
            bonds.append(f'"{first} -> {second}"')
    inputs = sorted({line.split('input = "')[1].split('"')[0] for line in elements if "input" in line})
    outputs = [f'y{k} = "{monomial()}*{rng.choice("ef")}({name}) - {rng.choice("ef")}({rng.choice(one_ports)})"'
               for k, name in enumerate(rng.sample(one_ports, min(2, len(one_ports))))]
    return "\n".join([
        'format = "ehspcs-bondgraph/1"', 'name = "random"', "bonds = [" + ", ".join(bonds) + "]",
        "[parameters]", "a = 2.0", "b = 0.5", "c = 3.0", "[inputs]", *[f"{u} = {{}}" for u in inputs],
        "[elements]", *elements, "[outputs]", *outputs]) + "\n"


def test_random_linear_graphs_have_the_general_paths_matrices():
    import random

    from ehspcs_sym.errors import EhspcsError

    rng = random.Random(2026)
    compared = declined = refused = 0
    for trial in range(60):
        try:
            graph = parse_model(_random_model(rng, rng.randrange(2, 7)), f"random{trial}.toml")
        except EhspcsError:
            continue  # a graph the reader refuses
        try:
            causal = assign_causality(graph)
        except EhspcsError as conflict:
            with pytest.raises(EhspcsError) as fast:
                exact_state_space(graph)
            assert fast.value.problems == conflict.problems
            refused += 1
            continue
        if causal.derivative_storages:  # declined; the general path's merge is slow, not run here
            assert linear_state_space(causal) is None
            declined += 1
            continue
        try:
            general = compile_graph(graph)
        except EhspcsError as refusal:  # the fast path declines or refuses with the same words
            refused += 1
            try:
                assert exact_state_space(graph) is None
            except EhspcsError as fast:
                assert fast.problems == refusal.problems
            continue
        if general.algebraic_loops:
            assert linear_state_space(causal) is None
            declined += 1
            continue
        _assert_same_matrices(graph)
        compared += 1
    assert compared >= 20 and refused + declined >= 20, (compared, declined, refused)
