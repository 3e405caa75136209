"""``energy`` runs the closed loop of ``simulate`` with its sampling, drive and integrator options."""

from __future__ import annotations

import json

import pytest

from ehspcs_sym.cli import main


def _energy(capsys, *flags: str) -> dict:
    assert main(["energy", "--t-end", "1", "--json", *flags]) == 0
    return json.loads(capsys.readouterr().out)


def test_energy_takes_the_sample_time_drive_limit_and_integrator_of_simulate(capsys):
    """Each option reaches the run: the printed energy is that of the run made with the option given to the
    library (``simulate`` + ``analyse``), a smaller ``--h`` gives another energy (the step at 0.75 s inside
    the 1 s run), and ``--integrator radau`` agrees with the exact hold to the Radau step's accuracy."""
    from ehspcs_sym.analysis.energy import analyse
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.run import SimulateOptions, simulate
    from ehspcs_sym.simulate.scenarios import scenario
    from ehspcs_sym.statespace import linearise

    system = compile_model(None)
    numeric = linearise(system).numeric(system.graph.parameter_values)
    for flags, h, u_max, integrator in (((), 1e-4, 380.0, "auto"), (("--h", "5e-5"), 5e-5, 380.0, "auto"),
                                        (("--u-max", "200"), 1e-4, 200.0, "auto")):
        printed = _energy(capsys, *flags)
        trajectory = simulate(system, scenario("step").with_options(t_end=1.0, h=h), SimulateOptions("smc", u_max, integrator))
        assert printed["energy_in_J"] == pytest.approx(analyse(system, trajectory, numeric).energy_in_J, rel=1e-12)
    coarse, fine = _energy(capsys)["energy_in_J"], _energy(capsys, "--h", "5e-5")["energy_in_J"]
    assert coarse != fine
    radau = _energy(capsys, "--integrator", "radau")
    assert radau["energy_in_J"] == pytest.approx(coarse, rel=1e-6)


@pytest.mark.parametrize("flags, message", [(("--u-max", "0"), "voltage limit"), (("--h", "3e-4"), "whole number"),
                                             (("--integrator", "euler"), "unknown integrator")])
def test_energy_refuses_bad_run_options_in_one_line(capsys, flags, message):
    assert main(["energy", *flags]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
