"""SymbolicSystem -> the C99 library ``<prefix>.h`` / ``<prefix>.c`` (and ``<prefix>_loop``).

Everything the templates need is computed here: each C function arrives as
its signature and its statements (printed by the one :class:`CPrinter`), so
``templates/model.{h,c}.j2`` only loop and substitute.  The model-independent
C (LU, Radau IIA step, zero-order hold, controllers) is the runtime of
``ehspcs_sym/runtime/``, copied beside the library for the prefix.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import sympy

from ehspcs_sym.codegen.c_functions import CHUNK, DENSE_LIMIT, DERIVED_MEMBER, ModelFunctions, SparsePattern, c_names, model_functions
from ehspcs_sym.codegen.loop_context import loop_context
from ehspcs_sym.codegen.ordering import band_layout
from ehspcs_sym.codegen.parameter_rules import OFFSET, ParameterRule, Relation, parameter_rules
from ehspcs_sym.laws import SLOPE_OFFSETS
from ehspcs_sym.codegen.printer import CPrinter
from ehspcs_sym.codegen.tables import CodeForm, RowTable, c_integers
from ehspcs_sym.codegen.names import parameter_name_problem, prefix_problem, reserved_identifiers
from ehspcs_sym.codegen.runtime import LIBRARY_MODULES, render_runtime, spell
from ehspcs_sym.codegen.templates import render
from ehspcs_sym.equations import SymbolicSystem
from ehspcs_sym.errors import CodegenError
from ehspcs_sym.model.checks import check_name
from ehspcs_sym.power_balance import power_count
from ehspcs_sym.switching import surface_of_sign, switching_functions
from ehspcs_sym.units import si_unit

@dataclass(frozen=True)
class CLibraryOptions:
    """What the caller chooses: the symbol prefix and the banner line."""

    prefix: str
    banner: str
    parameter_values: dict[str, float] = field(default_factory=dict)
    form: CodeForm | None = None  # straight-line or tables; None: by the model's size (CodeForm.for_states)


def check_identifiers(system: SymbolicSystem, prefix: str) -> None:
    """Refuse a prefix or parameter name that is unsafe in generated C (the policy of :mod:`.names`).

    Raises
    ------
    CodegenError
        Naming every offending name, one line each.
    """
    problems = []
    advice = []
    if (why := check_name(prefix, "prefix")) is not None:
        problems.append(why)
    elif (why := prefix_problem(prefix, header_stems(prefix))) is not None:
        problems.append(why)
        advice = [("--prefix", " or prefix (--prefix)")]  # generate and fmu have --prefix; simulate takes the model's name
    problems += [why for name in system.parameters if (why := parameter_name_problem(name)) is not None]
    problems += [f"parameter {name!r} is the name of the derived-coefficient member of the generated parameter struct; rename it"
                 for name in system.parameters if name == DERIVED_MEMBER]
    if problems:
        raise CodegenError([f"{system.graph.source}: {p}" for p in problems], advice)


def header_stems(prefix: str) -> tuple[str, ...]:
    """The stems of every header the C library of ``prefix`` writes."""
    runtime = tuple(spell(module.stem, prefix) for module in LIBRARY_MODULES)
    return (prefix, f"{prefix}_loop", f"{prefix}_parts", f"{prefix}_casadi", f"{prefix}_fmu", *runtime)


COMMENT_LIMIT = 200
"""Most characters of a doc text in a generated comment; longer ones are cut at a word, ending ``...``."""


def comment_text(text: str, limit: int | None = COMMENT_LIMIT) -> str:
    """Text safe inside a C block comment: printable ASCII, no comment delimiters, at most ``limit`` characters
    (cut after a whole word, marked ``...``; ``None``: whole, as for the banner line)."""
    cleaned = "".join(ch if " " <= ch <= "~" else " " for ch in text)
    words = " ".join(cleaned.replace("*/", "* /").replace("/*", "/ *").split())
    if limit is None or len(words) <= limit:
        return words
    cut = words[: limit - 3]
    if " " in cut and words[limit - 3] != " ":
        cut = cut.rsplit(" ", 1)[0]
    return cut.rstrip() + "..."


PATTERN_COMMENT_LIMIT = 200
"""Most non-zeros listed in the header's comment; a larger pattern is only in the static arrays."""


def _pattern(entries, name: str) -> str:
    if len(entries) > PATTERN_COMMENT_LIMIT:
        return f"{len(entries)} entries: see the arrays {name}_colptr and {name}_rowind"
    cells = [f"({r},{c})" for r, c in sorted(entries)]
    lines = [" ".join(cells[i : i + 12]) for i in range(0, len(cells), 12)]
    return "\n *   ".join(lines) or "none"


def _newton_context(pattern: SparsePattern, stepped: bool = False) -> dict:
    """How the step stores its Newton matrix: banded in RCM order above DENSE_LIMIT states, and below it too
    when the banded factors are smaller than the dense 3n x 3n matrix (their LU then costs less still: about
    ``n l (l + u)`` against ``n^3`` operations), or when the right-hand side holds a step or kink of a state
    (``stepped``: only the banded step has the embedded error estimate, which alone keeps a count there;
    without it two counts that both step over a contact agree on a wrong sample); else dense.  The two solve
    the same Newton systems, so the steps agree to rounding (the rig's 11 states: bandwidths 2 and 2, 363
    doubles against 1089, the factorisation several times cheaper)."""
    n = pattern.columns
    layout = band_layout(n, pattern.entries) if n else None
    if n <= DENSE_LIMIT and (layout is None or (layout.storage >= 9 * n * n and not stepped)):
        return {"newton_banded": 0, "newton_lower": 0, "newton_upper": 0, "newton_storage": 9 * max(n, 1) ** 2,
                "newton_position": "0", "newton_note": "dense, stage-major"}
    lower2, upper2 = layout.pair_bandwidths
    note = (f"the stages transformed (real/complex), two banded systems in reverse Cuthill-McKee order of the states: "
            f"g I - h J ({n} x {n}, {layout.lower} sub- and {layout.upper} super-diagonals) and the pair system "
            f"({2 * n} x {2 * n}, {lower2} and {upper2}), {layout.storage} doubles against {9 * n * n} dense")
    return {"newton_banded": 1, "newton_lower": layout.lower, "newton_upper": layout.upper, "newton_storage": layout.storage,
            "newton_position": ", ".join(map(str, layout.position)), "newton_note": note}


def _sparse_context(generated: ModelFunctions) -> dict:
    """The static CSC patterns (``colptr``, ``rowind``), whether the dense Jacobians exist, the Newton layout."""
    context = {"dense_jacobians": int(len(generated.jacobian_x.colptr) - 1 <= DENSE_LIMIT), "dense_limit": DENSE_LIMIT,
               **_newton_context(generated.jacobian_x, generated.stepped)}
    for name, pattern in (("x", generated.jacobian_x), ("u", generated.jacobian_u)):
        context[f"colptr_{name}"] = ", ".join(map(str, pattern.colptr))
        context[f"rowind_{name}"] = ", ".join(map(str, pattern.rowind)) or "0"
        context[f"nnz_{name}_alloc"] = max(len(pattern.rowind), 1)
    return context


def _row_table_context(name: str, rows: RowTable) -> dict:
    """One row table's arrays; an identity ``target`` and an empty ``product_start`` are NULL in the C."""
    fields = {"target": rows.target, "linear": rows.linear, "product_start": rows.product_start, "products": rows.products}
    if rows.target == tuple(range(len(rows.target))):
        del fields["target"]
    if not rows.products:
        del fields["product_start"], fields["products"]
    arrays = [{"member": member, "data": c_integers(values), "size": max(len(values), 1)} for member, values in fields.items()]
    pointers = [f"{name}_{member}" if member in fields else "NULL" for member in ("target", "linear", "product_start", "products")]
    return {"name": name, "count": len(rows.target), "arrays": arrays, "pointers": ", ".join(pointers)}


def _table_context(generated: ModelFunctions, prefix: str) -> dict:
    """The static arrays of the table form (:mod:`.tables`), printed compactly; empty in the straight-line form."""
    forms = generated.forms
    if forms is None or not generated.rows:
        return {"tables": 0, "forms": {}, "row_tables": []}
    arrays = [{"member": name, "data": c_integers(getattr(forms, name)), "size": max(len(getattr(forms, name)), 1)}
              for name in ("start", "x_end", "u_end", "terms")]
    tables = [_row_table_context(f"{prefix}_{name}_table", rows) for name, rows in generated.rows.items()]
    return {"tables": 1, "forms": {"arrays": arrays, "count": len(forms.x_end), "terms_count": len(forms.terms) // 2},
            "row_tables": tables}


ADVANCE_HALVINGS = 20
"""Most halvings of a sample whose error-controlled steps fail (``<prefix>_advance_halved``, of simulate's
samples and the FMU's sub-steps): a reversal of a step law's flow within ``2^-20`` of a step of ``h/4096``
before its end moves away from the ends of the halves' steps (each halving doubles that distance in steps)."""

CLOSED_LOOP_HALVINGS = 4
"""Most halvings of a closed-loop sample (``<prefix>_closed_loop_energy``): a sample whose counts all fail
costs every count again in each half that fails, and a closed loop runs its samples in one call, so it refuses
such a sample after four (a stop's contact at h/4096, tests/test_closed_loop_halved.py, needs fewer) rather
than spend seconds a sample where Newton cannot converge at any step size."""


def _step_law_context(system: SymbolicSystem) -> dict:
    """The step laws of a resistor's own flow for ``<prefix>_step_law_sticks``: each one's bond and the reason
    its stick is refused (:func:`~ehspcs_sym.simulate.stuck_steps.stuck_reason`, the text simulate prints)."""
    from ehspcs_sym.simulate.stuck_steps import event_stuck_reason, step_resistors, stuck_reason

    laws = step_resistors(system)
    surfaces = switching_functions(system.rhs, (*system.state_symbols, *system.input_symbols))
    return {"step_laws": [{"bond": bond, "reason": c_string(stuck_reason(name, law, system=system)),
                           "event_reason": c_string(event_stuck_reason(name, law, system)),
                           "indicator": surface_of_sign(system.flows[bond], surfaces)} for name, bond, law in laws],
            "advance_halvings": ADVANCE_HALVINGS, "closed_loop_halvings": CLOSED_LOOP_HALVINGS,
            "nz_alloc": max(len(surfaces), 1)}


def library_context(system: SymbolicSystem, options: CLibraryOptions) -> dict:
    """The template context of the C library (every value precomputed)."""
    prefix = options.prefix
    check_identifiers(system, prefix)
    names = c_names(system)
    generated = model_functions(system, prefix, options.form)
    nx, nu = len(system.states), len(system.inputs)
    bonds = system.graph.bonds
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
    rules = parameter_rules(system)
    checks = parameter_checks(rules, names, prefix)
    derived, derived_texts = derived_checks(generated, prefix, len(rules), system.parameters)
    rule_parts = _rule_parts(checks, generated, prefix, len(rules), system.parameters)
    rule_texts = [rule.describe(system.parameters) for rule in rules] + [text for text, _ in derived_texts]
    rule_parameters = [rule.index for rule in rules] + [index for _, index in derived_texts]
    fields = params or [{"name": "unused_", "value": "0.0", "comment": "the model has no parameters"}]
    return {
        "banner": comment_text(options.banner, None),
        "prefix": prefix,
        "guard": f"{prefix}_h_",
        "loop_guard": f"{prefix}_loop_h_",
        "parameter_checks": checks, "derived_checks": derived, "rule_parts": rule_parts,
        "update_parts": generated.update_parts if len(generated.update_parts) > 1 else [],
        "rule_texts": [c_string(text) for text in rule_texts] or ['""'], "nrules": len(rule_texts),
        "rule_parameters": ", ".join(map(str, rule_parameters)) or "-1",
        "slope_offsets": ", ".join(repr(float(offset)) for offset in SLOPE_OFFSETS[1:]), "nslope_offsets": len(SLOPE_OFFSETS) - 1,
        "any_over_offsets": any(check["over_offsets"] for check in checks),
        "parameter_rules": [comment_text(f"{k}: {rule.describe(system.parameters)}", None) for k, rule in enumerate(rules)
                            if rule.relation is not Relation.VALUE] or ["no rule but every parameter's own"],
        "nx": nx, "nu": nu, "ny": len(system.outputs), "nbonds": len(bonds), "np": len(params),
        "nstorages": len(system.storages), "nresistors": len(system.resistors),
        "npowers": power_count(system),
        "npowers_alloc": power_count(system), "nz": generated.event_count,
        "stage_list": comment_text(", ".join(system.stage_names) or "none"),
        "source_list": comment_text(", ".join(e.name for e in system.graph.elements if e.kind.is_source) or "none"),
        "nu_alloc": max(nu, 1), "ny_alloc": max(len(system.outputs), 1),
        "nnz_x": len(generated.jacobian_x.entries), "nnz_u": len(generated.jacobian_u.entries),
        "linear": int(generated.linear), "stepped": int(generated.stepped), "nx_alloc": max(nx, 1),
        "outputs_use_u": int(any(g.free_symbols & set(system.input_symbols) for g in system.outputs)),
        "states": [s.name for s in system.states], "inputs": list(system.inputs), "outputs": list(system.output_names),
        "bonds": [f"{b.tail} -> {b.head}" for b in bonds],
        "storages": list(system.storages), "resistors": list(system.resistors),
        "jacobian_x_pattern": _pattern(generated.jacobian_x.entries, f"{prefix}_jacobian_x"),
        "jacobian_u_pattern": _pattern(generated.jacobian_u.entries, f"{prefix}_jacobian_u"),
        **_sparse_context(generated), **_step_law_context(system),
        **_table_context(generated, prefix), "code_form": generated.form.value,
        "struct_fields": fields,
        "derived_member": DERIVED_MEMBER, "nderived": generated.derived_count, "nderived_alloc": max(generated.derived_count, 1),
        "params_update": generated.params_update,
        "functions": generated.functions, "parts": generated.parts,
        "name_tables": [
            {"kind": kind, "names": names_, "count": len(names_)}
            for kind, names_ in (
                ("state", [s.name for s in system.states]), ("input", list(system.inputs)),
                ("output", list(system.output_names)), ("parameter", list(system.parameters)),
            )
        ],
    }


PARTS_PER_UNIT = 8
"""Function parts (of at most CHUNK assignments each) per translation unit ``<prefix>_part<k>.c``; their
prototypes are the internal header ``<prefix>_parts.h``, which every part file and ``<prefix>.c`` include."""

_CONDITIONS = {
    Relation.SLOPE_AT_REST: "!({c} < 0.0)",
    Relation.SLOPE_NEARER: "!({c} < 0.0)",
    Relation.VALUE: "{prefix}_rt_is_value({c})",
    Relation.FINITE: "{prefix}_rt_is_finite({c})",
    Relation.POSITIVE: "{prefix}_rt_is_finite({c}) && {c} > 0.0",
    Relation.NONZERO: "{prefix}_rt_is_finite({c}) && {c} != 0.0",
    Relation.NONNEGATIVE: "{prefix}_rt_is_finite({c}) && {c} >= 0.0",
    Relation.SLOPE: "{prefix}_rt_is_finite({c}) && {c} >= 0.0",
    Relation.SECANT: "!({c} < -1e-12 * ({scale}))",
    Relation.SECANT_NEARER: "!({c} < -1e-12 * ({scale}))",
}
"""A secant's condition leaves its rounding in doubles alone: ``k*(offset - x_s) - k*(-offset - x_s)`` is 0 there,
and a smooth part's rise 2 k offset is the slope rules' (a NaN passes, left to the other rules)."""


def parameter_checks(rules: tuple[ParameterRule, ...], names: dict[sympy.Symbol, str], prefix: str) -> list[dict]:
    """The conditions of ``<prefix>_params_rule`` as C, in order: ``{"condition", "rule", "over_offsets"}``.

    Each condition is true for a usable value (false for NaN, as every
    comparison with NaN is, except the slope at rest's, which leaves NaN to
    the one-sided slopes), so the C returns the rule's number when it fails;
    a nearer one-sided slope's condition is tested for every ``offset`` of
    :data:`~ehspcs_sym.laws.SLOPE_OFFSETS` but 1e-40 (a loop over the array
    ``<prefix>_slope_offset``).
    """
    printer = CPrinter({**names, OFFSET: "offset"})

    def scale(expression: sympy.Expr) -> str:  # the sizes of a secant's terms, whose rounding its rule leaves alone
        return printer.expression(sympy.Add(*(sympy.Abs(term) for term in sympy.Add.make_args(expression))))

    return [
        {"condition": _CONDITIONS[rule.relation].format(
            prefix=prefix, c=printer.expression(rule.expression),
            scale=scale(rule.expression) if rule.relation in (Relation.SECANT, Relation.SECANT_NEARER) else ""),
         "rule": number, "over_offsets": rule.over_offsets}
        for number, rule in enumerate(rules)
    ]


_DERIVED_LINE = re.compile(rf"p->{DERIVED_MEMBER}\[(\d+)\] = (.*);\Z")


DERIVED_SHOWN = 120
"""Most characters of a derived coefficient's expression quoted in its rule's text (longer ones end ``...``)."""


def derived_rule_text(expression: sympy.Expr, charged: str) -> str:
    """The rule that a derived coefficient is finite, in the model's names: ``a coefficient derived from M (1/M)
    must be finite; charged to M`` (the parameters it holds, in their order of name, and its expression)."""
    names = sorted(symbol.name for symbol in expression.free_symbols)
    held = names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"
    if len(names) > 6:
        held = f"{', '.join(names[:5])} and {len(names) - 5} more parameters"
    shown = str(expression)
    if len(shown) > DERIVED_SHOWN:
        shown = shown[: DERIVED_SHOWN - 3].rsplit(" ", 1)[0] + " ..."
    return f"a coefficient derived from {held} ({shown}) must be finite; charged to {charged}"


def derived_checks(generated: ModelFunctions, prefix: str, first_rule: int, parameters: tuple[str, ...],
                   update: tuple[str, ...] | None = None) -> tuple[list[str], list[tuple[str, int]]]:
    """The statements of ``<prefix>_params_rule`` that compute every derived coefficient as
    ``<prefix>_params_update`` does (its shared temporaries, then each coefficient) and return the rule's number
    (from ``first_rule`` on) when it is not finite: an overflowing ``R_w/I_w`` or ``1/kk`` at ``kk = 0``; and per
    such rule its text and the index of the parameter it is charged to; of the statements ``update`` (one part of
    ``<prefix>_params_update``) when given."""
    lines, rules = [], []
    for line in generated.params_update if update is None else update:
        match = _DERIVED_LINE.match(line)
        if match is None:
            lines.append(line)  # a shared temporary
        elif (charged := generated.derived_charged[int(match.group(1))]) >= 0:
            number = first_rule + len(rules)
            rules.append((derived_rule_text(generated.derived_expressions[int(match.group(1))], parameters[charged]),
                          charged))
            lines.append(f"if (!{prefix}_rt_is_finite({match.group(2)})) {{ return {number}; }}")
    return (lines, rules) if rules else ([], [])


def _rule_parts(checks: list[dict], generated: ModelFunctions, prefix: str, first_rule: int,
                parameters: tuple[str, ...]) -> list[dict]:
    """``<prefix>_params_rule`` in parts of bounded size (its checks :data:`CHUNK` at a time, then the derived
    coefficients' checks part by part of ``<prefix>_params_update``), each ``{"checks", "derived", "offsets"}``,
    in the rules' order; [] for a model whose checks fit one function (one function of 35,000 lines, 1000
    lumps of their own parameters, did not compile in 1500 s)."""
    if len(checks) <= CHUNK and len(generated.update_parts) <= 1:
        return []
    parts = [{"checks": checks[start : start + CHUNK], "derived": [],
              "offsets": any(c["over_offsets"] for c in checks[start : start + CHUNK])}
             for start in range(0, len(checks), CHUNK)]
    number = first_rule
    for update in generated.update_parts:
        lines, texts = derived_checks(generated, prefix, number, parameters, update)
        if texts:
            parts.append({"checks": [], "derived": lines, "offsets": False})
            number += len(texts)
    return parts


C_STRING_LIMIT = 400
"""Most characters of a rule's text in the generated table (longer ones end ``...``)."""


def c_string(text: str) -> str:
    """``text`` as a C string literal: printable ASCII, ``"``, ``\\`` and ``?`` escaped (no trigraph), at most
    :data:`C_STRING_LIMIT` characters."""
    cleaned = "".join(ch if " " <= ch <= "~" else " " for ch in text)
    if len(cleaned) > C_STRING_LIMIT:
        cleaned = cleaned[: C_STRING_LIMIT - 3] + "..."
    return '"' + cleaned.replace("\\", "\\\\").replace('"', '\\"').replace("?", "\\?") + '"'


def render_library(system: SymbolicSystem, options: CLibraryOptions) -> dict[str, str]:
    """``{file name: content}`` of the C library."""
    context = library_context(system, options)
    files = {
        f"{options.prefix}.h": render("model.h.j2", context),
        f"{options.prefix}.c": render("model.c.j2", context),
        f"{options.prefix}_loop.h": render("closed_loop.h.j2", context),
        f"{options.prefix}_loop.c": render("closed_loop.c.j2", {**context, **loop_context(context)}),
        **render_runtime(options.prefix, LIBRARY_MODULES, context["banner"]),
    }
    parts = context["parts"]
    if parts:
        files[f"{options.prefix}_parts.h"] = render("model_parts.h.j2", context)
    for k, start in enumerate(range(0, len(parts), PARTS_PER_UNIT)):
        files[f"{options.prefix}_part{k}.c"] = render("model_part.c.j2", {**context, "unit": parts[start : start + PARTS_PER_UNIT]})
    if clashes := reserved_identifiers(options.prefix, files):
        raise CodegenError(f"{system.graph.source}: prefix {options.prefix!r} makes {', '.join(clashes)}, reserved by the C headers or gcc; choose another prefix")
    return files
