"""SymbolicSystem -> the C99 library ``<prefix>.h`` / ``<prefix>.c`` (and ``<prefix>_loop``).

Everything the templates need is computed here: each C function arrives as
its signature and its statements (printed by the one :class:`CPrinter`), so
``templates/model.{h,c}.j2`` only loop and substitute.  The model-independent
C (LU, Radau IIA step, zero-order hold, controllers) is the runtime of
``ehspcs_sym/runtime/``, copied beside the library for the prefix.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy

from ehspcs_sym.codegen.parameter_rules import Relation, parameter_rules
from ehspcs_sym.codegen.printer import CPrinter
from ehspcs_sym.codegen.names import parameter_name_problem, prefix_problem, reserved_identifiers
from ehspcs_sym.codegen.runtime import LIBRARY_MODULES, render_runtime, spell
from ehspcs_sym.codegen.templates import render
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.model.checks import check_name
from ehspcs_sym.statespace import sparse_jacobian
from ehspcs_sym.units import si_unit

@dataclass(frozen=True)
class CFunction:
    """One generated function: its signature and the statements of its body."""

    signature: str
    arguments: tuple[str, ...]
    body: tuple[str, ...]
    prologue: tuple[str, ...] = ()
    epilogue: tuple[str, ...] = ()


@dataclass(frozen=True)
class CLibraryOptions:
    """What the caller chooses: the symbol prefix and the banner line."""

    prefix: str
    banner: str
    parameter_values: dict[str, float] = field(default_factory=dict)


def check_identifiers(system: SymbolicSystem, prefix: str) -> None:
    """Refuse a prefix or parameter name that is unsafe in generated C (the policy of :mod:`.names`).

    Raises
    ------
    CodegenError
        Naming every offending name, one line each.
    """
    problems = []
    if (why := check_name(prefix, "prefix")) is not None:
        problems.append(why)
    elif (why := prefix_problem(prefix, header_stems(prefix))) is not None:
        problems.append(why)
    problems += [why for name in system.parameters if (why := parameter_name_problem(name)) is not None]
    if problems:
        raise CodegenError([f"{system.graph.source}: {p}" for p in problems])


def header_stems(prefix: str) -> tuple[str, ...]:
    """The stems of every header the C library of ``prefix`` writes."""
    runtime = tuple(spell(module.stem, prefix) for module in LIBRARY_MODULES)
    return (prefix, f"{prefix}_loop", f"{prefix}_casadi", f"{prefix}_fmu", *runtime)


def c_names(system: SymbolicSystem) -> dict[sympy.Symbol, str]:
    """How model symbols are spelled in the generated functions."""
    names = {s.symbol: f"x[{i}]" for i, s in enumerate(system.states)}
    names.update({make_symbol(u): f"u[{i}]" for i, u in enumerate(system.inputs)})
    names.update({make_symbol(p): f"p->{p}" for p in system.parameters})
    return names


def comment_text(text: str) -> str:
    """Text safe inside a C block comment: printable ASCII, no comment delimiters."""
    cleaned = "".join(ch if " " <= ch <= "~" else " " for ch in text)
    return " ".join(cleaned.replace("*/", "* /").replace("/*", "/ *").split())[:200]


def _pattern(entries: dict[tuple[int, int], sympy.Expr]) -> str:
    cells = [f"({r},{c})" for r, c in sorted(entries)]
    lines = [" ".join(cells[i : i + 12]) for i in range(0, len(cells), 12)]
    return "\n *   ".join(lines) or "none"


def _function(names, prefix, name, signature_args, assignments, prologue=(), epilogue=()) -> CFunction:
    printer = CPrinter(names)
    arguments = tuple(arg.split()[-1].lstrip("*") for arg in signature_args)  # (void) each: some bodies are empty
    return_type = "double" if epilogue else "void"
    signature = f"{return_type} {prefix}_{name}({', '.join(signature_args)})"
    return CFunction(signature, arguments, tuple(printer.block(assignments)), tuple(prologue), tuple(epilogue))


def library_context(system: SymbolicSystem, options: CLibraryOptions) -> dict:
    """The template context of the C library (every value precomputed)."""
    prefix = options.prefix
    check_identifiers(system, prefix)
    names = c_names(system)
    x, u = system.state_symbols, system.input_symbols
    nx, nu = len(x), len(u)
    jac_x, jac_u = sparse_jacobian(system.rhs, x), sparse_jacobian(system.rhs, u)
    varying = set(x) | set(u)
    linear = all(not (entry.free_symbols & varying) for entry in jac_x.values())
    xup = ["const double *x", "const double *u", f"const {prefix}_params *p"]
    xp = ["const double *x", f"const {prefix}_params *p"]
    bonds = system.graph.bonds
    functions = [
        _function(names, prefix, "rhs", xup + ["double *dxdt"], [(f"dxdt[{i}]", f) for i, f in enumerate(system.rhs)]),
        _function(names, prefix, "outputs", xup + ["double *y"], [(f"y[{i}]", g) for i, g in enumerate(system.outputs)]),
        _function(
            names, prefix, "jacobian_x", xup + ["double *J"],
            [(f"J[{r * nx + c}]", v) for (r, c), v in sorted(jac_x.items())],
            prologue=("int k;", f"for (k = 0; k < {nx * nx}; ++k) {{", "    J[k] = 0.0;", "}"),
        ),
        _function(
            names, prefix, "jacobian_u", xup + ["double *J"],
            [(f"J[{r * nu + c}]", v) for (r, c), v in sorted(jac_u.items())],
            prologue=("int k;", f"for (k = 0; k < {nx * nu}; ++k) {{", "    J[k] = 0.0;", "}"),
        ),
        _function(names, prefix, "bond_effort", xup + ["double *effort"], [(f"effort[{b.index}]", system.efforts[b.index]) for b in bonds]),
        _function(names, prefix, "bond_flow", xup + ["double *flow"], [(f"flow[{b.index}]", system.flows[b.index]) for b in bonds]),
        _function(
            names, prefix, "bond_power", xup + ["double *power"],
            [(f"power[{b.index}]", system.efforts[b.index] * system.flows[b.index]) for b in bonds],
        ),
        _function(names, prefix, "storage_energy", xp + ["double *energy"], [(f"energy[{k}]", h) for k, h in enumerate(system.stored_energy)]),
        _function(
            names, prefix, "stored_energy", xp, [("energy", system.hamiltonian)],
            prologue=("double energy;",), epilogue=("return energy;",),
        ),
        _function(names, prefix, "dissipation", xup + ["double *power"], [(f"power[{k}]", d) for k, d in enumerate(system.dissipation)]),
    ]
    values = {**{p.name: p.value for p in system.graph.parameters}, **options.parameter_values}
    docs = {p.name: p for p in system.graph.parameters}
    params = [
        {
            "name": name,
            "value": repr(float(values[name])),
            "comment": comment_text(f"{docs[name].doc or name}" + (f" [{si_unit(docs[name].unit)}]" if docs[name].unit else "")),
        }
        for name in system.parameters
    ]
    checks = parameter_checks(system, names, prefix)
    fields = params or [{"name": "unused_", "value": "0.0", "comment": "the model has no parameters"}]
    return {
        "banner": comment_text(options.banner),
        "prefix": prefix,
        "guard": f"{prefix}_h_",
        "loop_guard": f"{prefix}_loop_h_",
        "parameter_checks": checks,
        "parameter_rules": [comment_text(rule.describe(system.parameters)) for rule in parameter_rules(system)
                            if rule.relation is not Relation.FINITE] or ["every parameter finite, no other rule"],
        "nx": nx, "nu": nu, "ny": len(system.outputs), "nbonds": len(bonds), "np": len(params),
        "nstorages": len(system.storages), "nresistors": len(system.resistors),
        "nu_alloc": max(nu, 1), "ny_alloc": max(len(system.outputs), 1),
        "nnz_x": len(jac_x), "nnz_u": len(jac_u), "linear": int(linear), "nx_alloc": max(nx, 1),
        "outputs_use_u": int(any(g.free_symbols & set(u) for g in system.outputs)),
        "states": [s.name for s in system.states], "inputs": list(system.inputs), "outputs": list(system.output_names),
        "bonds": [f"{b.tail} -> {b.head}" for b in bonds],
        "storages": list(system.storages), "resistors": list(system.resistors),
        "jacobian_x_pattern": _pattern(jac_x), "jacobian_u_pattern": _pattern(jac_u),
        "struct_fields": fields,
        "functions": functions,
        "name_tables": [
            {"kind": kind, "names": names_, "count": len(names_)}
            for kind, names_ in (
                ("state", [s.name for s in system.states]), ("input", list(system.inputs)),
                ("output", list(system.output_names)), ("parameter", list(system.parameters)),
            )
        ],
    }


_CONDITIONS = {
    Relation.FINITE: "{prefix}_rt_is_finite({c})",
    Relation.POSITIVE: "{c} > 0.0",
    Relation.NONZERO: "{c} != 0.0",
    Relation.NONNEGATIVE: "{c} >= 0.0",
}


def parameter_checks(system: SymbolicSystem, names: dict[sympy.Symbol, str], prefix: str) -> list[dict]:
    """The conditions of ``<prefix>_params_check`` as C, in order: ``{"condition", "index"}``.

    Each condition is true for a usable value (false for NaN, as every
    comparison with NaN is), so the C returns ``index`` when it fails.
    """
    printer = CPrinter(names)
    return [
        {"condition": _CONDITIONS[rule.relation].format(prefix=prefix, c=printer.expression(rule.expression)), "index": rule.index}
        for rule in parameter_rules(system)
    ]


def render_library(system: SymbolicSystem, options: CLibraryOptions) -> dict[str, str]:
    """``{file name: content}`` of the C library."""
    context = library_context(system, options)
    files = {
        f"{options.prefix}.h": render("model.h.j2", context),
        f"{options.prefix}.c": render("model.c.j2", context),
        f"{options.prefix}_loop.h": render("closed_loop.h.j2", context),
        f"{options.prefix}_loop.c": render("closed_loop.c.j2", context),
        **render_runtime(options.prefix, LIBRARY_MODULES, context["banner"]),
    }
    if clashes := reserved_identifiers(options.prefix, files):
        raise CodegenError(f"{system.graph.source}: prefix {options.prefix!r} makes {', '.join(clashes)}, reserved by the C headers or gcc; choose another prefix")
    return files
