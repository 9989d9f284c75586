"""Extended XYZ at full float64 precision, readable by ``ase.io.read``.

ASE's own extxyz writer prints every per-particle value with ``%16.8f``:
eight decimal places, so a millimetre net in metres keeps only five
significant digits of its positions and a microgram mass only three. That
is enough to turn the shells at exactly 2h into coin tosses. This writer
produces the same format with 17 significant digits, so that
``ase.io.read`` gives back every bit. The columns are those of the Atoms
adapter (:mod:`ase_sph.particles.atoms`).
"""

from __future__ import annotations

import os

import base64
import json
from typing import Any, Mapping

import numpy as np

from ..particles.metadata import CELL_KEY, COLUMNS_KEY, DIGITS_KEY, PROBE_KEY
from ..errors import FormatError
from ..particles import ParticleSet
from ..particles.metadata import decode_json
from ._columns import check_count, checked_metadata, column_layout
from ._text import FLOAT, ends_with_newline, write_rows
from ..particles.metadata import array_key, atoms_key

__all__ = ["DIGITS_KEY", "files", "read", "read_with_ase", "write_extxyz", "write_extxyz_stream"]

#: How ASE's own extxyz writer prints every float of a per-particle array.
ASE_FLOAT_FORMAT = "%16.8f"

_INT = "%d"
# The prefix ase_sph.particles.metadata.decode_json reads.
_BASE64 = "base64:"


def _properties(ps: ParticleSet) -> list[tuple[str, str, int, np.ndarray]]:
    """(extxyz name, type letter, width, (n, width) values) of every column."""
    found = []
    for name, array in ps.columns.items():
        if name == "numbers":
            continue  # the species column carries it
        key = {"positions": "pos", "masses": "masses"}.get(name, array_key(name))
        array = np.asarray(array)
        # The width from the shape, not reshape(n, -1): that fails for n = 0.
        width = 1 if array.ndim == 1 else int(np.prod(array.shape[1:]))
        values = array.reshape(len(ps), width)
        # Booleans as integers: sph_columns gives them their dtype back.
        letter = "R" if values.dtype.kind == "f" else "I"
        found.append((key, letter, width, values))
    return found


def _ase_reads_back(key: str, text: str) -> bool:
    """True when ASE's header parser gives ``text`` back as the same string.

    A key follows, because a value can swallow the next pair (one that
    ends with ``=``, as base64 padding does).
    """
    from ase.io.extxyz import key_val_dict_to_str, key_val_str_to_dict

    if not text.isascii() or not text.isprintable():
        return False  # the file is ASCII, the header one line
    probe = {key: text, PROBE_KEY: 1}
    back = key_val_str_to_dict(key_val_dict_to_str(probe))
    return list(back) == list(probe) and isinstance(back[key], str) and back[key] == text


def header_value(key: str, value: Any) -> Any:
    """A metadata value as the header carries it, so that ASE reads it back unchanged.

    Every string of :meth:`ParticleSet.metadata` is JSON text (see
    :func:`ase_sph.particles.metadata.encode_json`). ASE's writer leaves
    backslashes, newlines and non-ASCII letters as they are; its reader
    drops backslashes, makes ``T`` a boolean and lets a value that ends
    with ``=`` swallow the next key. A text ASE would not give back travels
    as ``base64:`` of its UTF-8, padded with JSON's insignificant trailing
    spaces to a multiple of three bytes so that the base64 needs no ``=``:
    :func:`~ase_sph.particles.metadata.decode_json` reads it as it is, also where
    ``ase.io.read`` and ``ParticleSet.from_atoms`` read the file.

    Raises
    ------
    FormatError
        If a string is not JSON text (a slip of the metadata's maker).
    """
    if not isinstance(value, str) or _ase_reads_back(key, value):
        return value
    text = json.dumps(decode_json(value, f"metadata {key}"), ensure_ascii=False,
                      separators=(",", ":"))
    data = text.encode("utf-8")
    data += b" " * (-len(data) % 3)
    return _BASE64 + base64.b64encode(data).decode("ascii")


def _check_arrays(atoms, metadata: Mapping[str, Any], name: str) -> None:
    """Refuse Atoms that lack an array of a column ``sph_columns`` lists.

    ASE ignores the fields of a row beyond its ``Properties``, so a column
    dropped from that list would otherwise vanish without a word.
    """
    listed = column_layout(metadata, name) if COLUMNS_KEY in metadata else {}
    keys = {column: atoms_key(column) for column in listed if column != "volume"}
    missing = sorted(column for column, key in keys.items() if key not in atoms.arrays)
    if missing:
        raise FormatError(f"{name!r}: lacks the columns {missing} that sph_columns lists")


def _header(ps: ParticleSet, properties) -> str:
    from ase.io.extxyz import key_val_dict_to_str

    # metadata(), not to_atoms().info: that would copy every array to read a dict.
    info = {key: header_value(key, value) for key, value in ps.metadata().items()}
    info.pop(CELL_KEY, None)  # Lattice and pbc carry it
    info[DIGITS_KEY] = 17
    if ps.periodic:
        info["Lattice"] = " ".join(FLOAT % x for x in np.asarray(ps.cell).reshape(-1))
    info["Properties"] = "species:S:1:" + ":".join(f"{k}:{t}:{w}" for k, t, w, _ in properties)
    info["pbc"] = np.array(ps.pbc)
    return key_val_dict_to_str(info)


def _species(ps: ParticleSet) -> np.ndarray | None:
    """The chemical symbol of every particle, from ``numbers``; None for a set of X."""
    from ase.data import chemical_symbols

    numbers = ps.columns.get("numbers")
    return None if numbers is None else np.asarray(chemical_symbols)[np.asarray(numbers)]


def write_extxyz_stream(handle, ps: ParticleSet) -> None:
    """Write ``ps`` to an open text file in extended XYZ (line 1: the particle count)."""
    properties = _properties(ps)
    handle.write(f"{len(ps)}\n{_header(ps, properties)}\n")
    fields = []
    for _, letter, width, values in properties:
        fields += [FLOAT if letter == "R" else _INT] * width
    species = _species(ps)
    # The columns go to one float64 block at a time: integers up to 2**53
    # print exactly through %d.
    write_rows(handle, [values for *_, values in properties], " ".join(fields) + "\n",
               labels="X" if species is None else species)


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``."""

    def write(temporary: str) -> None:
        with open(temporary, "w", encoding="ascii") as handle:
            write_extxyz_stream(handle, ps)

    return {target: write}


def _check_claimed_count(path) -> None:
    """Refuse a first frame that claims more atoms than the file has bytes for.

    ASE reads one line a claimed atom: a 100 kB file claiming 1e12 atoms ran
    for minutes. Each atom needs a line of at least two bytes.
    """
    with open(path, "rb") as handle:
        first = handle.readline(64).strip()
    try:
        claimed = int(first)
    except ValueError:
        return  # not a count: ASE's own error names what is wrong
    size = os.path.getsize(path)
    if claimed < 0 or 2 * claimed > size:
        raise FormatError(f"{str(path)!r} claims {claimed} atoms in its first line but holds "
                          f"{size} bytes, too few for them; the file is truncated or forged")


def _read_atoms(path, format: str | None):
    import ase.io

    if format in ("extxyz", "xyz") or (format is None and
                                       str(path).lower().endswith((".xyz", ".extxyz"))):
        _check_claimed_count(path)
    try:
        atoms = ase.io.read(path, format=format)
    except Exception as exc:  # ASE raises many types for malformed files
        as_format = "" if format is None else f" as {format}"
        raise FormatError(f"cannot read {str(path)!r}{as_format}: "
                          f"{str(exc) or type(exc).__name__}") from None
    return atoms[-1] if isinstance(atoms, list) else atoms


def read_with_ase(path, format: str | None = None) -> ParticleSet:
    """Read a set that ``ase.io.read`` can read (an Atoms made by ``to_atoms()``).

    An extxyz file written by ASE's own writer (``%16.8f``) gets back the
    full-precision value of each uniform column whose every entry equals it
    as printed; nothing else is replaced.

    Raises
    ------
    FormatError
        If ASE cannot read the file, it holds no particle set, lacks a
        column its metadata lists, holds a non-finite value or malformed
        metadata; names the file.
    """
    name = str(path)
    atoms = _read_atoms(path, format)
    metadata = checked_metadata(atoms.info, name)
    check_count(metadata, len(atoms), name)
    _check_arrays(atoms, metadata, name)
    # ASE's own extxyz writer rounds; ours (DIGITS_KEY) does not.
    rounded = format == "extxyz" and DIGITS_KEY not in metadata
    try:
        return ParticleSet.from_atoms(atoms, rounded_by=ASE_FLOAT_FORMAT if rounded else None)
    except ValueError as exc:  # a FormatError names 'Atoms.info', not the file
        raise FormatError(f"{name!r}: {exc}") from exc
    except (TypeError, KeyError) as exc:
        # checked_metadata should have caught these; the cause stays chained.
        raise FormatError(f"{name!r}: malformed metadata ({type(exc).__name__}: {exc})") from exc


def read(path) -> ParticleSet:
    """Read an extxyz particle set (ours or ASE's).

    ASE itself refuses a file with fewer rows than its first line counts;
    a file ase_sph wrote must also end with a newline, so that one cut
    inside its last number is refused too.

    Raises
    ------
    FormatError
        If the file is malformed or truncated; names the file.
    """
    ps = read_with_ase(path, "extxyz")
    if not ends_with_newline(path):
        raise FormatError(f"{str(path)!r}: the last line does not end with a newline; "
                          "the file is truncated")
    return ps


def write_extxyz(path, ps: ParticleSet, *, force: bool = False) -> None:
    """Deprecated: use ``ase_sph.io.write(path, ps, format="extxyz")``."""
    import warnings
    from pathlib import Path

    from ..errors import InputError
    from .atomic import atomic_write_files

    warnings.warn("write_extxyz(path, ps) is deprecated; use ase_sph.io.write(path, ps)",
                  DeprecationWarning, stacklevel=2)
    # What ase_sph.io.write does for this format, without importing the
    # registry that imports this module.
    if not isinstance(ps, ParticleSet):
        raise InputError(f"write needs a ParticleSet, got {type(ps).__name__}")
    atomic_write_files(files(ps, Path(path)), force=force)
