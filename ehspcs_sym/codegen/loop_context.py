"""What the closed loop's template (``templates/closed_loop.c.j2``) needs beyond the library's context.

A model of at most :data:`REGISTER_LIMIT` states gets a loop on its exact
transition whose whole sample is one function: the rows of
``x <- Phi x + Gamma u`` held in SSE2 registers, two rows each, across the
controller, and the outputs and the law compiled in line.  Above that size
the rows would not fit in the sixteen registers of x86-64, and the general
loop (rows through memory) runs.
"""

from __future__ import annotations

from ehspcs_sym.codegen.c_functions import CFunction

REGISTER_LIMIT = 16
"""Most states whose transition rows the register loop holds (8 registers of two rows)."""


def _outputs_function(functions: tuple[CFunction, ...], prefix: str) -> CFunction | None:
    """``<prefix>_outputs`` when its body is whole (not calls of parts in other translation units, nor of
    the table form, whose arrays are static in ``<prefix>.c``)."""
    for function in functions:
        if function.signature.startswith(f"void {prefix}_outputs("):
            whole = not any(f"{prefix}_outputs_part" in line or f"{prefix}_outputs_table" in line for line in function.body)
            return function if whole else None
    return None


def loop_context(context: dict) -> dict:
    """The fields of the register loop: the first row of each register, whether a last odd row is
    a scalar, the C sum of the registers, and the outputs' body (no register loop: empty)."""
    nx, prefix = context["nx"], context["prefix"]
    outputs = _outputs_function(context["functions"], prefix)
    pairs = list(range(0, nx - 1, 2)) if 0 < nx <= REGISTER_LIMIT and outputs is not None else []
    total = f"rows{pairs[0]}" if pairs else ""
    for q in pairs[1:]:
        total = f"_mm_add_pd({total}, rows{q})"
    return {
        "register_pairs": pairs, "register_odd": bool(pairs) and nx % 2 == 1, "register_total": total,
        "register_limit": REGISTER_LIMIT, "loop_outputs": outputs,
    }
