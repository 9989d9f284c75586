"""Issue 24, files: sets that read back anywhere, writes that stay where they belong.

Each test reproduces an audit case. No test replaces or reads a device for
real: special files are FIFOs made in ``tmp_path`` (a write that opened one
would block, so the refusal is checked by ``stat`` before any open), and the
loaders that must not run are replaced by ones that fail the test.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from ase_sph.cli import main
from ase_sph.errors import FileExistsInputError
from ase_sph.io.atomic import atomic_write

BOX = ["--box", "0", "0", "0", "0.004", "0.004", "0.004"]
FILL = ["fill", "--spacing", "0.001", "--density", "1000", *BOX]


def _writing(text: str):
    return lambda temporary: Path(temporary).write_text(text)


def _fifo(tmp_path: Path, name: str = "pipe") -> Path:
    path = tmp_path / name
    os.mkfifo(path)
    return path


def _one_error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ase-sph: error: "), captured.err
    return lines[0]


# --------------------------------------------------------------------------
# Cause 5: force replaced any non-directory, FIFOs and device nodes included


@pytest.mark.parametrize("force", [True, False])
@pytest.mark.parametrize("through_link", [False, True])
def test_atomic_write_refuses_a_fifo_force_or_not(tmp_path, force, through_link):
    fifo = _fifo(tmp_path)
    target = fifo
    if through_link:
        target = tmp_path / "link.txt"
        target.symlink_to(fifo)
    written = []
    with pytest.raises(FileExistsInputError, match="FIFO") as caught:
        atomic_write(target, lambda tmp: written.append(tmp), force=force)
    assert str(target) in str(caught.value)
    assert not written  # refused before anything was written
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.path.islink(target) == through_link
    assert sorted(os.listdir(tmp_path)) == sorted({"pipe", target.name})


def test_atomic_write_refuses_a_device_without_touching_it(tmp_path, monkeypatch):
    # /dev/full itself stays out of reach: a link to it, and os.replace and
    # os.link made to fail the test if the publication were ever reached.
    link = tmp_path / "full.txt"
    link.symlink_to("/dev/full")

    def never(*args, **kwargs):
        raise AssertionError("a device was about to be replaced")

    monkeypatch.setattr(os, "replace", never)
    monkeypatch.setattr(os, "link", never)
    with pytest.raises(FileExistsInputError, match="character device"):
        atomic_write(link, _writing("x"), force=True)
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_atomic_write_refuses_a_special_file_appearing_before_publication(tmp_path):
    # The check at publication too: a FIFO made while the writer ran.
    target = tmp_path / "out.txt"

    def write(temporary):
        Path(temporary).write_text("new")
        os.mkfifo(target)

    with pytest.raises(FileExistsInputError, match="FIFO"):
        atomic_write(target, write, force=True)
    assert stat.S_ISFIFO(os.lstat(target).st_mode)
    assert os.listdir(tmp_path) == ["out.txt"]


def test_cli_fill_with_force_onto_a_fifo_is_one_line_and_exit_2(tmp_path, capsys):
    fifo = _fifo(tmp_path, "set.extxyz")
    assert main([*FILL, "-o", str(fifo), "--force"]) == 2
    line = _one_error_line(capsys)
    assert "FIFO" in line and str(fifo) in line
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert os.listdir(tmp_path) == ["set.extxyz"]


# --------------------------------------------------------------------------
# Weak rows of io/atomic.py


def test_force_keeps_the_replaced_files_mode(tmp_path):
    target = tmp_path / "private.txt"
    target.write_text("old")
    os.chmod(target, 0o600)
    atomic_write(target, _writing("new"), force=True)
    assert target.read_text() == "new"
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o600


def test_a_name_near_name_max_has_a_temporary(tmp_path):
    limit = os.pathconf(tmp_path, "PC_NAME_MAX")
    target = tmp_path / ("n" * (limit - 10 - len(".txt")) + ".txt")
    assert len(target.name) == limit - 10
    atomic_write(target, _writing("first"))
    seen = []

    def write(temporary):
        seen.append(Path(temporary))
        Path(temporary).write_text("second")

    atomic_write(target, write, force=True)
    assert target.read_text() == "second"
    assert seen[0].parent == tmp_path and seen[0].suffix == ".txt"
    assert os.listdir(tmp_path) == [target.name]


# --------------------------------------------------------------------------
# Cause 4: a case file decided where its output went, and what it read

DATA = Path(__file__).parent / "data"

CASE = """[net]
{net}
[domain]
{domain}
[material]
density = 1000
{output}"""
NET = 'lattice = "fcc"\nspacing = 0.001'
DOMAIN = "box = [0, 0, 0, 0.004, 0.004, 0.004]"


def _case(folder: Path, *, net: str = NET, domain: str = DOMAIN, output: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "case.toml"
    path.write_text(CASE.format(net=net, domain=domain, output=output))
    return path


def _outside(tmp_path: Path) -> Path:
    notes = tmp_path / "outside" / "notes.txt"
    notes.parent.mkdir()
    notes.write_text("keep me")
    return notes


def _never(what: str):
    def fail(*args, **kwargs):
        raise AssertionError(f"{what} was opened")

    return fail


@pytest.fixture
def no_mesh_loading(monkeypatch):
    from ase_sph.domains import Mesh

    monkeypatch.setattr(Mesh, "from_file", classmethod(_never("a mesh file")))


@pytest.fixture
def no_structure_loading(monkeypatch):
    import ase_sph.cli.commands
    import ase_sph.lattice.nets

    monkeypatch.setattr(ase_sph.lattice.nets, "read_net", _never("a structure file"))
    monkeypatch.setattr(ase_sph.cli.commands, "read_net", _never("a structure file"))


@pytest.mark.parametrize("how", ["dotdot", "absolute", "symlink"])
@pytest.mark.parametrize("command", ["case", "fill"])
def test_case_output_outside_its_folder_is_refused(tmp_path, capsys, how, command):
    notes = _outside(tmp_path)
    folder = tmp_path / "a" / "b"
    name = {"dotdot": "../../outside/notes.txt", "absolute": str(notes),
            "symlink": "out/notes.txt"}[how]
    path = _case(folder, output=f'[output]\npath = "{name}"\nforce = true\n')
    if how == "symlink":
        (folder / "out").symlink_to(notes.parent)
    argv = ["case", str(path)] if command == "case" else ["fill", "--case", str(path)]
    assert main(argv) == 2
    line = _one_error_line(capsys)
    assert "[output] path" in line and "outside the case file's folder" in line
    assert notes.read_text() == "keep me"
    assert sorted(os.listdir(notes.parent)) == ["notes.txt"]
    assert sorted(os.listdir(folder)) == sorted(["case.toml"] + (["out"] if how == "symlink" else []))


def test_case_output_named_on_the_command_line_goes_anywhere(tmp_path, capsys):
    folder = tmp_path / "case"
    path = _case(folder, output='[output]\npath = "../escaped.csv"\n')
    target = tmp_path / "chosen.csv"
    assert main(["case", str(path), "-o", str(target)]) == 0
    assert target.is_file() and not (tmp_path / "escaped.csv").exists()
    # Inside its folder, the case's own output is written.
    inside = _case(tmp_path / "other", output='[output]\npath = "sub/set.csv"\n')
    (inside.parent / "sub").mkdir()
    assert main(["case", str(inside)]) == 0
    assert (inside.parent / "sub" / "set.csv").is_file()


@pytest.mark.parametrize("how", ["dotdot", "absolute", "symlink"])
def test_case_mesh_outside_its_folder_is_refused(tmp_path, capsys, no_mesh_loading, how):
    import shutil

    outside = tmp_path / "outside" / "block.stl"
    outside.parent.mkdir()
    shutil.copy(DATA / "angle_block.STL", outside)
    folder = tmp_path / "case"
    folder.mkdir()
    name = {"dotdot": "../outside/block.stl", "absolute": str(outside),
            "symlink": "block.stl"}[how]
    if how == "symlink":
        (folder / "block.stl").symlink_to(outside)
    path = _case(folder, domain=f'mesh = {{ path = "{name}", unit_scale = 0.001 }}')
    assert main(["case", str(path)]) == 2
    line = _one_error_line(capsys)
    assert "[domain] mesh" in line and "outside the case file's folder" in line


@pytest.mark.parametrize("how", ["dotdot", "absolute"])
def test_case_structure_outside_its_folder_is_refused(tmp_path, capsys, no_structure_loading, how):
    outside = tmp_path / "outside" / "si.cif"
    outside.parent.mkdir()
    outside.write_text("not read\n")
    name = "../outside/si.cif" if how == "dotdot" else str(outside)
    path = _case(tmp_path / "case", net=f'structure = "{name}"')
    assert main(["case", str(path)]) == 2
    line = _one_error_line(capsys)
    assert "[net] structure" in line and "outside the case file's folder" in line


def _special(folder: Path, kind: str, name: str) -> Path:
    """A FIFO, a link to one, or a node of /dev/zero's device, inside ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "link-to-fifo":
        os.mkfifo(folder / f"real-{name}")
        path.symlink_to(f"real-{name}")
    else:
        try:
            os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 5))  # /dev/zero's numbers
        except PermissionError:
            pytest.skip("cannot make a device node here")
    return path


@pytest.mark.parametrize("kind", ["fifo", "link-to-fifo", "device"])
def test_case_mesh_that_is_a_special_file_is_refused_unopened(tmp_path, capsys, no_mesh_loading,
                                                              kind):
    folder = tmp_path / "case"
    _special(folder, kind, "block.stl")
    path = _case(folder, domain='mesh = { path = "block.stl" }')
    assert main(["case", str(path)]) == 2
    line = _one_error_line(capsys)
    assert "[domain] mesh" in line and "a regular file is needed" in line


@pytest.mark.parametrize("kind", ["fifo", "device"])
def test_case_structure_that_is_a_special_file_is_refused_unopened(tmp_path, capsys,
                                                                   no_structure_loading, kind):
    folder = tmp_path / "case"
    _special(folder, kind, "si.cif")
    path = _case(folder, net='structure = "si.cif"')
    assert main(["case", str(path)]) == 2
    line = _one_error_line(capsys)
    assert "[net] structure" in line and "a regular file is needed" in line


@pytest.mark.parametrize("flag", ["--mesh", "--structure"])
def test_cli_mesh_or_structure_that_is_a_fifo_is_refused_unopened(tmp_path, capsys, flag,
                                                                 no_mesh_loading,
                                                                 no_structure_loading):
    fifo = _fifo(tmp_path, "input.stl")
    argv = ["fill", "--density", "1000", flag, str(fifo)]
    argv += ["--spacing", "0.001"] + (BOX if flag == "--structure" else [])
    assert main(argv) == 2
    line = _one_error_line(capsys)
    assert str(fifo) in line and "a FIFO" in line


def test_case_file_that_is_a_fifo_is_refused_unopened(tmp_path, capsys, monkeypatch):
    import builtins

    fifo = _fifo(tmp_path, "case.toml")
    real_open = builtins.open

    def guarded(file, *args, **kwargs):
        if os.fspath(file) == str(fifo):
            raise AssertionError("the FIFO was opened")
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded)
    assert main(["case", str(fifo)]) == 2
    line = _one_error_line(capsys)
    assert str(fifo) in line and "a FIFO" in line
