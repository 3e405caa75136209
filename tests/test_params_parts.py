"""A model whose every lump has its own parameters: ``<prefix>_params_rule`` and ``<prefix>_params_update`` in
parts of bounded size (one function of 35,000 lines, 1000 such lumps, did not compile in 1500 s), each part
still checking and computing what the one function did."""

from __future__ import annotations

import random
import re

import numpy as np
import pytest

from ehspcs_sym.codegen.build import build_library, library_sources
from ehspcs_sym.codegen.c_functions import CHUNK
from ehspcs_sym.errors import CodegenError
from tests.conftest import compile_text

LUMPS = 90  # 270 parameters and as many derived coefficients: more than CHUNK of each


def _line(lumps: int) -> tuple[dict[str, float], str]:
    """The lumped line (C, I, R a lump) with every value its own parameter."""
    rnd = random.Random(7)
    values, bonds = {}, ['"Q -> z1"']
    elements = ['Q = { kind = "Sf", input = "Q_in" }']
    for k in range(1, lumps + 1):
        values |= {f"C{k}v": 1e-13 * rnd.uniform(0.5, 2), f"I{k}v": 5e6 * rnd.uniform(0.5, 2), f"R{k}v": 1e8 * rnd.uniform(0.5, 2)}
        after = f"z{k + 1}" if k < lumps else "Rt"
        bonds += [f'"z{k} -> C{k}"', f'"z{k} -> o{k}"', f'"o{k} -> I{k}"', f'"o{k} -> R{k}"', f'"o{k} -> {after}"']
        elements += [f'z{k} = {{ kind = "0" }}', f'C{k} = {{ kind = "C", value = "C{k}v", state = "V{k}" }}',
                     f'o{k} = {{ kind = "1" }}', f'I{k} = {{ kind = "I", value = "I{k}v", state = "G{k}" }}',
                     f'R{k} = {{ kind = "R", value = "R{k}v" }}']
    values["Rtv"] = 1e9
    elements.append('Rt = { kind = "R", value = "Rtv" }')
    text = "\n".join(['format = "ehspcs-bondgraph/1"', 'name = "own_values"', "bonds = [" + ", ".join(bonds) + "]",
                      "[parameters]", *(f"{k} = {v!r}" for k, v in values.items()), "[inputs]", 'Q_in = { unit = "m^3/s" }',
                      "[elements]", *elements, "[outputs]", f'p_end = "e(z{lumps})"'])
    return values, text + "\n"


def _rhs(values: dict[str, float], lumps: int, x: np.ndarray, q: float) -> np.ndarray:
    """The line's right-hand side by hand: V_k' = G_{k-1}/I_{k-1} - G_k/I_k (Q first), G_k' = p_k - p_{k+1} - R_k G_k/I_k."""
    V, G = x[0::2], x[1::2]
    p = V / np.array([values[f"C{k}v"] for k in range(1, lumps + 1)])
    f = G / np.array([values[f"I{k}v"] for k in range(1, lumps + 1)])
    R = np.array([values[f"R{k}v"] for k in range(1, lumps + 1)])
    inflow = np.concatenate([[q], f[:-1]])
    after = np.concatenate([p[1:], [values["Rtv"] * f[-1]]])
    out = np.empty_like(x)
    out[0::2], out[1::2] = inflow - f, p - after - R * f
    return out


def _longest_function(text: str) -> tuple[int, str]:
    """The most lines of one function body of a C file (a body: from a line ``{`` to a line ``}``)."""
    longest, name, lines, signature, previous = 0, "", None, "", ""
    for line in text.splitlines():
        if line == "{":
            lines, signature = 0, previous
        elif line == "}" and lines is not None:
            if lines > longest:
                longest, name = lines, signature
            lines = None
        elif lines is not None:
            lines += 1
        previous = line
    return longest, name


def test_each_lump_its_own_parameters_checks_and_updates_in_bounded_parts():
    values, text = _line(LUMPS)
    system = compile_text(text)
    assert len(system.parameters) > CHUNK
    main = library_sources(system, "own", "0" * 64)["own.c"]
    longest, name = _longest_function(main)
    assert longest <= 3 * CHUNK + 10, name  # one check is 3 lines; before: params_rule alone 1400 lines here
    assert len(re.findall(r"^int own_params_rule_part\d+\(const own_params \*p\)$", main, re.M)) >= 3
    assert len(re.findall(r"^void own_params_update_part\d+\(own_params \*p\)$", main, re.M)) >= 2

    library = build_library(system)
    state = np.random.default_rng(3).normal(size=2 * LUMPS) * np.tile([1e-8, 1e-2], LUMPS)
    new = {f"C{LUMPS}v": 3e-13, f"I{LUMPS}v": 2e7, f"R{LUMPS}v": 4e8, "C1v": 7e-14}  # the last parts' and the first's
    library.set_parameters(**new)
    expected = _rhs({**values, **new}, LUMPS, state, 2e-4)
    np.testing.assert_allclose(library.rhs(state, [2e-4]), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
    with pytest.raises(CodegenError, match=f"C{LUMPS}v"):  # a rule of the last part of the checks
        library.set_parameters(**{f"C{LUMPS}v": -1.0})
    with pytest.raises(CodegenError, match=f"I{LUMPS}v"):  # 1/I overflows: a derived coefficient's rule, last part
        library.set_parameters(**{f"I{LUMPS}v": 1e-320})
    np.testing.assert_allclose(library.rhs(state, [2e-4]), expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
