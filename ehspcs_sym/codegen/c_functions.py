"""SymbolicSystem -> the generated C functions of ``<prefix>.c``, each as a signature and statements.

Every function reads the parameter struct; the subexpressions that depend
on parameters alone are hoisted into derived coefficients
(:mod:`.coefficients`), computed once per parameter change by
``<prefix>_params_update``.  The Jacobians come in compressed sparse column
form (``<prefix>_jacobian_x_csc``: values in the order of the static
pattern arrays ``colptr``/``rowind``), and for models of at most
:data:`DENSE_LIMIT` states also dense, row-major, with the zeros written.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy

from ehspcs_sym.codegen.coefficients import CoefficientTable, hoist_assignments
from ehspcs_sym.codegen.printer import CPrinter
from ehspcs_sym.codegen.tables import CodeForm, Decomposer, FormTable, RowTable, TableBuilder
from ehspcs_sym.derivatives import NON_SMOOTH
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.graph import make_symbol
from ehspcs_sym.power_balance import balance_powers
from ehspcs_sym.statespace import sparse_jacobian
from ehspcs_sym.switching import frozen_signs, mode_symbols, switching_functions

DENSE_LIMIT = 100
"""Most states for which the dense Jacobians ``<prefix>_jacobian_x``/``_u`` (NX*NX) are generated
and the step factorises a dense Newton matrix; above it only the CSC forms and the banded step exist."""

CHUNK = 200
"""Most assignments one generated function body holds; a longer one (bond powers of a large
model) calls parts ``<prefix>_<name>_part<k>``, each with its own subexpressions, which keeps
the C compiler's work linear in the model size (it is not, in one function of 10^4 statements)."""

DERIVED_MEMBER = "derived_"
"""The member of ``<prefix>_params`` holding the derived coefficients (``<prefix>_params_update``)."""


@dataclass(frozen=True)
class CFunction:
    """One generated function: its signature and the statements of its body."""

    signature: str
    arguments: tuple[str, ...]
    body: tuple[str, ...]
    prologue: tuple[str, ...] = ()
    epilogue: tuple[str, ...] = ()


@dataclass(frozen=True)
class SparsePattern:
    """The structural non-zeros of a Jacobian, in compressed sparse column order."""

    rows: int
    columns: int
    colptr: tuple[int, ...]
    rowind: tuple[int, ...]
    entries: tuple[tuple[int, int], ...]  # (row, column) of each stored value, in CSC order

    @classmethod
    def of(cls, entries: dict[tuple[int, int], sympy.Expr], rows: int, columns: int) -> "SparsePattern":
        order = sorted(entries, key=lambda rc: (rc[1], rc[0]))
        colptr = [0] * (columns + 1)
        for _, c in order:
            colptr[c + 1] += 1
        for c in range(columns):
            colptr[c + 1] += colptr[c]
        return cls(rows, columns, tuple(colptr), tuple(r for r, _ in order), tuple(order))


@dataclass(frozen=True)
class ModelFunctions:
    """The generated functions, the derived coefficients they read and the Jacobian patterns."""

    functions: tuple[CFunction, ...]
    parts: tuple[CFunction, ...]    # the parts of the long functions (their own translation units)
    update_parts: tuple[tuple[str, ...], ...]  # statements of <prefix>_params_update: one block, or one a part
    derived_count: int
    jacobian_x: SparsePattern
    jacobian_u: SparsePattern
    linear: bool
    form: CodeForm = CodeForm.STRAIGHT
    forms: FormTable | None = None      # the table form's affine forms (None: straight-line)
    rows: dict[str, RowTable] = field(default_factory=dict)  # the tabled rows of each function, by name
    stepped: bool = False               # a step (sign, Heaviside, ...) of a state or input in the right-hand side
    derived_charged: tuple[int, ...] = ()  # per derived coefficient: the first parameter (struct order) it holds, -1 for a number
    derived_expressions: tuple[sympy.Expr, ...] = ()  # per derived coefficient: its expression of the parameters
    event_count: int = 0                # switching functions of the right-hand side (<prefix>_event_indicators)

    @property
    def params_update(self) -> tuple[str, ...]:
        """Every statement of ``<prefix>_params_update`` (the parts' temporaries are distinct: valid in one scope)."""
        return tuple(line for part in self.update_parts for line in part)


def c_names(system: SymbolicSystem) -> dict[sympy.Symbol, str]:
    """How model symbols are spelled in the generated functions."""
    names = {s.symbol: f"x[{i}]" for i, s in enumerate(system.states)}
    names.update({make_symbol(u): f"u[{i}]" for i, u in enumerate(system.inputs)})
    names.update({make_symbol(p): f"p->{p}" for p in system.parameters})
    return names


class _Writer:
    """Prints functions that share one table of derived coefficients (and, in the table form, one table of forms)."""

    def __init__(self, system: SymbolicSystem, prefix: str, form: CodeForm):
        self.prefix = prefix
        self.names = c_names(system)
        parameters = frozenset(make_symbol(p) for p in system.parameters)
        self.table = CoefficientTable(parameters)
        self.parts: list[CFunction] = []
        self.rows: dict[str, RowTable] = {}
        self.forms = TableBuilder(self.table, len(system.states)) if form is CodeForm.TABLES else None
        self.decomposer = Decomposer((*system.state_symbols, *system.input_symbols), parameters)

    def function(self, name, signature_args, output: str, rows, prologue=(), epilogue=()) -> CFunction:
        """``void <prefix>_<name>(...)`` writing ``output[index] = expression`` for each ``(index, expression)`` of ``rows``
        (``output = expression`` for a scalar ``output``, with an ``epilogue`` that returns it).

        In the table form, the rows that are affine forms (or sums of products of two) are a row table,
        evaluated by ``<prefix>_rt_rows_evaluate``; the others stay straight-line.
        """
        rows = list(rows)
        arguments = tuple(arg.split()[-1].lstrip("*") for arg in signature_args)  # (void) each: some bodies are empty
        calls = []
        if self.forms is not None:
            decomposed, straight = [], []
            for index, expression in rows:
                found = self.decomposer.row(expression)
                if found is None:  # a product left unevaluated (a bond power) is multiplied out for printing
                    straight.append((index, sympy.Mul(*expression.args) if expression.is_Mul else expression))
                else:
                    decomposed.append((index, *found))
            if decomposed:
                self.rows[name] = self.forms.rows(decomposed)
                u = "u" if "u" in arguments else "NULL"
                out = f"&{output}" if epilogue else output
                calls.append(f"{self.prefix}_rt_rows_evaluate(&{self.prefix}_{name}_table, &{self.prefix}_forms, x, {u}, p->{DERIVED_MEMBER}, {out});")
            rows = straight
        assignments = [(output if epilogue else f"{output}[{index}]", expression) for index, expression in rows]
        hoisted = hoist_assignments(assignments, self.table)
        return_type = "double" if epilogue else "void"
        signature = f"{return_type} {self.prefix}_{name}({', '.join(signature_args)})"
        if len(hoisted) <= CHUNK or epilogue:
            body = (*calls, *self._printer().block(hoisted))
            return CFunction(signature, arguments, body, tuple(prologue), tuple(epilogue))
        for k, start in enumerate(range(0, len(hoisted), CHUNK)):
            part = f"{self.prefix}_{name}_part{k}"
            self.parts.append(CFunction(f"void {part}({', '.join(signature_args)})", arguments,
                                        tuple(self._printer().block(hoisted[start : start + CHUNK]))))
            calls.append(f"{part}({', '.join(arguments)});")
        return CFunction(signature, arguments, tuple(calls), tuple(prologue), tuple(epilogue))

    def _printer(self) -> CPrinter:
        return CPrinter({**self.names, **self.table.c_names(DERIVED_MEMBER)})

    def update(self) -> tuple[tuple[str, ...], ...]:
        """``p->derived_[k] = ...;`` for every coefficient, sharing subexpressions: one block, or above
        :data:`CHUNK` coefficients one block per CHUNK of them, each with its own temporaries (``t<k>_<i>``),
        the body of a part ``<prefix>_params_update_part<k>`` (one function of 10^4 statements does not
        compile in time linear in its size: 1000 lumps of their own parameters, over 1500 s)."""
        if not self.table.symbols:
            return ((f"p->{DERIVED_MEMBER}[0] = 0.0; /* none: the member only keeps the struct layout uniform */",),)
        assignments = [(f"p->{DERIVED_MEMBER}[{k}]", e) for k, e in enumerate(self.table.expressions)]
        if len(assignments) <= CHUNK:
            return (tuple(CPrinter(self.names).block(assignments)),)
        return tuple(tuple(CPrinter(self.names).block(assignments[start : start + CHUNK], temporary=f"t{k}_"))
                     for k, start in enumerate(range(0, len(assignments), CHUNK)))


def _dense(name: str, entries: dict, rows: int, columns: int) -> tuple[str, list, tuple[str, ...]]:
    prologue = ("int k;", f"for (k = 0; k < {rows * columns}; ++k) {{", "    J[k] = 0.0;", "}")
    return name, [(r * columns + c, v) for (r, c), v in sorted(entries.items())], prologue


def _balance_powers(writer: _Writer, system: SymbolicSystem, signature_args: list[str]) -> CFunction:
    """``<prefix>_balance_powers``: the powers of :func:`~ehspcs_sym.power_balance.balance_powers` in its order,
    the resistors' from ``<prefix>_dissipation`` (printed once), the sources' sums, the stages' and each source's here."""
    supplied, absorbed, *rest = balance_powers(system)
    stages = rest[len(system.dissipation):]  # the stages, then each source's own power
    first_stage = 2 + len(system.dissipation)
    rows = [(0, supplied), (1, absorbed), *((first_stage + k, power) for k, power in enumerate(stages))]
    call = (f"{writer.prefix}_dissipation(x, u, p, power + 2);",)
    return writer.function("balance_powers", signature_args + ["double *power"], "power", rows, prologue=call)


def _rhs_frozen(writer: _Writer, system: SymbolicSystem, switching: tuple[sympy.Expr, ...], signature_args: list[str]) -> CFunction:
    """``<prefix>_rhs_frozen``: f with each sign of a switching function read from ``mode``
    (:func:`~ehspcs_sym.switching.frozen_signs`); f itself, called, where f has no such sign."""
    frozen = frozen_signs(system.rhs, switching)
    arguments = signature_args + ["const double *mode", "double *dxdt"]
    if all(a == b for a, b in zip(frozen, system.rhs)):
        return CFunction(f"void {writer.prefix}_rhs_frozen({', '.join(arguments)})", ("mode",),
                         (f"{writer.prefix}_rhs(x, u, p, dxdt);",))
    writer.names.update({mode: f"mode[{j}]" for j, mode in enumerate(mode_symbols(len(switching)))})
    return writer.function("rhs_frozen", arguments, "dxdt", enumerate(frozen))


def model_functions(system: SymbolicSystem, prefix: str, form: CodeForm | None = None) -> ModelFunctions:
    """Every function of ``<prefix>.c`` but the parameter defaults, checks and name tables.

    ``form`` is by default chosen by the model's size (:meth:`CodeForm.for_states`).
    """
    form = CodeForm.for_states(len(system.states)) if form is None else form
    writer = _Writer(system, prefix, form)
    evaluate_power = form is CodeForm.STRAIGHT  # the table form takes a bond power as the product e*f itself, unevaluated
    x, u = system.state_symbols, system.input_symbols
    nx, nu = len(x), len(u)
    jac_x, jac_u = sparse_jacobian(system.rhs, x), sparse_jacobian(system.rhs, u)
    pattern_x, pattern_u = SparsePattern.of(jac_x, nx, nx), SparsePattern.of(jac_u, nx, nu)
    varying = set(x) | set(u)
    switching = switching_functions(system.rhs, varying)  # where f has a kink or a step: the FMU's event indicators
    xup = ["const double *x", "const double *u", f"const {prefix}_params *p"]
    xp = ["const double *x", f"const {prefix}_params *p"]
    bonds = system.graph.bonds
    functions = [
        writer.function("rhs", xup + ["double *dxdt"], "dxdt", enumerate(system.rhs)),
        writer.function("outputs", xup + ["double *y"], "y", enumerate(system.outputs)),
        writer.function("jacobian_x_csc", xup + ["double *values"], "values", ((k, jac_x[rc]) for k, rc in enumerate(pattern_x.entries))),
        writer.function("jacobian_u_csc", xup + ["double *values"], "values", ((k, jac_u[rc]) for k, rc in enumerate(pattern_u.entries))),
    ]
    if nx <= DENSE_LIMIT:
        for name, assignments, prologue in (_dense("jacobian_x", jac_x, nx, nx), _dense("jacobian_u", jac_u, nx, nu)):
            functions.append(writer.function(name, xup + ["double *J"], "J", assignments, prologue=prologue))
    functions += [
        writer.function("bond_effort", xup + ["double *effort"], "effort", ((b.index, system.efforts[b.index]) for b in bonds)),
        writer.function("bond_flow", xup + ["double *flow"], "flow", ((b.index, system.flows[b.index]) for b in bonds)),
        writer.function("bond_power", xup + ["double *power"], "power",
                        ((b.index, sympy.Mul(system.efforts[b.index], system.flows[b.index], evaluate=evaluate_power)) for b in bonds)),
        writer.function("storage_energy", xp + ["double *energy"], "energy", enumerate(system.stored_energy)),
        writer.function("stored_energy", xp, "energy", [(0, system.hamiltonian)], prologue=("double energy;",), epilogue=("return energy;",)),
        writer.function("dissipation", xup + ["double *power"], "power", enumerate(system.dissipation)),
        _balance_powers(writer, system, xup),
        writer.function("event_indicators", xup + ["double *z"], "z", enumerate(switching)),
    ]
    functions.append(_rhs_frozen(writer, system, switching, xup))
    # a step of a state or input (sign, Heaviside) has a Jacobian free of it, 0 away from the step, yet the right-hand
    # side is not linear: the step must then iterate Newton on its stages (one iteration at F(x0) ignores a switch)
    stepped = any(function.free_symbols & varying for f in system.rhs for function in f.atoms(*NON_SMOOTH))
    linear = all(not (entry.free_symbols & varying) for entry in jac_x.values()) and not stepped
    order = {make_symbol(name): k for k, name in enumerate(system.parameters)}
    charged = tuple(min((order[s] for s in e.free_symbols if s in order), default=-1) for e in writer.table.expressions)
    return ModelFunctions(tuple(functions), tuple(writer.parts), writer.update(), len(writer.table.symbols), pattern_x, pattern_u, linear,
                          form, writer.forms.frozen() if writer.forms else None, dict(writer.rows), stepped, charged,
                          writer.table.expressions, len(switching))
