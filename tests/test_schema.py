"""The schema of ``ehspcs-bondgraph/1`` and the model-file reader's input checks.

The schema (a JSON Schema file shipped in the package) is applied to the
whole TOML document before anything else reads it: every wrong table, key
or type is one line naming its key path.  Model paths must be regular files
of bounded size; their names never reach generated files raw.
"""

from __future__ import annotations

import datetime
import json
import os
import signal
import time
import tomllib
from pathlib import Path

import jsonschema
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.errors import ModelError
from ehspcs_sym.graph import ElementKind
from ehspcs_sym.model.format import FORMAT, parse_model
from ehspcs_sym.model.source import MAX_MODEL_BYTES, display_path
from ehspcs_sym.model.schema import key_path, schema_problems, schema_text
from tests.test_bad_models import GOOD

REPO = Path(__file__).resolve().parents[1]
MODELS = [REPO / "ehspcs_sym" / "data" / "ehspcs.toml", *sorted((REPO / "tests" / "data" / "models").glob("*.toml"))]


def test_the_schema_is_valid_draft_7_and_matches_the_reader():
    schema = json.loads(schema_text())
    jsonschema.Draft7Validator.check_schema(schema)
    assert schema["properties"]["format"]["const"] == FORMAT
    assert schema["definitions"]["element"]["properties"]["kind"]["enum"] == [k.value for k in ElementKind]


def test_every_list_of_the_schema_names_each_item_once():
    """Draft 7 asks ``enum`` items to be unique, and the refusal of an unknown key lists them: a C element's
    list named 'energy' twice ("valid: kind, value, effort, energy, state, energy, doc, component")."""
    def lists(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if key in ("enum", "required") and isinstance(value, list):
                    yield value
                yield from lists(value)
        elif isinstance(node, list):
            for item in node:
                yield from lists(item)

    found = list(lists(json.loads(schema_text())))
    assert len(found) > 10
    assert [items for items in found if len(items) != len({json.dumps(item) for item in items})] == []


def test_an_unknown_key_of_a_storage_lists_each_valid_key_once(tmp_path, capsys):
    model = tmp_path / "m.toml"
    model.write_text(GOOD.replace('C1 = { kind = "C", value = "C", state = "q_C" }',
                                  'C1 = { kind = "C", value = "C", state = "q_C", initial = 1 }'))
    assert main(["check", str(model)]) == 2
    line = capsys.readouterr().err
    assert "unknown key 'initial' for kind 'C' (valid: kind, value, effort, energy, state, doc, component)" in line


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_every_shipped_model_fits_the_schema(path):
    assert schema_problems(tomllib.loads(path.read_text(encoding="utf-8"))) == []


@pytest.mark.parametrize(("old", "new", "line"), [
    ('E  = { kind = "Se", input = "E" }', 'E  = { kind = "Se", input = ["E"] }', "elements.E.input: expected a string, got a list"),
    ("[parameters]\nR = 10.0\nL = 0.5\nC = 1e-3\n", "parameters = 5\n", "parameters: expected a table, got an integer (5)"),
])
def test_the_issue_s_examples_name_their_key_path(old, new, line, tmp_path, capsys):
    assert old in GOOD
    path = tmp_path / "m.toml"
    path.write_text(GOOD.replace(old, new))
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{path}: {line}" in err, err


def test_a_component_type_given_as_a_list():
    text = (REPO / "ehspcs_sym" / "data" / "ehspcs.toml").read_text(encoding="utf-8").replace('type = "pmsm"', 'type = ["pmsm"]')
    with pytest.raises(ModelError, match=r"components\.motor\.type: expected a string, got a list"):
        parse_model(text)


def _toml_value(value) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (datetime.date, datetime.time)):
        return value.isoformat()
    return json.dumps(value)


def _toml(document: dict) -> str:
    lines = [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in document.items() if not isinstance(v, dict)]
    for table, entries in ((k, v) for k, v in document.items() if isinstance(v, dict)):
        lines.append(f"[{json.dumps(table)}]")
        lines += [f"{json.dumps(k)} = {_toml_value(v)}" for k, v in entries.items()]
    return "\n".join(lines) + "\n"


def _leaves(document, path=()):
    if isinstance(document, dict):
        for key, value in document.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(document, list):
        for index, value in enumerate(document):
            yield from _leaves(value, (*path, index))
    if path:
        yield path


WRONG = [["x"], {"a": 1}, True, datetime.date(2020, 1, 1), 7, "s"]


def test_any_value_of_any_type_anywhere_is_a_one_line_refusal_or_accepted():
    """Every key path of a model, with every TOML type in its place: ModelError or a graph, never anything else."""
    base = tomllib.loads(GOOD.replace("R = 10.0", 'R = { value = 10.0, unit = "ohm", doc = "r" }'))
    assert _toml(base) and parse_model(_toml(base))
    refused = 0
    for path in _leaves(base):
        for wrong in WRONG:
            document = json.loads(json.dumps(base))  # a deep copy
            target = document
            for part in path[:-1]:
                target = target[part]
            target[path[-1]] = wrong
            try:
                parse_model(_toml(document))
            except ModelError as exc:
                assert "\n" not in str(exc)
                refused += 1
    assert refused > 100


def test_key_paths_quote_what_is_not_a_bare_key():
    assert key_path(["elements", "E", "input"]) == "elements.E.input"
    assert key_path(["bonds", 3]) == "bonds[3]"
    assert key_path(["parameters", "a.b\n"]) == 'parameters."a.b\\n"'


def test_a_schema_problem_is_found_before_components_are_expanded():
    text = GOOD + '[components]\nmotor = { type = "pmsm", R_s = [1] }\n'
    with pytest.raises(ModelError, match=r"components\.motor\.R_s: expected a string or a number, got a list"):
        parse_model(text)


# -- input files --------------------------------------------------------------


def _refused(path, fragment, capsys):
    assert main(["inspect", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err, err


def test_a_directory_is_refused(tmp_path, capsys):
    (tmp_path / "model.toml").mkdir()
    _refused(tmp_path / "model.toml", "is a directory, not a regular file", capsys)


def test_a_fifo_is_refused_without_blocking(tmp_path, capsys):
    fifo = tmp_path / "model.toml"
    os.mkfifo(fifo)

    def hung(signum, frame):
        raise AssertionError("reading a FIFO blocked")

    previous = signal.signal(signal.SIGALRM, hung)
    signal.alarm(20)
    try:
        _refused(fifo, "is a FIFO, not a regular file", capsys)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_dev_zero_is_refused_without_reading(capsys):
    _refused("/dev/zero", "/dev/zero: the model path is a device, not a regular file", capsys)


def test_a_file_over_the_limit_is_refused_before_reading(tmp_path, capsys):
    big = tmp_path / "big.toml"
    with open(big, "wb") as handle:  # sparse: costs no disk
        handle.truncate(MAX_MODEL_BYTES + 1)
    _refused(big, "larger than 64 MiB", capsys)


def test_a_file_that_is_not_utf8_is_refused(tmp_path, capsys):
    path = tmp_path / "latin1.toml"
    path.write_bytes(GOOD.replace('name = "rlc"', 'name = "r\xe9sistance"').encode("latin-1"))
    _refused(path, "is not UTF-8 text (byte 0xe9 at offset", capsys)


def test_missing_and_dangling_paths_are_one_line(tmp_path, capsys):
    (tmp_path / "dangling.toml").symlink_to(tmp_path / "nowhere.toml")
    _refused(tmp_path / "dangling.toml", "cannot read model file: No such file or directory", capsys)


def test_display_path_escapes_bad_bytes_and_control_characters():
    assert display_path(os.fsdecode(b"a\xffb\n\x1b[31m") + "\u202e.toml") == "a\\xffb\\x0a\\x1b[31m\\u202e.toml"
    assert display_path("mod\u00e8le.toml") == "mod\u00e8le.toml"


def test_a_hostile_file_name_never_reaches_generated_files_raw(tmp_path):
    name = os.fsdecode(b"m\xff\n#include <stdio.h>\x1b.toml")
    model = tmp_path / name
    model.write_text(GOOD)
    out = tmp_path / "out"
    assert main(["generate", str(model), "--out", str(out)]) == 0
    files = [p for p in out.rglob("*") if p.is_file()]
    assert files
    for path in files:
        data = path.read_bytes()
        assert b"\xff" not in data and b"\x1b" not in data and b"\n#include <stdio.h>" not in data, path
    banner = (out / "rlc_casadi.h").read_text(encoding="utf-8").splitlines()[0]
    assert "m\\xff\\x0a#include <stdio.h>\\x1b.toml" in banner


def test_ehspcs_gen_schema_prints_the_shipped_schema(capsys):
    assert main(["schema"]) == 0
    printed = capsys.readouterr().out
    assert printed == schema_text() and json.loads(printed)["properties"]["format"]["const"] == FORMAT


def test_validating_by_shapes_finds_exactly_what_full_validation_finds():
    """The shape-reduced validation of large models against jsonschema's own, on every mutation of a model."""
    from ehspcs_sym.model.schema import _errors, _validator

    base = tomllib.loads(GOOD.replace("R = 10.0", 'R = { value = 10.0, unit = "ohm", doc = "r" }'))
    for path in _leaves(base):
        for wrong in (["x"], True, 7):
            document = json.loads(json.dumps(base))
            target = document
            for part in path[:-1]:
                target = target[part]
            target[path[-1]] = wrong
            if isinstance(document.get("elements"), dict):  # entries of one shape, reduced to one
                document["elements"].update({f"extra{k}": {"kind": "R", "value": "R"} for k in range(3)})
            full = {(tuple(e.absolute_path), e.validator) for e in _validator().iter_errors(document)}
            assert {(tuple(e.absolute_path), e.validator) for e in _errors(document)} == full


def test_a_large_model_is_validated_in_linear_time():
    n = 5000
    document = {
        "format": FORMAT, "name": "big", "bonds": [f"j -> R{i}" for i in range(n)],
        "parameters": {f"p{i}": {"value": 1.0, "unit": "ohm"} for i in range(n)},
        "elements": {f"R{i}": {"kind": "R", "value": f"p{i}"} for i in range(n)},
    }
    started = time.process_time()
    assert schema_problems(document) == []
    assert time.process_time() - started < 5.0  # about 0.1 s; whole-document jsonschema took about 12 s
    document["elements"]["R7"]["colour"] = "red"
    assert schema_problems(document) == ["elements.R7: unknown key 'colour' for kind 'R' (valid: kind, value, effort, flow, doc, component)"]
