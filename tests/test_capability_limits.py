"""capability applies every drive limit a model declares, or refuses the model in one line as simulate does.

Oracles: the model's linearity (a hold at the speed limit is the hold at the
voltage limit scaled by ``omega_max / omega`` there), simulate's own refusal
(the same message), and the exit code and stderr of the command line.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from ehspcs_sym.analysis.capability import capability
from ehspcs_sym.pipeline import compile_model

MODEL = Path(__file__).parent / "data" / "models" / "pump_cylinder_limits.toml"
OMEGA_LINE = 'omega = "f(motor_speed)"\n'
I_LINE = 'i = "f(motor_current)"\n'


def _run(command: str, path: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ehspcs_sym.cli", command, str(path)], capture_output=True, text=True)


def _without(tmp_path: Path, *lines: str, drop_limit: str | None = None) -> Path:
    text = MODEL.read_text()
    for line in lines:
        assert line in text
        text = text.replace(line, "")
    if drop_limit:
        text = "\n".join(row for row in text.splitlines() if not row.startswith(drop_limit)) + "\n"
    path = tmp_path / "pc.toml"
    path.write_text(text)
    return path


def test_the_speed_limit_binds_the_hold_of_the_pump_cylinder():
    """3000 rpm = 314.159 rad/s: the 20 A hold would turn the pump faster, so the speed limit binds and the hold
    is the 20 A hold scaled by omega_max / omega there (held still, the steady equations are linear in the load)."""
    result = capability(compile_model(MODEL))
    at_current = capability(compile_model(MODEL, {"omega_max": 1e4}))
    assert at_current.hold.binding == "current" and at_current.hold.omega_rad_s == pytest.approx(324.3, rel=1e-3)
    assert result.omega_max == pytest.approx(3000 * math.pi / 30, rel=1e-12) and result.hold.binding == "speed"
    scale = result.omega_max / at_current.hold.omega_rad_s
    assert result.max_hold_force_N == pytest.approx(at_current.max_hold_force_N * scale, rel=1e-9)
    assert result.max_hold_force_N == pytest.approx(45293.7, rel=1e-5)
    assert result.free_speed_m_s == pytest.approx(0.100379, rel=1e-5)  # not the 0.151 m/s of the 380 V limit alone


@pytest.mark.parametrize(("lines", "drop_limit", "missing"), [
    ((OMEGA_LINE,), None, "omega"),  # omega_max was silently dropped: 46755 N held at 324 rad/s, 0.151 m/s free at 467 rad/s
    ((OMEGA_LINE, I_LINE), None, "i, omega"),
    ((I_LINE,), None, "i"),  # i_max was applied to the supply's current instead
    ((OMEGA_LINE, I_LINE), "omega_max", "i"),
])
def test_a_declared_limit_without_its_output_is_refused_as_simulate_refuses_it(tmp_path, lines, drop_limit, missing):
    path = _without(tmp_path, *lines, drop_limit=drop_limit)
    run = _run("capability", path)
    assert run.returncode == 2 and run.stdout == "", run.stderr
    (line,) = run.stderr.splitlines()
    assert "Traceback" not in run.stderr and line.endswith(f"; missing: {missing}"), line
    assert ("omega_max" in line) == (drop_limit is None) and "i_max" in line
    if drop_limit is None:  # both limits declared: simulate's controller needs both outputs, and says it the same way
        assert _run("simulate", path).stderr == run.stderr


def test_a_model_without_limits_needs_neither_output(tmp_path):
    path = _without(tmp_path, OMEGA_LINE, I_LINE, drop_limit="i_max")
    path.write_text("\n".join(row for row in path.read_text().splitlines() if not row.startswith("omega_max")) + "\n")
    run = _run("capability", path)
    assert run.returncode == 0 and run.stderr == "" and "U <= 380 V\n" in run.stdout, run.stderr
