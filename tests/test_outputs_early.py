"""Output files that cannot be written are refused before the work that fills them, and nothing is made.

``simulate``, ``energy``, ``analyse``, ``capability``, ``sensitivity`` and
``draw`` write their files once their work is done; a path the writer would
refuse is refused first (a long run is not spent on an output it cannot
write).  The order shows it: the output's line comes before the model is
read, so a missing model is not what is reported.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym.errors import OutputError
from ehspcs_sym.files import check_output_early

COMMANDS = [
    ["simulate", "MISSING.toml", "--csv"],
    ["simulate", "MISSING.toml", "--plot"],
    ["energy", "MISSING.toml", "--markdown"],
    ["analyse", "MISSING.toml", "--plot"],
    ["capability", "MISSING.toml", "--plot"],
    ["sensitivity", "MISSING.toml", "--wrt", "R_w", "--plot"],
    ["draw", "MISSING.toml", "--out"],
]


def _bad_targets(folder: Path, suffix: str) -> dict[str, tuple[str, str]]:
    """Each refused kind of output path (named with the ``suffix`` its option needs: .png for --plot, .svg for
    draw --out) and its message."""
    (folder / "a-file").write_text("")
    (folder / f"a-folder{suffix}").mkdir()
    (folder / f"kept{suffix}").write_text("kept")
    (folder / f"link{suffix}").symlink_to(f"kept{suffix}")
    (folder / f"dangling{suffix}").symlink_to("nothing-here")
    return {
        "under a file": (str(folder / "a-file" / f"x{suffix}"), "is not a folder"),
        "a folder": (str(folder / f"a-folder{suffix}"), "is a folder"),
        "a link to a file": (str(folder / f"link{suffix}"), "a symbolic link"),
        "a dangling link": (str(folder / f"dangling{suffix}"), "a dangling symlink"),
    }


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: f"{c[0]} {c[-1]}")
@pytest.mark.parametrize("kind", ["under a file", "a folder", "a link to a file", "a dangling link"])
def test_an_unwritable_output_is_refused_before_the_model_is_read(command, kind, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    suffix = ".svg" if command[0] == "draw" else ".png"
    target, fragment = _bad_targets(tmp_path, suffix)[kind]
    before = sorted(os.listdir(tmp_path))
    assert main([*command, target]) == 2
    err = capsys.readouterr().err
    assert fragment in err and "MISSING" not in err and err.count("\n") == 1 and "Traceback" not in err
    assert sorted(os.listdir(tmp_path)) == before and (tmp_path / f"kept{suffix}").read_text() == "kept"


def test_missing_parent_folders_are_left_to_the_writer(tmp_path, capsys):
    """A path in folders that do not exist yet passes (the writer makes them) and the check makes none: a run
    refused after it leaves nothing behind."""
    target = tmp_path / "new" / "sub" / "x.png"
    check_output_early(target)
    assert not (tmp_path / "new").exists()
    assert main(["analyse", str(tmp_path / "MISSING.toml"), "--plot", str(target)]) == 2
    assert "MISSING.toml" in capsys.readouterr().err and not (tmp_path / "new").exists()


def test_a_folder_that_cannot_be_written_is_refused_early(tmp_path, monkeypatch):
    """The nearest existing folder is the one asked (the missing ones would be made in it); as root every
    folder can be written, so the operating system's answer is replaced by one that denies ``locked``."""
    import ehspcs_sym.files as files

    locked = tmp_path / "locked"
    locked.mkdir()
    asked = []

    def access(path, mode):
        asked.append(Path(path))
        return Path(path) != locked

    monkeypatch.setattr(files.os, "access", access)
    with pytest.raises(OutputError, match=r"locked/new/x.png: cannot write: folder .*locked is not writable"):
        check_output_early(locked / "new" / "x.png")
    assert asked == [locked]
    check_output_early(tmp_path / "x.png")  # a folder it may write


def test_standard_output_and_devices_pass(tmp_path):
    for target in ("-", "/dev/stdout", "/dev/null"):
        check_output_early(target)


def test_a_good_output_is_still_written_after_the_check(tmp_path, capsys):
    """The check changes nothing for a path that can be written: the file appears with its missing folders."""
    model = Path(__file__).parent / "data" / "textbook" / "rlc.toml"
    target = tmp_path / "made" / "run.csv"
    assert main(["simulate", str(model), "--input", "E=step(0,1)", "--t-end", "0.01", "--csv", str(target)]) == 0
    assert target.read_text().startswith("t,")
