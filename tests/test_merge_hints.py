"""A nonlinear storage in derivative causality is refused with the element that frees it, and that element does.

Oracles: the derivation itself. Each hint is followed (a resistance between the
accumulator and the linear C it shares a node with; a compliance between two
masses on one junction) and the model then derives; the other element the old
hint offered (another compliance on the node, another resistance on the
junction) is tried too and still refused.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from ehspcs_sym.errors import CausalityError
from tests.conftest import compile_text

NODE = """
format = "ehspcs-bondgraph/1"
name = "acc_node"
bonds = ["Q -> j", "j -> c1", "j -> r1", {bonds}]
[parameters]
C = {{ value = 1e-12, unit = "m^3/Pa" }}
R = {{ value = 1e10, unit = "Pa*s/m^3" }}
p0 = {{ value = 2e6, unit = "Pa" }}
V0 = {{ value = 1e-3, unit = "m^3" }}
[inputs]
Q = {{ unit = "m^3/s" }}
[elements]
Q = {{ kind = "Sf", input = "Q" }}
j = {{ kind = "0" }}
c1 = {{ kind = "C", value = "C", state = "V1" }}
r1 = {{ kind = "R", value = "R" }}
{elements}
[components]
acc = {{ type = "accumulator", p_0 = "p0", V_0 = "V0" }}
[outputs]
p = "e(j)"
"""
SHARED = ('"j -> acc.port"', "")
WITH_COMPLIANCE = ('"j -> acc.port", "j -> c2"', 'c2 = { kind = "C", value = "C", state = "V2" }')  # still one pressure
WITH_RESISTANCE = ('"j -> k", "k -> rk", "k -> acc.port"',  # the accumulator behind a resistance
                   'k = { kind = "1" }\nrk = { kind = "R", value = "R" }')

MASSES = """
format = "ehspcs-bondgraph/1"
name = "two_masses"
bonds = ["F -> j", "j -> d", {bonds}]
[parameters]
M1 = 1.0
M2 = 2.0
a = 0.1
b = 3.0
[inputs]
F = {{}}
[elements]
F = {{ kind = "Se", input = "F" }}
j = {{ kind = "1" }}
m1 = {{ kind = "I", value = "M1", state = "p1" }}
m2 = {{ kind = "I", flow = "p2/M2 + a*p2**3", energy = "p2**2/(2*M2) + a*p2**4/4", state = "p2" }}
d = {{ kind = "R", value = "b" }}
{elements}
[outputs]
v = "f(j)"
"""
ONE_SPEED = ('"j -> m1", "j -> m2"', "")
WITH_DAMPER = ('"j -> m1", "j -> m2", "j -> d2"', 'd2 = { kind = "R", value = "b" }')  # still one speed
WITH_SPRING = ('"j -> m1", "j -> s", "s -> spring", "s -> j2", "j2 -> m2"',  # the nonlinear mass behind a spring
               's = { kind = "0" }\nspring = { kind = "C", value = "1/b", state = "x" }\nj2 = { kind = "1" }')

C_HINT = ("element 'acc_gas' (derivative causality): a nonlinear storage cannot be merged: it shares its effort with "
          "'c1'; put a resistance between them (a 1-junction with an R, e.g. a hydraulic_line), not another compliance "
          "on the same node")
I_HINT = ("element 'm2' (derivative causality): a nonlinear storage cannot be merged: it shares its flow with 'm1'; put "
          "a compliance between them (a 0-junction with a C, e.g. a compliant_shaft), not a resistance on the same junction")


def _model(template: str, variant: tuple[str, str]) -> str:
    bonds, elements = variant
    return template.format(bonds=bonds, elements=elements)


@pytest.mark.parametrize(("template", "refused", "hint", "freed", "states"), [
    (NODE, (SHARED, WITH_COMPLIANCE), C_HINT, WITH_RESISTANCE, ["V1", "acc_volume"]),
    (MASSES, (ONE_SPEED, WITH_DAMPER), I_HINT, WITH_SPRING, ["p1", "p2", "x"]),
], ids=["accumulator-on-a-C-node", "nonlinear-mass-on-a-junction"])
def test_the_hint_names_the_element_that_frees_the_storage(template, refused, hint, freed, states):
    for variant in refused:  # the old hint's "a compliance or resistance": the wrong one of the two changes nothing
        with pytest.raises(CausalityError) as info:
            compile_text(_model(template, variant))
        assert str(info.value).endswith(hint), str(info.value)
    system = compile_text(_model(template, freed))  # the hint followed: it derives, every storage a state
    assert sorted(s.name for s in system.states) == states


def test_the_refusal_is_one_line_and_exit_2(tmp_path):
    path = tmp_path / "acc.toml"
    path.write_text(_model(NODE, SHARED))
    run = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "inspect", str(path)], capture_output=True, text=True)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "Traceback" not in run.stderr, run.stderr
    assert run.stderr.rstrip().endswith(C_HINT), run.stderr
