"""``ehspcs-gen generate``: deterministic, skipped when current, checked, atomic, and refusing bad names."""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import pytest

from ehspcs_sym.cli import main
from ehspcs_sym import files
from ehspcs_sym.codegen import output
from ehspcs_sym.errors import OutputError
from tests.test_textbook import RLC
from tests.test_odd_values import TANK as ODD_TANK

REPO = Path(__file__).resolve().parents[1]


def snapshot(directory: Path) -> dict[str, bytes]:
    return {str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()}


def test_committed_generated_output_is_current(capsys):
    """generated/ehspcs is what the generator makes of the built-in model today."""
    assert main(["generate", "--check", "--out", str(REPO / "generated" / "ehspcs")]) == 0, capsys.readouterr().err


def test_regeneration_is_byte_identical_and_skipped_when_unchanged(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    assert main(["generate", "--out", str(out)]) == 0
    assert "written" in capsys.readouterr().out
    first = snapshot(out)
    assert {"ehspcs.h", "ehspcs.c", "ehspcs_casadi.c", "ehspcs_casadi.h", "casadi/ehspcs_rhs.casadi"} <= set(first)
    assert main(["generate", "--out", str(out)]) == 0
    assert "up to date" in capsys.readouterr().out
    assert main(["generate", "--out", str(out), "--force"]) == 0
    assert snapshot(out) == first
    header = first["ehspcs.h"].decode()
    assert "ehspcs_sym" in header.splitlines()[0] and "content hash" in header.splitlines()[0]


def test_check_reports_a_hand_edited_file(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    main(["generate", "--out", str(out)])
    (out / "ehspcs.c").write_text((out / "ehspcs.c").read_text() + "/* edited */\n")
    assert main(["generate", "--check", "--out", str(out)]) == 1
    assert "ehspcs.c" in capsys.readouterr().err


def test_set_changes_the_defaults_and_the_hash(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    main(["generate", "--out", str(out)])
    before = output.hash_on_disk(out, "ehspcs")
    main(["generate", "--out", str(out), "--set", "R_w=2.5"])
    assert output.hash_on_disk(out, "ehspcs") != before
    assert "p->R_w = 2.5;" in (out / "ehspcs.c").read_text()


def test_a_failure_mid_write_leaves_the_previous_output(tmp_path, monkeypatch, capsys):
    out = tmp_path / "ehspcs"
    main(["generate", "--out", str(out)])
    before = snapshot(out)

    def failing_exchange(stage, outdir):
        raise OSError(28, "No space left on device", str(outdir))

    monkeypatch.setattr(files, "_exchange", failing_exchange)
    capsys.readouterr()
    assert main(["generate", "--out", str(out), "--set", "R_w=2.5"]) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err and len(err.strip().splitlines()) == 1
    assert snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["ehspcs"]  # no staging directory left behind


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["--prefix", "int"], "prefix 'int' is a C, C++ or Python keyword"),
        (["--prefix", "2fast"], "prefix '2fast' is not an identifier"),
        (["--prefix", "math"], "prefix 'math' would write math.h, which shadows a system or FMI header"),
        (["--prefix", "fmi2Functions"], "shadows a system or FMI header"),
        (["--prefix", "plant_rt"], "prefix 'plant_rt' contains '_rt'"),
        (["--prefix", "_Bad"], "begins with an underscore"),
    ],
)
def test_bad_prefix_exits_2_and_changes_nothing(tmp_path, capsys, argv, fragment):
    out = tmp_path / "ehspcs"
    main(["generate", "--out", str(out)])
    before = snapshot(out)
    capsys.readouterr()
    assert main(["generate", "--out", str(out), *argv]) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1
    assert snapshot(out) == before


def test_textbook_model_generates_into_its_own_folder(tmp_path, capsys, monkeypatch):
    model = tmp_path / "rlc.toml"
    model.write_text(RLC)
    monkeypatch.chdir(tmp_path)
    assert main(["generate", str(model)]) == 0
    assert (tmp_path / "generated" / "rlc_series" / "rlc_series.h").is_file()


def test_a_foreign_directory_is_never_replaced(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["generate", "--out", str(tmp_path)]) == 2
    assert "does not own" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_files_the_generator_does_not_make_are_kept(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    main(["generate", "--out", str(out)])
    (out / "README.local").write_text("kept")
    main(["generate", "--out", str(out), "--set", "R_w=2.0"])
    assert (out / "README.local").read_text() == "kept"


def test_the_strict_printer_refuses_what_c99_lacks():
    import sympy

    from ehspcs_sym.codegen.printer import CPrinter
    from ehspcs_sym.errors import CodegenError

    x = sympy.Symbol("x", real=True)
    with pytest.raises(CodegenError, match="cannot print"):
        CPrinter({x: "x[0]"}).expression(sympy.besselj(0, x))
    with pytest.raises(CodegenError, match="has no C name"):
        CPrinter({}).expression(x + 1)


# ---------------------------------------------------------------- ownership (issue 11.4): the manifest decides


def test_regeneration_keeps_every_entry_of_the_user_untouched(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    assert main(["generate", "--out", str(out)]) == 0
    (out / "mine.h").write_text("/* my header */\n")
    os.chmod(out / "mine.h", 0o600)
    (out / "casadi" / "notes.txt").write_text("kept")
    os.symlink("../elsewhere", out / "link")
    os.mkfifo(out / "pipe")
    os.chmod(out / "pipe", 0o620)
    (out / "empty").mkdir()
    os.chmod(out / "empty", 0o711)
    inode = (out / "mine.h").stat().st_ino
    assert main(["generate", "--out", str(out), "--set", "R_w=2.5"]) == 0
    assert "written" in capsys.readouterr().out
    assert (out / "mine.h").stat().st_ino == inode and stat.S_IMODE((out / "mine.h").stat().st_mode) == 0o600
    assert (out / "casadi" / "notes.txt").read_text() == "kept"
    assert os.readlink(out / "link") == "../elsewhere"
    assert stat.S_ISFIFO(os.lstat(out / "pipe").st_mode) and stat.S_IMODE(os.lstat(out / "pipe").st_mode) == 0o620
    assert stat.S_IMODE((out / "empty").stat().st_mode) == 0o711
    manifest = json.loads((out / files.MANIFEST_NAME).read_text())
    assert "mine.h" not in manifest["files"] and "ehspcs.c" in manifest["files"]
    assert "p->R_w = 2.5;" in (out / "ehspcs.c").read_text()


def test_only_manifest_files_are_removed(tmp_path):
    """A file the tool no longer makes goes; a file of the user's with a generated-looking name stays."""
    out = tmp_path / "out"
    files.write_tree({"a.c": "a", "old.c": "old"}, out, "ehspcs-gen generate")
    (out / "user.c").write_text("/* Generated by ehspcs_sym (copied by hand) */\n")
    result = files.write_tree({"a.c": "a2"}, out, "ehspcs-gen generate")
    assert result.changed == ("a.c",) and result.removed == ("old.c",)
    assert sorted(p.name for p in out.iterdir()) == ["a.c", "ehspcs-manifest.json", "user.c"]


@pytest.mark.parametrize("force", [[], ["--force"]])
def test_a_folder_without_a_manifest_is_refused_even_with_force(tmp_path, capsys, force):
    (tmp_path / "ehspcs.h").write_text("/* Generated by ehspcs_sym; a copy */\n")
    (tmp_path / "main.c").write_text("int main(void) { return 0; }\n")
    before = snapshot(tmp_path)
    assert main(["generate", "--out", str(tmp_path), *force]) == 2
    assert "does not own" in capsys.readouterr().err
    assert snapshot(tmp_path) == before


def test_entries_in_the_way_are_refused(tmp_path):
    out = tmp_path / "out"
    files.write_tree({"a.c": "a"}, out, "ehspcs-gen generate")
    (out / "b.c").write_text("mine")
    with pytest.raises(OutputError, match="not written by ehspcs-gen"):
        files.write_tree({"a.c": "a", "b.c": "generated"}, out, "ehspcs-gen generate")
    (out / "a.c").unlink()
    (out / "a.c").symlink_to("b.c")
    with pytest.raises(OutputError, match="no longer a regular file"):
        files.write_tree({"a.c": "a2"}, out, "ehspcs-gen generate")
    with pytest.raises(OutputError, match="written by 'ehspcs-gen generate'"):
        files.write_tree({"report.md": "x"}, out, "ehspcs-gen report")
    assert (out / "b.c").read_text() == "mine" and (out / "a.c").is_symlink()


def test_an_edited_or_missing_generated_file_is_rewritten(tmp_path, capsys):
    out = tmp_path / "ehspcs"
    main(["generate", "--out", str(out)])
    first = snapshot(out)
    (out / "ehspcs.c").write_text("/* edited */\n")
    (out / "casadi" / "ehspcs_rhs.casadi").unlink()
    capsys.readouterr()
    assert main(["generate", "--out", str(out)]) == 0
    assert "written (2 files changed)" in capsys.readouterr().out
    assert snapshot(out) == first


def test_trailing_slash_and_missing_parents_make_folders(tmp_path, capsys):
    assert main(["generate", "--out", f"{tmp_path}/a/b/gen/"]) == 0
    assert (tmp_path / "a" / "b" / "gen" / "ehspcs.h").is_file()
    (tmp_path / "plain").write_text("a file")
    assert main(["generate", "--out", str(tmp_path / "plain")]) == 2
    assert "not a folder" in capsys.readouterr().err


def test_a_large_casadi_c_is_said_once_to_be_for_casadi_users_only(tmp_path, capsys, monkeypatch):
    """The 2000-lump line's ``<prefix>_casadi.c`` (4.7 MB) did not compile at -O2 in 500 s, while the README said
    to build every .c file: ``generate`` now warns in one line, with its size, above ``CASADI_LARGE`` bytes (here
    lowered to the paper model's); the paper model's own writes nothing on stderr."""
    assert main(["generate", "--out", str(tmp_path / "small")]) == 0
    assert capsys.readouterr().err == ""
    size = (tmp_path / "small" / "ehspcs_casadi.c").stat().st_size
    monkeypatch.setattr(output, "CASADI_LARGE", size - 1)
    assert main(["generate", "--out", str(tmp_path / "large")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(f"ehspcs-gen: warning: ehspcs_casadi.c is {size / 1e6:.1f} MB: "), err
    assert "for CasADi users only" in err and "the library is every other .c file" in err


TANK = ODD_TANK.replace('name = "tank"', 'name = "NAME"')
"""tests/test_odd_values.py's tank, its name a placeholder."""


@pytest.mark.parametrize("swap", ["exchange", "inplace"])
def test_an_edited_file_the_new_output_no_longer_has_is_kept_and_disowned(tmp_path, monkeypatch, swap):
    """A dropped file the user edited is left with its inode, content and mode, and leaves the manifest; the
    unedited dropped ones go; the journal of the in-place fallback never lists it."""
    if swap == "inplace":
        monkeypatch.setenv("EHSPCS_TEST_SWAP", "inplace")
    out = tmp_path / "out"
    files.write_tree({"a.c": "a", "sub/old.c": "old", "gone.c": "gone"}, out, "ehspcs-gen generate")
    (out / "sub" / "old.c").write_text("old\n// precious edit\n")
    os.chmod(out / "sub" / "old.c", 0o640)
    inode = (out / "sub" / "old.c").stat().st_ino
    result = files.write_tree({"a.c": "a2"}, out, "ehspcs-gen generate")
    assert result.method == ("in place" if swap == "inplace" else "exchange")
    assert result.kept == ("sub/old.c",) and result.removed == ("gone.c",) and result.edited == ()
    assert (out / "sub" / "old.c").read_text() == "old\n// precious edit\n"
    assert (out / "sub" / "old.c").stat().st_ino == inode and stat.S_IMODE((out / "sub" / "old.c").stat().st_mode) == 0o640
    assert not (out / "gone.c").exists()
    assert json.loads((out / files.MANIFEST_NAME).read_text())["files"].keys() == {"a.c"}
    again = files.write_tree({"a.c": "a2"}, out, "ehspcs-gen generate")  # the user's now: nothing more to say
    assert again.method == "unchanged" and again.kept == ()
    with pytest.raises(OutputError, match="not in ehspcs-manifest.json"):  # never replaced as the tool's again
        files.write_tree({"a.c": "a2", "sub/old.c": "new"}, out, "ehspcs-gen generate")
    assert (out / "sub" / "old.c").read_text() == "old\n// precious edit\n"


def test_generating_another_model_into_the_folder_keeps_an_edited_file_with_one_warning(tmp_path, capsys):
    """The tester's case: tank then tunk into one folder, tank.c edited between: it stays, said in one line;
    every other tank file (as the tool wrote it) goes."""
    for name in ("tank", "tunk"):
        (tmp_path / f"m_{name}.toml").write_text(TANK.replace("NAME", name))
    out = tmp_path / "rn"
    assert main(["generate", str(tmp_path / "m_tank.toml"), "--out", str(out)]) == 0
    written = len(json.loads((out / files.MANIFEST_NAME).read_text())["files"])  # 28: tank*, casadi/tank_*
    with open(out / "tank.c", "a") as handle:
        handle.write("// precious edit\n")
    edited = (out / "tank.c").read_text()
    capsys.readouterr()
    assert main(["generate", str(tmp_path / "m_tunk.toml"), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert captured.err == (f"ehspcs-gen: warning: kept {out / 'tank.c'}: changed since ehspcs-gen wrote it and no "
                            "longer in its output, so it is yours now (dropped from the folder's manifest; move a file "
                            "away before generating one of its name again)\n")
    assert f"written ({2 * written - 1} files changed)" in captured.out  # the other tank files went, the tunk ones came
    assert (out / "tank.c").read_text() == edited
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("tank*")) == ["tank.c"]
    manifest = json.loads((out / files.MANIFEST_NAME).read_text())["files"]
    assert "tank.c" not in manifest and "tunk.c" in manifest
