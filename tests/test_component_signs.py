"""A component's parameter has the sign its physics gives it, wherever its value enters.

A piston area, a pump displacement or a motor constant given negative or 0
(or a damping given negative) was taken: ``inspect --set A=-0.0002`` printed
matrices and ``capability --set D_p=-1e-6`` a table of negative forces.  The
sign is declared on the component's parameter (``ComponentParameter.sign``)
and one rule (:func:`ehspcs_sym.model.checks.sign_problem`) refuses a value
that breaks it in one line: from the model file, ``--set`` of any command, a
sweep's point (fast check and exact check alike) and the generated
``params_check``.  A TF or GY the model writes itself may still have either
sign.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.components import default_library
from ehspcs_sym.components.base import ComponentParameter, Sign
from ehspcs_sym.errors import ModelError
from ehspcs_sym.model.builtin import builtin_models
from ehspcs_sym.model.checks import override_parameters, value_problems
from ehspcs_sym.model.format import load_model, parse_model
from ehspcs_sym.units import parse_unit_text

ROOT = Path(__file__).parents[1]
PAPER = (ROOT / "ehspcs_sym" / "data" / "ehspcs.toml").read_text()

UNSIGNED = {("pole_piece", "x_c"), ("constant_force", "F_0"), ("gravity", "g")}
"""Parameters with no sign: a contact position (0 is mid-stroke), a force that may aid or oppose extension, and
gravity's acceleration (a rod extending downwards has it negative)."""

# the paper model's parameters and the component parameter each one is: (type, instance, doc, unit, sign)
PAPER_SIGNED = {
    "R_w": ("pmsm", "motor", "stator (armature) resistance", "ohm", "nonnegative"),
    "I_w": ("pmsm", "motor", "q-axis (armature) inductance", "H", "positive"),
    "m": ("pmsm", "motor", "torque and back-EMF constant K_e*p", "N*m/A", "positive"),
    "I_m": ("pmsm", "motor", "rotor inertia", "kg*m^2", "positive"),
    "B_m": ("pmsm", "motor", "viscous damping of the rotor", "N*m*s/rad", "nonnegative"),
    "C_k": ("compliant_shaft", "shaft", "torsional compliance", "rad/(N*m)", "positive"),
    "I_p": ("fixed_displacement_pump", "pump", "rotor inertia", "kg*m^2", "positive"),
    "B_p": ("fixed_displacement_pump", "pump", "viscous damping of the rotor", "N*m*s/rad", "nonnegative"),
    "D_p": ("fixed_displacement_pump", "pump", "displacement", "m^3/rad", "positive"),
    "C_a": ("fixed_displacement_pump", "pump", "capacitance of the outlet channel and chamber", "m^3/Pa", "positive"),
    "k_ep": ("fixed_displacement_pump", "pump", "external leakage coefficient (outlet to case)", "m^3/(s*Pa)", "nonnegative"),
    "C_b": ("fixed_displacement_pump", "pump", "capacitance of the inlet channel, accumulator and chamber", "m^3/Pa", "positive"),
    "R_g1": ("hydraulic_line", "line_hp", "flow resistance", "Pa*s/m^3", "nonnegative"),
    "R_g2": ("hydraulic_line", "line_lp", "flow resistance", "Pa*s/m^3", "nonnegative"),
    "A": ("hydraulic_cylinder", "cylinder", "effective piston area", "m^2", "positive"),
    "I_c": ("hydraulic_cylinder", "cylinder", "piston, rod and load mass", "kg", "positive"),
    "B": ("hydraulic_cylinder", "cylinder", "viscous damping of the piston", "N*s/m", "nonnegative"),
    "C_c1": ("hydraulic_cylinder", "cylinder", "capacitance V_1/beta_e of chamber 1", "m^3/Pa", "positive"),
    "C_c2": ("hydraulic_cylinder", "cylinder", "capacitance V_2/beta_e of chamber 2", "m^3/Pa", "positive"),
}
POSITIVE = [name for name, claim in PAPER_SIGNED.items() if claim[-1] == "positive"]
NONNEGATIVE = [name for name, claim in PAPER_SIGNED.items() if claim[-1] == "nonnegative"]
DEFAULTS = {p.name: p.value for p in load_model().parameters}


def expected(name: str, value: float, source: str = "ehspcs.toml", where: str = "--set: ") -> str:
    kind, instance, doc, unit, sign = PAPER_SIGNED[name]
    phrase = "must be positive" if sign == "positive" else "must not be negative"
    return f"ehspcs-gen: error: {source}: {where}parameter {name!r} ({kind} {instance!r}: {doc}) {phrase}, got {value:g} {unit}\n"


def refused(capsys, *argv) -> str:
    """The one line a command refused with (exit 2, no traceback, nothing on stdout)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 2, (argv, out[:300], err)
    assert out == "" and "Traceback" not in err and err.count("\n") == 1, (argv, err)
    return err


# --- the declarations -------------------------------------------------------------------------------

def test_every_component_parameter_declares_its_sign_but_the_few_that_have_none():
    library = default_library()
    unsigned = {(t, p.name) for t in library.names for p in library[t].parameters if p.sign is None}
    assert unsigned == UNSIGNED
    cylinder, pump, motor = library["hydraulic_cylinder"], library["fixed_displacement_pump"], library["pmsm"]
    assert cylinder.parameter("A").sign is Sign.POSITIVE and pump.parameter("D_p").sign is Sign.POSITIVE
    assert motor.parameter("K_t").sign is Sign.POSITIVE and cylinder.parameter("B").sign is Sign.NONNEGATIVE
    assert pump.parameter("k_ip").sign is Sign.NONNEGATIVE


def test_every_default_has_its_sign_and_every_unit_is_si():
    """A value is refused in the component's unit, which is the SI one the values are held in."""
    library = default_library()
    for name in library.names:
        for parameter in library[name].parameters:
            assert parse_unit_text(parameter.unit).factor == 1, (name, parameter.name)
            if parameter.default is not None and parameter.sign is not None:
                assert parameter.sign.holds(parameter.default), (name, parameter.name)


def test_a_sign_is_one_of_two_words():
    assert ComponentParameter("A", "m^2", "area", sign="positive").sign is Sign.POSITIVE
    with pytest.raises(ValueError):
        ComponentParameter("A", "m^2", "area", sign="negative")
    assert Sign.POSITIVE.holds(1e-300) and not Sign.POSITIVE.holds(0.0) and not Sign.POSITIVE.holds(-0.0)
    assert Sign.NONNEGATIVE.holds(0.0) and Sign.NONNEGATIVE.holds(-0.0) and not Sign.NONNEGATIVE.holds(-1e-300)


def test_the_paper_model_carries_each_signed_parameter():
    graph = load_model()
    bare = {str(s.expression): (s.component_type, s.component, s.doc, s.unit, s.sign) for s in graph.signed
            if s.expression.is_Symbol}
    assert bare == PAPER_SIGNED
    assert sorted(str(s.expression) for s in graph.signed if not s.expression.is_Symbol) == ["1/R_c", "1/R_p"]


# --- --set of the commands, on the paper's model ---------------------------------------------------

@pytest.mark.parametrize("name", POSITIVE)
@pytest.mark.parametrize("command", ["inspect", "capability", "simulate"])
def test_set_refuses_a_positive_parameter_at_minus_its_value_and_at_zero(capsys, command, name):
    for value in (-DEFAULTS[name], 0.0):
        assert refused(capsys, command, "--set", f"{name}={value!r}") == expected(name, value)


@pytest.mark.parametrize("name", NONNEGATIVE)
def test_set_refuses_a_nonnegative_parameter_below_zero_and_allows_zero(capsys, name):
    value = -(DEFAULTS[name] or 1.0)
    for command in ("inspect", "capability", "simulate"):
        assert refused(capsys, command, "--set", f"{name}={value!r}") == expected(name, value)
    graph = load_model()
    assert not [p for p in value_problems(graph.with_parameter_values({name: 0.0})) if "must not be negative" in p]


def test_the_brief_cases_word_for_word(capsys):
    assert refused(capsys, "inspect", "--set", "A=-0.0002") == (
        "ehspcs-gen: error: ehspcs.toml: --set: parameter 'A' (hydraulic_cylinder 'cylinder': effective piston area) "
        "must be positive, got -0.0002 m^2\n")
    assert "parameter 'D_p' (fixed_displacement_pump 'pump': displacement) must be positive, got -1e-06 m^3/rad" in (
        refused(capsys, "capability", "--set", "D_p=-1e-6"))
    assert "parameter 'm' (pmsm 'motor': torque and back-EMF constant K_e*p) must be positive, got 0 N*m/A" in (
        refused(capsys, "capability", "--set", "m=0"))


@pytest.mark.parametrize("argv", [
    ["energy", "--t-end", "0.05"], ["analyse"], ["sensitivity", "--wrt", "R_w", "--of", "dc_gain"], ["check"],
])
def test_every_command_refuses_it(capsys, argv):
    assert refused(capsys, *argv, "--set", "A=-0.0002") == expected("A", -0.0002)


def test_generate_and_fmu_refuse_it_and_write_nothing(capsys, tmp_path):
    assert refused(capsys, "generate", "--set", "D_p=-3e-6", "--out", str(tmp_path / "c")) == expected("D_p", -3e-6)
    assert refused(capsys, "fmu", "--set", "m=-0.2", "--out", str(tmp_path / "m.fmu")) == expected("m", -0.2)
    assert list(tmp_path.iterdir()) == []


def test_a_value_given_as_an_expression_is_named_by_it(capsys):
    err = refused(capsys, "inspect", "--set", "R_c=-5e11")
    assert err == ("ehspcs-gen: error: ehspcs.toml: --set: k_c = 1/R_c (hydraulic_cylinder 'cylinder': "
                   "cross-piston leakage coefficient) must not be negative, got -2e-12 m^3/(s*Pa)\n")


# --- the model file -----------------------------------------------------------------------------------

def _paper_with(line_start: str, replacement: str) -> str:
    lines = PAPER.splitlines(keepends=True)
    (k,) = [k for k, line in enumerate(lines) if line.startswith(line_start)]
    lines[k] = replacement + "\n"
    return "".join(lines)


def test_the_model_files_value_is_refused_as_set_is(capsys, tmp_path):
    path = tmp_path / "negative_area.toml"
    path.write_text(_paper_with("A    =", 'A = { value = -2e-4, unit = "m^2", doc = "a sign slip" }'))
    for command in ("inspect", "capability", "check"):
        err = refused(capsys, command, str(path))
        assert err.endswith(": parameter 'A' (hydraulic_cylinder 'cylinder': effective piston area) "
                            "must be positive, got -0.0002 m^2\n"), err
        assert "negative_area.toml" in err


def test_a_file_in_engineering_units_is_refused_in_si(capsys):
    """``D_p`` of cm^3/rev: -3 cm^3/rev is -4.77e-7 m^3/rad, said in the component's unit."""
    model = str(ROOT / "tests" / "data" / "models" / "ehspcs_engineering_units.toml")
    err = refused(capsys, "inspect", model, "--set", "A=-1e-3")
    assert "parameter 'A' (hydraulic_cylinder 'cylinder': effective piston area) must be positive, got -0.001 m^2" in err


def test_a_number_given_in_the_instance_is_refused_in_the_users_names():
    text = PAPER.replace('cylinder = { type = "hydraulic_cylinder", A = "A",',
                         'cylinder = { type = "hydraulic_cylinder", A = -2e-4,').replace(
        'A    = { value = 1.256e-3,  unit = "m^2",        doc = "effective area of the cylinder (Table 1)" }\n', "")
    with pytest.raises(ModelError) as refusal:
        parse_model(text, "inline.toml")
    assert str(refusal.value) == ("inline.toml: parameter 'cylinder_A' (hydraulic_cylinder 'cylinder': effective piston area) "
                                  "must be positive, got -0.0002 m^2")


# --- models of other components ---------------------------------------------------------------------

def test_the_rig_refuses_each_of_its_component_signs_in_one_line(capsys):
    """Two relief valves share p_relief, an end stop and the pole piece share w_contact: one line each."""
    assert refused(capsys, "inspect", "ehspcs_rig", "--set", "p_relief=-1") == (
        "ehspcs-gen: error: ehspcs_rig.toml: --set: parameter 'p_relief' (relief_valve 'relief_12' and 'relief_21': "
        "cracking (setting) pressure) must not be negative, got -1 Pa\n")
    assert refused(capsys, "inspect", "ehspcs_rig", "--set", "w_contact=0") == (
        "ehspcs-gen: error: ehspcs_rig.toml: --set: parameter 'w_contact' (end_stop 'stops': width of the smooth contact "
        "switch; pole_piece 'pole': width of the smooth contact switch) must be positive, got 0 m\n")
    for name, fragment in (("stroke", "end_stop 'stops': stroke"), ("v_St", "seal_friction 'seal': Stribeck velocity"),
                           ("band_check", "check_valve 'check_1' and 'check_2'"), ("F_pre", "pole_piece 'pole'")):
        err = refused(capsys, "capability", "ehspcs_rig", "--set", f"{name}=-1")
        assert fragment in err and f"parameter {name!r}" in err


def test_a_users_model_from_components_is_refused_in_its_own_names(capsys):
    model = str(ROOT / "tests" / "data" / "models" / "pump_cylinder_limits.toml")
    assert "parameter 'Dp' (fixed_displacement_pump 'pump': displacement) must be positive, got -1e-06 m^3/rad" in (
        refused(capsys, "capability", model, "--set", "Dp=-1e-6"))
    assert "parameter 'Kt' (pmsm 'motor': torque and back-EMF constant K_e*p) must be positive" in (
        refused(capsys, "simulate", model, "--set", "Kt=-0.2"))
    assert "parameter 'kc' (hydraulic_cylinder 'cyl': cross-piston leakage coefficient) must not be negative" in (
        refused(capsys, "inspect", model, "--set", "kc=-1e-12"))


def test_the_motor_stop_model_refuses_a_stop_given_in_its_instance():
    model = ROOT / "tests" / "data" / "models" / "motor_stop.toml"
    text = model.read_text().replace("stroke = 0.01", "stroke = -0.01")
    with pytest.raises(ModelError, match=r"parameter 'stop_stroke' \(end_stop 'stop': stroke; the stops are at \+-stroke/2\) "
                                         r"must be positive, got -0.01 m"):
        parse_model(text, "motor_stop.toml")


PLAIN_TWO_PORTS = """\
format = "ehspcs-bondgraph/1"
name = "plain"
bonds = ["S -> j1", "j1 -> L", "j1 -> T", "T -> j2", "j2 -> M", "j2 -> R"]
[parameters]
r = { value = -0.5 }
[inputs]
u = {}
[elements]
S = { kind = "Se", input = "u" }
j1 = { kind = "1" }
L = { kind = "I", value = 0.1, state = "p1" }
T = { kind = "TF", value = "r" }
j2 = { kind = "1" }
M = { kind = "I", value = 2.0, state = "p2" }
R = { kind = "R", value = 1.0 }
[outputs]
v = "f(M)"
"""


def test_a_plain_two_port_of_the_users_graph_may_have_either_sign(capsys):
    """The sign rule is the components': a TF the model writes with -0.5 is its own sign convention."""
    graph = parse_model(PLAIN_TWO_PORTS, "plain.toml")
    assert graph.signed == () and value_problems(graph) == []
    assert override_parameters(graph, {"r": -3.0}).parameter_values["r"] == -3.0
    rotary = str(ROOT / "tests" / "data" / "rotary" / "dc_motor_rotary.toml")  # a plain GY, K_t
    assert main(["inspect", rotary, "--set", "K_t=-0.3"]) == 0
    capsys.readouterr()


# --- a sweep -----------------------------------------------------------------------------------------

def test_the_sweeps_fast_check_refuses_what_set_refuses_and_accepts_the_zeros_of_the_defaults():
    from ehspcs_sym.sweep.values import POINT, compile_value_check

    graph = load_model()
    check = compile_value_check(graph)
    assert check.function is not None
    assert check.accepts({"A": 1.3e-3})  # B, B_m, B_p, k_ep are 0 in the file: exactly 0 is not negative
    for values in ({"A": -1e-3}, {"A": 0.0}, {"D_p": -3e-6}, {"B": -1.0}, {"k_ep": -1e-300}, {"R_p": -1e8}):
        assert not check.accepts(values), values
        with pytest.raises(ModelError) as fast:
            check.apply(values)
        with pytest.raises(ModelError) as exact:
            override_parameters(graph, values, given=POINT)
        assert str(fast.value) == str(exact.value)
    assert not check.accepts({"B": -1e-200, "B_m": 0.0})


def test_a_sweep_point_with_a_negative_area_is_an_error_row():
    from ehspcs_sym.simulate.scenarios import scenario
    from ehspcs_sym.sweep.evaluate import ModelSpec, RunSettings, evaluate_point, metric_columns, prepare

    prepared = prepare(ModelSpec.from_file().system())
    row = evaluate_point(prepared, {"A": -1.256e-3}, RunSettings(scenario("hold").with_options(load=1000.0, t_end=0.05)))
    assert row["status"] == "error"
    assert "parameter 'A' (hydraulic_cylinder 'cylinder': effective piston area) must be positive" in row["message"]
    assert all(math.isnan(row[c]) for c in metric_columns(prepared.stage_names))


def test_a_sweep_flags_its_points_that_break_a_sign_as_it_flags_a_negative_capacitance(capsys, tmp_path):
    """Each point is an error row with the one-line refusal; a sweep of only such points exits 2 saying the first."""
    import csv

    for name, values, fragment in (("D_p", "-3e-6,-1e-6", "(fixed_displacement_pump 'pump': displacement) must be positive"),
                                   ("C_a", "-3e-6,-1e-6", "(fixed_displacement_pump 'pump': capacitance of the outlet")):
        out = tmp_path / f"{name}.csv"
        assert main(["sweep", "--grid", f"{name}={values}", "--out", str(out)]) == 2
        captured = capsys.readouterr()
        assert captured.out == "" and "Traceback" not in captured.err
        last = captured.err.splitlines()[-1]
        assert last.startswith("ehspcs-gen: error: all 2 points failed; the first: ehspcs.toml: this point's --grid/--sample values: ") and fragment in last
        with out.open() as table:
            rows = list(csv.DictReader(table))
        assert [r["status"] for r in rows] == ["error", "error"] and all(fragment in r["message"] for r in rows)


# --- the generated C ---------------------------------------------------------------------------------

def test_the_generated_params_check_refuses_a_negative_area_and_displacement():
    from ehspcs_sym.codegen.build import build_library
    from ehspcs_sym.errors import CodegenError
    from ehspcs_sym.pipeline import compile_model

    compiled = build_library(compile_model())
    before = compiled.parameter_values
    for name, value, fragment in (("A", -1.256e-3, "A must be positive (effective piston area"),
                                  ("A", 0.0, "A must be positive"),
                                  ("D_p", -3e-6, "D_p must be positive (displacement"),
                                  ("m", -0.2, "m must be positive (torque and back-EMF constant"),
                                  ("B", -1.0, "B must be not negative")):
        with pytest.raises(CodegenError, match=fr"'{name}' = {value!r} is not usable: .*{fragment}".replace("(", r"\(")):
            compiled.set_parameters(**{name: value})
        assert compiled.parameter_values == before
    compiled.set_parameters(B=0.0, A=2e-3)
    assert compiled.parameter_values["A"] == 2e-3


# --- every model that loaded still loads -------------------------------------------------------------

def _model_files() -> list[Path]:
    folders = [ROOT / "tests" / "data", ROOT / "examples"]
    files = sorted(p for folder in folders for p in folder.rglob("*.toml") if not {"bad", "hostile"} & set(p.parts))
    return [*builtin_models().values(), *files]


@pytest.mark.parametrize("path", _model_files(), ids=lambda p: p.name)
def test_the_default_values_of_every_model_keep_their_signs(path):
    """Every built-in model, every model under tests/data (its bad/ and hostile/ models are refused for other
    reasons, word for word as before: tests/test_bad_models.py) and under examples."""
    assert value_problems(load_model(path)) == []


def test_the_models_built_from_components_carry_their_signs():
    signed = {p.name: len(load_model(p).signed) for p in _model_files() if "[components]" in p.read_text()}
    assert len(signed) >= 7 and all(signed.values()), signed
