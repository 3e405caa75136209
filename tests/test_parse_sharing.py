"""The model reader's shared work (each value text parsed once per scope, linear laws built directly) gives the
same graph, expression for expression, as building every element on its own with sympy's arithmetic.

Oracle: ``parse_model(..., share=False)``, which parses every element's text and multiplies with sympy's ``*``
and ``/`` as the reader always did; expressions are compared by ``srepr`` (argument order included), refusals
by their exact lines.
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
from pathlib import Path

import pytest
import sympy

from benchmarks.lumped_line import lumped_line_model
from ehspcs_sym.errors import ModelError
from ehspcs_sym.graph import effort_symbol, flow_symbol, make_symbol
from ehspcs_sym.model.format import builtin_models, parse_model
from ehspcs_sym.model.products import symbol_product

DATA = Path(__file__).resolve().parent / "data"
MODELS = [*sorted(builtin_models().values()), *sorted((DATA / "textbook").glob("*.toml")),
          *sorted((DATA / "models").glob("*.toml"))]


def _canonical(value):
    """Every field of a graph, sympy objects as ``srepr`` (so argument order counts)."""
    if isinstance(value, sympy.Basic):
        return "sympy:" + sympy.srepr(value)
    if dataclasses.is_dataclass(value):
        return {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, enum.Enum):
        return f"{type(value).__name__}.{value.name}"
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    if isinstance(value, dict):
        return {repr(k): _canonical(v) for k, v in value.items()}
    return repr(value)


def _outcome(text: str, source: str, share: bool):
    try:
        return _canonical(parse_model(text, source, share=share))
    except ModelError as exc:
        return ("refused", exc.problems)


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.name)
def test_a_model_parses_to_the_same_graph_shared_or_not(path):
    text = path.read_text(encoding="utf-8")
    shared = _outcome(text, path.name, share=True)
    assert shared == _outcome(text, path.name, share=False) and not isinstance(shared, tuple)


def test_the_line_parses_to_the_same_graph_shared_or_not():
    text = lumped_line_model(40)
    assert _outcome(text, "line.toml", True) == _outcome(text, "line.toml", False)
    graph = parse_model(text, "line.toml")
    law = graph.element["C7"].law.expression  # the oracle by hand: q/C for lump 7
    assert sympy.srepr(law) == sympy.srepr(make_symbol("V7") / make_symbol("C_l"))


@pytest.mark.parametrize("path", sorted((DATA / "bad").glob("*.toml")), ids=lambda p: p.name)
def test_a_bad_model_is_refused_in_the_same_words_shared_or_not(path):
    text = path.read_bytes().decode("utf-8", errors="replace")
    shared = _outcome(text, path.name, share=True)
    assert shared == _outcome(text, path.name, share=False)


LINE_HEAD = '''format = "ehspcs-bondgraph/1"
name = "scopes"
bonds = ["Q -> z", "z -> C1", "z -> C2", "z -> T", "T -> R1"]
[parameters]
C_l = 1e-13
R_l = 1e8
[inputs]
Q_in = {}
[elements]
Q = { kind = "Sf", input = "Q_in" }
z = { kind = "0" }
T = { kind = "MTF", value = "V1" }
R1 = { kind = "R", value = "R_l" }
'''


def test_one_text_is_parsed_again_in_another_scope():
    """``V1`` is a state: a modulated transformer may use it, a capacitance may not, even after the first."""
    text = LINE_HEAD + 'C1 = { kind = "C", value = "C_l", state = "V1" }\nC2 = { kind = "C", value = "V1", state = "V2" }\n'
    with pytest.raises(ModelError) as refused:
        parse_model(text, "scopes.toml")
    assert any("element 'C2': value: unknown name 'V1'" in line for line in refused.value.problems)
    assert not any("'T'" in line for line in refused.value.problems)
    assert refused.value.problems == _outcome(text, "scopes.toml", share=False)[1]


def test_a_refused_text_is_refused_for_every_element_that_writes_it():
    text = LINE_HEAD.replace('value = "V1"', 'value = "C_l"') + \
        'C1 = { kind = "C", value = "C_x", state = "V1" }\nC2 = { kind = "C", value = "C_x", state = "V2" }\n'
    with pytest.raises(ModelError) as refused:
        parse_model(text, "scopes.toml")
    lines = [line for line in refused.value.problems if "unknown name 'C_x'" in line]
    assert [line.split(":")[1].strip() for line in lines] == ["element 'C1'", "element 'C2'"]


SYMBOLS = [make_symbol(n) for n in ("a", "Z", "C_l", "R_l", "V1", "zz", "_x", "a1")] + [
    flow_symbol("R1"), effort_symbol("R9"), sympy.Symbol("plain"), sympy.Symbol("nc", commutative=False)]
FACTORS = SYMBOLS + [1 / s for s in SYMBOLS] + [
    2 * SYMBOLS[0], SYMBOLS[1] ** 2, SYMBOLS[2] + SYMBOLS[3], sympy.Float(2.5), sympy.Integer(3), sympy.Rational(1, 3),
    sympy.sqrt(SYMBOLS[0]), sympy.Integer(0)]


def test_a_direct_product_is_sympys_product():
    for left, right in itertools.product(FACTORS, repeat=2):
        fast, slow = symbol_product(left, right), left * right
        assert sympy.srepr(fast) == sympy.srepr(slow) and fast == slow and hash(fast) == hash(slow), (left, right)
        assert type(fast) is type(slow) and fast.is_commutative == slow.is_commutative
