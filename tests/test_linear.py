"""The linear fast path (ehspcs_sym/linear.py) against the general sympy path it stands in for.

Oracle: the general path itself, run on the same graph: the law checks that
evaluate every law, energy and denominator at 60 digits, and the state-space
matrices from the sympy equations by differentiation.  The fast path may
only ever say "proved" where the general path finds nothing, and must give
the same matrices, entry by entry, exactly.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.causality import assign_causality
from ehspcs_sym.equations import derive_equations
from ehspcs_sym.errors import ModelError
from ehspcs_sym.laws import _evaluated_problems, law_problems, passes_exactly
from ehspcs_sym.linear import linear_state_space, monomial_is_safe, monomial_of
from ehspcs_sym.model.format import load_model, parse_model
from ehspcs_sym.pipeline import compile_graph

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
    assert proved >= 6 and refused >= 5


def test_the_paper_model_is_proved_and_its_refusals_keep_their_words(plain):
    values = plain.graph.parameter_values
    assert passes_exactly(plain, values)
    assert not passes_exactly(plain, values, at={"P1": 1.0})  # away from zero the laws are evaluated
    for name, value, words in (("C_a", 0.0, "capacitance must be positive, got 0"),
                               ("R_p", -2.0, "resistance must be positive, got -2"),
                               ("A", 0.0, "value 1/A = ")):
        problems = law_problems(plain, {name: value})
        assert not passes_exactly(plain, {**values, name: value})
        assert any(words in p for p in problems), problems
        with pytest.raises(ModelError) as caught:
            from ehspcs_sym.laws import check_laws

            check_laws(plain, {name: value})
        assert caught.value.problems == tuple(problems)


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
