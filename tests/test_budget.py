"""Budgets on the sympy work that can explode: counted, never timed, and a refusal names the element."""

from __future__ import annotations

import math
import time

import pytest
import sympy

from ehspcs_sym.budget import BudgetError, bounded_cancel, bounded_simplify, expanded_terms, node_count, require_size
from ehspcs_sym.energy_law import integrate_law
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from tests.test_bad_models import GOOD

a, b, c, q, C = sympy.symbols("a b c q C", real=True)


@pytest.mark.parametrize(
    "expression",
    [(a + b) ** 5, (a + b + c) ** 4 * (a - 1), a * (b + c) + (a + 1) ** 3 / (b + 2), (a + b) ** -3 + c],
)
def test_the_expansion_bound_is_an_upper_bound(expression):
    expanded = sympy.expand(sympy.numer(sympy.together(expression))) + sympy.expand(sympy.denom(sympy.together(expression)))
    assert expanded_terms(expression) >= len(sympy.Add.make_args(expanded)) / 2


def test_the_bounds_saturate_without_expanding():
    huge = (a + b + c + q + C) ** 64  # C(68, 4) = 814385 terms
    assert math.comb(68, 4) == 814385 and expanded_terms(huge) == 2001
    start = time.process_time()
    assert bounded_cancel(huge / (a + 1) + 1) == huge / (a + 1) + 1  # kept exact, not expanded
    assert bounded_simplify(huge - huge / 2) == huge / 2
    assert node_count(sympy.Add(*sympy.symbols("x0:5000")), 100) == 101
    assert time.process_time() - start < 2.0
    assert bounded_cancel((a**2 - 1) / (a - 1)) == a + 1


def test_a_law_whose_cancel_would_explode_compiles_in_time():
    text = GOOD.replace('R1 = { kind = "R", value = "R" }', 'R1 = { kind = "R", effort = "f(R1)*(R + L + C + R*L)**64" }')
    start = time.process_time()
    system = compile_graph(parse_model(text, source="rlc.toml"))
    assert time.process_time() - start < 10.0
    assert system.rhs[0].has((sympy.Symbol("R", real=True) + sympy.Symbol("L", real=True) + sympy.Symbol("C", real=True)
                              + sympy.Symbol("R", real=True) * sympy.Symbol("L", real=True)) ** 64)


def test_derived_size_is_bounded():
    with pytest.raises(BudgetError, match="element 'X'.*more than 10 nodes"):
        require_size(sympy.Add(*sympy.symbols("x0:20")), "element 'X'", limit=10)


@pytest.mark.parametrize(
    "law, energy",
    [
        (q**3 / C, q**4 / (4 * C)),
        (q / (C * (1 + q**2)), sympy.log(1 + q**2) / (2 * C)),
        (sympy.tanh(q) / C, sympy.log(sympy.cosh(q)) / C),
        (sympy.sign(q) * sympy.sqrt(sympy.Abs(q)), None),  # checked numerically below
    ],
)
def test_energies_are_integrated_from_zero(law, energy):
    result = integrate_law(law, q)
    assert result is not None
    for sample in (-1.7, 0.3, 2.2):
        values = {q: sample, C: 0.5}
        if energy is None:  # 2/3 |q|^(3/2), by hand
            expected = 2 / 3 * abs(sample) ** 1.5
        else:
            expected = float(energy.subs(values))
        assert float(result.subs(values)) == pytest.approx(expected, rel=1e-12)


def test_an_energy_out_of_reach_is_refused_quickly():
    start = time.process_time()
    assert integrate_law(sympy.exp(q**2) * sympy.tanh(q) / C, q) is None
    assert integrate_law(sympy.exp(sympy.exp(q)) * sympy.cos(q), q) is None  # needs Ei: not printable
    assert time.process_time() - start < 5.0


def test_a_given_energy_is_used_after_it_is_checked():
    text = GOOD.replace(
        'C1 = { kind = "C", value = "C", state = "q_C" }',
        'C1 = { kind = "C", effort = "(exp(q_C**2) - 1)*q_C/C", energy = "(exp(q_C**2) - 1 - q_C**2)/(2*C)", state = "q_C" }',
    )
    system = compile_graph(parse_model(text, source="rlc.toml"))
    energy = system.stored_energy[system.storages.index("C1")]
    q_C, cap = sympy.symbols("q_C C", real=True)
    assert sympy.simplify(energy.diff(q_C) - (sympy.exp(q_C**2) - 1) * q_C / cap) == 0


def test_models_above_the_size_limit_are_refused_before_any_work():
    from ehspcs_sym.errors import ModelError
    from ehspcs_sym.model.checks import MAX_ELEMENTS, refuse_oversized

    refuse_oversized({f"e{k}": {} for k in range(MAX_ELEMENTS)}, "big.toml")  # at the limit: accepted
    with pytest.raises(ModelError, match=rf"big.toml: {MAX_ELEMENTS + 1} elements, more than the limit of {MAX_ELEMENTS}"):
        refuse_oversized({f"e{k}": {} for k in range(MAX_ELEMENTS + 1)}, "big.toml")


def test_dense_numeric_matrices_are_refused_above_their_limit():
    from ehspcs_sym.errors import ModelError
    from ehspcs_sym.statespace import MAX_DENSE_STATES, StateSpace

    names = tuple(f"x{k}" for k in range(MAX_DENSE_STATES + 1))
    space = StateSpace(entries={m: {} for m in "ABCD"}, states=names, inputs=("u",), outputs=("y",))
    with pytest.raises(ModelError, match=r"5001 states, inputs or outputs: the dense numeric A, B, C, D would take about 0.2 GB"):
        space.numeric({})
