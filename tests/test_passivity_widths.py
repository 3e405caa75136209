"""A law's passivity at rest is checked for smooth steps of any width, in Python and in the generated C.

The model is a tester's: a mass on a spring with a friction ``b f + Fc s(f/vs)``, ``s`` a smooth step (tanh,
atan, ``u/sqrt(u**2 + 1)``, a tanh written with exp).  The oracle is the slope at rest by hand,
``b + Fc s'(0)/vs`` with ``s'(0) = 1`` for each of them: negative (``Fc < 0``) is an active law whatever the
width, positive a passive one.  The check looked at one offset, 1e-40 from rest, where ``tanh(f/vs)`` with
``vs = 1e-50`` is flat: ``Fc = -2`` passed, and the run went 24 % off.
"""

from __future__ import annotations

import logging

import pytest
import sympy

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.errors import CodegenError, ModelError
from ehspcs_sym.laws import law_problems, narrow_steps
from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph

DUFFING = """\
format = "ehspcs-bondgraph/1"
name = "duff"
bonds = ["F -> v", "v -> mass", "v -> spring", "v -> damper"]
[parameters]
m = 1.0
k = 100.0
k3 = 1e4
b = 0.5
Fc = 2.0
vs = 0.01
[inputs]
F = { unit = "N" }
[elements]
F = { kind = "Se", input = "F" }
v = { kind = "1" }
mass = { kind = "I", value = "m", state = "p" }
spring = { kind = "C", effort = "k*xs + k3*xs**3", state = "xs" }
damper = { kind = "R", effort = "b*f(damper) + Fc*STEP" }
[outputs]
pos = "xs"
"""

U = "(f(damper)/vs)"
STEPS = {  # each with slope 1 at 0 in u = f/vs
    "tanh": f"tanh{U}",
    "atan": f"atan{U}",
    "algebraic": f"{U}/sqrt({U}**2 + 1)",
    "exp": f"(exp(2*{U}) - 1)/(exp(2*{U}) + 1)",
}
WIDTHS = (1e-2, 1e-39, 1e-50, 1e-120, 1e-250, 1e-300)


def model(step: str):
    return compile_graph(parse_model(DUFFING.replace("STEP", STEPS[step]), source="duff.toml"))


@pytest.fixture(scope="module")
def systems():
    return {step: model(step) for step in STEPS}


def hand_slope(values) -> float:
    """de/df at rest: b + Fc/vs (every step here has slope 1 at 0)."""
    return values["b"] + values["Fc"] / values["vs"]


def refused_by_set(system, **values) -> bool:
    return bool(law_problems(system, {**system.graph.parameter_values, **values}))


@pytest.mark.parametrize("step", STEPS)
@pytest.mark.parametrize("vs", WIDTHS)
def test_an_active_step_of_any_width_is_refused_and_a_passive_one_taken(systems, step, vs):
    """(The tanh written with exp is checked only for the active sign: far outside its width its slope is two
    terms of exp(2e80) that cancel, below any precision, so a passive one that narrow is not proved.)"""
    system = systems[step]
    for fc in (-2.0, 2.0) if step != "exp" or vs > 1e-40 else (-2.0,):
        values = {**system.graph.parameter_values, "Fc": fc, "vs": vs}
        active = hand_slope(values) < 0
        assert refused_by_set(system, Fc=fc, vs=vs) == active, (step, vs, fc)


def test_a_negative_slope_nearer_than_1e40_is_refused_where_the_slope_at_rest_is_not():
    """``b f + c f/sqrt(f**2 + eps)`` with c < 0 and b = 0 has slope c/sqrt(eps) at rest: the at-rest rule; a
    law whose slope at rest is positive but which falls below 0 between 1e-250 and 1e-40 from rest (a
    Stribeck dip 1e-200 wide: ``Fc tanh(f/vs) - Fs tanh(f/vs2)``, slope Fc/vs - Fs/vs2 > 0 at rest, about
    -Fs/vs2 between vs and vs2) is seen only by the nearer offsets."""
    text = DUFFING.replace("STEP", "tanh(f(damper)/vs) - Fs*tanh(f(damper)/vs2)").replace(
        "vs = 0.01", "vs = 0.01\nFs = 1.0\nvs2 = 0.02")
    system = compile_graph(parse_model(text, source="stribeck.toml"))
    # at rest: b + Fc/vs - Fs/vs2 = 0.5 + 2e250 - 1e200 > 0; at 1e-240 (vs << f << vs2): b - Fs/vs2 = 0.5 - 1e200
    problems = law_problems(system, {**system.graph.parameter_values, "vs": 1e-250, "vs2": 1e-200, "b": 0.5})
    assert problems and "negative on both sides" in problems[0], problems
    assert not law_problems(system, {**system.graph.parameter_values, "vs": 1e-250, "vs2": 1e-200, "Fs": -1.0})


@pytest.fixture(scope="module")
def tanh_library(systems):
    return build_library(systems["tanh"])


@pytest.mark.parametrize("vs", WIDTHS)
def test_the_generated_check_refuses_an_active_step_of_any_width(tanh_library, vs):
    """params_check (through the binding) refuses Fc = -2 and takes Fc = 2 at each width, as --set does."""
    values = tanh_library.system.graph.parameter_values
    with pytest.raises(CodegenError, match="not usable together: Fc/vs . b must be not negative"):
        tanh_library.set_parameters(Fc=-2.0, vs=vs)
    assert tanh_library.parameter_values["vs"] == values["vs"]  # nothing half-applied
    tanh_library.set_parameters(Fc=2.0, vs=vs)
    tanh_library.set_parameters(**values)


def test_the_generated_check_refuses_the_nearer_dip_too():
    text = DUFFING.replace("STEP", "tanh(f(damper)/vs) - Fs*tanh(f(damper)/vs2)").replace(
        "vs = 0.01", "vs = 0.01\nFs = 1.0\nvs2 = 0.02")
    compiled = build_library(compile_graph(parse_model(text, source="stribeck.toml")))
    with pytest.raises(CodegenError, match="just (above|below) rest"):
        compiled.set_parameters(vs=1e-250, vs2=1e-200)
    compiled.set_parameters(vs=1e-250, vs2=1e-200, Fs=-1.0)


def test_a_zero_divisor_is_reported_as_that_divisor(tanh_library):
    """vs = 0: the slope rule charged to b is not finite, but the divisor rule comes first and is vs's: the
    C check returns vs's index (5), and the message names vs with its own value (it named b with 0)."""
    with pytest.raises(CodegenError) as refused:
        tanh_library.set_parameters(vs=0.0)
    assert str(refused.value).startswith("parameter 'vs' = 0.0 is not usable: vs must be non-zero (a divisor)")
    candidate = tanh_library._Params.from_buffer_copy(tanh_library.params)
    candidate.vs = 0.0
    import ctypes

    check = tanh_library._call("params_check", [ctypes.POINTER(tanh_library._Params)], ctypes.c_int)
    assert check(ctypes.byref(candidate)) == list(tanh_library.system.parameters).index("vs")


def test_a_step_narrower_than_a_run_resolves_is_warned_naming_the_law(systems, caplog):
    """vs = 1e-50 (and 1e-20) is Coulomb friction in effect, a law that is not a step (not STEPPED): the run was
    9.3e-5 of the largest position off an exact stick-slip reference with no warning; vs = 0.01 is resolved."""
    system = systems["tanh"]
    for vs in (1e-50, 1e-20):
        (line,) = narrow_steps(system, {"vs": vs})
        assert "element 'damper'" in line and "sign(" in line
    assert narrow_steps(system, {"vs": 1e-2}) == []
    with caplog.at_level(logging.WARNING, logger="ehspcs_sym.laws"):
        compile_graph(system.graph.with_parameter_values({"vs": 1e-50}))
    assert any("element 'damper'" in r.getMessage() and "narrower" in r.getMessage() for r in caplog.records)


def test_the_command_line_says_the_narrow_step_once(tmp_path):
    """An open-loop ``--set`` run derives its model twice (the file's values, then the set ones), each
    derivation checking the laws: the warning was written twice, word for word; now once."""
    import subprocess
    import sys

    model = tmp_path / "duff.toml"
    model.write_text(DUFFING.replace("STEP", "tanh(f(damper)/vs)"))
    done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "simulate", str(model), "--input", "F=sine(10,3)",
                           "--t-end", "0.01", "--h", "1e-3", "--set", "vs=1e-50", "--csv", str(tmp_path / "run.csv")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("narrower than a run resolves") == 1, done.stderr


SIGN = DUFFING.replace("STEP", "sign(f(damper))").replace(
    'spring = { kind = "C", effort = "k*xs + k3*xs**3", state = "xs" }',
    'spring = { kind = "C", effort = "k*xs + ks*max(xs - x0, 0)", energy = "k*xs**2/2 + ks*max(xs - x0, 0)**2/2", '
    'state = "xs" }').replace(
    "k3 = 1e4", "ks = 1e6\nx0 = 1e-3")
"""A Coulomb friction ``b f + Fc sign(f)`` and an end stop ``k x + ks max(x - x0, 0)``.  The oracle by hand: the
friction's power is ``b f**2 + Fc |f|``, negative for small ``f`` exactly when ``Fc < 0`` (whatever b); the
stop's stiffness at rest is ``k`` for ``x0 > 0`` and ``k + ks`` for ``x0 < 0``."""


@pytest.fixture(scope="module")
def sign_system():
    return compile_graph(parse_model(SIGN, source="coulomb.toml"))


@pytest.mark.parametrize("fc, b", [(-2.0, 0.5), (-1e-300, 0.5), (-0.5, 0.0), (2.0, 0.5), (0.0, 0.5), (1e-300, 0.0)])
def test_a_step_down_of_zero_width_is_refused_and_a_step_up_taken(sign_system, fc, b):
    """sign' is 0 beside rest, so the slopes saw b only: Fc = -2 (the friction accelerating the mass) passed."""
    problems = law_problems(sign_system, {**sign_system.graph.parameter_values, "Fc": fc, "b": b})
    if fc < 0:
        assert len(problems) == 1 and "'damper': its law steps down across the operating point" in problems[0], problems
        assert "a resistor must not generate power" in problems[0]
    else:
        assert not problems, problems


def test_a_law_written_as_a_step_down_is_refused_when_loaded():
    text = SIGN.replace("Fc*sign(f(damper))", "-Fc*sign(f(damper))")
    with pytest.raises(ModelError, match="'damper': its law steps down across the operating point"):
        compile_graph(parse_model(text, source="negative.toml"))
    assert not law_problems(compile_graph(parse_model(text.replace("Fc = 2.0", "Fc = -2.0"), source="ok.toml")))


def test_an_end_stop_passes_where_its_stiffness_at_rest_does(sign_system):
    """x0 = -1e-3 puts rest inside the stop: k = -500 with ks = 1e6 is a positive stiffness there (the secant
    2 (k + ks) o, whose terms ks (o - x0) cancel in doubles, must not be refused by the generated rule)."""
    values = sign_system.graph.parameter_values
    assert not law_problems(sign_system, {**values, "x0": -1e-3, "k": -500.0})
    assert law_problems(sign_system, {**values, "k": -500.0})


def test_the_generated_check_refuses_a_step_down(sign_system):
    """params_check (through the binding), as --set: Fc < 0 refused by the rise of the law across rest."""
    compiled = build_library(sign_system)
    for fc in (-2.0, -1e-300):
        with pytest.raises(CodegenError, match="rise of damper's law across rest: passivity"):
            compiled.set_parameters(Fc=fc)
        assert compiled.parameter_values["Fc"] == 2.0
    compiled.set_parameters(Fc=0.0)
    compiled.set_parameters(x0=-1e-3, k=-500.0)
    compiled.set_parameters(Fc=2.0, x0=1e-3, k=100.0)


def test_the_fmu_refuses_a_step_down(tmp_path, capsys):
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    from ehspcs_sym.cli import main

    (tmp_path / "coulomb.toml").write_text(SIGN)
    fmu = tmp_path / "coulomb.fmu"
    assert main(["fmu", str(tmp_path / "coulomb.toml"), "--out", str(fmu)]) == 0
    description = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(fmu), str(tmp_path / "unzipped")),
                      modelIdentifier=description.coSimulation.modelIdentifier, instanceName="test")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    capsys.readouterr()
    with pytest.raises(FMICallException):
        slave.setReal([vr["Fc"]], [-0.5])
    assert "parameter Fc = -0.5 is not usable" in capsys.readouterr().out
    assert slave.getReal([vr["Fc"]]) == [2.0]
    slave.setReal([vr["x0"], vr["k"]], [-1e-3, -500.0])
    slave.freeInstance()


def test_a_second_run_in_the_same_process_says_its_warning_again(tmp_path):
    """The once-per-run filter is per run: main() called twice in one process (a script, a test) warns twice."""
    import subprocess
    import sys

    model = tmp_path / "duff.toml"
    model.write_text(DUFFING.replace("STEP", "tanh(f(damper)/vs)"))
    run = (f"from ehspcs_sym.cli import main\n"
           f"for _ in range(2):\n"
           f"    main(['simulate', {str(model)!r}, '--input', 'F=1', '--t-end', '0.002', '--h', '1e-3', '--set', "
           f"'vs=1e-50', '--csv', {str(tmp_path / 'run.csv')!r}])\n")
    done = subprocess.run([sys.executable, "-c", run], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("narrower than a run resolves") == 2, done.stderr


def test_beside_a_point_other_than_rest_the_offsets_stop_where_a_double_does():
    """At rest every offset, 1e-40 ... 1e-300; beside v != 0 only those of at least 1e-20 |v| (nearer ones lie
    between v and the next double, 2.2e-16 |v| away), and where none is, the one decade just above 1e-20 |v|:
    the rig's pressures at its held start took 350-digit evaluations at 1e-300 beside 1e6 Pa."""
    from ehspcs_sym.laws import SLOPE_OFFSETS, offsets_beside

    assert offsets_beside(sympy.Float(0.0)) == offsets_beside(sympy.Integer(0)) == SLOPE_OFFSETS
    assert offsets_beside(sympy.Float(0.5)) == (sympy.Rational(1, 10**20),)
    assert offsets_beside(sympy.Float(-3e6)) == (sympy.Rational(1, 10**13),)
    assert offsets_beside(sympy.Float(1e300)) == (sympy.Integer(10) ** 281,)
    assert offsets_beside(sympy.Float(1e-255)) == SLOPE_OFFSETS[:24]  # 1e-40 ... 1e-270 >= 1e-275
    for v in (1e-255, 1e-30, 0.5, -3e6, 1e300):
        offsets = offsets_beside(sympy.Float(v))
        assert all(o >= sympy.Rational(abs(v)) / 10**20 for o in offsets)


DIP_AT = DUFFING.replace("STEP", "tanh((f(damper) - f0)/vs) - Fs*tanh((f(damper) - f0)/vs2)").replace(
    "vs = 0.01", "vs = 1e-30\nFs = 1.0\nvs2 = 1e-19\nf0 = 0.5")
"""A Stribeck-like dip centred on the damper's speed at the point p = 0.5 (m = 1): slope b + Fc/vs - Fs/vs2 > 0
there, about b - Fs/vs2 sech(0.1)**2 = -9.9e18 at 1e-20 beside it (vs << 1e-20 < vs2).  The offsets from rest,
1e-40 and nearer, lay inside vs beside 0.5: the dip passed."""


def test_a_dip_beside_a_point_other_than_rest_is_refused_where_a_double_resolves_it():
    system = compile_graph(parse_model(DIP_AT, source="dip.toml"))
    at = {"p": 0.5, "xs": 0.0}
    problems = law_problems(system, at=at)
    assert problems and "'damper'" in problems[0] and "negative on both sides" in problems[0], problems
    assert not law_problems(system, {"Fs": -1.0}, at=at)  # the same shape rising: passive
    # a dip 1e-45 wide about f = 0.5 lies between 0.5 and the next double: no run reaches it, and the slope
    # at the point (which the linearisation uses) is still checked exactly
    assert not law_problems(system, {"vs": 1e-60, "vs2": 1e-45}, at=at)
    assert law_problems(system, {"vs": 1e-60, "vs2": 1e-45, "Fc": 1e-20}, at=at)  # slope at f0 negative
