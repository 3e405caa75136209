"""Defects a tester found in the second round, each with the physics or the contract it breaks.

A. An error's advice names only options the command has (the turbulent orifice refused at dp = 0: ``simulate``
   has no ``--at``; the memory budget: ``energy`` has no ``--h``).
B. ``inspect --energy`` never reads as a failed balance when sympy only cannot show the identity: a saturating
   spring's residual is 0 for ``x0 > 0`` (by hand: ``dH/dx = k clip(x, -x0, x0) + 0.1 k x``, the law) but
   stays a ``Piecewise``; it is checked at random points, and a wrong energy fails at a named point.
C. The sliding-mode design's load feed-forward is the derived model's own steady state (oracle: a least-squares
   solve of ``A x + B_U U + B_F F = 0`` with ``v = 0`` and ``x = 0``), not the band-centre fit, which had the
   wrong sign on a PMSM-driven pump (-21.8 V at 500 N where holding needs +3.7 V); a poor fit is warned.
D. ``-v`` after the subcommand; a null efficiency says why; a chirp from 0 Hz.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from ehspcs_sym.cli import build_parser, main
from ehspcs_sym.errors import EhspcsError

TANK_ORIFICE = textwrap.dedent('''\
    format = "ehspcs-bondgraph/1"
    name = "tank_orifice"
    bonds = ["Q -> n", "n -> Ct", "n -> Or"]

    [parameters]
    Ct = { value = 0.2, unit = "L/bar" }
    Gd = { value = 3e-6, unit = "m^3/(s*Pa^(1/2))" }

    [inputs]
    Qin = { unit = "m^3/s" }

    [elements]
    Q = { kind = "Sf", input = "Qin" }
    n = { kind = "0" }
    Ct = { kind = "C", value = "Ct", state = "V" }
    Or = { kind = "R", flow = "Gd*sign(e(Or))*sqrt(abs(e(Or)))" }

    [outputs]
    p = "e(Ct)"
    ''')


def _refusal(capsys, args) -> str:
    code = main(args)
    out, err = capsys.readouterr()
    assert code == 2 and out == "" and "Traceback" not in err, (code, out, err)
    assert len(err.strip().splitlines()) == 1, err
    return err.strip()


def _options(command: str) -> set[str]:
    """The long options of one subcommand, read from the parser itself (the oracle of what a command has)."""
    parser = build_parser()
    commands = next(a for a in parser._actions if a.dest == "command")
    return {s for a in commands.choices[command]._actions for s in a.option_strings if s.startswith("--")}


@pytest.fixture
def tank(tmp_path) -> Path:
    path = tmp_path / "tank_orifice.toml"
    path.write_text(TANK_ORIFICE)
    return path


def test_simulate_at_a_kink_suggests_a_regularised_law_not_the_at_option_it_lacks(capsys, tank):
    # sign(dp)*sqrt(|dp|) has an infinite slope at dp = 0, where an open-loop run starts (x = 0)
    assert "--at" not in _options("simulate")
    line = _refusal(capsys, ["simulate", str(tank), "--input", "Qin=1e-3", "--t-end", "0.01", "--h", "1e-3"])
    assert "'Or' has no derivative there" in line and "regularised" in line and "orifice" in line, line
    assert "--at" not in line, line


@pytest.mark.parametrize("command", [["inspect"], ["analyse"], ["sensitivity", "--wrt", "Gd"]])
def test_commands_with_at_still_suggest_moving_the_operating_point(capsys, tank, command):
    assert "--at" in _options(command[0])
    line = _refusal(capsys, [command[0], str(tank), *command[1:]])
    assert "regularised" in line and "linearise elsewhere (--at NAME=VALUE)" in line, line


def test_the_suggested_point_is_accepted_where_at_is_offered(capsys, tank):
    # the advice must work: at V = 1e-5 m^3 (p = V/Ct = 5 kPa) the law is smooth, dQ/dV = -Gd/(2 Ct sqrt(p))
    assert main(["inspect", str(tank), "--at", "V=1e-5"]) == 0
    ct, gd = 0.2e-3 / 1e5, 3e-6
    expected = -gd / (2 * ct * (1e-5 / ct) ** 0.5)
    assert f"= {expected:.6g}" in capsys.readouterr().out, expected


def test_the_memory_budget_suggests_h_only_where_the_command_has_it(capsys):
    # energy runs simulate's closed loop with its --h; sweep samples at the default h
    assert "--h" in _options("simulate") and "--h" in _options("energy") and "--h" not in _options("sweep")
    simulate = _refusal(capsys, ["simulate", "--t-end", "1e7"])
    energy = _refusal(capsys, ["energy", "--t-end", "1e7"])
    sweep = _refusal(capsys, ["sweep", "--t-end", "1e7", "--grid", "R_w=1,2", "--out", "points.csv"])
    assert simulate.endswith("shorten --t-end or lengthen --h"), simulate
    assert energy.endswith("shorten --t-end or lengthen --h"), energy
    assert sweep.endswith("shorten --t-end") and "--h" not in sweep, sweep


def test_a_run_time_off_the_sample_grid_names_h_as_an_option_only_where_the_command_has_it(capsys):
    assert _refusal(capsys, ["sweep", "--t-end", "5e-5", "--grid", "R_w=1,2", "--out", "points.csv"]).endswith(
        "samples of h = 0.0001 s")
    assert _refusal(capsys, ["energy", "--t-end", "5e-5"]).endswith("samples of h = 0.0001 s (--h)")
    assert _refusal(capsys, ["simulate", "--t-end", "5e-5"]).endswith("samples of h = 0.0001 s (--h)")


def test_advice_is_kept_by_option_and_spelled_after_the_first_problem():
    error = EhspcsError(["first", "second"], advice=[("--at", ", or move (--at)"), ("--h", "; or --h")])
    assert error.lines({"--at"}) == ("first, or move (--at)", "second")
    assert error.lines(()) == ("first", "second") and str(error) == "first (and 1 more problem)"


def test_a_bad_prefix_suggests_the_prefix_option_only_to_commands_that_have_it(tmp_path, capsys):
    # CasADi refuses "__" in function names; generate has --prefix, simulate takes the model's name
    from ehspcs_sym.codegen.c_library import check_identifiers
    from ehspcs_sym.pipeline import compile_graph, load_graph

    rlc = (Path(__file__).parent / "data" / "textbook" / "rlc.toml").read_text()
    path = tmp_path / "rlc.toml"
    path.write_text(rlc.replace('name = "rlc"', 'name = "rl__c"'))
    line = _refusal(capsys, ["generate", str(path), "--out", str(tmp_path / "out")])
    assert line.endswith("choose another model name or prefix (--prefix)"), line
    with pytest.raises(EhspcsError) as refused:
        check_identifiers(compile_graph(load_graph(str(path), {})), "rl__c")
    assert refused.value.lines(_options("simulate"))[0].endswith("choose another model name"), refused.value.lines()


SAT_SPRING = (Path(__file__).parent / "data" / "sat_spring.toml").read_text()


def _identity_line(capsys, tmp_path, text: str, *options: str) -> str:
    path = tmp_path / "model.toml"
    path.write_text(text)
    assert main(["inspect", str(path), "--energy", *options]) == 0
    (line,) = [line for line in capsys.readouterr().out.splitlines() if line.startswith("dH/dt")]
    return line


def test_a_true_identity_sympy_cannot_simplify_is_checked_numerically_not_shown_as_a_residual(capsys, tmp_path):
    line = _identity_line(capsys, tmp_path, SAT_SPRING)
    assert line.endswith("is not shown 0 symbolically; holds numerically at 200 points to 1e-12 "
                         "(random states and inputs, parameters of the signs of their values)"), line
    assert "Piecewise" not in line and "simplifies to" not in line


def test_the_identity_says_how_many_of_its_random_points_it_checked(capsys, tmp_path):
    """A damper with a square root of its flow (not real below f = -1): of the 200 random points only those where
    the residual is real are checked, and the line says how many (it said "at 148 points", the README "200")."""
    root = SAT_SPRING.replace('d = { kind = "R", value = "c" }', 'd = { kind = "R", effort = "c*f(d) + c*(sqrt(1 + f(d)) - 1)" }')
    assert root != SAT_SPRING
    line = _identity_line(capsys, tmp_path, root)
    found = re.search(r"holds numerically at (\d+) of 200 random points \(not a real number at the other (\d+)\) to 1e-12 ", line)
    assert found and 0 < int(found[1]) < 200 and int(found[1]) + int(found[2]) == 200, line
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    assert "holds numerically at 200 points to 1e-12" in readme and " of 200 random\npoints (not a real number at the other " in readme


def test_an_energy_that_is_not_the_laws_integral_at_set_values_is_refused_before_the_identity(capsys, tmp_path):
    # with x0 < 0 the law is k*|x0| + 0.1 k x, while dH/dx = -k|x0| sign(x) + 0.1 k x: they differ for x > 0; --set
    # now checks a stated energy at its values as the reader does at the file's (tests/test_stated_energy_values.py)
    path = tmp_path / "model.toml"
    path.write_text(SAT_SPRING)
    assert main(["inspect", str(path), "--energy", "--set", "x0=-0.05"]) == 2
    assert "energy: its derivative" in capsys.readouterr().err


def test_an_identity_shown_with_the_parameter_signs_says_which(capsys, tmp_path):
    # abs(x0)/x0 is 1 only for x0 > 0: the energy k x^2/2 is the law's integral there, not for every real x0
    text = SAT_SPRING.replace('effort = "kk*max(-x0, min(x, x0)) + 0.1*kk*x", energy = "kk*(min(abs(x), x0)**2/2 '
                              '+ x0*max(abs(x) - x0, 0)) + 0.05*kk*x**2"', 'effort = "kk*x*abs(x0)/x0", energy = "kk*x**2/2"')
    line = _identity_line(capsys, tmp_path, text)
    assert line.endswith("simplifies to 0 (with M > 0, kk > 0, x0 > 0, the signs of their values)"), line


def test_the_numerical_check_catches_an_energy_off_by_a_relative_1e_9(capsys, tmp_path):
    # 0.05000000005 k x^2 differs from the integral of 0.1 k x by 1e-9 of that term: the file's own energy check
    # lets it through, the identity must not (its share of all the powers is below 1e-9, above the 1e-12 tolerance)
    text = SAT_SPRING.replace("+ 0.05*kk*x**2", "+ 0.05000000005*kk*x**2")
    line = _identity_line(capsys, tmp_path, text)
    assert "FAILS at " in line, line
    point = dict(item.split(" = ") for item in line.split("FAILS at ")[1].split(":")[0].split(", "))
    assert "x" in point and "p" in point, point  # the named point: the states and parameters it failed at
    relative = float(line.split("|residual| is ")[1].split(" ")[0])
    assert 1e-12 < relative <= 1e-9, line


EHA = """format = "ehspcs-bondgraph/1"
name = "eha"
bonds = ["SU -> motor.electric", "motor.shaft -> pump.shaft", "pump.outlet -> hp.a", "hp.b -> cyl.chamber1", "cyl.chamber2 -> lp.a", "lp.b -> pump.inlet", "cyl.rod -> SF"]

[parameters]
Rs = { value = 0.5, unit = "ohm" }
Lq = { value = 4, unit = "mH" }
Kt = { value = 0.9, unit = "N*m/A" }
Jm = { value = 20, unit = "kg*cm^2" }
Bm = { value = 2e-3, unit = "N*m*s/rad" }
Dp = { value = 8, unit = "cm^3/rev" }
Jp = { value = 4, unit = "kg*cm^2" }
kip = { value = 0.05, unit = "L/(min*bar)" }
kep = { value = 0.01, unit = "L/(min*bar)" }
Ca = { value = 0.5, unit = "mm^3/kPa" }
Cb = { value = 2, unit = "mm^3/kPa" }
Ac = { value = 1256, unit = "mm^2" }
kc = { value = 0.02, unit = "L/(min*bar)" }
Mc = { value = 150, unit = "kg" }
Bc = { value = 2, unit = "kN*s/m" }
C1 = { value = 70, unit = "mm^3/kPa" }
C2 = { value = 70, unit = "mm^3/kPa" }
Rhp = { value = 2, unit = "bar*min/L" }
Rlp = { value = 1, unit = "bar*min/L" }

[inputs]
U = { unit = "V" }
F = { unit = "N" }

[elements]
SU = { kind = "Se", input = "U" }
SF = { kind = "Se", input = "F" }

[components]
motor = { type = "pmsm", R_s = "Rs", L_q = "Lq", K_t = "Kt", J_m = "Jm", B_m = "Bm", states = { flux = "lam", momentum = "pm" } }
pump = { type = "fixed_displacement_pump", D_p = "Dp", J_p = "Jp", k_ip = "kip", k_ep = "kep", C_a = "Ca", C_b = "Cb", states = { outlet_volume = "Va", inlet_volume = "Vb" } }
hp = { type = "hydraulic_line", R = "Rhp" }
lp = { type = "hydraulic_line", R = "Rlp" }
cyl = { type = "hydraulic_cylinder", A = "Ac", k_c = "kc", M = "Mc", B = "Bc", C_1 = "C1", C_2 = "C2", states = { chamber1_volume = "V1", momentum = "pc", chamber2_volume = "V2" } }

[integrators]
x = "pc/Mc"

[outputs]
v = "pc/Mc"
x = "x"
i = "lam/Lq"
"""


def _holding_voltage_per_newton(system) -> float:
    """The voltage that holds the piston still per newton of load, by a direct linear solve of the steady state."""
    import numpy as np

    from ehspcs_sym.statespace import linearise

    numeric = linearise(system).numeric(system.graph.parameter_values)
    u, f = system.inputs.index("U"), system.inputs.index("F")
    v, x = system.output_names.index("v"), system.output_names.index("x")
    n = numeric.A.shape[0]
    matrix = np.block([[numeric.A, numeric.B[:, [u]]], [numeric.C[[v, x]], numeric.D[[v, x]][:, [u]]]])
    rhs = -np.concatenate([numeric.B[:, f], numeric.D[[v, x], f]])
    columns = np.abs(matrix).max(axis=0)
    columns[columns == 0] = 1.0
    scaled, *_ = np.linalg.lstsq(matrix / columns, rhs, rcond=None)  # volumes of 1e-9 next to momenta of 1
    solution = scaled / columns
    size = np.abs(matrix) @ np.abs(solution) + np.abs(rhs)
    assert np.all(np.abs(matrix @ solution - rhs) <= 1e-9 * size.max())  # consistent: a true steady state
    return float(solution[n])


@pytest.mark.parametrize("model", ["eha", "paper"])
def test_the_load_feed_forward_is_the_derived_models_steady_state(tmp_path, model):
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.controllers import design_controller
    from ehspcs_sym.statespace import linearise

    if model == "eha":
        path = tmp_path / "eha.toml"
        path.write_text(EHA)
        system = compile_model(str(path), {})
    else:
        system = compile_model(None, {})
    numeric = linearise(system).numeric(system.graph.parameter_values)
    design = design_controller(system, numeric)
    exact = _holding_voltage_per_newton(system)
    assert exact > 0  # a load pushing the piston back is held by a positive voltage
    if model == "eha":  # the band-centre gain had the opposite sign (-0.044 V/N): the steady state's is used
        assert -design.b_load / design.b == pytest.approx(exact, rel=1e-6)
    else:  # within 25 % of it (4.7 %), the band-centre gain is kept: the paper's closed-loop results are unchanged
        import numpy as np

        s = 20j  # the band's geometric centre, sqrt(2 * 200) rad/s
        u, f, v = system.inputs.index("U"), system.inputs.index("F"), system.output_names.index("v")
        load_response = numeric.C[v] @ np.linalg.solve(s * np.eye(len(numeric.A)) - numeric.A, numeric.B[:, f])
        assert design.b_load == pytest.approx(np.real(load_response * (design.a1 + design.a2 * s + s * s)), rel=1e-9)
        assert 0.01 < abs(-design.b_load / design.b / exact - 1) < 0.25


def test_simulate_holds_the_eha_load_with_the_right_sign_and_warns_of_the_poor_fit(tmp_path, capsys):
    import csv

    from ehspcs_sym.pipeline import compile_model

    path = tmp_path / "eha.toml"
    path.write_text(EHA)
    expected = 5000.0 * _holding_voltage_per_newton(compile_model(str(path), {}))  # about +37.3 V
    table = tmp_path / "hold.csv"
    assert main(["simulate", str(path), "--scenario", "hold", "--load", "5000", "--t-end", "0.002", "--csv", str(table)]) == 0
    first = next(csv.DictReader(table.open()))
    assert float(first["U"]) == pytest.approx(expected, rel=1e-6), first["U"]  # s = 0 at t = 0: U is the feed-forward
    warnings = [line for line in capsys.readouterr().err.splitlines() if "reduced model fits this plant poorly" in line]
    assert len(warnings) == 1 and "52 % off the derived model's" in warnings[0], warnings


def test_the_paper_models_fit_is_not_warned():
    from ehspcs_sym.pipeline import compile_model
    from ehspcs_sym.simulate.controllers import design_controller
    from ehspcs_sym.simulate.reduced import POOR_FIT
    from ehspcs_sym.statespace import linearise

    for values in ({}, {"R_p": 1e12}):
        system = compile_model(None, values)
        design = design_controller(system, linearise(system).numeric(system.graph.parameter_values))
        assert design.fit_warning == ""
    assert 0.1 < POOR_FIT < 0.5


@pytest.mark.parametrize("argv, verbose", [
    (["inspect", "m.toml", "--json", "-v"], True), (["-v", "inspect", "m.toml"], True),
    (["simulate", "--verbose"], True), (["inspect", "m.toml"], False),
])
def test_verbose_is_taken_before_or_after_the_subcommand(argv, verbose):
    assert build_parser().parse_args(argv).verbose is verbose


STAGE0 = """format = "ehspcs-bondgraph/1"
name = "screw_stage0"
bonds = ["SU -> je", "je -> Ra", "je -> La", "je -> gy", "gy -> jm", "jm -> Jm", "jm -> bm", "jm -> sc", "sc -> jl", "jl -> ml", "jl -> bl", "jl -> SF"]

[parameters]
R = { value = 0.8, unit = "ohm" }
L = { value = 2, unit = "mH" }
K = { value = 0.12, unit = "N*m/A" }
Jm = { value = 3, unit = "kg*cm^2" }
bm = { value = 2e-4, unit = "N*m*s/rad" }
rs = { value = 0.0007957747154594767, unit = "m/rad" }
M = { value = 20, unit = "kg" }
bL = { value = 500, unit = "N*s/m" }
g0 = 9.81

[inputs]
U = { unit = "V" }
F = { unit = "N" }

[elements]
SU = { kind = "Se", input = "U" }
je = { kind = "1" }
Ra = { kind = "R", value = "R" }
La = { kind = "I", value = "L", state = "lam" }
gy = { kind = "GY", value = "K" }
jm = { kind = "1" }
Jm = { kind = "I", value = "Jm", state = "pm" }
bm = { kind = "R", value = "bm" }
sc = { kind = "TF", value = "rs" }
jl = { kind = "1" }
ml = { kind = "I", value = "M", state = "pl" }
bl = { kind = "R", value = "bL" }
SF = { kind = "Se", input = "F" }

[outputs]
v = "f(ml)"
i = "f(La)"
x = "x"

[integrators]
x = "f(ml)"

[stages]
mech = "e(SF)*f(SF)"
elec = "e(SU)*f(SU)"
cubic = "f(ml)**3"
"""


def test_a_null_efficiency_says_the_first_stage_did_no_work(tmp_path, capsys):
    # the first stage is the load's power e(SF) f(SF) with no load: 0 J, so no stage has a share of it
    path = tmp_path / "screw.toml"
    path.write_text(STAGE0)
    assert main(["energy", str(path), "--json", "--t-end", "0.05"]) == 0
    captured = capsys.readouterr()
    import json

    stages = json.loads(captured.out)["stages"]
    assert stages[0]["energy_J"] == 0 and all(stage["efficiency"] is None for stage in stages)
    warnings = [line for line in captured.err.splitlines() if "efficiency" in line]
    assert warnings == [f"ehspcs-gen: warning: stages[{k}].efficiency is nan; written as null (the first stage's energy "
                        "is 0 J, so there is no share of it)" for k in range(3)], warnings


def test_a_chirp_may_start_at_0_hz_but_not_below():
    import numpy as np

    from ehspcs_sym.simulate.signals import SignalError, parse_signal

    t = np.linspace(0.0, 2.0, 9)
    # from 0 Hz the phase is 2 pi f1 t^2 / (2 T): its frequency f1 t / T rises from 0 to f1 at T
    assert np.allclose(parse_signal("chirp(1, 0, 100)").at(t, 2.0), np.sin(2 * np.pi * 100 * t * t / 4))
    assert np.allclose(parse_signal("chirp(2, 5, 0)").at(t, 2.0), 2 * np.sin(2 * np.pi * (5 * t - 5 * t * t / 4)))
    for text in ("chirp(1, -1, 100)", "chirp(1, 0, 0)", "sine(1, 0)"):
        with pytest.raises(SignalError):
            parse_signal(text)
