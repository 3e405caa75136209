"""No writer replaces a file through a symbolic link.

An output path that is a link to a file (``ln -s notes.txt link.fmu``) is
refused in one line, exit 2, before anything is written: the file the link
names may be anyone's, anywhere.  The user's file keeps its bytes and the
link stays a link.  A link to a device or FIFO is still written through.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from ehspcs_sym import files
from ehspcs_sym.cli import main
from ehspcs_sym.errors import OutputError

TEXTBOOK = Path(__file__).parent / "data" / "textbook"
RLC = str(TEXTBOOK / "rlc.toml")
NOTES = b"my notes\n"

WRITERS = {  # each command's file options, with the link in place of the file
    "simulate --csv": ["simulate", RLC, "--input", "E=1", "--t-end", "0.01", "--csv", "LINK.csv"],
    "simulate --plot": ["simulate", RLC, "--input", "E=1", "--t-end", "0.01", "--plot", "LINK.png"],
    "energy --csv": ["energy", "--t-end", "0.001", "--csv", "LINK.csv"],
    "energy --plot": ["energy", "--t-end", "0.001", "--plot", "LINK.png"],
    "energy --markdown": ["energy", "--t-end", "0.001", "--markdown", "LINK.md"],
    "analyse --plot": ["analyse", RLC, "--points", "5", "--plot", "LINK.png"],
    "sensitivity --plot": ["sensitivity", RLC, "--wrt", "R", "--plot", "LINK.png"],
    "capability --plot": ["capability", "--plot", "LINK.png"],
    "draw --out": ["draw", RLC, "--out", "LINK.svg"],
    "fmu --out": ["fmu", RLC, "--out", "LINK.fmu"],
    "sweep --out": ["sweep", RLC, "--grid", "R=1,2", "--t-end", "0.01", "--workers", "1", "--out", "LINK.csv"],
    "sweep --plot": ["sweep", RLC, "--grid", "R=1,2", "--t-end", "0.01", "--workers", "1", "--out", "OTHER/rows.csv",
                     "--plot", "LINK.png"],
}


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("EHSPCS_CACHE", str(tmp_path / "cache"))


@pytest.mark.parametrize("writer", sorted(WRITERS))
def test_a_link_to_a_file_of_the_user_is_refused_and_the_file_kept(writer, tmp_path, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_bytes(NOTES)
    argv = [word.replace("OTHER", str(tmp_path)) for word in WRITERS[writer]]
    (link_index,) = [k for k, word in enumerate(argv) if word.startswith("LINK")]
    link = tmp_path / argv[link_index]
    link.symlink_to(notes)
    argv[link_index] = str(link)
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert err.count("\n") == 1 and "a symbolic link" in err and str(link) in err, err
    assert notes.read_bytes() == NOTES and link.is_symlink() and os.readlink(link) == str(notes)
    written = sorted(p.name for p in tmp_path.iterdir() if p.name != "cache")
    assert written == sorted([link.name, notes.name])  # a sweep refused for its plot writes no table either


def test_the_fmu_is_refused_before_anything_is_compiled(tmp_path, monkeypatch, capsys):
    notes = tmp_path / "notes.txt"
    notes.write_bytes(NOTES)
    (tmp_path / "link.fmu").symlink_to(notes)
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))  # compiling would fail with another message
    assert main(["fmu", RLC, "--out", str(tmp_path / "link.fmu")]) == 2
    assert "a symbolic link" in capsys.readouterr().err and notes.read_bytes() == NOTES


def test_a_link_to_a_device_or_fifo_is_written_through(tmp_path):
    (tmp_path / "null.csv").symlink_to(os.devnull)
    files.write_file(tmp_path / "null.csv", "t\n0\n")
    assert (tmp_path / "null.csv").is_symlink()
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    (tmp_path / "fifo.csv").symlink_to(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)
    try:
        files.write_file(tmp_path / "fifo.csv", "t\n0\n")
        assert os.read(reader, 100) == b"t\n0\n"
    finally:
        os.close(reader)


def test_check_output_refuses_the_link_before_the_work(tmp_path):
    (tmp_path / "real.csv").write_text("old")
    (tmp_path / "link.csv").symlink_to("real.csv")
    with pytest.raises(OutputError, match="a symbolic link"):
        files.check_output(tmp_path / "link.csv")
    with pytest.raises(OutputError, match="a symbolic link"):
        files.write_files([(tmp_path / "fresh.csv", "new"), (tmp_path / "link.csv", "new")])
    assert (tmp_path / "real.csv").read_text() == "old" and not (tmp_path / "fresh.csv").exists()
