"""Two-port energy transfer matrices, eqs. (12)-(14), derived from the component equations.

Each component's equations (Laplace domain, ``s``) are solved for its output
energy characteristic state in terms of its input one::

    [outputs] = M(s) [inputs] + offset

PMSM ``[U I] -> [T_m omega_m]`` (eq. (12), with the load torque ``T_L`` in
the offset), pump ``[T_L omega_p] -> [p_a Q_a]`` (eq. (13)), cylinder
``[p_1 Q_1] -> [F v]`` (eq. (14)).  For chaining, :func:`shaft_two_ports`
writes the same components between the quantities that actually pass from
one to the next: the shaft torque, the pressure difference and the flow.

:func:`model_two_ports` gives the same forms for the components of a given
model file (its ``[components]`` of the types above), in the model's own
parameters and with its values: what ``inspect --two-ports MODEL`` prints.
A model with no such component has no two-ports, and says so.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import sympy

from ehspcs_sym.components import cylinder, default_library, pmsm, pump
from ehspcs_sym.components.base import laplace_symbols
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.expressions import Scope, parse_expression


@dataclass(frozen=True)
class TwoPort:
    """``outputs = matrix * inputs + offset`` of one component, from its equations."""

    name: str
    equation: str
    inputs: tuple[sympy.Symbol, ...]
    outputs: tuple[sympy.Symbol, ...]
    matrix: sympy.Matrix
    offset: sympy.Matrix


def derive_two_port(
    name: str,
    equation: str,
    equations: Sequence[sympy.Eq],
    outputs: Sequence[sympy.Symbol],
    inputs: Sequence[sympy.Symbol],
    eliminate: Sequence[sympy.Symbol] = (),
    substitute: Mapping[sympy.Symbol, sympy.Expr] | None = None,
) -> TwoPort:
    """Solve linear ``equations`` for ``outputs`` (and ``eliminate``) in terms of ``inputs``."""
    unknowns = list(outputs) + list(eliminate)
    residuals = [(eq.lhs - eq.rhs).xreplace(substitute or {}) for eq in equations]
    matrix, vector = sympy.linear_eq_to_matrix(residuals, unknowns)
    solution = matrix.LUsolve(vector)[: len(outputs), :]
    solved = sympy.Matrix([sympy.cancel(v) for v in solution])
    transfer = solved.jacobian(list(inputs)).applyfunc(sympy.factor)
    offset = solved.xreplace({i: 0 for i in inputs}).applyfunc(sympy.factor)
    return TwoPort(name, equation, tuple(inputs), tuple(outputs), transfer, offset)


def paper_two_ports() -> dict[str, TwoPort]:
    """Eqs. (12), (13), (14) as the paper writes them, derived from eqs. (4)-(11)."""
    U, I, T_m, T_L, w_m = laplace_symbols("U I T_m T_L omega_m")
    w_p, p_a, Q_a = laplace_symbols("omega_p p_a Q_a")
    p_1, Q_1, F, v = laplace_symbols("p_1 Q_1 F v")
    motor, hydraulic, actuator = pmsm.equations(), pump.equations(), cylinder.equations()
    return {
        "pmsm": derive_two_port("pmsm", "(12)", [motor["(4)"], motor["(5)"]], (T_m, w_m), (U, I)),
        "pump": derive_two_port("pump", "(13)", [hydraulic["(6)"], hydraulic["(8)"]], (p_a, Q_a), (T_L, w_p)),
        "cylinder": derive_two_port("cylinder", "(14)", [actuator["(9)"], actuator["(11)"]], (F, v), (p_1, Q_1)),
    }


def shaft_two_ports() -> dict[str, TwoPort]:
    """The components between the quantities they exchange, ready to multiply.

    PMSM ``[U I] -> [T_L omega]`` (its torque law ``T_m = K_t i`` included),
    pump ``[T_L omega] -> [dp Q]`` with ``dp = p_a - p_b`` and the case at
    ``p_0 = 0``, cylinder ``[dp Q] -> [F v]`` with ``dp = p_1 - p_2``.
    """
    U, I, T_m, T_L, w = laplace_symbols("U I T_m T_L omega_m")
    w_p, p_a, p_b, p_0, Q_a, dp = laplace_symbols("omega_p p_a p_b p_0 Q_a Delta_p")
    p_1, p_2, Q_1, F, v = laplace_symbols("p_1 p_2 Q_1 F v")
    motor, hydraulic, actuator = pmsm.equations(), pump.equations(), cylinder.equations()
    return {
        "pmsm": derive_two_port("pmsm", "(12)", list(motor.values()), (T_L, w), (U, I), eliminate=(T_m,)),
        "pump": derive_two_port(
            "pump", "(13)", [*hydraulic.values(), sympy.Eq(dp, p_a - p_b)], (dp, Q_a), (T_L, w_p),
            eliminate=(p_a,), substitute={p_0: 0},
        ),
        "cylinder": derive_two_port(
            "cylinder", "(14)", [eq.xreplace({p_1: dp + p_2}) for eq in actuator.values()], (F, v), (dp, Q_1),
        ),
    }


def chain(ports: Sequence[TwoPort]) -> sympy.Matrix:
    """The product of transfer matrices, last component first (offsets must vanish)."""
    total = sympy.eye(2)
    for port in ports:
        total = port.matrix * total
    return total.applyfunc(sympy.cancel)


TWO_PORT_FORMS = {"pmsm": "pmsm", "fixed_displacement_pump": "pump", "hydraulic_cylinder": "cylinder"}
"""Component types with a two-port form, and the key of that form in :func:`paper_two_ports`."""


@dataclass(frozen=True)
class ComponentTwoPort:
    """The two-port of one component instance of a model, in the model's parameters.

    Attributes
    ----------
    instance, component_type
        The instance's name in ``[components]`` and its type.
    port
        The form of eqs. (12)-(14) with the instance's parameter bindings.
    numeric
        ``port.matrix`` with the model's parameter values (a polynomial in ``s``).
    """

    instance: str
    component_type: str
    port: TwoPort
    numeric: sympy.Matrix


def model_two_ports(path: str | Path | None, values: Mapping[str, float] | None = None) -> tuple[ComponentTwoPort, ...]:
    """The two-ports of the components of a model file (the built-in model if None).

    Parameters
    ----------
    path
        The model file; it is read and validated as for every command.
    values
        Parameter overrides (``--set``).

    Returns
    -------
    tuple of ComponentTwoPort
        One per ``[components]`` instance of a type in :data:`TWO_PORT_FORMS`,
        in file order; empty when the model has none.
    """
    from ehspcs_sym.model.checks import override_parameters
    from ehspcs_sym.model.format import model_source, parse_model
    from ehspcs_sym.model.source import toml_text

    text, source = model_source(path)
    graph = parse_model(text, source=source)
    if values:
        graph = override_parameters(graph, values)
    components = tomllib.loads(toml_text(text)).get("components") or {}
    parameters = {p.name: make_symbol(p.name) for p in graph.parameters}
    numbers = {make_symbol(n): sympy.Float(v) for n, v in graph.parameter_values.items()}
    forms = paper_two_ports()
    library = default_library()
    result = []
    for instance, spec in components.items():
        if spec.get("type") not in TWO_PORT_FORMS:
            continue
        ctype = library[spec["type"]]
        bindings = {}
        for parameter in ctype.parameters:
            given = spec.get(parameter.name)
            local = make_symbol(parameter.name)
            if isinstance(given, str):
                bindings[local] = parse_expression(given, Scope(parameters))
            elif f"{instance}_{parameter.name}" in parameters:
                bindings[local] = parameters[f"{instance}_{parameter.name}"]
            else:  # an omitted optional element (a chamber capacitance): not in the two-port form
                continue
        form = forms[TWO_PORT_FORMS[spec["type"]]]
        port = TwoPort(
            instance, form.equation, form.inputs, form.outputs,
            form.matrix.xreplace(bindings).applyfunc(sympy.factor), form.offset.xreplace(bindings).applyfunc(sympy.factor),
        )
        numeric = port.matrix.xreplace(numbers).applyfunc(lambda e: sympy.expand(e).evalf(6))
        result.append(ComponentTwoPort(instance, spec["type"], port, numeric))
    return tuple(result)


def two_ports_text(path: str | Path | None = None, values: Mapping[str, float] | None = None) -> str:
    """The two-ports of a model's components, for ``inspect --two-ports [MODEL]``."""
    from ehspcs_sym.model.format import DEFAULT_MODEL

    ports = model_two_ports(path, values)
    shown = path if path is not None else DEFAULT_MODEL
    if not ports:
        kinds = ", ".join(TWO_PORT_FORMS)
        return f"{shown}: no component has a two-port form (component types that have one: {kinds})\n"
    lines = []
    for item in ports:
        port = item.port
        lines.append(
            f"{item.instance} ({item.component_type}), the form of eq. {port.equation}: "
            f"{list(port.outputs)} = M(s) {list(port.inputs)} + offset"
        )
        for r in range(2):
            row = ", ".join(str(port.matrix[r, c]) for c in range(2))
            lines.append(f"  [{row}]   + {port.offset[r]}")
        lines.append("  with the model's values:")
        for r in range(2):
            lines.append("  [" + ", ".join(str(item.numeric[r, c]) for c in range(2)) + "]")
    return "\n".join(lines) + "\n"
