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

# The grid is not the subject here (see conftest.small_mesh_grid).
pytestmark = pytest.mark.usefixtures("small_mesh_grid")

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


# --------------------------------------------------------------------------
# Cause 3: reading a set rebuilt its domain from the recorded mesh path

FORMAT_NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py", "swift-ic": "h5py",
                "phantom": "sarracen", "pysph-hdf5": "h5py"}


def _format_target(tmp_path: Path, name: str) -> Path:
    from conftest import optional
    from ase_sph.io import registry

    if name in FORMAT_NEEDS:
        optional(FORMAT_NEEDS[name])
    return tmp_path / f"set.{registry.FORMATS[name].extensions[0]}"


def _format_names():
    from ase_sph.io import registry

    return registry.format_names()


def _with_mesh_record(record: dict):
    """A small fill whose one body records ``record`` as its domain, as a mesh fill's would."""
    from dataclasses import replace

    from ase_sph import Box, fill, net
    from ase_sph.particles import ParticleSet
    from ase_sph.particles.provenance import Provenance

    ps = fill(Box([0, 0, 0], [0.004, 0.004, 0.004]), net("fcc", spacing=1e-3), density=1000.0)
    body = replace(ps.provenance.single, domain=None, domain_spec=record,
                   domain_text=f"Mesh({record.get('path', record.get('file'))!r})")
    return ParticleSet(dict(ps.columns), cell=ps.cell, provenance=Provenance((body,)))


def _assert_same_columns(a, b) -> None:
    import numpy as np

    assert list(a.columns) == list(b.columns)
    for name, column in a.columns.items():
        assert column.dtype == b.columns[name].dtype, name
        np.testing.assert_array_equal(column, b.columns[name], err_msg=name)


@pytest.fixture
def no_file_opening_for(monkeypatch):
    """Fail the test if anything opens (or stats for opening) one of the registered paths."""
    import builtins

    watched: set[str] = set()
    real_open = builtins.open

    def guarded(file, *args, **kwargs):
        if isinstance(file, (str, os.PathLike)) and os.fspath(file) in watched:
            raise AssertionError(f"{file!r} was opened")
        return real_open(file, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded)
    return watched


@pytest.mark.parametrize("name", _format_names())
def test_a_set_whose_mesh_file_is_gone_reads_back_bit_for_bit(tmp_path, no_mesh_loading, name):
    # Format 2 files recorded the mesh by its path: once it is moved, deleted, or
    # the path relative and the reader elsewhere, every format refused the set.
    from ase_sph.domains.spec import MeshDescription
    from ase_sph.particles import ParticleSet

    gone = tmp_path / "parts" / "block.stl"
    record = {"kind": "mesh", "path": str(gone), "unit_scale": 0.001, "sha256": "ab" * 32}
    ps = _with_mesh_record(record)
    target = _format_target(tmp_path, name)
    ps.write(target)
    back = ParticleSet.read(target)
    _assert_same_columns(ps, back)
    domain = back.domain
    assert isinstance(domain, MeshDescription)
    assert domain.file == "block.stl" and domain.sha256 == "ab" * 32
    assert back.provenance.single.domain_spec == record  # the old path kept as text
    assert "block.stl" in repr(domain) and "not rebuilt" in repr(domain)


@pytest.mark.parametrize("forged", ["/dev/zero", "/etc/passwd", "relative/../../x.stl"])
def test_a_forged_mesh_path_is_read_without_opening_it(tmp_path, no_mesh_loading,
                                                      no_file_opening_for, forged):
    from ase_sph.particles import ParticleSet

    no_file_opening_for.add(forged)
    ps = _with_mesh_record({"kind": "mesh", "path": forged})
    target = tmp_path / "set.extxyz"
    ps.write(target)
    back = ParticleSet.read(target)
    _assert_same_columns(ps, back)
    assert back.domain.file == Path(forged).name


@pytest.mark.parametrize("written", ["before", "now"])
def test_a_set_read_with_a_mesh_description_says_it_has_no_geometry(tmp_path, capsys,
                                                                   no_mesh_loading, written):
    from ase_sph.domains.spec import describe
    from ase_sph.errors import DomainError
    from ase_sph.particles import ParticleSet

    record = ({"kind": "mesh", "path": str(tmp_path / "gone.stl")} if written == "before"
              else describe(_FileMesh(str(tmp_path / "gone.stl"))))
    ps = _with_mesh_record(record)
    target = tmp_path / "set.extxyz"
    ps.write(target)
    back = ParticleSet.read(target)
    with pytest.raises(DomainError, match="no geometry"):
        back.domain.contains([[0.0, 0.0, 0.0]])
    # What needs no geometry still works: the summary, neighbour statistics.
    assert main(["info", str(target), "--neighbours"]) == 0
    capsys.readouterr()
    # What needs it says so, in one line.
    assert main(["symmetry", str(target), "--expected"]) == 2
    assert "no geometry" in _one_error_line(capsys)


class _FileMesh:
    """Stands for a Mesh read from a file: the attributes describe() reads (no trimesh here)."""

    def __init__(self, path: str, shift: float = 0.0):
        import numpy as np

        self.vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float) + shift
        self.faces = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
        self.bounds = (self.vertices.min(axis=0), self.vertices.max(axis=0))
        self.volume, self.watertight = 1.0 / 6.0, True
        self.source, self.unit_scale, self.source_sha256 = path, 1.0, "cd" * 32

    def spec(self):
        return {"kind": "mesh", "path": self.source, "unit_scale": self.unit_scale,
                "sha256": self.source_sha256}


class _Union:
    def __init__(self, *parts):
        self.parts = parts

    def spec(self):
        return {"kind": "union", "domains": [p.spec() for p in self.parts]}


def test_a_mesh_is_described_by_what_it_was_never_by_its_path(tmp_path):
    from ase_sph.domains.spec import (MeshDescription, RecordedDomain, describe, from_record,
                                      geometry_sha256)
    from ase_sph.errors import DomainError

    mesh = _FileMesh(str(tmp_path / "deep" / "tetra.stl"))
    spec = describe(mesh)
    assert "path" not in spec and str(tmp_path) not in str(spec)
    assert spec["file"] == "tetra.stl" and spec["sha256"] == "cd" * 32
    assert spec["geometry_sha256"] == geometry_sha256(mesh.vertices, mesh.faces)
    assert spec["face_count"] == 4 and spec["volume"] == pytest.approx(1 / 6)
    assert spec["bounds"] == [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]
    described = from_record(spec)
    assert isinstance(described, MeshDescription) and described.face_count == 4
    assert described.verify(mesh) is mesh
    other = _FileMesh(str(tmp_path / "tetra.stl"), shift=0.5)
    other.source_sha256 = "ef" * 32
    with pytest.raises(DomainError, match="not the mesh"):
        described.verify(other)
    # Inside a combination too.
    union = describe(_Union(_FileMesh("a/b.stl"), _FileMesh("c.stl", shift=2.0)))
    assert [part["file"] for part in union["domains"]] == ["b.stl", "c.stl"]
    assert "path" not in str(union)
    assert isinstance(from_record(union), RecordedDomain)


def test_provenance_gives_a_described_mesh_its_geometry_back_once_checked(tmp_path,
                                                                         no_mesh_loading):
    from ase_sph.domains.spec import describe
    from ase_sph.errors import DomainError
    from ase_sph.particles import ParticleSet

    mesh = _FileMesh(str(tmp_path / "tetra.stl"))
    ps = _with_mesh_record(describe(mesh))
    target = tmp_path / "set.extxyz"
    ps.write(target)
    back = ParticleSet.read(target)
    restored = back.provenance.with_domain(mesh)
    assert restored.single.domain is mesh
    edited = _FileMesh(str(tmp_path / "tetra.stl"), shift=1.0)
    edited.source_sha256 = "ef" * 32  # the file was edited since
    with pytest.raises(DomainError, match="not the mesh"):
        back.provenance.with_domain(edited)


def test_a_real_mesh_fill_reads_back_after_its_file_moved(tmp_path, monkeypatch):
    from conftest import optional

    optional("trimesh")
    import shutil

    from ase_sph import fill, net
    from ase_sph.domains import Mesh
    from ase_sph.particles import ParticleSet

    stl = tmp_path / "block.stl"
    shutil.copy(DATA / "angle_block.STL", stl)
    mesh = Mesh.from_file(stl, unit_scale=0.001)
    ps = fill(mesh, net("fcc", spacing=1.5e-4), density=1000.0)
    target = tmp_path / "set.extxyz"
    ps.write(target)
    moved = tmp_path / "elsewhere.stl"
    stl.rename(moved)
    monkeypatch.setattr(Mesh, "from_file", classmethod(_never("a mesh file")))
    back = ParticleSet.read(target)
    _assert_same_columns(ps, back)
    assert back.domain.file == "block.stl" and back.domain.face_count == len(mesh.faces)
    monkeypatch.undo()
    again = Mesh.from_file(moved, unit_scale=0.001)
    assert back.provenance.with_domain(again).single.domain is again
