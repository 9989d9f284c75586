"""Extended XYZ at full float64 precision, readable by ``ase.io.read``.

ASE's own extxyz writer prints every per-particle value with ``%16.8f``:
eight decimal places, so a millimetre net in metres keeps only five
significant digits of its positions and a microgram mass only three. That
is enough to turn the shells at exactly 2h into coin tosses. This writer
produces the same format with 17 significant digits, so that
``ase.io.read`` gives back every bit.
"""

from __future__ import annotations

import os

import numpy as np
from ase.io.extxyz import key_val_dict_to_str

from ..particles import ParticleSet
from .atomic import atomic_write

__all__ = ["write_extxyz"]

_COLUMNS = (
    ("pos", 3),
    ("masses", 1),
    ("sph_h", 1),
    ("sph_rho", 1),
    ("sph_volume", 1),
)
_ROWS_PER_CHUNK = 100_000
_FLOAT = "%.17g"


def _header(ps: ParticleSet) -> str:
    atoms = ps.to_atoms()
    info = dict(atoms.info)
    properties = "species:S:1:" + ":".join(f"{name}:R:{width}" for name, width in _COLUMNS)
    if ps.periodic:
        cell = np.asarray(ps.cell)
        info["Lattice"] = " ".join(_FLOAT % x for x in cell.reshape(-1))
    info["Properties"] = properties
    info["pbc"] = np.array([ps.periodic] * 3)
    return key_val_dict_to_str(info)


def _table(ps: ParticleSet) -> np.ndarray:
    columns = [ps.positions, ps.masses, ps.h, ps.density, ps.volumes]
    return np.column_stack([np.asarray(c, dtype=np.float64).reshape(len(ps), -1) for c in columns])


def write_extxyz_stream(handle, ps: ParticleSet) -> None:
    """Write ``ps`` to an open text file in extended XYZ."""
    handle.write(f"{len(ps)}\n{_header(ps)}\n")
    table = _table(ps)
    row = "X " + " ".join([_FLOAT] * table.shape[1]) + "\n"
    # One %-format per chunk of rows: the loop runs over chunks, not particles.
    for start in range(0, len(table), _ROWS_PER_CHUNK):
        block = table[start : start + _ROWS_PER_CHUNK]
        handle.write((row * len(block)) % tuple(block.ravel().tolist()))


def write_extxyz(path: str | os.PathLike, ps: ParticleSet, *, force: bool = False) -> None:
    """Write ``ps`` atomically to ``path`` as full-precision extended XYZ.

    Raises
    ------
    FileExistsInputError
        If ``path`` exists and ``force`` is false.
    """

    def write(temporary: str) -> None:
        with open(temporary, "w", encoding="ascii") as handle:
            write_extxyz_stream(handle, ps)

    atomic_write(path, write, force=force)
