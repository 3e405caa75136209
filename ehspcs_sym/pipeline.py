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
from ehspcs_sym.laws import check_laws
from ehspcs_sym.model.checks import override_parameters
from ehspcs_sym.model.format import load_model


@paused_collection()
def compile_graph(graph: BondGraph) -> SymbolicSystem:
    """Assign causality to a validated bond graph, derive its equations, check its laws for its values."""
    system = derive_equations(assign_causality(graph))
    check_laws(system)
    return system


def compile_model(model: str | Path | None = None, parameters: Mapping[str, float] | None = None) -> SymbolicSystem:
    """Load a model file (the built-in paper model if None) and derive its equations.

    Parameters
    ----------
    model
        Path of an ``ehspcs-bondgraph/1`` file.
    parameters
        Parameter values overriding the file's (``--set``).
    """
    graph = load_model(model)
    if parameters:
        graph = override_parameters(graph, parameters)
    return compile_graph(graph)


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
