"""SymbolicSystem -> CasADi functions (and their C, by CasADi's own code generator).

Each function takes ``(x, u, p)`` (or ``(x, p)``) as dense column vectors in
the order of ``inspect --json`` and returns the same quantities as the C
library: ``rhs``, ``outputs``, ``jacobian_x``, ``jacobian_u``,
``bond_effort``, ``bond_flow``, ``bond_power``, ``storage_energy``,
``stored_energy``, ``dissipation``.  Jacobians are CasADi's own (algorithmic
differentiation of ``rhs``), which makes them an independent check of the
symbolic ones.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import casadi
import sympy

from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.log_cosh import casadi_value, log_cosh
from ehspcs_sym.sech_squared import casadi_tanh, casadi_value as sech_squared_value, sech_squared

_FUNCTIONS = {
    sympy.Abs: casadi.fabs,
    sympy.sign: casadi.sign,
    sympy.exp: casadi.exp,
    sympy.log: casadi.log,
    sympy.sin: casadi.sin,
    sympy.cos: casadi.cos,
    sympy.tan: casadi.tan,
    sympy.asin: casadi.asin,
    sympy.acos: casadi.acos,
    sympy.atan: casadi.atan,
    sympy.sinh: casadi.sinh,
    sympy.cosh: casadi.cosh,
    sympy.tanh: casadi_tanh,  # its derivative sech**2, not CasADi's 1 - tanh**2 (ehspcs_sym.sech_squared)
    sympy.asinh: casadi.asinh,
    sympy.acosh: casadi.acosh,
    sympy.atanh: casadi.atanh,
    sympy.erf: casadi.erf,
    sympy.atan2: casadi.atan2,
}
"""sympy function -> CasADi: every function of :data:`ehspcs_sym.energy_law.PRINTABLE` (the ones an
integrated energy may contain) and the laws' own; ``Min``, ``Max``, ``Piecewise`` and powers are walked
in :func:`to_casadi`."""

_RELATIONS = {
    sympy.StrictLessThan: lambda a, b: a < b,
    sympy.LessThan: lambda a, b: a <= b,
    sympy.StrictGreaterThan: lambda a, b: a > b,
    sympy.GreaterThan: lambda a, b: a >= b,
    sympy.Equality: lambda a, b: a == b,
    sympy.Unequality: lambda a, b: a != b,
}


def to_casadi(expression: sympy.Expr, table: Mapping[sympy.Symbol, casadi.SX]) -> casadi.SX:
    """Translate a sympy expression into CasADi SX, node by node.

    Raises
    ------
    CodegenError
        For a symbol not in ``table`` or a function CasADi is not given here.
    """
    memo: dict[sympy.Basic, casadi.SX] = {}

    def walk(node: sympy.Basic) -> casadi.SX:
        if node in memo:
            return memo[node]
        if node.is_Symbol:
            if node not in table:
                raise CodegenError(f"symbol {node.name!r} has no CasADi variable")
            result = table[node]
        elif node.is_Number or isinstance(node, sympy.NumberSymbol):  # pi, E, ...: the nearest double
            result = casadi.SX(float(node))
        elif node.is_Add:
            result = sum((walk(a) for a in node.args[1:]), walk(node.args[0]))
        elif node.is_Mul:
            result = walk(node.args[0])
            for factor in node.args[1:]:
                result = result * walk(factor)
        elif node.is_Pow:
            base, exponent = node.args
            result = casadi.sqrt(walk(base)) if exponent == sympy.Rational(1, 2) else walk(base) ** walk(exponent)
        elif isinstance(node, (sympy.Min, sympy.Max)):
            combine = casadi.fmin if isinstance(node, sympy.Min) else casadi.fmax
            result = walk(node.args[0])
            for other in node.args[1:]:
                result = combine(result, walk(other))
        elif node.func in _FUNCTIONS:
            result = _FUNCTIONS[node.func](*(walk(a) for a in node.args))
        elif isinstance(node, log_cosh):  # log(cosh(z)) without overflow (ehspcs_sym.log_cosh)
            result = casadi_value(walk(node.args[0]))
        elif isinstance(node, sech_squared):  # tanh's derivative (ehspcs_sym.sech_squared)
            result = sech_squared_value(walk(node.args[0]))
        elif isinstance(node, sympy.Piecewise):
            result = casadi.SX(float("nan"))  # no branch holds: sympy's value is nan too
            for value, condition in reversed(node.args):
                result = walk(value) if condition == sympy.true else casadi.if_else(walk(condition), walk(value), result)
        elif node.func in _RELATIONS:
            result = _RELATIONS[node.func](walk(node.lhs), walk(node.rhs))
        elif isinstance(node, (sympy.And, sympy.Or)):
            combine = casadi.logic_and if isinstance(node, sympy.And) else casadi.logic_or
            result = walk(node.args[0])
            for other in node.args[1:]:
                result = combine(result, walk(other))
        elif isinstance(node, sympy.Not):
            result = casadi.logic_not(walk(node.args[0]))
        elif node is sympy.true or node is sympy.false:
            result = casadi.SX(1.0 if node is sympy.true else 0.0)
        elif node.has(sympy.I):
            raise CodegenError(f"cannot translate {node} to CasADi: it is complex (holds sympy's I) and CasADi is real")
        else:
            raise CodegenError(f"cannot translate {node} to CasADi")
        memo[node] = result
        return result

    return walk(sympy.sympify(expression))


def _vector(expressions: Sequence[sympy.Expr], table, where: Sequence[str]) -> casadi.SX:
    """The expressions as one CasADi column; a failed translation names its ``where`` (file and element)."""
    if not expressions:
        return casadi.SX(0, 1)
    entries = []
    for expression, place in zip(expressions, where, strict=True):
        try:
            entries.append(to_casadi(expression, table))
        except CodegenError as exc:
            raise CodegenError(f"{place}: {exc}") from None
    return casadi.vertcat(*entries)


def _places(system: SymbolicSystem) -> dict[str, list[str]]:
    """What each entry of the translated vectors belongs to, for the one line of a failed translation."""
    source = system.graph.source
    bonds = [f"{source}: bond {b.index} ({b.tail} -> {b.head})" for b in system.graph.bonds]
    return {
        "rhs": [f"{source}: element {s.element or s.name!r} (equation of d{s.name}/dt)" for s in system.states],
        "outputs": [f"{source}: output {name!r}" for name in system.output_names],
        "bonds": bonds,
        "storages": [f"{source}: element {name!r} (its stored energy)" for name in system.storages],
    }


def casadi_functions(system: SymbolicSystem, prefix: str) -> list[casadi.Function]:
    """The model's CasADi functions, named ``<prefix>_casadi_<quantity>``.

    The namespace ``<prefix>_casadi_`` keeps CasADi's C apart from the C
    library's ``<prefix>_<quantity>``, so both link into one program.
    """
    x = casadi.SX.sym("x", len(system.states))
    u = casadi.SX.sym("u", len(system.inputs))
    p = casadi.SX.sym("p", len(system.parameters))
    table = {s: x[i] for i, s in enumerate(system.state_symbols)}
    table.update({make_symbol(n): u[i] for i, n in enumerate(system.inputs)})
    table.update({make_symbol(n): p[i] for i, n in enumerate(system.parameters)})
    bonds = system.graph.bonds
    places = _places(system)
    efforts = _vector(system.efforts, table, places["bonds"])
    flows = _vector(system.flows, table, places["bonds"])
    rhs = _vector(system.rhs, table, places["rhs"])
    storage_energy = _vector(system.stored_energy, table, places["storages"])  # first: names the element
    quantities = {
        "rhs": ([x, u, p], rhs, "dxdt"),
        "outputs": ([x, u, p], _vector(system.outputs, table, places["outputs"]), "y"),
        "jacobian_x": ([x, u, p], casadi.jacobian(rhs, x), "J"),
        "jacobian_u": ([x, u, p], casadi.jacobian(rhs, u), "J"),
        "bond_effort": ([x, u, p], efforts, "effort"),
        "bond_flow": ([x, u, p], flows, "flow"),
        "bond_power": ([x, u, p], efforts * flows if bonds else casadi.SX(0, 1), "power"),
        "storage_energy": ([x, p], storage_energy, "energy"),
        "stored_energy": ([x, p], to_casadi(system.hamiltonian, table), "H"),
        "dissipation": ([x, u, p], _vector(system.dissipation, table, [f"{system.graph.source}: element {r!r} (its dissipation)" for r in system.resistors]), "power"),
    }
    functions = []
    for name, (arguments, output, output_name) in quantities.items():
        input_names = ["x", "u", "p"] if len(arguments) == 3 else ["x", "p"]
        functions.append(casadi.Function(f"{prefix}_casadi_{name}", arguments, [output], input_names, [output_name]))
    return functions


def render_casadi(system: SymbolicSystem, prefix: str, banner: str) -> dict[str, str | bytes]:
    """``{file name: content}``: each function saved as ``casadi/<prefix>_<quantity>.casadi``
    (load with ``casadi.Function.load``), and all of them as C in ``<prefix>_casadi.{c,h}``."""
    functions = casadi_functions(system, prefix)
    files: dict[str, str | bytes] = {}
    generator = casadi.CodeGenerator(f"{prefix}_casadi.c", {"with_header": True})
    with tempfile.TemporaryDirectory() as scratch:
        for function in functions:
            generator.add(function)
            quantity = function.name()[len(f"{prefix}_casadi_") :]
            saved = Path(scratch) / f"{quantity}.casadi"
            function.save(str(saved))
            files[f"casadi/{prefix}_{quantity}.casadi"] = saved.read_bytes()
        generator.generate(scratch + "/")
        for suffix in ("c", "h"):
            text = (Path(scratch) / f"{prefix}_casadi.{suffix}").read_text()
            files[f"{prefix}_casadi.{suffix}"] = f"/* {banner} */\n{text}"
    return files
