"""Read and write functions that ASE calls for ase_sph's formats.

``ase.io.write(path, atoms, format="sph-vtu")`` takes an ``Atoms`` made by
:meth:`ase_sph.ParticleSet.to_atoms`; ``ase.io.read`` gives one back.
Writes are atomic and, as ASE expects, replace an existing file.
"""

from __future__ import annotations

from ase import Atoms

from ..particles import ParticleSet
from .registry import read as _read
from .registry import write as _write


def _writer(name: str):
    def write(filename, atoms: Atoms, **kwargs) -> None:
        if isinstance(atoms, (list, tuple)):
            atoms = atoms[-1]
        _write(filename, ParticleSet.from_atoms(atoms), format=name, force=True)

    write.__name__ = f"write_{name.replace('-', '_')}"
    return write


def _reader(name: str):
    def read(filename, **kwargs) -> Atoms:
        return _read(filename, format=name).to_atoms()

    read.__name__ = f"read_{name.replace('-', '_')}"
    return read


write_lammps_sph = _writer("lammps-sph")
read_lammps_sph = _reader("lammps-sph")
write_sph_vtu = _writer("sph-vtu")
read_sph_vtu = _reader("sph-vtu")
write_sph_h5part = _writer("sph-h5part")
read_sph_h5part = _reader("sph-h5part")
write_sph_csv = _writer("sph-csv")
read_sph_csv = _reader("sph-csv")
write_swift_ic = _writer("swift-ic")
read_swift_ic = _reader("swift-ic")
write_phantom = _writer("phantom")
read_phantom = _reader("phantom")
write_pysph_hdf5 = _writer("pysph-hdf5")
read_pysph_hdf5 = _reader("pysph-hdf5")
