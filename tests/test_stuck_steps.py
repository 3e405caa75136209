"""A resistor whose law is a step of its own flow, Coulomb friction ``F_c*sign(f(fr))``, cannot hold a load: the
law gives no force at its step (sign(0) = 0), and the Radau step's stages straddled the step with the flow 0 at
every sample while the position crept by F h / (4 m) a second (1.25e-4 m in 0.1 s at h = 1e-4 s for a mass that
does not move).  Such a run is refused in one line naming the law and its regularised form; a friction that
slides, or sits unloaded at rest, runs (oracle: the closed form of the motion)."""

from __future__ import annotations

from pathlib import Path

import pytest

from ehspcs_sym.cli import main

TANH = (Path(__file__).parent / "data" / "models" / "friction_mass.toml").read_text()
FRICTION = TANH.replace('effort = "F_c*tanh(f(fr)/v_s)"', 'effort = "F_c*sign(f(fr))"').replace("v_s = 1e-6\n", "")

# the same friction on a second mass that nothing pushes, beside the pushed free mass
UNLOADED = FRICTION.replace('bonds = ["Fs -> j", "j -> m1", "j -> fr"]',
                            'bonds = ["Fs -> j", "j -> m1", "k -> m2", "k -> fr"]').replace(
    'm1 = { kind = "I", value = "m", state = "p" }',
    'm1 = { kind = "I", value = "m", state = "p" }\nk = { kind = "1" }\nm2 = { kind = "I", value = "m", state = "p2" }')


def _simulate(tmp_path, text: str, force: float, capsys) -> tuple[int, str, str]:
    path = tmp_path / "coulomb.toml"
    path.write_text(text)
    code = main(["simulate", str(path), "--input", f"F=step(0,{force})", "--t-end", "0.1", "--csv", str(tmp_path / "run.csv")])
    out, err = capsys.readouterr()
    return code, out, err


def _end(tmp_path) -> dict[str, float]:
    lines = (tmp_path / "run.csv").read_text().splitlines()
    return dict(zip(lines[0].split(","), map(float, lines[-1].split(","))))


def test_a_step_friction_that_would_hold_is_refused(tmp_path, capsys):
    code, out, err = _simulate(tmp_path, FRICTION, 50.0, capsys)
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    # from the start (50 N against F_c = 100 N): the generated step iterates a model with a step and does not converge
    assert err.startswith("ehspcs-gen: error: the run sticks on a step law at t = 0 s: fr's law F_c*sign(f(fr)) ")
    assert "regularise it, e.g. F_c*tanh(f(fr)/v_s)" in err


def test_a_step_friction_that_slides_runs(tmp_path, capsys):
    """F = 1.5 F_c: v = (F - F_c) t / m = 5 m/s at 0.1 s (to the one step of h = 1e-4 s with sign(0) = 0 at rest)."""
    code, _, err = _simulate(tmp_path, FRICTION, 150.0, capsys)
    assert code == 0, err
    assert _end(tmp_path)["v"] == pytest.approx(5.0, rel=2e-3)


def test_an_unloaded_step_friction_at_rest_runs(tmp_path, capsys):
    """Nothing pushes the rubbing mass (sign(0) = 0 is its solution) while the other, free, one moves: v = F t / m."""
    code, _, err = _simulate(tmp_path, UNLOADED, 50.0, capsys)
    assert code == 0, err
    end = _end(tmp_path)
    assert end["p2"] == 0.0 and end["v"] == pytest.approx(5.0, rel=1e-9)
