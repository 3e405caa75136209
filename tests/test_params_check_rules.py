"""``<prefix>_params_check`` (and so ``fmi2SetReal`` and the binding) refuses at least what ``--set`` refuses.

The oracle is the tool's own validation of a parameter set: ``--set``'s
:func:`~ehspcs_sym.model.checks.override_parameters` (parameter ranges, the
element constants of :func:`~ehspcs_sym.model.checks.constant_rules`) and the
law checks the pipeline runs for the values it compiles with
(:func:`~ehspcs_sym.laws.law_problems` at the zero operating point).  The
models are the built-in one and a tester's: an affine mass on a spring
``1/kk`` (``grav``), a nonlinear tank with a regularised orifice (``nlhyd``),
a motor with two inputs (``mimo``) and laws with ``atan``, ``abs`` and
``log`` (``fns``).
"""

from __future__ import annotations

from pathlib import Path

import pytest

from ehspcs_sym.codegen.build import build_library
from ehspcs_sym.errors import CodegenError, EhspcsError
from ehspcs_sym.laws import law_problems
from ehspcs_sym.model.checks import override_parameters
from ehspcs_sym.pipeline import compile_model

MODELS = Path(__file__).parent / "data" / "embedding"


@pytest.fixture(scope="module")
def libraries():
    """``{model: (system, compiled library)}``, each built once."""
    built = {}
    for name in ("ehspcs", "grav", "nlhyd", "mimo", "fns"):
        system = compile_model(None if name == "ehspcs" else MODELS / f"{name}.toml")
        built[name] = (system, build_library(system))
    return built


def set_refuses(system, name: str, value: float) -> bool:
    """What ``--set NAME=VALUE`` says of the value: the parameter checks, then the laws at the compiled values."""
    try:
        override_parameters(system.graph, {name: value})
    except EhspcsError:
        return True
    return bool(law_problems(system, {**system.graph.parameter_values, name: value}))


def check_refuses(compiled, name: str, value: float) -> bool:
    """What the generated ``params_check`` says (through the binding, which keeps the old values on a refusal)."""
    try:
        compiled.set_parameters(**{name: value})
    except CodegenError:
        return True
    compiled.set_parameters(**{name: compiled.system.graph.parameter_values[name]})
    return False


REPORTED = [
    ("ehspcs", "C_k", 1e-320),   # subnormal capacitance: 1/C_k overflows, the right-hand side was NaN
    ("ehspcs", "I_w", 4e-309),   # subnormal inertance
    ("ehspcs", "R_p", -1.0),     # a leakage given as a law e/R_p: negative, it generates power
    ("grav", "M", 1e-320),
    ("grav", "kk", 0.0),         # the capacitance is 1/kk: `1/kk > 0` passed, as 1/0 is +inf
    ("grav", "cd", -1.0),        # a negative damper (its causality allows 0)
    ("nlhyd", "V0", 1e-310),
    ("nlhyd", "pcr", 0.0),       # the orifice's regularisation: e/(e**2 + pcr**2)**(1/4) is 0/0 at rest
    ("nlhyd", "G", -1.0),        # an active orifice
    ("mimo", "R", -1.0),
    ("mimo", "b1", -1.0),
    ("mimo", "n", 0.0),          # a zero transformer ratio
    ("fns", "cq", -0.7),         # cq*f*abs(f): slope 0 at rest, negative beside it
]


@pytest.mark.parametrize(("model", "name", "value"), REPORTED, ids=[f"{m}-{n}={v!r}" for m, n, v in REPORTED])
def test_values_the_tool_refuses_are_refused_by_the_generated_check(libraries, model, name, value):
    """Each of these was accepted by params_check (index -1) and refused by --set."""
    system, compiled = libraries[model]
    assert set_refuses(system, name, value)
    assert check_refuses(compiled, name, value)


def test_every_value_set_refuses_is_refused_by_the_generated_check(libraries):
    """Every parameter of the five models at 0, its negative and a subnormal: --set's refusals are a subset of
    params_check's (which also refuses a value whose derived coefficients overflow, such as 1/I**2)."""
    missed, checked = [], 0
    for model, (system, compiled) in libraries.items():
        for name in system.parameters:
            default = system.graph.parameter_values[name]
            for value in sorted({0.0, -default, 1e-320}):
                checked += 1
                if set_refuses(system, name, value) and not check_refuses(compiled, name, value):
                    missed.append(f"{model}: {name} = {value!r}")
    assert checked > 150
    assert missed == []


def test_the_defaults_and_ordinary_values_are_accepted(libraries):
    """The rules refuse no file value, nor doubled ones (or zeros where the model allows them)."""
    for model, (system, compiled) in libraries.items():
        values = system.graph.parameter_values
        compiled.set_parameters(**{name: values[name] for name in system.parameters})
        compiled.set_parameters(**{name: 2.0 * values[name] for name in system.parameters})
        compiled.set_parameters(**{name: values[name] for name in system.parameters})
    system, compiled = libraries["ehspcs"]
    compiled.set_parameters(B_m=0.0, k_ep=0.0, R_w=0.0)  # no friction, no external leakage, an ideal winding
