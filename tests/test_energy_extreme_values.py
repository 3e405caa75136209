"""Energy analysis at parameter values whose squares leave a double (a tester's ``--set I_m=1e200``).

The quadratic form of the motor's friction loss is ``B_m P2**2 / I_m**2``; Python's float ``I_m**2`` raised
OverflowError at I_m = 1e200 and ``energy`` ended in a traceback.  The coefficient is now evaluated in IEEE
doubles as the generated C does (``B_m/inf = 0``: the true 1e-400 rounded to a double), and one that is not a
double is refused in one line.  The oracle of the run: a rotor of 1e200 kg m^2 does not turn, so the motor
delivers nothing (its output stage is 0) and the balance closes.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import sympy

from ehspcs_sym.analysis.energy import quadratic_form
from ehspcs_sym.errors import ModelError


def test_a_coefficient_below_a_double_is_its_rounding_and_one_beyond_is_refused():
    b, i, p = sympy.symbols("B_m I_m P2")
    form = quadratic_form(b * p**2 / i**2, [p], [b, i])
    assert form.at([0.5, 1e200], {})[0, 0] == 0.0  # 0.5e-400: below the least double
    assert form.at([0.5, 2.0], {})[0, 0] == pytest.approx(0.125)
    grown = quadratic_form(b * i**2 * p**2, [p], [b, i])
    with pytest.raises(ModelError, match="beyond a double"):
        grown.at([0.5, 1e200], {})
    with pytest.raises(ModelError, match="beyond a double"):
        quadratic_form(sympy.exp(i) * p**2, [p], [i]).at([1000.0], {})


def test_energy_with_an_immovable_rotor_runs_and_closes(tmp_path):
    done = subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", "energy", "--set", "I_m=1e200", "--t-end", "0.8",
                           "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    result = json.loads(done.stdout)
    stages = {s["name"]: s["energy_J"] for s in result["stages"]}
    assert abs(result["balance_residual"]) < 1e-10
    assert abs(stages["pmsm_output"]) < 1e-9 * stages["electric_input"], stages
