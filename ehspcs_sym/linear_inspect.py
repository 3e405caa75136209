"""``inspect --json`` and ``inspect --latex`` of a linear model by the fast path of :mod:`ehspcs_sym.linear`.

For a model in the fast path's class (every C, I, R constant and TF, GY
modulus a monomial in the parameters, sources that are inputs, outputs
linear in the states and inputs, no algebraic loop, no storage in derivative
causality), the matrices A, B, C, D of eq. (16) are read off exact
coefficient maps without building the sympy state equations of eq. (15).
What ``inspect --json`` prints beside the matrices (the states with their
elements and kinds, the inputs, outputs, parameters and their units) comes
from the graph in the order the general path gives it; such a model has no
merged storage and no algebraic loop, so those lists are empty.

The readable output (no ``--json``, no ``--latex``) prints the state
equations themselves, in the form the sympy derivation builds them, so it
takes the general path, as do ``--at``, ``--energy`` and ``--two-ports``
and every model outside the class: :func:`linear_inspect_output` then
returns None and the caller runs the general path, which decides (and words
any refusal) exactly as before.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from ehspcs_sym.collection import paused_collection
from ehspcs_sym.equations import AlgebraicLoop, Merge, State
from ehspcs_sym.graph import BondGraph
from ehspcs_sym.linear import ExactStateSpace, element_constants
from ehspcs_sym.output_cache import CommandOutput


@dataclass(frozen=True)
class LinearSummary:
    """What ``inspect --json`` reads about a derived system, for a model of the fast path's class.

    The fields have the names and meaning of those of
    :class:`~ehspcs_sym.equations.SymbolicSystem`; ``merged`` and
    ``algebraic_loops`` are empty (a merge or a loop puts a model outside
    the class).
    """

    graph: BondGraph
    states: tuple[State, ...]
    inputs: tuple[str, ...]
    output_names: tuple[str, ...]
    merged: tuple[Merge, ...] = ()
    algebraic_loops: tuple[AlgebraicLoop, ...] = ()


def linear_summary(graph: BondGraph, exact: ExactStateSpace) -> LinearSummary:
    """The summary of ``graph``, whose fast-path matrices are ``exact``.

    The states are the storages in model order, then the integrators, sorted
    by the model's ``state_order`` when it gives one, as
    :func:`~ehspcs_sym.equations.derive_equations` orders them.

    Raises
    ------
    AssertionError
        If that order is not the one of ``exact`` (an internal inconsistency,
        never a model's fault).
    """
    states = [State(s.state, s.name, s.kind.value) for s in graph.storages]
    states += [State(i.name, None, "integrator") for i in graph.integrators]
    if graph.state_order:
        position = {name: k for k, name in enumerate(graph.state_order)}
        states.sort(key=lambda state: position[state.name])
    summary = LinearSummary(graph, tuple(states), tuple(i.name for i in graph.inputs), tuple(o.name for o in graph.outputs))
    if (tuple(s.name for s in summary.states), summary.inputs, summary.output_names) != (exact.states, exact.inputs, exact.outputs):
        raise AssertionError(f"{graph.name}: the fast path's rows and columns differ from the model's states and ports")
    return summary


def fast_path_applies(options: Mapping) -> bool:
    """True when the options ask for what the fast path gives: ``--json`` or ``--latex``, no ``--at``, ``--energy``, ``--two-ports``.

    (An ``--at`` even of zeros is printed as the operating point, which the
    fast path does not take, so any ``--at`` takes the general path.)
    """
    return bool((options["json"] or options["latex"]) and not options["at"] and not options["energy"] and not options["two_ports"])


@paused_collection()
def linear_inspect_output(graph: BondGraph, options: Mapping) -> CommandOutput | None:
    """``inspect``'s output by the fast path, byte for byte the general path's; None when it does not apply.

    Parameters
    ----------
    graph
        The model, read and with its ``--set`` values, as the general path reads it.
    options
        ``inspect``'s normalised options, as the CLI builds them (``set``,
        ``at``, ``json``, ``latex``, ``sparse``, ``two_ports``, ``energy``).

    Raises
    ------
    ModelError, CausalityError
        As the general path, word for word: causality is assigned and the
        laws checked the same way (a check not proved exactly runs the
        general checks, which refuse).
    """
    if not fast_path_applies(options) or element_constants(graph) is None:
        return None  # (element_constants first: a model outside the class costs no causality assignment here)
    from ehspcs_sym.pipeline import exact_state_space

    exact = exact_state_space(graph)
    if exact is None:
        return None
    space = exact.to_state_space(graph.source)
    values = graph.parameter_values  # evaluated for --latex too, as the general path does: it refuses what does not fit a double
    numeric = space.numeric_sparse(values) if options["json"] and options["sparse"] else space.numeric(values)
    if options["json"]:
        from ehspcs_sym.display import inspect_json
        from ehspcs_sym.files import json_text

        from ehspcs_sym.model_constants import ModelConstants

        constants = ModelConstants.none(space)  # every source an input, every output linear: no constant terms
        text, replaced = json_text(inspect_json(linear_summary(graph, exact), space, numeric, sparse=options["sparse"],
                                                constants=constants))
        return CommandOutput(text, tuple(f"ehspcs-gen: warning: {warning}\n" for warning in replaced))
    from ehspcs_sym.display import inspect_latex

    return CommandOutput(inspect_latex(space))
