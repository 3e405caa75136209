"""Many storages merged into one (derivative causality): compact, exact and well-conditioned.

N capacitors on one 0-junction fed by a current source and drained by a
resistor share one voltage ``e = q_C0/C0``, so KCL gives
``(C0 + ... + C_{N-1}) de/dt = Q - e/R0``: ``dq_C0/dt = (C0 R0 Q - q_C0)/(R0 sum C)``
and ``A = -1/(R0 sum C)``.  A gear train of N inertias ``J_k`` with viscous
losses ``b_k``, joined by transformers ``w_{k+1} = r_k w_k`` and driven by a
torque ``T`` on the first shaft, reflects everything to shaft 0 through the
ratios squared (``rho_k = r_0 ... r_{k-1}``): ``J_eq dw_0/dt = T - b_eq w_0``,
``J_eq = sum J_k rho_k**2``, ``b_eq = sum b_k rho_k**2``, so with the state
``p_J0 = J0 w_0``: ``dp_J0/dt = (J0 T - b_eq p_J0)/J_eq`` and ``A = -b_eq/J_eq``.

These hand formulas are the oracles.  The merge used to solve the dependent
storages' outputs by a symbolic LU and substitute the nested quotients:
expressions that grew exponentially with N (7 capacitors did not finish in
100 s) and held ``1 - x/(1 + x)``, which cancels in doubles at C values
1e-14 against 1.
"""

from __future__ import annotations

import math
import random
import time
from fractions import Fraction

import pytest
import sympy

from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise


def _number(value) -> str:
    return repr(float(value))


def parallel_capacitors(capacitances, resistance=2.0) -> str:
    n = len(capacitances)
    bonds = ", ".join(['"Qs -> n"', '"n -> R0"'] + [f'"n -> C{k}"' for k in range(n)])
    lines = ['format = "ehspcs-bondgraph/1"', 'name = "caps"', f"bonds = [{bonds}]", "[parameters]"]
    lines += [f"R0 = {_number(resistance)}"] + [f"C{k} = {_number(c)}" for k, c in enumerate(capacitances)]
    lines += ["[inputs]", 'Q = { unit = "A" }', "[elements]", 'Qs = { kind = "Sf", input = "Q" }', 'n = { kind = "0" }']
    lines += ['R0 = { kind = "R", value = "R0" }'] + [f'C{k} = {{ kind = "C", value = "C{k}" }}' for k in range(n)]
    lines += ["[outputs]", 'p = "e(n)"']
    return "\n".join(lines) + "\n"


def gear_train(inertias, losses, ratios) -> str:
    n = len(inertias)
    bonds = ['"Ts -> j0"']
    for k in range(n):
        bonds += [f'"j{k} -> J{k}"', f'"j{k} -> b{k}"'] + ([f'"j{k} -> r{k}"', f'"r{k} -> j{k + 1}"'] if k < n - 1 else [])
    lines = ['format = "ehspcs-bondgraph/1"', 'name = "gears"', f"bonds = [{', '.join(bonds)}]", "[parameters]"]
    lines += [f"J{k} = {_number(v)}" for k, v in enumerate(inertias)] + [f"b{k} = {_number(v)}" for k, v in enumerate(losses)]
    lines += [f"r{k} = {_number(v)}" for k, v in enumerate(ratios)]
    lines += ["[inputs]", 'T = { unit = "N*m" }', "[elements]", 'Ts = { kind = "Se", input = "T" }']
    for k in range(n):
        lines += [f'j{k} = {{ kind = "1" }}', f'J{k} = {{ kind = "I", value = "J{k}" }}', f'b{k} = {{ kind = "R", value = "b{k}" }}']
        lines += [f'r{k} = {{ kind = "TF", value = "r{k}" }}'] if k < n - 1 else []
    lines += ["[outputs]", 'w = "f(j0)"']
    return "\n".join(lines) + "\n"


def _compile(text: str):
    return compile_graph(parse_model(text, source="test.toml"))


def _symbol(name: str) -> sympy.Symbol:
    return sympy.Symbol(name, real=True)


def _capacitor_rate(n: int) -> sympy.Expr:
    C = [_symbol(f"C{k}") for k in range(n)]
    R0, Q, q = _symbol("R0"), _symbol("Q"), _symbol("q_C0")
    return (C[0] * R0 * Q - q) / (R0 * sympy.Add(*C))


def _reflected(n: int) -> tuple[sympy.Expr, sympy.Expr]:
    """``J_eq`` and ``b_eq`` referred to shaft 0."""
    rho = [sympy.Mul(*(_symbol(f"r{i}") for i in range(k))) for k in range(n)]
    return (
        sympy.Add(*(_symbol(f"J{k}") * rho[k] ** 2 for k in range(n))),
        sympy.Add(*(_symbol(f"b{k}") * rho[k] ** 2 for k in range(n))),
    )


def _gear_rate(n: int) -> sympy.Expr:
    J_eq, b_eq = _reflected(n)
    return (_symbol("J0") * _symbol("T") - b_eq * _symbol("p_J0")) / J_eq


def _equal_at_rational_points(derived: sympy.Expr, expected: sympy.Expr, points: int = 3) -> None:
    """Exact equality at random positive rational parameter, state and input values."""
    generator = random.Random(7)
    names = sorted(derived.free_symbols | expected.free_symbols, key=str)
    for _ in range(points):
        at = {s: sympy.Rational(generator.randint(1, 97), generator.randint(1, 89)) for s in names}
        assert derived.xreplace(at) == expected.xreplace(at)


@pytest.mark.parametrize("n", range(2, 13))
def test_parallel_capacitors_add_up_exactly(n):
    """dq_C0/dt = (C0 R0 Q - q_C0)/(R0 sum C): exact, in reduced form, one state, the group's constant summed."""
    system = _compile(parallel_capacitors([0.01 * (k + 1) for k in range(n)]))
    assert [s.name for s in system.states] == ["q_C0"]
    (rhs,) = system.rhs
    assert sympy.cancel(rhs - _capacitor_rate(n)) == 0
    _equal_at_rational_points(rhs, _capacitor_rate(n))
    assert sympy.count_ops(rhs) <= 2 * n + 8  # one sum of the capacitances, not a nest
    C = [_symbol(f"C{k}") for k in range(n)]
    assert [m.effective for m in system.merged] == [sympy.Add(*C)] * (n - 1)
    # each dependent capacitor takes its share of the current: f_Ck = Ck * de/dt
    for k, bond in ((k, b) for b in system.graph.bonds for k in range(1, n) if b.head == f"C{k}"):
        assert sympy.cancel(system.flows[bond.index] - C[k] / C[0] * rhs) == 0


@pytest.mark.parametrize("n", range(2, 13))
def test_gear_train_reflects_through_the_ratios_squared(n):
    """dp_J0/dt = (J0 T - b_eq p_J0)/J_eq with J_eq, b_eq the inertias and losses through rho_k**2."""
    system = _compile(gear_train([0.1 * (k + 1) for k in range(n)], [0.01 * (k + 1) for k in range(n)], [1.5 + 0.5 * k for k in range(n - 1)]))
    assert [s.name for s in system.states] == ["p_J0"]
    (rhs,) = system.rhs
    _equal_at_rational_points(rhs, _gear_rate(n))
    if n <= 6:
        assert sympy.cancel(rhs - _gear_rate(n)) == 0
    J_eq, _ = _reflected(n)
    assert all(sympy.expand(m.effective - J_eq) == 0 for m in system.merged)
    assert sympy.simplify(system.outputs[0] - _symbol("p_J0") / _symbol("J0")) == 0


def _relative_error(derived: float, expected: float) -> float:
    return abs(derived - expected) / abs(expected)


@pytest.mark.parametrize("n", [2, 5, 12])
def test_capacitors_1e14_apart_keep_full_precision(n):
    """C alternating 1e-14 and 1 (hydraulic and electric magnitudes side by side): A = -1/(R0 sum C) to 1e-13."""
    capacitances = [1e-14 if k % 2 == 0 else 1.0 for k in range(n)]
    system = _compile(parallel_capacitors(capacitances, resistance=3.0))
    numeric = linearise(system).numeric(system.graph.parameter_values)
    total = math.fsum(Fraction(repr(c)) for c in capacitances)  # the exact decimals the model writes
    assert _relative_error(float(numeric.A[0, 0]), float(-1 / (3 * Fraction(total)))) <= 1e-13
    assert _relative_error(float(numeric.B[0, 0]), float(Fraction("1e-14") / Fraction(total))) <= 1e-13


@pytest.mark.parametrize("n", [2, 5, 12])
def test_gear_train_1e14_apart_keeps_full_precision(n):
    """Inertias and losses alternating 1e-14 and 1 through ratios 10 and 0.1: A = -b_eq/J_eq to 1e-13."""
    inertias = [1e-14 if k % 2 == 0 else 1.0 for k in range(n)]
    losses = [1.0 if k % 2 == 0 else 1e-14 for k in range(n)]
    ratios = [10.0 if k % 2 == 0 else 0.1 for k in range(n - 1)]
    system = _compile(gear_train(inertias, losses, ratios))
    numeric = linearise(system).numeric(system.graph.parameter_values)
    rho = [math.prod(Fraction(repr(r)) for r in ratios[:k]) for k in range(n)]
    J_eq = sum(Fraction(repr(j)) * rho[k] ** 2 for k, j in enumerate(inertias))
    b_eq = sum(Fraction(repr(b)) * rho[k] ** 2 for k, b in enumerate(losses))
    assert _relative_error(float(numeric.A[0, 0]), float(-b_eq / J_eq)) <= 1e-13


def test_a_long_gear_train_derives_in_seconds():
    """25 geared inertias: the merge is linear in the chain, not exponential (it ran for minutes)."""
    n = 25
    text = gear_train([0.1 * (k + 1) for k in range(n)], [0.01 * (k + 1) for k in range(n)], [1.0 + 0.04 * k for k in range(n - 1)])
    start = time.process_time()
    system = _compile(text)
    elapsed = time.process_time() - start
    assert elapsed < 30.0, f"{elapsed:.1f} s of CPU for a 25-inertia gear train"
    (rhs,) = system.rhs
    _equal_at_rational_points(rhs, _gear_rate(n), points=1)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    J_eq, b_eq = _reflected(n)
    values = {_symbol(k): sympy.Rational(repr(v)) for k, v in system.graph.parameter_values.items()}
    assert _relative_error(float(numeric.A[0, 0]), float((-b_eq / J_eq).xreplace(values))) <= 1e-13


def test_the_independent_storage_flow_is_its_reduced_rate():
    """f of C0's bond is dq_C0/dt itself, not Q - e/R0 - sum f_Ck: at C0 = 1e-14 beside 1 F that sum cancels."""
    capacitances = [1e-14, 1.0, 1.0]
    system = _compile(parallel_capacitors(capacitances, resistance=3.0))
    (bond,) = [b for b in system.graph.bonds if b.head == "C0"]
    assert system.flows[bond.index] == system.rhs[0]
    at = {"Q": 2.0, "q_C0": 1e-14, **system.graph.parameter_values}
    f = sympy.lambdify([_symbol(n) for n in at], system.flows[bond.index])(*at.values())
    C0, total = Fraction("1e-14"), Fraction("1e-14") + 2
    exact = (C0 * 3 * 2 - Fraction(1e-14)) / (3 * total)  # (C0 R0 Q - q)/(R0 sum C)
    assert _relative_error(f, float(exact)) <= 1e-13
