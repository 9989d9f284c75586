import base64
import json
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

NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py", "swift-ic": "h5py", "phantom": "sarracen",
         "pysph-hdf5": "h5py"}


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

    from ase_sph import extras as _optional

    real = importlib.util.find_spec
    monkeypatch.setattr(_optional.importlib.util, "find_spec",
                        lambda name, *a: None if name == "meshio" else real(name, *a))
    with pytest.raises(ImportError, match=r'pip install "ase_sph\[vtk\]"'):
        ps.write(tmp_path / "x.vtu")


def test_csv_has_a_readable_header(ps, tmp_path):
    target = tmp_path / "s.csv"
    ps.write(target)
    lines = target.read_text().splitlines()
    fields = lines[0].split(",")
    # The required columns first, then the lattice keys fill() keeps, then the metadata.
    assert fields[:-1] == "x,y,z,mass,h,rho,volume,site,cell_i,cell_j,cell_k".split(",")
    assert fields[-1].startswith("sph_metadata:")
    metadata = json.loads(base64.b64decode(fields[-1][len("sph_metadata:"):]))
    assert metadata["sph_count"] == len(ps)
    assert metadata["sph_units"]["x"] == "length" and metadata["sph_units"]["rho"] == "mass/length^3"
    assert len(lines) == 1 + len(ps)
    assert all(line.count(",") == 10 for line in lines[1:])


def _edited(ps, column):
    values = np.array(ps.columns[column], dtype=float)
    values[3] *= 1.0009  # 0.09 %: what the old 5e-9 rule silently replaced
    return ps.with_columns(**{column: values})


@pytest.mark.parametrize("column", ["masses", "h", "volume"])
@pytest.mark.parametrize("name", registry.format_names())
def test_an_edited_column_survives_every_format(ps, tmp_path, name, column):
    edited = _edited(ps, column)
    target = _target(tmp_path, name)
    if name == "lammps-sph" and column == "masses":
        # LAMMPS's volume is mass / rho by definition: edit them together.
        edited = edited.with_columns(volume=edited.masses / edited.density)
    if name == "phantom" and column == "masses":
        # A dump holds one mass per particle type: refused, not written short.
        with pytest.raises(InputError, match="one mass per particle type"):
            edited.write(target)
        assert not target.exists()
        return
    if name == "lammps-sph" and column == "volume":
        # A data file holds no volume: refused, not written short.
        with pytest.raises(InputError, match="holds no volume"):
            edited.write(target)
        assert not target.exists()
        return
    edited.write(target)
    back = ParticleSet.read(target)
    np.testing.assert_array_equal(back.columns[column], edited.columns[column])
    assert back.columns[column][3] != ps.columns[column][3]


@pytest.mark.parametrize("column", ["masses", "h", "volume"])
def test_an_edited_column_survives_the_atoms_adapter(ps, column):
    edited = _edited(ps, column)
    back = ParticleSet.from_atoms(edited.to_atoms())
    np.testing.assert_array_equal(back.columns[column], edited.columns[column])
    # Editing the Atoms itself, with the uniform values still in info, counts too.
    atoms = ps.to_atoms()
    if column == "masses":
        atoms.set_masses(np.asarray(edited.masses))
    else:
        atoms.arrays[f"sph_{column}"][:] = edited.columns[column]
    np.testing.assert_array_equal(ParticleSet.from_atoms(atoms).columns[column],
                                  edited.columns[column])


def test_a_hand_edited_csv_row_is_kept(ps, tmp_path):
    target = tmp_path / "set.csv"
    ps.write(target)
    lines = target.read_text().splitlines()
    fields = lines[1].split(",")
    fields[3] = repr(float(fields[3]) * 1.0009)  # the mass of the first particle
    lines[1] = ",".join(fields)
    target.write_text("\n".join(lines) + "\n")
    back = ParticleSet.read(target)
    assert back.masses[0] == pytest.approx(ps.masses[0] * 1.0009, rel=1e-15)
    np.testing.assert_array_equal(back.masses[1:], ps.masses[1:])


@pytest.mark.parametrize("name", registry.format_names())
def test_optional_and_user_columns_round_trip(ps, tmp_path, name):
    n = len(ps)
    rich = ps.with_columns(
        type=np.arange(n) % 3, ids=np.arange(10, 10 + n), velocity=np.outer(np.arange(n), [1, -2, 0.5]),
        internal_energy=np.linspace(1.0, 2.0, n), tracer=np.arange(n) * 0.25,
        flag=np.arange(n) % 2 == 0,
    )
    target = _target(tmp_path, name)
    if name == "lammps-sph":
        with pytest.raises(InputError, match=r"cannot hold the columns \['velocity', 'internal_energy', 'tracer', 'flag'\]"):
            rich.write(target)
        rich = rich.without_columns("velocity", "internal_energy", "tracer", "flag")
    rich.write(target)
    _assert_same(rich, ParticleSet.read(target))


def test_ase_extxyz_restores_only_columns_it_rounded(ps, tmp_path):
    import ase.io

    edited = _edited(ps, "masses")
    path = tmp_path / "ase.extxyz"
    ase.io.write(path, edited.to_atoms(), format="extxyz")
    back = registry.read(path)
    # ASE printed the masses with 8 decimals; the edited set has no uniform mass to restore.
    np.testing.assert_allclose(back.masses, edited.masses, rtol=0, atol=5.1e-9)
    assert back.masses.strides != (0,)
    # h is uniform and every entry equals it as printed: restored exactly.
    np.testing.assert_array_equal(back.h, ps.h)
