"""The eigenvalue a regularised law brings, on a mass merged into another storage.

The model: a DC motor (rotor J) drives a ball screw of lead l (rad -> m) onto a mass M on a spring,
with tanh friction ``F_c tanh(v/v_c)`` on the mass.  The mass is in derivative causality (merged
into the rotor through the screw), so the friction's slope ``F_c/v_c`` acts on the inertia
``M + J/l^2`` seen at the mass, by hand 50 + 1e-3/(5e-3/(2 pi))^2 = 1629.1 kg: a local estimate
of ``-(F_c/v_c)/(M + J/l^2)``.  At ``v_c = 1e-9``, ``F_c = 1000`` that is -6.138e8 1/s, which is
then an eigenvalue of A (the friction dominates every other rate).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from ehspcs_sym.analysis.stiffness import _shown
from ehspcs_sym.cli import main

TANH = str(Path(__file__).parent / "data" / "models" / "motor_screw_tanh.toml")
MERGED_MASS = 50.0 + 10e-4 / (5e-3 / (2 * math.pi)) ** 2


def _inspect(capsys, *extra):
    assert main(["inspect", TANH, *extra]) == 0
    return capsys.readouterr()


def test_the_estimate_uses_the_merged_inertia(capsys):
    out = _inspect(capsys).out
    (line,) = [line for line in out.splitlines() if line.startswith("  fr: ")]
    local = float(re.search(r"local estimate (\S+) 1/s", line).group(1))
    assert local == pytest.approx(-(20.0 / 1e-3) / MERGED_MASS, rel=1e-3)  # was "-0": no storage on the mass's junction


def test_a_steep_friction_is_warned_by_name_with_its_signed_eigenvalue(capsys):
    out, err = _inspect(capsys, "--set", "vc=1e-9", "--set", "Fc=1000")
    hand = -(1000.0 / 1e-9) / MERGED_MASS
    (line,) = [line for line in out.splitlines() if line.startswith("  fr: ")]
    nearest, local = (float(v) for v in re.findall(r"(-[\d.]+e\+\d+) 1/s", line))
    assert local == pytest.approx(hand, rel=1e-3) and nearest == pytest.approx(hand, rel=1e-3)
    assert f"the regularisation of fr introduces an eigenvalue of {hand:.3g} 1/s" in err, err


def test_a_zero_slope_and_a_zero_are_said_plainly(tmp_path, capsys):
    """A cubic friction has slope 0 at rest: no eigenvalue of its own (and no "-0" anywhere)."""
    cubic = tmp_path / "cubic.toml"
    cubic.write_text(Path(TANH).read_text().replace("Fc*tanh(f(fr)/vc)", "Fc*(f(fr)/vc)**3"))
    assert main(["inspect", str(cubic)]) == 0
    out = capsys.readouterr().out
    assert "  fr: no eigenvalue of its own here (its slope is 0)" in out
    assert main(["inspect", str(cubic), "--at", "h=1e-3"]) == 0  # 0.796 mm/s: slope 3 F_c v^2 / v_c^3
    out = capsys.readouterr().out
    v = 1e-3 * (5e-3 / (2 * math.pi)) / 10e-4
    local = float(re.search(r"fr: local estimate (\S+) 1/s", out).group(1))
    assert local == pytest.approx(-(3 * 20.0 * v**2 / 1e-3**3) / MERGED_MASS, rel=1e-3)
    assert _shown(-0.0) == "0" and _shown(complex(-0.0, 2.0)) == "0+2j"
