"""The registry of particle-set formats, and ``read`` / ``write`` by name.

=============== ============== ======== =============================================
name            extensions     extra    what
=============== ============== ======== =============================================
extxyz          .extxyz .xyz            extended XYZ at full precision (ase.io reads it)
lammps-sph      .lmp .data     (lammps) LAMMPS data file for atom_style sph + input .in
sph-vtu         .vtu           vtk      VTK XML points for ParaView (meshio)
sph-h5part      .h5part        hdf5     H5Part / HDF5 for ParaView (h5py)
sph-csv         .csv                    comma-separated columns with a commented header
=============== ============== ======== =============================================

Every write is atomic (temporary files, then renames) and refuses to replace
an existing file unless ``force=True``.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..particles import ParticleSet
from .atomic import atomic_write_files

__all__ = ["FORMATS", "Format", "format_names", "read", "resolve_format", "write"]


@dataclass(frozen=True)
class Format:
    """A particle-set format: the module that writes and reads it."""

    name: str
    module: str
    extensions: tuple[str, ...]
    description: str

    def _module(self):
        return importlib.import_module(f"ase_sph.io.{self.module}")

    def files(self, ps: ParticleSet, target: Path):
        return self._module().files(ps, target)

    def read(self, path) -> ParticleSet:
        return self._module().read(path)


FORMATS: dict[str, Format] = {
    f.name: f
    for f in (
        Format("extxyz", "extxyz", ("extxyz", "xyz"), "extended XYZ, full precision"),
        Format("lammps-sph", "lammps", ("lmp", "data"), "LAMMPS data file, atom_style sph"),
        Format("sph-vtu", "vtu", ("vtu",), "VTK XML unstructured grid for ParaView"),
        Format("sph-h5part", "h5part", ("h5part",), "H5Part / HDF5 for ParaView"),
        Format("sph-csv", "csvfile", ("csv",), "comma-separated columns"),
    )
}


def format_names() -> tuple[str, ...]:
    return tuple(FORMATS)


def resolve_format(path: str | os.PathLike, format: str | None = None) -> Format:
    """The format named, or the one the file's extension names.

    Raises
    ------
    InputError
        For an unknown name, or an extension that names no format.
    """
    if format is not None:
        if format not in FORMATS:
            raise InputError(f"unknown format {format!r}; known formats: {', '.join(FORMATS)}")
        return FORMATS[format]
    suffix = Path(path).suffix.lower().lstrip(".")
    for fmt in FORMATS.values():
        if suffix in fmt.extensions:
            return fmt
    raise InputError(
        f"cannot tell the format of {str(path)!r} from its extension; pass format= "
        f"(one of {', '.join(FORMATS)})"
    )


def write(ps: ParticleSet, path: str | os.PathLike, *, format: str | None = None,
          force: bool = False) -> list[Path]:
    """Write a particle set atomically; return the files written."""
    fmt = resolve_format(path, format)
    return atomic_write_files(fmt.files(ps, Path(path)), force=force)


def read(path: str | os.PathLike, *, format: str | None = None) -> ParticleSet:
    """Read a particle set.

    Raises
    ------
    FormatError
        If the file is malformed, truncated or not a particle set (names the file).
    InputError
        If the format cannot be told.
    OSError
        If the file cannot be opened.
    """
    fmt = resolve_format(path, format)
    if not Path(path).exists():
        raise FileNotFoundError(f"cannot read {str(path)!r}: no such file")
    return fmt.read(path)
