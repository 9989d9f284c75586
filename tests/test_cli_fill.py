import json
import os

import ase.io
import pytest
from scipy.spatial import cKDTree

from ase_sph.cli import main
from ase_sph.particles import ParticleSet

BOX = ["--box", "0", "0", "0", "0.01", "0.01", "0.01"]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_fill_prints_the_summary_and_writes(capsys, tmp_path):
    path = tmp_path / "block.extxyz"
    code, out, err = run(capsys, "fill", "--lattice", "fcc", "--spacing", "0.001", *BOX,
                         "--density", "7850", "-o", str(path))
    assert code == 0, err
    assert "54 within 2h" in out and f"written              {path}" in out
    ps = ParticleSet.from_atoms(ase.io.read(path))
    assert ps.total_mass == pytest.approx(7850 * 1e-6, rel=1e-12)
    assert os.listdir(tmp_path) == ["block.extxyz"]  # no temporary left


def test_refuses_to_overwrite_without_force(capsys, tmp_path):
    path = tmp_path / "block.extxyz"
    path.write_text("precious")
    code, _, err = run(capsys, "fill", "--spacing", "0.001", *BOX, "--density", "1", "-o", str(path))
    assert code == 2 and "exists; pass --force" in err
    assert path.read_text() == "precious"
    code, _, _ = run(capsys, "fill", "--spacing", "0.001", *BOX, "--density", "1", "-o", str(path), "--force")
    assert code == 0 and path.read_text() != "precious"


def test_failed_write_leaves_nothing(capsys, tmp_path, monkeypatch):
    import ase_sph.io.extxyz as extxyz

    def explode(handle, ps):
        handle.write("half a file")
        raise OSError("disk full")

    monkeypatch.setattr(extxyz, "write_extxyz_stream", explode)
    path = tmp_path / "block.extxyz"
    code, _, err = run(capsys, "fill", "--spacing", "0.001", *BOX, "--density", "1", "-o", str(path))
    assert code == 2 and "disk full" in err
    assert os.listdir(tmp_path) == []


@pytest.mark.parametrize("shape, values", [
    ("--sphere", ["0", "0", "0", "0.005"]),
    ("--cylinder", ["0", "0", "0", "1", "1", "0", "0.003", "0.01"]),
])
def test_other_shapes(capsys, shape, values):
    code, out, _ = run(capsys, "fill", "--lattice", "hcp", "--spacing", "0.001", shape, *values,
                       "--density", "1000", "--json")
    data = json.loads(out)["summary"]
    assert code == 0 and data["lattice"] == "hcp"
    assert data["n"] * data["consistent_mass"] == pytest.approx(data["total_mass"])


def test_mass_and_h_options(capsys):
    code, out, _ = run(capsys, "fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0",
                       "4", "4", "4", "--density", "2", "--mass", "nominal", "--h-factor", "1.25", "--json")
    data = json.loads(out)["summary"]
    assert data["mass_rule"] == "nominal" and data["h_min"] == 1.25
    assert data["total_mass"] == pytest.approx(2 * 64)


def test_info(capsys, tmp_path):
    path = tmp_path / "s.extxyz"
    run(capsys, "fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0", "4", "4", "4",
        "--density", "1", "-o", str(path))
    code, out, _ = run(capsys, "info", str(path), "--neighbours", "--json")
    data = json.loads(out)
    assert code == 0 and data["summary"]["n"] == 64
    assert data["neighbours"]["expected"] == 122


def test_other_ase_format(capsys, tmp_path):
    # ASE's own extxyz keeps every array: written through ASE, read back whole.
    path = tmp_path / "s.extxyz"
    code, _, err = run(capsys, "fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0",
                       "3", "3", "3", "--density", "1", "-o", str(path), "--format", "extxyz")
    assert code == 0, err
    assert len(ase.io.read(path)) == 27


@pytest.mark.parametrize("suffix, fragment", [
    ("traj", "would drop the columns ['h', 'rho', 'volume', 'site', 'cell_index']"),
    ("vasp", "writer cannot write this set"),
])
def test_an_ase_format_that_drops_columns_is_refused(capsys, tmp_path, suffix, fragment):
    path = tmp_path / f"s.{suffix}"
    code, _, err = run(capsys, "fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0",
                       "3", "3", "3", "--density", "1", "-o", str(path))
    assert code == 2 and fragment in err and len(err.splitlines()) == 1
    assert not path.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv, fragment", [
    (["fill", "--spacing", "0.001", "--density", "1"], "one of the arguments --box --sphere --cylinder --rectangle --disc --mesh is required"),
    (["fill", *BOX, "--density", "1"], "--spacing is required"),
    (["fill", "--spacing", "0.001", *BOX], "--density"),
    (["fill", "--spacing", "0.001", *BOX, "--density", "-5"], "density must be a positive"),
    (["fill", "--spacing", "0.001", *BOX, "--density", "nan"], "density must be a positive"),
    (["fill", "--spacing", "0.001", "--box", "0", "0", "0", "1", "1", "-1", "--density", "1"], "hi > lo"),
    (["fill", "--spacing", "0.001", "--sphere", "0", "0", "0", "0", "--density", "1"], "radius must be"),
    (["fill", "--spacing", "1", "--box", "0.1", "0.1", "0.1", "0.2", "0.2", "0.2", "--density", "1"], "holds no particle"),
    (["fill", "--spacing", "1e-5", *BOX, "--density", "1"], "max_particles"),
    (["fill", "--spacing", "0.001", *BOX, "--density", "1", "--mass", "x"], "invalid choice"),
    (["fill", "--spacing", "0.001", *BOX, "--density", "1", "-o", "out.nosuchformat"], "cannot write format"),
    (["fill", "--spacing", "0.001", *BOX, "--density", "1", "-o", "noext"], "cannot tell the format"),
    (["fill", "--spacing", "0.001", *BOX, "--density", "1", "-o", "/no/such/dir/x.extxyz"], "No such file"),
    (["info", "/no/such/file.extxyz"], "cannot read"),
])
def test_bad_fill_input(capsys, argv, fragment):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and fragment in err, err
    assert "Traceback" not in err


def test_info_on_a_file_that_is_not_a_set(capsys, tmp_path):
    path = tmp_path / "cu.extxyz"
    ase.io.write(path, ase.build.bulk("Cu"))
    code, _, err = run(capsys, "info", str(path))
    assert code == 2 and "not an ase_sph particle set" in err

    broken = tmp_path / "broken.extxyz"
    broken.write_text("12\nProperties=species:S:1:pos:R:3\nX 0 0\n")
    code, _, err = run(capsys, "info", str(broken))
    assert code == 2 and "cannot read" in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("suffix, fmt, module", [
    ("lmp", None, None), ("csv", None, None), ("vtu", None, "meshio"),
    ("h5part", None, "h5py"), ("txt", "sph-csv", None),
])
def test_fill_and_info_in_every_format(capsys, tmp_path, suffix, fmt, module):
    from conftest import optional

    if module:
        optional(module)
    path = tmp_path / f"s.{suffix}"
    extra = ["--format", fmt] if fmt else []
    code, out, err = run(capsys, "fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0",
                         "4", "4", "4", "--density", "2", "-o", str(path), *extra, "--json")
    assert code == 0, err
    code, out, err = run(capsys, "info", str(path), *extra, "--json")
    assert code == 0, err
    assert json.loads(out)["summary"]["n"] == 64


def test_info_on_a_truncated_file(capsys, tmp_path):
    path = tmp_path / "s.lmp"
    run(capsys, "fill", "--lattice", "cubic", "--spacing", "1", "--box", "0", "0", "0", "4", "4", "4",
        "--density", "2", "-o", str(path))
    path.write_text(path.read_text()[:600])
    code, _, err = run(capsys, "info", str(path))
    assert code == 2 and "s.lmp" in err and len(err.strip().splitlines()) == 1


def test_structure_is_scaled_to_the_spacing(capsys, tmp_path):
    import ase.build

    cif = tmp_path / "si.cif"
    ase.io.write(cif, ase.build.bulk("Si", "diamond", a=5.43))
    out = tmp_path / "ball.extxyz"
    code, text, err = run(capsys, "fill", "--structure", str(cif), "--spacing", "0.001",
                          "--sphere", "0", "0", "0", "0.01", "--density", "2330", "-o", str(out))
    assert code == 0, err
    ps = ParticleSet.read(out)
    positions = ps.positions
    distances, _ = cKDTree(positions).query(positions, k=2)
    assert distances[:, 1].min() == pytest.approx(0.001, rel=1e-9)
    assert ps.spacing == pytest.approx(0.001, rel=1e-12)
    assert "scaled" in text
    # Without --spacing the structure keeps its own size, and the summary says so.
    code, text, err = run(capsys, "fill", "--structure", str(cif), "--sphere", "0", "0", "0", "12",
                          "--density", "2330")
    assert code == 0, err
    assert "own size" in text


def test_an_internal_error_is_exit_1_not_2(capsys, monkeypatch):
    from ase_sph.cli import commands

    def broken(*args, **kwargs):
        raise ValueError("an internal bug that looks like bad input")

    monkeypatch.setattr(commands, "fill", broken)
    argv = ("fill", "--box", "0", "0", "0", "1", "1", "1", "--spacing", "0.5", "--density", "1")
    code, _, err = run(capsys, *argv)
    assert code == 1
    assert err.count("\n") == 1
    assert "internal error: ValueError: an internal bug" in err and "--debug" in err
    code, _, err = run(capsys, *argv, "--debug")
    assert code == 1 and "Traceback" in err
