"""CausalGraph -> SymbolicSystem: explicit state equations from causality.

Causality says which element computes each bond variable, so every effort
and flow has exactly one defining equation (the element laws of the
model-format contract and the junction sums).  The equations form a
dependency graph; its strongly connected components, taken in topological
order (Tarjan), give an explicit evaluation order in linear time.  A
component with more than one variable is an algebraic loop: its resistor
outputs are torn, the rest is evaluated in terms of them, and the small
linear system left is solved symbolically.

A storage in derivative causality has no state: its co-energy variable
``z`` (flow of an I, effort of a C) is an algebraic function of the other
states, so its output ``S*dz/dt`` is linear in the state derivatives; that
linear system is solved too, which is exactly the storage merged into the
storages it is tied to (for two inertias on a rigid shaft: one state, the
inertias added through the moduli between them).

The state equations of the paper's EHSPCS come out as its eq. (15).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

import sympy
from sympy.solvers.solveset import NonlinearError

from ehspcs_sym.budget import MAX_TORN_VARIABLES, BudgetError, bounded_cancel, expanded_terms, node_count, require_size
from ehspcs_sym.causality import CausalGraph, StorageCausality
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.energy_law import integrate_law
from ehspcs_sym.log_cosh import stable_logarithms
from ehspcs_sym.errors import CausalityError
from ehspcs_sym.graph import Bond, BondGraph, Element, ElementKind, LawOutput, effort_symbol, flow_symbol, make_symbol

log = logging.getLogger(__name__)

MAX_CANCELLED_NODES = 200
"""Nodes of a bond variable, once a merge is substituted into it, above which it is not put over one denominator."""
MAX_GCD_TERMS = 16
"""Terms of a numerator or denominator above which a merge's quotient is not reduced by a polynomial gcd."""


@dataclass(frozen=True)
class State:
    """One entry of the state vector: a storage's energy variable or an integrator."""

    name: str
    element: str | None
    kind: str  # "C", "I" or "integrator"

    @property
    def symbol(self) -> sympy.Symbol:
        return make_symbol(self.name)


@dataclass(frozen=True)
class Merge:
    """A storage in derivative causality, merged into the storages it depends on.

    Attributes
    ----------
    element
        The dependent storage.
    into
        The independent storages whose states its co-energy variable uses.
    coupling
        Its co-energy variable (flow of an I, effort of a C) in the states.
    effective
        With a single independent storage ``j``: the combined constant
        ``S_j + sum_k k_k**2 * S_k`` of ``j`` and every storage merged into
        it through a constant modulus ``k_k`` (the same for each of them);
        otherwise None.
    """

    element: str
    into: tuple[str, ...]
    coupling: sympy.Expr
    effective: sympy.Expr | None


@dataclass(frozen=True)
class AlgebraicLoop:
    """A set of bond variables that had to be solved simultaneously."""

    elements: tuple[str, ...]
    bonds: tuple[int, ...]
    torn: tuple[str, ...]


@dataclass(frozen=True)
class SymbolicSystem:
    """Explicit equations ``dx/dt = f(x, u, theta)``, ``y = g(x, u, theta)``.

    Attributes
    ----------
    graph, causal
        Where the equations came from.
    states
        The state vector: storages in model order, then integrators, unless
        the model gives a ``state_order``; merged storages have none.
    inputs, parameters
        Names of ``u`` and ``theta``, in model order.
    rhs
        ``f``, one expression per state.
    output_names, outputs
        ``g``, one expression per output.
    efforts, flows
        The effort and flow of every bond, in bond order.
    merged, algebraic_loops
        What the derivation had to do beyond explicit evaluation.
    storages, stored_energy
        Every C and I (merged ones included) and the energy it stores, in
        the states: ``q**2/(2*C)``, ``p**2/(2*I)``, or the integral of a
        nonlinear law.
    stage_names, stage_powers
        The model's ``[stages]``: named powers for the energy analysis.
    """

    graph: BondGraph
    causal: CausalGraph
    states: tuple[State, ...]
    inputs: tuple[str, ...]
    parameters: tuple[str, ...]
    rhs: tuple[sympy.Expr, ...]
    output_names: tuple[str, ...]
    outputs: tuple[sympy.Expr, ...]
    efforts: tuple[sympy.Expr, ...]
    flows: tuple[sympy.Expr, ...]
    merged: tuple[Merge, ...]
    algebraic_loops: tuple[AlgebraicLoop, ...]
    storages: tuple[str, ...] = ()
    stored_energy: tuple[sympy.Expr, ...] = ()
    stage_names: tuple[str, ...] = ()
    stage_powers: tuple[sympy.Expr, ...] = ()

    @property
    def hamiltonian(self) -> sympy.Expr:
        """Total stored energy ``H(x)``."""
        return sympy.Add(*self.stored_energy)

    @property
    def resistors(self) -> tuple[str, ...]:
        return tuple(e.name for e in self.graph.elements if e.kind is ElementKind.R)

    @property
    def dissipation(self) -> tuple[sympy.Expr, ...]:
        """Power dissipated in each R (``e*f`` on its bond), in :attr:`resistors` order."""
        bonds = self.graph.bonds_of
        return tuple(self.efforts[bonds[r][0].index] * self.flows[bonds[r][0].index] for r in self.resistors)

    @property
    def state_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(s.symbol for s in self.states)

    @property
    def input_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(make_symbol(n) for n in self.inputs)

    @property
    def parameter_symbols(self) -> tuple[sympy.Symbol, ...]:
        return tuple(make_symbol(n) for n in self.parameters)


@paused_collection()
def derive_equations(causal: CausalGraph) -> SymbolicSystem:
    """Derive the explicit state and output equations of a causal bond graph.

    Raises
    ------
    CausalityError
        For a nonlinear or singular algebraic loop, a nonlinear storage in
        derivative causality, or a derivative storage driven by an input.
    """
    graph = causal.graph
    variables = _BondVariables.of(graph)
    definitions = _bond_definitions(causal, variables)
    values: dict[sympy.Symbol, sympy.Expr] = {}
    loops = _solve(definitions, values, _resistor_outputs(causal, variables), graph)
    efforts = [values[e] for e in variables.efforts]
    flows = [values[f] for f in variables.flows]
    storages = [s for s in graph.storages if causal.storage_causality(s.name) is StorageCausality.INTEGRAL]
    states = [State(s.state, s.name, s.kind.value) for s in storages]
    states += [State(i.name, None, "integrator") for i in graph.integrators]
    ports = _port_values(graph, efforts, flows, _placeholders(graph))
    rhs = [efforts[b.index] if s.kind is ElementKind.I else flows[b.index] for s in storages for b in graph.bonds_of[s.name]]
    rhs += [i.expression.xreplace(ports) for i in graph.integrators]
    if graph.state_order:
        position = {name: k for k, name in enumerate(graph.state_order)}
        states, rhs = map(list, zip(*sorted(zip(states, rhs), key=lambda pair: position[pair[0].name]))) if states else ([], [])
    merged: list[Merge] = []
    if causal.derivative_storages:
        merged, solution, rates = _merge_derivative_storages(causal, states, rhs, efforts, flows)
        rhs = [rates.get(s.symbol, f) for s, f in zip(states, rhs)]  # the tied states' rates: solved already
        efforts, flows, rhs = (_substitute(exprs, solution) for exprs in (efforts, flows, rhs))
        _storage_rates(graph, states, rhs, efforts, flows)
        ports = {**_port_values(graph, efforts, flows, _placeholders(graph)), **solution}
    outputs = [o.expression.xreplace(ports) for o in graph.outputs]
    stages = [stage.expression.xreplace(ports) for stage in graph.stages]
    energies = [_stored_energy(causal, s, efforts, flows) for s in graph.storages]
    _check_sizes(graph, states, rhs, outputs)
    return SymbolicSystem(
        graph=graph,
        causal=causal,
        states=tuple(states),
        inputs=tuple(i.name for i in graph.inputs),
        parameters=tuple(p.name for p in graph.parameters),
        rhs=tuple(rhs),
        output_names=tuple(o.name for o in graph.outputs),
        outputs=tuple(outputs),
        efforts=tuple(efforts),
        flows=tuple(flows),
        merged=tuple(merged),
        algebraic_loops=tuple(loops),
        storages=tuple(s.name for s in graph.storages),
        stored_energy=tuple(energies),
        stage_names=tuple(stage.name for stage in graph.stages),
        stage_powers=tuple(stages),
    )


def _storage_rates(graph: BondGraph, states, rhs, efforts, flows) -> None:
    """The bond variable of a storage in integral causality (``f`` of a C, ``e`` of an I) is its state's rate.

    Written as the reduced ``dx/dt`` rather than the junction sum it was
    derived from: once merged storages are substituted that sum is a
    difference of terms nearly equal where the storage is small beside the
    ones merged into it (1e-14 against 1), which cancels in doubles.
    """
    for state, rate in zip(states, rhs):
        if state.element is not None:
            (bond,) = graph.bonds_of[state.element]
            (flows if state.kind == ElementKind.C.value else efforts)[bond.index] = rate


def _stored_energy(causal: CausalGraph, element: Element, efforts, flows) -> sympy.Expr:
    """Energy in a C or I: the integral of its law over its state (``z**2*S/2`` if merged).

    A law given with ``energy = "..."`` uses that energy, once it is checked
    to be the law's integral from zero; otherwise the law is integrated
    within the budgets of :mod:`ehspcs_sym.budget`.
    """
    graph = causal.graph
    where = f"{graph.source}: element {element.name!r}"
    (bond,) = graph.bonds_of[element.name]
    constant = element.law.linear_value
    if causal.storage_causality(element.name) is StorageCausality.DERIVATIVE:
        coupling = flows[bond.index] if element.kind is ElementKind.I else efforts[bond.index]
        return constant * coupling**2 / 2
    state = make_symbol(element.state)
    if constant is not None:
        return state**2 / (2 * constant)
    if element.law.energy is not None:  # stated in the model file, checked against the law by the reader
        energy = stable_logarithms(element.law.energy)  # log((e^z + e^-z)/2) overflows beyond |z| = 710
        return energy - energy.xreplace({state: 0})
    energy = integrate_law(element.law.expression, state, where)
    if energy is None:
        raise BudgetError(
            f"{where}: cannot integrate its law for the stored energy within the budget; "
            f'give energy = "..." explicitly (a function of {element.state} whose derivative is the law)'
        )
    return energy


def _check_sizes(graph: BondGraph, states, rhs, outputs) -> None:
    """Every derived state equation and output within :data:`~ehspcs_sym.budget.MAX_DERIVED_NODES`."""
    for state, expression in zip(states, rhs):
        require_size(expression, f"{graph.source}: element {state.element or state.name!r} (equation of d{state.name}/dt)")
    for output, expression in zip(graph.outputs, outputs):
        require_size(expression, f"{graph.source}: output {output.name!r}")


# -- one defining equation per bond variable -----------------------------------
@dataclass(frozen=True)
class _BondVariables:
    """The unknowns ``e[k]`` and ``f[k]`` of every bond, each symbol created once."""

    efforts: tuple[sympy.Symbol, ...]
    flows: tuple[sympy.Symbol, ...]

    @classmethod
    def of(cls, graph: BondGraph) -> "_BondVariables":
        indices = range(len(graph.bonds))
        return cls(
            tuple(sympy.Symbol(f"e[{k}]", real=True) for k in indices),
            tuple(sympy.Symbol(f"f[{k}]", real=True) for k in indices),
        )

    def effort(self, bond: Bond) -> sympy.Symbol:
        return self.efforts[bond.index]

    def flow(self, bond: Bond) -> sympy.Symbol:
        return self.flows[bond.index]


def _derivative_output(element: str) -> sympy.Symbol:
    return sympy.Symbol(f"d[{element}]", real=True)


def _bond_definitions(causal: CausalGraph, variables: _BondVariables) -> dict[sympy.Symbol, tuple[sympy.Expr, str]]:
    """Each bond variable's defining expression and the element that defines it."""
    definitions: dict[sympy.Symbol, tuple[sympy.Expr, str]] = {}
    for element in causal.graph.elements:
        for variable, expression in _element_equations(causal, element, variables):
            definitions[variable] = (expression, element.name)
    return definitions


def _element_equations(causal: CausalGraph, element: Element, variables: _BondVariables) -> list[tuple[sympy.Symbol, sympy.Expr]]:
    graph, name, kind = causal.graph, element.name, element.kind
    bonds = graph.bonds_of[name]
    _effort, _flow = variables.effort, variables.flow
    if kind.is_junction:
        return _junction_equations(causal, name, kind, bonds, variables)
    if kind.is_two_port:
        return _two_port_equations(causal, element, variables)
    (bond,) = bonds
    sets_effort = causal.effort_setter(bond) == name
    if kind.is_source:
        value = make_symbol(element.input) if element.input else element.value
        return [(_effort(bond) if kind is ElementKind.SE else _flow(bond), value)]
    if kind.is_storage:
        if causal.storage_causality(name) is StorageCausality.DERIVATIVE:
            return [(_flow(bond) if kind is ElementKind.C else _effort(bond), _derivative_output(name))]
        return [(_effort(bond) if kind is ElementKind.C else _flow(bond), element.law.expression)]
    return [_resistor_equation(element, bond, sets_effort, variables)]


def _resistor_equation(element: Element, bond: Bond, sets_effort: bool, variables: _BondVariables) -> tuple[sympy.Symbol, sympy.Expr]:
    """R: ``e = law(f)`` in resistance causality, ``f = law(e)`` in conductance causality."""
    law = element.law
    _effort, _flow = variables.effort, variables.flow
    own = {flow_symbol(element.name): _flow(bond), effort_symbol(element.name): _effort(bond)}
    natural = sets_effort == (law.output is LawOutput.EFFORT)
    # against its law only a linear one can be used (assign_causality guarantees it)
    expression = law.expression if natural else law.inverse
    return (_effort(bond) if sets_effort else _flow(bond)), expression.xreplace(own)


def _junction_equations(causal, name, kind, bonds, variables: _BondVariables) -> list[tuple[sympy.Symbol, sympy.Expr]]:
    """0-junction: common effort, flows sum to zero; 1-junction: the dual.

    The strong bond's summed variable is ``-s_strong * sum(s_b * x_b)`` over
    the other bonds (``s = +1`` into the junction), built as one sum of
    ``+x_b`` and ``-x_b`` terms.
    """
    zero = kind is ElementKind.ZERO
    if zero:
        strong = next(b for b in bonds if causal.effort_setter(b) != name)
        common, summed = variables.effort, variables.flow
    else:
        strong = next(b for b in bonds if causal.effort_setter(b) == name)
        common, summed = variables.flow, variables.effort
    others = [b for b in bonds if b is not strong]
    equations = [(common(b), common(strong)) for b in others]
    sign = -strong.sign_at(name)
    terms = [summed(b) if sign * b.sign_at(name) == 1 else -summed(b) for b in others]
    equations.append((summed(strong), sympy.Add(*terms)))
    return equations


def _two_port_equations(causal: CausalGraph, element: Element, variables: _BondVariables) -> list[tuple[sympy.Symbol, sympy.Expr]]:
    """TF(r): e1 = r*e2, f2 = r*f1.  GY(r): e1 = r*f2, e2 = r*f1 (port 1 in, port 2 out)."""
    port1, port2 = causal.graph.ports(element.name)
    r = element.value
    sets_e1 = causal.effort_setter(port1) == element.name
    e1, f1 = variables.effort(port1), variables.flow(port1)
    e2, f2 = variables.effort(port2), variables.flow(port2)
    if element.kind.is_transformer:
        return [(e1, r * e2), (f2, r * f1)] if sets_e1 else [(e2, e1 / r), (f1, f2 / r)]
    return [(e1, r * f2), (e2, r * f1)] if sets_e1 else [(f2, e1 / r), (f1, e2 / r)]


def _resistor_outputs(causal: CausalGraph, variables: _BondVariables) -> set[sympy.Symbol]:
    """The variables resistors compute: the tearing candidates of algebraic loops."""
    torn = set()
    for name in causal.assumed_resistors:
        (bond,) = causal.graph.bonds_of[name]
        torn.add(variables.effort(bond) if causal.effort_setter(bond) == name else variables.flow(bond))
    return torn


# -- evaluation order -------------------------------------------------------------
def _strongly_connected(nodes: Iterable[sympy.Symbol], edges: Mapping[sympy.Symbol, list[sympy.Symbol]]):
    """Tarjan's algorithm, iterative; components come dependencies first."""
    index: dict[sympy.Symbol, int] = {}
    low: dict[sympy.Symbol, int] = {}
    on_stack: set[sympy.Symbol] = set()
    stack: list[sympy.Symbol] = []
    components = []
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(edges[root]))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(edges[child])))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(component)
    return components


def _solve(definitions, values, tear_candidates, graph: BondGraph) -> list[AlgebraicLoop]:
    """Evaluate every defined variable into ``values``; returns the loops solved."""
    unknown = set(definitions)
    edges = {v: [s for s in expr.free_symbols if s in unknown] for v, (expr, _) in definitions.items()}
    loops = []
    for component in _strongly_connected(definitions, edges):
        variable = component[0]
        if len(component) == 1 and variable not in edges[variable]:
            values[variable] = definitions[variable][0].xreplace(values)
            continue
        loops.append(_solve_loop(component, definitions, values, tear_candidates, graph))
    return loops


def _solve_loop(component, definitions, values, tear_candidates, graph) -> AlgebraicLoop:
    """Tear a loop at its resistor outputs, evaluate the rest, solve for the tears."""
    torn = sorted((v for v in component if v in tear_candidates), key=str) or sorted(component, key=str)
    inner = {v: definitions[v] for v in component if v not in torn}
    _solve(inner, values, set(), graph)  # in terms of the torn variables
    elements = tuple(sorted({definitions[v][1] for v in component}))
    residuals = [t - definitions[t][0].xreplace(values) for t in torn]
    try:
        matrix, rhs = sympy.linear_eq_to_matrix(residuals, torn)
    except NonlinearError:
        raise CausalityError(
            f"{graph.source}: nonlinear algebraic loop among {', '.join(elements)}: "
            "give one of its resistors the other causality or add a storage"
        ) from None
    if len(torn) > MAX_TORN_VARIABLES:
        raise BudgetError(
            f"{graph.source}: algebraic loop among {', '.join(elements)}: {len(torn)} unknowns, more than the "
            f"budget of {MAX_TORN_VARIABLES}; add a storage to break it"
        )
    if matrix.det() == 0:
        raise CausalityError(f"{graph.source}: singular algebraic loop among {', '.join(elements)}")
    solution = {t: bounded_cancel(s) for t, s in zip(torn, matrix.LUsolve(rhs))}
    for expression in solution.values():
        require_size(expression, f"{graph.source}: algebraic loop among {', '.join(elements)}")
    values.update(solution)
    for v in inner:
        values[v] = values[v].xreplace(solution)
    bonds = tuple(sorted({int(str(v)[2:-1]) for v in component}))
    log.info("algebraic loop among %s solved for %s", elements, torn)
    return AlgebraicLoop(elements, bonds, tuple(str(t) for t in torn))


def _placeholders(graph: BondGraph) -> set[sympy.Symbol]:
    """The symbols of the outputs, stages and integrators: where ``e(X)``/``f(X)`` can appear."""
    expressions = [o.expression for o in graph.outputs] + [s.expression for s in graph.stages]
    expressions += [i.expression for i in graph.integrators]
    return set().union(*(e.free_symbols for e in expressions))


def _port_values(graph: BondGraph, efforts, flows, used: set[sympy.Symbol]) -> dict[sympy.Symbol, sympy.Expr]:
    """``e(X)``/``f(X)`` placeholders among ``used`` -> bond expressions.

    ``e(X)`` and ``f(X)`` are the port variables of a one-port ``X``, ``e(X)``
    the common effort of a 0-junction, ``f(X)`` the common flow of a
    1-junction.
    """
    ports = {}
    for symbol in used:
        name = symbol.name
        if len(name) < 4 or name[1] != "(" or name[-1] != ")" or name[0] not in "ef":
            continue
        element = graph.element.get(name[2:-1])
        if element is None:
            continue
        first = graph.bonds_of[element.name][0]
        if name[0] == "e" and (element.kind.is_one_port or element.kind is ElementKind.ZERO):
            ports[symbol] = efforts[first.index]
        elif name[0] == "f" and (element.kind.is_one_port or element.kind is ElementKind.ONE):
            ports[symbol] = flows[first.index]
    return ports


def _substitute(expressions, solution):
    """Apply a merge's solution; the rows it touches are put over a common denominator.

    A row larger than :data:`MAX_CANCELLED_NODES` once substituted (the
    bond variables along a long chain of merged storages, each a sum over
    the storages beyond it) is kept as substituted: exact, its size that of
    the bond structure, and every ``d_k`` in it already in reduced form.
    ``cancel`` would expand it into a polynomial with a term per path.
    """
    unknowns = set(solution)
    return [_reduced(e.xreplace(solution)) if e.free_symbols & unknowns else e for e in expressions]


def _reduced(expression: sympy.Expr) -> sympy.Expr:
    if node_count(expression, MAX_CANCELLED_NODES) > MAX_CANCELLED_NODES:
        return expression
    return sympy.factor_terms(bounded_cancel(expression))


# -- derivative causality -----------------------------------------------------------
@dataclass(frozen=True)
class _DerivativeStorage:
    """A storage in derivative causality: ``d = S * sum_x dz/dx * dx/dt`` over the states ``x`` its ``z`` uses."""

    output: sympy.Symbol
    constant: sympy.Expr
    gradient: tuple[tuple[sympy.Symbol, sympy.Expr], ...]


def _merge_derivative_storages(causal: CausalGraph, states, rhs, efforts, flows):
    """Solve ``d_k = S_k * sum_j dz_k/dx_j * f_j(d)`` for the derivative-storage outputs ``d_k``.

    The unknowns taken are the rates ``r_j = dx_j/dt`` of the states the
    couplings use, not the ``d_k``: with ``P = [S_k dz_k/dx_j]`` and
    ``f(d) = a + B d``, ``(I - B P) r = a`` has one row per such state
    (one for any number of capacitors on one node, or of inertias geared to
    one shaft), and ``d = P r``.  Sylvester's identity
    ``det(I - P B) = det(I - B P)`` makes it the same solution as
    ``(I - P B) d = P a``; every entry is kept in reduced rational form, so
    a group of merged storages gives ``a / (1 + sum_k k_k**2 S_k / S_j)``
    put over one denominator, the storages' constants summed once, never a
    nest of ``1 - x/(1 + x)`` that cancels in doubles.

    Returns the merges, the substitution ``{d_k: expression, eliminated
    state: S_k*z_k}`` and the solved rates ``{x_j: dx_j/dt}`` (the state
    equations of the storages merged into).
    """
    graph = causal.graph
    state_symbols = [s.symbol for s in states]
    dependents, merges, eliminated = [], [], {}
    for name in causal.derivative_storages:
        element = graph.element[name]
        coupling = _checked_coupling(causal, element, efforts, flows, states)
        gradient = tuple((x, coupling.diff(x)) for x in state_symbols if coupling.has(x))
        dependents.append(_DerivativeStorage(_derivative_output(name), element.law.linear_value, gradient))
        eliminated[make_symbol(element.state)] = element.law.linear_value * coupling
        merges.append(_describe_merge(graph, element, coupling, states))
    rates = _tied_rates(graph, dependents, dict(zip(state_symbols, rhs)))
    solution = {d.output: _derivative_value(d, rates) for d in dependents}
    solution.update({k: v.xreplace(solution) for k, v in eliminated.items()})
    merges = _with_group_constants(graph, merges)
    for merge in merges:
        log.info("merged %s into %s", merge.element, ", ".join(merge.into))
    return merges, solution, {x: sympy.factor_terms(r) for x, r in rates.items()}


def _derivative_value(storage: _DerivativeStorage, rates: Mapping[sympy.Symbol, sympy.Expr]) -> sympy.Expr:
    """``d = S * sum_x dz/dx * r_x``; tied to one state, ``(S * dz/dx) * r_x``, each factor reduced.

    (Putting the product over one denominator would only multiply out the
    rate's numerator: its gcd with the rest is 1 in the generic case.)
    """
    if len(storage.gradient) == 1:
        ((x, slope),) = storage.gradient
        return bounded_cancel(storage.constant * slope) * rates[x]
    return bounded_cancel(storage.constant * sympy.Add(*(slope * rates[x] for x, slope in storage.gradient)))


def _checked_coupling(causal: CausalGraph, element: Element, efforts, flows, states: Sequence[State]) -> sympy.Expr:
    """The co-energy variable of a derivative storage, refused unless it can be merged."""
    graph, name = causal.graph, element.name
    (bond,) = graph.bonds_of[name]
    coupling = flows[bond.index] if element.kind is ElementKind.I else efforts[bond.index]
    where = f"{graph.source}: element {name!r} (derivative causality)"
    if element.law.linear_value is None:
        raise CausalityError(f"{where}: {_unmergeable_hint(element, coupling, states)}")
    if coupling.free_symbols & {make_symbol(i.name) for i in graph.inputs}:
        raise CausalityError(f"{where}: its {'flow' if element.kind is ElementKind.I else 'effort'} follows an input, whose derivative is unknown")
    if any(coupling.has(_derivative_output(n)) for n in causal.derivative_storages):
        raise CausalityError(f"{where}: it is tied only to other derivative storages")
    return coupling


def _unmergeable_hint(element: Element, coupling: sympy.Expr, states: Sequence[State]) -> str:
    """Why a nonlinear storage in derivative causality is refused, and the element that frees it.

    A C shares its effort with the storages it is tied to (a 0-junction: one
    pressure); only a resistance between them (a 1-junction with an R, as a
    ``hydraulic_line`` is) gives it an effort of its own: another compliance
    on the node shares the same effort.  An I shares its flow (a 1-junction:
    one speed); only a compliance between them (a 0-junction with a C, as a
    ``compliant_shaft`` is) frees it, not another resistance on the junction.
    """
    others = [s.element or s.name for s in states if coupling.has(s.symbol)]
    tied = f" with {', '.join(repr(o) for o in others)}" if others else ""
    if element.kind is ElementKind.I:
        return (f"a nonlinear storage cannot be merged: it shares its flow{tied}; put a compliance between them "
                "(a 0-junction with a C, e.g. a compliant_shaft), not a resistance on the same junction")
    return (f"a nonlinear storage cannot be merged: it shares its effort{tied}; put a resistance between them "
            "(a 1-junction with an R, e.g. a hydraulic_line), not another compliance on the same node")


def _tied_rates(graph: BondGraph, dependents, rhs_of) -> dict[sympy.Symbol, sympy.Expr]:
    """``dx/dt`` of every state a coupling uses, free of the ``d_k``: ``(I - B P) r = a`` solved exactly."""
    tied = list(dict.fromkeys(x for d in dependents for x, _ in d.gradient))
    unknowns = [sympy.Symbol(f"r[{x}]", real=True) for x in tied]
    rate = dict(zip(tied, unknowns))
    in_rates = {d.output: d.constant * sympy.Add(*(g * rate[x] for x, g in d.gradient)) for d in dependents}
    equations = [r - rhs_of[x].xreplace(in_rates) for x, r in zip(tied, unknowns)]
    try:
        matrix, vector = sympy.linear_eq_to_matrix(equations, unknowns)
    except NonlinearError:
        raise CausalityError(f"{graph.source}: derivative-causality storages enter nonlinearly") from None
    values = _solve_reduced(matrix, vector)
    if values is None:
        names = ", ".join(str(d.output)[2:-1] for d in dependents)
        raise CausalityError(f"{graph.source}: the storages in derivative causality ({names}) leave their states' rates undetermined")
    return dict(zip(tied, values))


def _solve_reduced(matrix: sympy.Matrix, vector: sympy.Matrix) -> list[sympy.Expr] | None:
    """Gauss-Jordan elimination keeping every entry a reduced rational function; None if singular.

    Each pivot step cancels what it writes, so the entries stay the size of
    the minors they are, not the nested quotients of a symbolic LU.
    """
    n = matrix.rows
    rows = [[bounded_cancel(matrix[i, j]) for j in range(n)] + [bounded_cancel(vector[i])] for i in range(n)]
    for column in range(n):
        pivot = next((i for i in range(column, n) if rows[i][column] != 0), None)
        if pivot is None:
            return None
        rows[column], rows[pivot] = rows[pivot], rows[column]
        head = rows[column][column]
        rows[column] = [_quotient(v, head) for v in rows[column]]
        for i in range(n):
            factor = rows[i][column]
            if i != column and factor != 0:
                rows[i] = [bounded_cancel(a - factor * b) for a, b in zip(rows[i], rows[column])]
    return [row[n] for row in rows]


def _quotient(numerator: sympy.Expr, denominator: sympy.Expr) -> sympy.Expr:
    """``numerator / denominator`` of two reduced rational functions, itself reduced when it is small.

    With more than :data:`MAX_GCD_TERMS` terms on a side, the polynomial gcd
    of the two (heuristic, in as many variables as the model has parameters)
    costs seconds where it is nearly always 1: the quotient is then kept as
    ``(n1*d2) / (d1*n2)``, factors the same on both sides cancelled and
    nothing multiplied out.
    """
    if expanded_terms(numerator) <= MAX_GCD_TERMS and expanded_terms(denominator) <= MAX_GCD_TERMS:
        return bounded_cancel(numerator / denominator)
    n1, d1 = sympy.fraction(numerator)
    n2, d2 = sympy.fraction(denominator)
    return sympy.Mul(n1, d2) / sympy.Mul(d1, n2)


def _describe_merge(graph: BondGraph, element: Element, coupling: sympy.Expr, states) -> Merge:
    used = [s for s in states if coupling.has(s.symbol)]
    into = tuple(s.element or s.name for s in used)
    effective = None
    if len(used) == 1 and used[0].element is not None:
        independent = graph.element[used[0].element]
        constant = independent.law.linear_value
        if constant is not None:
            ratio = bounded_cancel(coupling * constant / used[0].symbol)
            if not ratio.free_symbols & {s.symbol for s in states}:
                effective = ratio**2 * element.law.linear_value  # this storage's share, referred to the independent one
    return Merge(element.name, into, coupling, effective)


def _with_group_constants(graph: BondGraph, merges: list[Merge]) -> list[Merge]:
    """Each merge's ``effective``: the independent storage's constant plus every share referred to it.

    All the storages merged into one independent storage ``j`` through
    constant moduli store ``(S_j + sum_k k_k**2 S_k) z_j**2 / 2``: that sum,
    built once per group, is the combined constant reported for each.
    """
    shares: dict[str, list[sympy.Expr]] = {}
    for merge in merges:
        if merge.effective is not None:
            shares.setdefault(merge.into[0], []).append(merge.effective)
    combined = {j: sympy.factor_terms(sympy.Add(graph.element[j].law.linear_value, *s)) for j, s in shares.items()}
    return [merge if merge.effective is None else replace(merge, effective=combined[merge.into[0]]) for merge in merges]
