"""The open loop's memory budget: a run too large for it is one line and exit 2 before any work, for every
integrator; a run that fits still runs; the CSV text is counted when asked for and made in blocks."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.simulate import budget
from ehspcs_sym.simulate.budget import BudgetError
from ehspcs_sym.simulate.open_loop import CSV_BLOCK_ROWS, OpenLoopOptions, simulate_open_loop
from ehspcs_sym.simulate.signals import parse_signal
from tests.conftest import compile_text

MSD = """
format = "ehspcs-bondgraph/1"
name = "msd2"
bonds = ["F -> v", "v -> mass", "v -> spring", "v -> damper"]
[parameters]
m = { value = 2.5, unit = "kg" }
k = { value = 3.0, unit = "kN/m" }
b = { value = 40.0, unit = "N*s/m" }
[inputs]
F = { unit = "N" }
[elements]
F = { kind = "Se", input = "F" }
v = { kind = "1" }
mass = { kind = "I", value = "m", state = "p" }
spring = { kind = "C", value = "1/k", state = "x" }
damper = { kind = "R", value = "b" }
[outputs]
position = "x"
velocity = "f(mass)"
force_spring = "e(spring)"
"""

TANK = (Path(__file__).parent / "data" / "models" / "tank_orifice.toml").read_text()


@pytest.fixture
def msd_file(tmp_path):
    path = tmp_path / "msd.toml"
    path.write_text(MSD)
    return path


@pytest.mark.parametrize("flags", [
    ["--t-end", "1e6"],  # 1e10 samples: numpy could not allocate the time column (a traceback)
    ["--t-end", "1e5"],  # 1e9 samples: OOM-killed
    ["--h", "1e-8", "--t-end", "2"],  # 2e8 samples: hung filling them
    ["--t-end", "1e5", "--integrator", "radau"],
    ["--t-end", "1e5", "--integrator", "zoh"],
])
def test_an_open_loop_run_over_the_budget_is_one_line_and_exit_2(tmp_path, msd_file, capsys, flags):
    target = tmp_path / "run.csv"
    code = main(["simulate", str(msd_file), "--input", "F=1", "--csv", str(target), *flags])
    out, err = capsys.readouterr()
    assert code == 2 and out == "", err
    assert len(err.strip().splitlines()) == 1 and "over the limit of 2 GiB" in err and "7 columns" in err, err
    assert not target.exists() and list(tmp_path.iterdir()) == [msd_file]


def test_a_nonlinear_model_is_refused_before_its_library_is_built(monkeypatch):
    """The Radau path of a nonlinear model: refused before the C library is built (which would be the first work)."""
    import ehspcs_sym.codegen.build as build

    monkeypatch.setattr(build, "build_library", lambda *a, **k: pytest.fail("built the library of a refused run"))
    system = compile_text(TANK)
    with pytest.raises(BudgetError, match=r"1e\+09 samples of 4 columns .* over the limit of 2 GiB"):
        simulate_open_loop(system, {"Q_in": parse_signal("1e-6")}, system.graph.parameter_values, OpenLoopOptions(1e5, 1e-4))


def test_the_estimate_counts_the_logged_columns_and_the_csv_text(monkeypatch):
    """Under a 1 MiB limit: 9001 samples of 7 columns (t, p, x, F, 3 outputs) x 16 bytes fit and run; with the
    CSV text (50 bytes a value more) the same run is refused; 9363 samples (one over 2^20 / 112) are refused too."""
    monkeypatch.setattr(budget, "MEMORY_LIMIT_BYTES", 1024**2)
    system = compile_text(MSD)
    values, signal = system.graph.parameter_values, {"F": parse_signal("step(0, 1)")}
    assert budget.open_loop_columns(system) == 7
    run = simulate_open_loop(system, signal, values, OpenLoopOptions(0.9, 1e-4))
    assert run.states.shape == (9001, 2) and run.outputs.shape == (9001, 3)
    with pytest.raises(BudgetError, match="and their CSV text"):
        simulate_open_loop(system, signal, values, OpenLoopOptions(0.9, 1e-4, csv=True))
    with pytest.raises(BudgetError, match="9.36e\\+03 samples of 7 columns"):
        simulate_open_loop(system, signal, values, OpenLoopOptions(0.9362, 1e-4, "radau"))
    assert len(simulate_open_loop(system, signal, values, OpenLoopOptions(0.2, 1e-4, csv=True)).t) == 2001


def test_the_csv_in_blocks_is_every_row_once():
    """More rows than a block: every sample once, in order, each value its float's repr."""
    system = compile_text(MSD)
    rows = CSV_BLOCK_ROWS * 2 + 7
    run = simulate_open_loop(system, {"F": parse_signal("step(0, 1)")}, system.graph.parameter_values,
                             OpenLoopOptions((rows - 1) * 1e-4, 1e-4))
    lines = run.csv().splitlines()
    assert lines[0] == "t,p,x,F,position,velocity,force_spring" and len(lines) == rows + 1
    table = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert np.array_equal(table[:, 0], run.t) and np.array_equal(table[:, 1:3], run.states)
    assert np.array_equal(table[:, 4:], run.outputs)
    assert lines[-1].split(",")[-1] == repr(float(run.outputs[-1, -1]))
