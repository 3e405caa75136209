"""The pipeline in one place: model file -> BondGraph -> CausalGraph -> SymbolicSystem.

Each stage is its own module; this one only chains them, in a fixed order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from ehspcs_sym.causality import assign_causality
from ehspcs_sym.collection import paused_collection
from ehspcs_sym.equations import SymbolicSystem, derive_equations
from ehspcs_sym.graph import BondGraph
from ehspcs_sym.laws import check_laws, constants_proved
from ehspcs_sym.linear import ExactStateSpace, linear_state_space
from ehspcs_sym.model.checks import override_parameters
from ehspcs_sym.model.format import load_model


@paused_collection()
def compile_graph(graph: BondGraph) -> SymbolicSystem:
    """Assign causality to a validated bond graph, derive its equations, check its laws for its values."""
    system = derive_graph(graph)
    check_laws(system)
    return system


@paused_collection()
def derive_graph(graph: BondGraph) -> SymbolicSystem:
    """Assign causality to a validated bond graph and derive its equations, its laws not checked (``check``
    reports a model's dimensional problems before its laws' values are judged: a law whose terms differ in
    dimension has no meaningful slope)."""
    return derive_equations(assign_causality(graph))


@paused_collection()
def exact_state_space(graph: BondGraph) -> ExactStateSpace | None:
    """Graph -> exact A, B, C, D of a linear model by the fast path, checked as :func:`compile_graph` checks; else None.

    The matrices are those of ``linearise(compile_graph(graph))`` as exact
    coefficient maps (:mod:`ehspcs_sym.linear`), derived without building
    the sympy equations.  None for a model outside the fast path's class:
    the caller takes the general path.

    Raises
    ------
    CausalityError
        As :func:`~ehspcs_sym.causality.assign_causality`.
    ModelError
        As :func:`compile_graph`, word for word: when the law checks are not
        proved exactly, the general path runs and refuses.
    """
    exact = linear_state_space(assign_causality(graph))
    if exact is not None and not constants_proved(graph, graph.parameter_values):
        compile_graph(graph)  # not proved: the general checks decide, and word a refusal
    return exact


def compile_model(model: str | Path | None = None, parameters: Mapping[str, float] | None = None) -> SymbolicSystem:
    """Load a model file (the built-in paper model if None) and derive its equations.

    Parameters
    ----------
    model
        Path of an ``ehspcs-bondgraph/1`` file.
    parameters
        Parameter values overriding the file's (``--set``).
    """
    return compile_graph(load_graph(model, parameters))


def load_graph(model: str | Path | None = None, parameters: Mapping[str, float] | None = None) -> BondGraph:
    """Load a model file (the built-in paper model if None) with ``parameters`` overriding its values (``--set``)."""
    graph = load_model(model)
    if parameters:
        graph = override_parameters(graph, parameters)
    return graph


def with_parameter_values(system: SymbolicSystem, values: Mapping[str, float]) -> SymbolicSystem:
    """The same derived system with other parameter values, checked as ``--set`` is; nothing is re-derived.

    The equations are symbolic in the parameters, so only the graph's values
    change; the compiled library (keyed by structure) is shared, and
    :func:`~ehspcs_sym.codegen.build.build_library` pushes the new values.

    Raises
    ------
    ModelError
        For an unknown name or a value the model does not allow.
    """
    graph = override_parameters(system.graph, values)
    return replace(system, graph=graph, causal=replace(system.causal, graph=graph))
