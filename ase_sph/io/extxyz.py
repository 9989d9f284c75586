"""Extended XYZ at full float64 precision, readable by ``ase.io.read``.

ASE's own extxyz writer prints every per-particle value with ``%16.8f``:
eight decimal places, so a millimetre net in metres keeps only five
significant digits of its positions and a microgram mass only three. That
is enough to turn the shells at exactly 2h into coin tosses. This writer
produces the same format with 17 significant digits, so that
``ase.io.read`` gives back every bit.
"""

from __future__ import annotations

import numpy as np

from ..particles import ParticleSet
from ._text import FLOAT, FormatError, write_rows

__all__ = ["files", "read", "read_with_ase", "write_extxyz", "write_extxyz_stream"]

_COLUMNS = (("pos", 3), ("masses", 1), ("sph_h", 1), ("sph_rho", 1), ("sph_volume", 1))


def _header(ps: ParticleSet) -> str:
    from ase.io.extxyz import key_val_dict_to_str

    # metadata(), not to_atoms().info: that would copy every array to read a dict.
    info = ps.metadata()
    info.pop("sph_cell", None)  # Lattice and pbc carry it
    if ps.periodic:
        info["Lattice"] = " ".join(FLOAT % x for x in np.asarray(ps.cell).reshape(-1))
    info["Properties"] = "species:S:1:" + ":".join(f"{n}:R:{w}" for n, w in _COLUMNS)
    info["pbc"] = np.array([ps.periodic] * 3)
    return key_val_dict_to_str(info)


def write_extxyz_stream(handle, ps: ParticleSet) -> None:
    """Write ``ps`` to an open text file in extended XYZ."""
    handle.write(f"{len(ps)}\n{_header(ps)}\n")
    columns = [ps.positions, ps.masses, ps.h, ps.density, ps.volumes]
    table = np.column_stack([np.asarray(c, dtype=np.float64).reshape(len(ps), -1) for c in columns])
    write_rows(handle, table, "X " + " ".join([FLOAT] * table.shape[1]) + "\n")


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``."""

    def write(temporary: str) -> None:
        with open(temporary, "w", encoding="ascii") as handle:
            write_extxyz_stream(handle, ps)

    return {target: write}


def read_with_ase(path, format: str | None = None) -> ParticleSet:
    """Read a set that ``ase.io.read`` can read (an Atoms made by ``to_atoms()``).

    Raises
    ------
    FormatError
        If ASE cannot read the file or it holds no particle set; names the file.
    """
    import ase.io

    try:
        atoms = ase.io.read(path, format=format)
    except Exception as exc:  # ASE raises many types for malformed files
        as_format = "" if format is None else f" as {format}"
        raise FormatError(f"cannot read {str(path)!r}{as_format}: {exc}") from None
    if isinstance(atoms, list):
        atoms = atoms[-1]
    try:
        return ParticleSet.from_atoms(atoms)
    except ValueError as exc:
        raise FormatError(f"{str(path)!r}: {exc}") from None


def read(path) -> ParticleSet:
    """Read an extxyz particle set (ours or ASE's)."""
    return read_with_ase(path, "extxyz")


def write_extxyz(path, ps: ParticleSet, *, force: bool = False) -> None:
    """Write ``ps`` atomically to ``path`` as full-precision extended XYZ.

    Raises
    ------
    FileExistsInputError
        If ``path`` exists and ``force`` is false.
    """
    from .atomic import atomic_write_files

    atomic_write_files(files(ps, path), force=force)
