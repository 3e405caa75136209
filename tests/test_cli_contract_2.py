"""The command line's promises, second set: Ctrl-C from the first import, options that do not apply refused
before any work, output names that match their bytes, defaults in every --help, the output cache setting."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

from pathlib import Path

import pytest

from tests.entry_points import console_command

RLC = str(Path(__file__).parent / "data" / "textbook" / "rlc.toml")

# Ctrl-C while the command line is still being imported: a SIGINT delivered (by the process itself) at the moment
# the module named is imported, the same as an interactive Ctrl-C in the first ~0.15 s
_INTERRUPT_AT_IMPORT = """
import os, signal, sys
class _CtrlC:
    def find_spec(self, name, path=None, target=None):
        if name == {module!r}:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None
sys.meta_path.insert(0, _CtrlC())
"""


def _console_code() -> str:
    """The ``-c`` code of the installed console script (tests/entry_points.py: what [project.scripts] names)."""
    return console_command("ehspcs-gen")[-1]


@pytest.mark.parametrize("how, module", [(how, module) for how in ("console script", "python -m ehspcs_sym.cli")
                                         for module in ("ehspcs_sym.cli", "argparse", "ehspcs_sym.errors", "ehspcs_sym.numbers")
                                         if (how, module) != ("python -m ehspcs_sym.cli", "ehspcs_sym.cli")])  # runpy's own look-up
def test_ctrl_c_while_the_cli_is_imported_is_one_line_and_exit_130(how, module):
    hook = _INTERRUPT_AT_IMPORT.format(module=module)
    code = hook + (_console_code() if how == "console script" else
                   "import runpy; sys.argv[1:] = ['schema']; runpy.run_module('ehspcs_sym.cli', run_name='__main__', alter_sys=True)")
    run = subprocess.run([sys.executable, "-c", code, "schema"], capture_output=True, text=True, timeout=60)
    assert (run.returncode, run.stderr, run.stdout) == (130, "ehspcs-gen: interrupted\n", "")


@pytest.mark.parametrize("delay", [0.02, 0.05, 0.1])
def test_ctrl_c_early_in_a_command_never_prints_a_traceback(delay):
    """SIGINT at several moments after the interpreter's own start (site's .pth files are Python's, before the
    tool's first line): one line, exit 130 (or the command was already done)."""
    code = "import os; os.write(2, b'started\\n'); " + _console_code()
    child = subprocess.Popen([sys.executable, "-c", code, "inspect", "ehspcs_rig", "--set", f"R_w=4.{os.getpid()}{int(delay * 1000)}"],
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert child.stderr.readline() == "started\n"
        time.sleep(delay)
        child.send_signal(signal.SIGINT)
        rest = child.stderr.read()
        child.wait(timeout=60)
    finally:
        child.kill()
    assert "Traceback" not in rest
    assert (child.returncode, rest) in ((130, "ehspcs-gen: interrupted\n"), (0, ""))


@pytest.mark.parametrize("argv, line", [
    (["inspect"], "ehspcs-gen: interrupted\n"),
    (["-v", "simulate", "--t-end", "1"], "ehspcs-gen: interrupted\n"),
    (["sweep", "--grid", "R_w=1:2:2"], "ehspcs-gen: interrupted (a sweep continues with --resume)\n"),
    (["-v", "sweep"], "ehspcs-gen: interrupted (a sweep continues with --resume)\n"),
])
def test_only_a_sweep_is_told_about_resume(monkeypatch, capsys, argv, line):
    from ehspcs_sym import cli

    def interrupted(argv):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_run", interrupted)
    try:
        code = cli.main(argv)
    except KeyboardInterrupt:  # escaping would stop the whole test session, not fail this test
        code = None
    assert (code, capsys.readouterr().err) == (130, line)


def _refused_before_running(monkeypatch, capsys, argv: list[str]) -> str:
    """Run ``ehspcs-gen argv`` in this process with every command's work replaced by a failure: the one line of
    its refusal (exit 2, from the parser or an ``EhspcsError``)."""
    from ehspcs_sym import cli

    def ran(args):
        raise AssertionError(f"{args.command} ran: the refusal came after the work")

    for name in dir(cli):
        if name.startswith("_cmd_"):
            monkeypatch.setattr(cli, name, ran)
    try:
        code = cli.main(argv)
    except SystemExit as exited:  # the parser's own refusal
        code = exited.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1, err
    return err


def test_outputs_without_plot_is_refused_for_an_open_loop_run(monkeypatch, capsys):
    """README: an --input run plots the --outputs chosen; without --plot nothing reads them."""
    err = _refused_before_running(monkeypatch, capsys, ["simulate", "--input", "U=1", "--t-end", "0.01", "--outputs", "v"])
    assert err == ("ehspcs-gen: error: --outputs does not apply to a run without --plot (--outputs chooses the plotted "
                   "outputs of an open-loop run)\n")


@pytest.mark.parametrize("argv", [["simulate", RLC, "--input", "E=1", "--plot", "{tmp}/v.png", "--outputs", "u_C"],
                                  ["sensitivity", RLC, "--wrt", "R", "--plot", "{tmp}/FIG.PNG"],
                                  ["draw", "--scenario", "hold", "--json", "--out", "{tmp}/d.svg"]])
def test_the_same_options_where_they_apply_reach_the_command(monkeypatch, tmp_path, argv):
    from ehspcs_sym import cli

    reached = []
    monkeypatch.setattr(cli, f"_cmd_{argv[0]}", lambda args: reached.append(args.command) or 0)
    assert cli.main([word.replace("{tmp}", str(tmp_path)) for word in argv]) == 0
    assert reached == [argv[0]]


@pytest.mark.parametrize("argv", [["draw", "--scenario", "hold", "--json"], ["draw", "ehspcs_rig", "--json", "--scenario", "step"]])
def test_draw_refuses_a_scenario_whose_widths_nothing_shows(monkeypatch, capsys, argv):
    err = _refused_before_running(monkeypatch, capsys, argv)
    assert err == "ehspcs-gen: error: --scenario does not apply to --json without --out (the scenario only sets the SVG's bond widths)\n"


@pytest.mark.parametrize("name", ["x.svg", "x.JPG", "figure", "x.png.svg"])
@pytest.mark.parametrize("argv", [["simulate", "--t-end", "0.1"], ["simulate", "--input", "U=1"], ["energy"], ["capability"],
                                  ["analyse"], ["sensitivity", "--wrt", "R_w"], ["sweep", "--grid", "R_w=1:2:2", "--out", "{tmp}/s.csv"]])
def test_a_plot_is_named_as_the_png_it_is(monkeypatch, capsys, tmp_path, argv, name):
    target = tmp_path / name
    argv = [word.replace("{tmp}", str(tmp_path)) for word in argv]
    err = _refused_before_running(monkeypatch, capsys, [*argv, "--plot", str(target)])
    assert err == f"ehspcs-gen: error: --plot {str(target)!r}: the figure is written as PNG; give a file name ending in .png\n"
    assert not target.exists()


@pytest.mark.parametrize("model", [[], [RLC]])
@pytest.mark.parametrize("folder", ["foreign", "generated"])
def test_report_refuses_a_folder_it_does_not_own_before_any_work(monkeypatch, capsys, tmp_path, model, folder):
    """The folder's owner is known before the report is computed (~15 s for the paper's): refused at once."""
    from ehspcs_sym import cli
    from ehspcs_sym.analysis import operating_point
    from ehspcs_sym.files import write_tree
    from ehspcs_sym.report import result_cache

    out = tmp_path / "out"
    if folder == "foreign":
        out.mkdir()
        (out / "a.txt").write_text("mine\n")
        expected = "refusing to write into a folder that ehspcs-gen does not own"
    else:
        write_tree({"model.h": "/* generated */\n"}, out, "ehspcs-gen generate")
        expected = "written by 'ehspcs-gen generate', not 'ehspcs-gen report'"

    def work(*args, **kwargs):
        raise AssertionError("the report was computed before its folder was checked")

    monkeypatch.setattr(result_cache, "cached_report", work)
    monkeypatch.setattr(operating_point, "linearise_at", work)
    before = sorted((p.name, p.read_bytes()) for p in out.iterdir())
    assert cli.main(["report", *model, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and expected in err, err
    assert sorted((p.name, p.read_bytes()) for p in out.iterdir()) == before


_FILE_OUTPUTS = ("csv", "plot", "markdown")  # without one, that file is not written: nothing to default to


def _value_options():
    """(command, action, rendered help) of every optional option of every subcommand that takes a value."""
    import argparse

    from ehspcs_sym.cli import build_parser

    parser = build_parser()
    (commands,) = [action for action in parser._actions if isinstance(action, argparse._SubParsersAction)]
    for name, command in commands.choices.items():
        formatter = command._get_formatter()
        for action in command._actions:
            if action.option_strings and action.nargs != 0 and not action.required:
                yield name, action, formatter._expand_help(action) if action.help else ""


def test_every_help_states_the_defaults():
    """README: every --help states the defaults (``analyse --fmin``/``--fmax`` did not)."""
    silent = [f"{name} {action.option_strings[0]}" for name, action, text in _value_options()
              if action.dest not in _FILE_OUTPUTS and "default" not in text and "is needed" not in text]
    assert silent == []


def test_a_stated_default_is_the_default():
    """An option with a default value names that value in its help (``--points`` 400, ``--u-max`` 380 V)."""
    wrong = []
    for name, action, text in _value_options():
        if action.default is not None:
            value = action.default if isinstance(action.default, str) else f"{action.default:g}"
            if value not in text:
                wrong.append(f"{name} {action.option_strings[0]}: {value!r} not in {text!r}")
    assert wrong == []


def test_the_phase_stays_right_where_the_magnitude_underflows(capsys):
    """RLC, E -> u_C: G(s) = 1 / (LC s^2 + RC s + 1) (R = 10, L = 0.5, C = 1e-3): the phase tends to -180 deg.
    At 1e200 Hz |G| = 1/(LC w^2) is about 1e-403, below the double range: the magnitude is 0.0 and the phase
    must still be -180 deg (it was the 0 deg of the rounded 0)."""
    import json
    import math

    from ehspcs_sym import cli

    freqs = (1.0, 1e3, 1e100, 1e200, 1e300)
    assert cli.main(["analyse", RLC, "--json", "--freq", ",".join(f"{f:g}" for f in freqs)]) == 0
    out, err = capsys.readouterr()
    response = json.loads(out)["frequency_response"]
    assert err == ""
    R, L, C = 10.0, 0.5, 1e-3
    for f, magnitude, phase in zip(freqs, response["magnitude"], response["phase_deg"]):
        w = 2 * math.pi * f
        expected = -math.degrees(math.atan2(R * C * w, 1 - L * C * w * w)) if f < 1e150 else -180.0
        assert phase == pytest.approx(expected, abs=1e-9), (f, phase)
        if f > 1e150:
            assert magnitude == 0.0  # the true magnitude is below the double range


def test_a_phase_that_cannot_be_known_is_null_with_a_warning():
    """An underflowed value whose leading term is not known (NaN from the leading-term estimate) is null, not 0."""
    import numpy as np

    from ehspcs_sym.analysis.linear import FrequencyResponse

    response = FrequencyResponse("E", "u_C", np.array([1.0, 1e200]), np.array([1j, 0j]), np.array([np.nan, np.nan]))
    assert response.phase_deg[0] == 90.0 and np.isnan(response.phase_deg[1])
    assert response.null_phases() == 1


@pytest.mark.parametrize("setting", ["relative/cache", "a file", "mode 0777"])
@pytest.mark.parametrize("argv", [["inspect", RLC], ["inspect"], ["simulate", RLC, "--input", "E=1", "--t-end", "0.001"],
                                  ["simulate", "--t-end", "0.001"], ["report", "--out", "{tmp}/r"]])
def test_a_bad_cache_setting_is_refused_by_every_command_before_any_work(monkeypatch, capsys, tmp_path, setting, argv):
    """inspect and open-loop simulate skipped a bad EHSPCS_CACHE silently while the closed loop refused it."""
    if setting == "a file":
        value = tmp_path / "cache"
        value.write_text("")
        reason = "not a folder"
    elif setting == "mode 0777":
        value = tmp_path / "cache"
        value.mkdir()
        value.chmod(0o777)
        reason = "bad permissions 0777"
    else:
        value, reason = setting, "a relative path is refused"
    monkeypatch.setenv("EHSPCS_CACHE", str(value))
    err = _refused_before_running(monkeypatch, capsys, [word.replace("{tmp}", str(tmp_path)) for word in argv])
    assert err.startswith(f"ehspcs-gen: error: EHSPCS_CACHE={str(value)!r}: {reason}"), err
    assert not (tmp_path / "r").exists()


def test_the_output_cache_refuses_a_folder_it_cannot_trust(monkeypatch, tmp_path):
    """The output cache read and write refuse as the library cache does (was: a silent miss)."""
    from ehspcs_sym.codegen.cache import CacheError
    from ehspcs_sym.output_cache import read_entry, write_entry

    folder = tmp_path / "cache"
    folder.mkdir()
    folder.chmod(0o777)
    monkeypatch.setenv("EHSPCS_CACHE", str(folder))
    for call in (lambda: read_entry("output-x.json", "x"), lambda: write_entry("output-x.json", "x", {})):
        with pytest.raises(CacheError, match="bad permissions 0777"):
            call()
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("name", ["x.png", "graph", "x.svg.png"])
def test_a_drawing_is_named_as_the_svg_it_is(monkeypatch, capsys, tmp_path, name):
    """draw --out x.png wrote an SVG under a PNG's name; refused as --plot refuses the reverse."""
    target = tmp_path / name
    err = _refused_before_running(monkeypatch, capsys, ["draw", "--out", str(target)])
    assert err == f"ehspcs-gen: error: --out {str(target)!r}: the bond graph is written as SVG; give a file name ending in .svg\n"
    assert not target.exists()
