import math
import os
import stat

import numpy as np
import pytest

from conftest import optional
from ase_sph import Box, InputError, Sphere, fill, net
from ase_sph.io import registry
from ase_sph import FormatError
from ase_sph import FileExistsInputError
from ase_sph.particles import ParticleSet

NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py"}


@pytest.fixture
def ps():
    return fill(Sphere([0, 0, 0], 0.004), net("fcc", spacing=1e-3), density=7850.0)


def _target(tmp_path, name):
    if name in NEEDS:
        optional(NEEDS[name])
    return tmp_path / f"set.{registry.FORMATS[name].extensions[0]}"


def _assert_same(a: ParticleSet, b: ParticleSet):
    assert list(a.columns) == list(b.columns)
    for name, column in a.columns.items():
        assert column.dtype == b.columns[name].dtype, name
        np.testing.assert_array_equal(column, b.columns[name], err_msg=name)
    for name in ("spacing", "domain_volume", "nominal_mass", "consistent_mass"):
        assert getattr(a, name) == getattr(b, name), name
    body_a, body_b = a.provenance.single, b.provenance.single
    np.testing.assert_array_equal(body_a.net.cell, body_b.net.cell)
    np.testing.assert_array_equal(body_a.origin, body_b.origin)
    assert body_a.domain_spec == body_b.domain_spec
    assert repr(b.domain) == repr(a.domain)  # the domain object is built again
    assert (a.lattice, a.mass_rule) == (b.lattice, b.mass_rule)
    assert a.summary() == b.summary()


@pytest.mark.parametrize("name", registry.format_names())
def test_round_trip_is_exact(ps, tmp_path, name):
    target = _target(tmp_path, name)
    ps.write(target)
    _assert_same(ps, ParticleSet.read(target))


@pytest.mark.parametrize("name", registry.format_names())
def test_periodic_round_trip(tmp_path, name):
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [2 * a, 3 * a, 2 * a]), net("fcc", spacing=1.0), density=2.0, periodic=True)
    target = _target(tmp_path, name)
    registry.write(target, ps, format=name)
    back = registry.read(target, format=name)
    assert back.periodic
    np.testing.assert_array_equal(back.cell, ps.cell)
    np.testing.assert_array_equal(back.positions, ps.positions)


@pytest.mark.parametrize("name", registry.format_names())
def test_existing_file_is_kept_without_force(ps, tmp_path, name):
    target = _target(tmp_path, name)
    target.write_text("precious")
    with pytest.raises(FileExistsInputError, match="exists"):
        ps.write(target)
    assert target.read_text() == "precious"
    ps.write(target, force=True)
    assert ParticleSet.read(target).n == ps.n


@pytest.mark.parametrize("name", registry.format_names())
def test_failed_write_halfway_leaves_nothing(ps, tmp_path, name, monkeypatch):
    target = _target(tmp_path, name)
    target.write_text("precious")
    fmt = registry.FORMATS[name]
    real = fmt.files

    def failing(ps_, target_):
        writers = real(ps_, target_)
        first = next(iter(writers))

        def half(temporary, write=writers[first]):
            write(temporary)
            with open(temporary, "r+b") as handle:
                handle.truncate(os.path.getsize(temporary) // 2)
            raise OSError("disk full")

        return {**writers, first: half}

    monkeypatch.setattr(registry.Format, "files", lambda self, p, t: failing(p, t))
    with pytest.raises(OSError, match="disk full"):
        ps.write(target, force=True)
    assert target.read_text() == "precious"
    assert sorted(os.listdir(tmp_path)) == [target.name]


@pytest.mark.parametrize("name", registry.format_names())
def test_truncated_file_names_the_file(ps, tmp_path, name):
    target = _target(tmp_path, name)
    ps.write(target)
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    with pytest.raises(FormatError, match=str(target.name)):
        ParticleSet.read(target)


@pytest.mark.parametrize("name", registry.format_names())
def test_garbage_file_names_the_file(tmp_path, name):
    target = _target(tmp_path, name)
    target.write_text("this is not a particle set\n1 2 3\n")
    with pytest.raises(FormatError, match=str(target.name)):
        ParticleSet.read(target)


def test_written_files_have_ordinary_permissions(ps, tmp_path):
    target = tmp_path / "set.csv"
    ps.write(target)
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~mask


def test_format_resolution():
    assert registry.resolve_format("a.XYZ").name == "extxyz"
    assert registry.resolve_format("a.data").name == "lammps-sph"
    with pytest.raises(InputError, match="cannot tell the format of 'a.bin'"):
        registry.resolve_format("a.bin")
    with pytest.raises(InputError, match="unknown format 'pdb'"):
        registry.resolve_format("a.csv", "pdb")


def test_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such file"):
        registry.read(tmp_path / "none.csv")


def test_missing_optional_dependency_names_the_extra(monkeypatch, ps, tmp_path):
    import importlib.util

    from ase_sph.io import _optional

    real = importlib.util.find_spec
    monkeypatch.setattr(_optional.importlib.util, "find_spec",
                        lambda name, *a: None if name == "meshio" else real(name, *a))
    with pytest.raises(ImportError, match=r'pip install "ase_sph\[vtk\]"'):
        ps.write(tmp_path / "x.vtu")


def test_csv_has_a_readable_header(ps, tmp_path):
    target = tmp_path / "s.csv"
    ps.write(target)
    lines = target.read_text().splitlines()
    assert lines[0].startswith("# ase_sph particle set {")
    assert "units" in lines[1]
    # The required columns first, then the lattice keys fill() keeps.
    assert lines[2] == "x,y,z,mass,h,rho,volume,site,cell_i,cell_j,cell_k"
    assert len(lines) == 3 + len(ps)
