"""Extended XYZ at full float64 precision, readable by ``ase.io.read``.

ASE's own extxyz writer prints every per-particle value with ``%16.8f``:
eight decimal places, so a millimetre net in metres keeps only five
significant digits of its positions and a microgram mass only three. That
is enough to turn the shells at exactly 2h into coin tosses. This writer
produces the same format with 17 significant digits, so that
``ase.io.read`` gives back every bit. The columns are those of the Atoms
adapter (:mod:`ase_sph.io.atoms`).
"""

from __future__ import annotations

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ._text import FLOAT, write_rows
from .atoms import ASE_FLOAT_FORMAT, array_key, from_atoms

__all__ = ["DIGITS_KEY", "files", "read", "read_with_ase", "write_extxyz", "write_extxyz_stream"]

#: Header key saying the file was written at full precision (by ase_sph).
DIGITS_KEY = "sph_digits"

_INT = "%d"


def _properties(ps: ParticleSet) -> list[tuple[str, str, int, np.ndarray]]:
    """(extxyz name, type letter, width, (n, width) values) of every column."""
    found = []
    for name, array in ps.columns.items():
        key = {"positions": "pos", "masses": "masses"}.get(name, array_key(name))
        values = np.asarray(array).reshape(len(ps), -1)
        # Booleans as integers: sph_columns gives them their dtype back.
        letter = "R" if values.dtype.kind == "f" else "I"
        found.append((key, letter, values.shape[1], values))
    return found


def _header(ps: ParticleSet, properties) -> str:
    from ase.io.extxyz import key_val_dict_to_str

    # metadata(), not to_atoms().info: that would copy every array to read a dict.
    info = ps.metadata()
    info.pop("sph_cell", None)  # Lattice and pbc carry it
    info[DIGITS_KEY] = 17
    if ps.periodic:
        info["Lattice"] = " ".join(FLOAT % x for x in np.asarray(ps.cell).reshape(-1))
    info["Properties"] = "species:S:1:" + ":".join(f"{k}:{t}:{w}" for k, t, w, _ in properties)
    info["pbc"] = np.array([ps.periodic] * 3)
    return key_val_dict_to_str(info)


def write_extxyz_stream(handle, ps: ParticleSet) -> None:
    """Write ``ps`` to an open text file in extended XYZ."""
    properties = _properties(ps)
    handle.write(f"{len(ps)}\n{_header(ps, properties)}\n")
    fields = []
    for _, letter, width, values in properties:
        fields += [FLOAT if letter == "R" else _INT] * width
    # One float64 table: integers up to 2**53 print exactly through %d.
    table = np.column_stack([values.astype(np.float64) for *_, values in properties])
    write_rows(handle, table, "X " + " ".join(fields) + "\n")


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``."""

    def write(temporary: str) -> None:
        with open(temporary, "w", encoding="ascii") as handle:
            write_extxyz_stream(handle, ps)

    return {target: write}


def read_with_ase(path, format: str | None = None) -> ParticleSet:
    """Read a set that ``ase.io.read`` can read (an Atoms made by ``to_atoms()``).

    An extxyz file written by ASE's own writer (``%16.8f``) gets back the
    full-precision value of each uniform column whose every entry equals it
    as printed; nothing else is replaced.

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
    # ASE's own extxyz writer rounds; ours (DIGITS_KEY) does not.
    rounded = format == "extxyz" and DIGITS_KEY not in atoms.info
    try:
        return from_atoms(atoms, rounded_by=ASE_FLOAT_FORMAT if rounded else None)
    except ValueError as exc:
        raise FormatError(f"{str(path)!r}: {exc}") from None


def read(path) -> ParticleSet:
    """Read an extxyz particle set (ours or ASE's)."""
    return read_with_ase(path, "extxyz")


def write_extxyz(path, ps: ParticleSet, *, force: bool = False) -> None:
    """Deprecated: use ``ase_sph.io.write(path, ps, format="extxyz")``."""
    import warnings

    from .registry import write

    warnings.warn("write_extxyz(path, ps) is deprecated; use ase_sph.io.write(path, ps)",
                  DeprecationWarning, stacklevel=2)
    write(path, ps, format="extxyz", force=force)
