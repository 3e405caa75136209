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

_FUNCTIONS = {
    sympy.Abs: casadi.fabs,
    sympy.sign: casadi.sign,
    sympy.exp: casadi.exp,
    sympy.log: casadi.log,
    sympy.tanh: casadi.tanh,
    sympy.sin: casadi.sin,
    sympy.cos: casadi.cos,
    sympy.atan: casadi.atan,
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
        else:
            raise CodegenError(f"cannot translate {node} to CasADi")
        memo[node] = result
        return result

    return walk(sympy.sympify(expression))


def _vector(expressions: Sequence[sympy.Expr], table) -> casadi.SX:
    if not expressions:
        return casadi.SX(0, 1)
    return casadi.vertcat(*(to_casadi(e, table) for e in expressions))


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
    efforts = _vector(system.efforts, table)
    flows = _vector(system.flows, table)
    rhs = _vector(system.rhs, table)
    quantities = {
        "rhs": ([x, u, p], rhs, "dxdt"),
        "outputs": ([x, u, p], _vector(system.outputs, table), "y"),
        "jacobian_x": ([x, u, p], casadi.jacobian(rhs, x), "J"),
        "jacobian_u": ([x, u, p], casadi.jacobian(rhs, u), "J"),
        "bond_effort": ([x, u, p], efforts, "effort"),
        "bond_flow": ([x, u, p], flows, "flow"),
        "bond_power": ([x, u, p], efforts * flows if bonds else casadi.SX(0, 1), "power"),
        "storage_energy": ([x, p], _vector(system.stored_energy, table), "energy"),
        "stored_energy": ([x, p], to_casadi(system.hamiltonian, table), "H"),
        "dissipation": ([x, u, p], _vector(system.dissipation, table), "power"),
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
