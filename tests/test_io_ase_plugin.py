"""ase_sph's formats through ASE's ase.ioformats entry point."""

import subprocess
import sys
from importlib.metadata import EntryPoint

import ase.io
import numpy as np
import pytest
from ase.io.formats import define_external_io_format, ioformats

from conftest import optional
from ase_sph import Sphere, fill, net
from ase_sph.particles import ParticleSet

# ASE finds the formats through the installed package's entry points: CI runs these on the wheel.
pytestmark = pytest.mark.packaging

PLUGIN = ["lammps-sph", "sph-vtu", "sph-h5part", "sph-csv", "swift-ic", "phantom", "pysph-hdf5"]
NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py", "swift-ic": "h5py", "phantom": "sarracen",
         "pysph-hdf5": "h5py"}


@pytest.fixture
def atoms():
    return fill(Sphere([0, 0, 0], 3.0), net("hcp", spacing=1.0), density=1000.0).to_atoms()


@pytest.mark.parametrize("name", PLUGIN)
def test_installed_package_registers_the_formats(name):
    fmt = ioformats[name]
    assert fmt.module_name == "ase_sph.io.ase_plugin"
    assert fmt.can_write and fmt.can_read


@pytest.mark.parametrize("name", PLUGIN)
def test_ase_io_round_trip(atoms, tmp_path, name):
    if name in NEEDS:
        optional(NEEDS[name])
    path = tmp_path / f"set.{name}"
    ase.io.write(path, atoms, format=name)
    back = ase.io.read(path, format=name)
    np.testing.assert_array_equal(back.positions, atoms.positions)
    np.testing.assert_array_equal(back.get_masses(), atoms.get_masses())
    np.testing.assert_array_equal(back.arrays["sph_h"], atoms.arrays["sph_h"])


def test_extensions_ase_owns_are_not_claimed():
    # ASE's own vtu and runner data formats keep their extensions.
    from ase.io.formats import extension2format

    assert extension2format["vtu"].name == "vtu"
    # .data is runnerdata's in newer ASE; we never claim it either way.
    assert "data" not in extension2format or extension2format["data"].name != "lammps-sph"
    assert extension2format["h5part"].name == "sph-h5part"


def test_entry_point_definition_as_ase_does_it():
    # The way ASE's test_external_io_formats defines a format from an entry point.
    entry = EntryPoint(name="sph-csv-copy", value="ase_sph.io.ase_formats:sph_csv", group="ase.ioformats")
    try:
        define_external_io_format(entry)
        fmt = ioformats["sph-csv-copy"]
        assert fmt.description.endswith("(ase_sph)")
        assert fmt.module_name == "ase_sph.io.ase_plugin"
        with pytest.raises(ValueError, match="already defined"):
            define_external_io_format(entry)
    finally:
        ioformats.pop("sph-csv-copy", None)


def test_entry_point_module_is_import_light():
    code = (
        "import sys, ase.io; "
        "heavy = [m for m in ('ase_sph.particles', 'ase_sph.lattice.nets', 'spglib', 'meshio', 'h5py', 'lammps') if m in sys.modules]; "
        "print(','.join(heavy)); "
        "assert 'sph-csv' in ase.io.formats.ioformats"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "", result.stdout


def test_particle_set_write_picks_the_format_by_extension(atoms, tmp_path):
    ps = ParticleSet.from_atoms(atoms)
    ps.write(tmp_path / "a.csv")
    ps.write(tmp_path / "a.lmp")
    assert (tmp_path / "a.in").exists()
    assert ParticleSet.read(tmp_path / "a.lmp").n == ps.n


def test_ase_info_lists_modes_and_whole_extensions():
    # ASE's own listing: read/write flags found, extensions not split into letters.
    result = subprocess.run([sys.executable, "-m", "ase", "info", "--formats"],
                            capture_output=True, text=True, timeout=120)
    lines = {line.split()[0]: line for line in result.stdout.splitlines() if "(ase_sph)" in line}
    assert "[rw/single, ext=lmp]" in lines["lammps-sph"]
    assert "[rw/single, ext=h5part]" in lines["sph-h5part"]
    assert all("rw/single" in line for line in lines.values())
