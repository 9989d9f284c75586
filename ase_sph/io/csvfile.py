"""Comma-separated columns with a commented header.

Layout::

    # ase_sph particle set {json metadata}
    # units: any consistent system; x: length (position) ...
    x,y,z,mass,h,rho,volume,...
    ...one row per particle, 17 significant digits...

Every column of the set is written, under the flat names of
:mod:`ase_sph.schema` (``x``, ``y``, ``z`` for positions, ``vx`` ... for
velocity, ``name_0`` ... for a user's vector column).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ..schema import column_spec, flat_names
from ._columns import (COUNT_KEY, build_set, check_count, checked_metadata, column_layout,
                       file_metadata, flatten, unflatten)
from ._text import FLOAT, ends_with_newline, metadata_from_json, metadata_to_json, write_rows

__all__ = ["files", "read"]

_MAGIC = "# ase_sph particle set "


def _units_line(ps: ParticleSet) -> str:
    parts = []
    for name, array in ps.columns.items():
        spec = column_spec(name, np.asarray(array))
        width = 1 if np.ndim(array) == 1 else np.shape(array)[1]
        parts.append(f"{'/'.join(flat_names(name, width))}: {spec.unit}")
    return "# units: any consistent system; " + "; ".join(parts) + "\n"


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``.

    The metadata line holds ``sph_count``, so that a file cut short at a
    line boundary is refused on reading; an empty set is a header without rows.
    """

    def write(temporary: str) -> None:
        flat = flatten(ps)
        with open(temporary, "w", encoding="ascii") as handle:
            # metadata_to_json escapes every non-ASCII character and newline.
            handle.write(_MAGIC + metadata_to_json(file_metadata(ps)) + "\n")
            handle.write(_units_line(ps))
            handle.write(",".join(flat) + "\n")
            write_rows(handle, list(flat.values()), ",".join([FLOAT] * len(flat)) + "\n")

    return {target: write}


def _read_header(path, name: str) -> tuple[dict, list[str], int]:
    """The metadata (checked), the column names and the number of lines before the rows."""
    metadata: dict = {}
    header_lines = 0
    # errors="replace": a binary file shows up as a bad header, not a UnicodeDecodeError.
    with open(path, encoding="ascii", errors="replace") as handle:
        for line in handle:
            header_lines += 1
            if line.startswith(_MAGIC):
                metadata = checked_metadata(metadata_from_json(line[len(_MAGIC):], name), name)
            elif not line.startswith("#"):
                return metadata, _column_names(line, name), header_lines
    raise FormatError(f"{name!r}: no column header; not an ase_sph csv file")


def _column_names(line: str, name: str) -> list[str]:
    header = line.strip().split(",")
    repeated = sorted({column for column in header if header.count(column) > 1})
    if repeated:
        raise FormatError(f"{name!r}: the column header names {repeated} more than once")
    return header


def _read_table(path, name: str, header: list[str], skip: int, metadata: dict) -> np.ndarray:
    """The (n, len(header)) float64 rows after the header."""
    with warnings.catch_warnings():
        # An empty set has no rows; sph_count tells it from a truncated file.
        warnings.filterwarnings("ignore", message="loadtxt: input contained no data")
        try:
            table = np.loadtxt(path, delimiter=",", skiprows=skip, ndmin=2, dtype=np.float64)
        except ValueError as exc:  # also UnicodeDecodeError, for binary rows
            raise FormatError(f"{name!r}: malformed row ({exc})") from None
    if table.size == 0:
        table = np.empty((0, len(header)))
        if COUNT_KEY not in metadata:
            # Without a count, no rows means a file cut short after its header.
            raise FormatError(f"{name!r}: no rows, and no {COUNT_KEY} that says the set is empty")
    if table.shape[1] != len(header):
        raise FormatError(f"{name!r}: expected {len(header)} columns (as the header "
                          f"{','.join(header)[:80]!r}), got {table.shape[1]}")
    return table


def read(path) -> ParticleSet:
    """Read a set written by :func:`files` (or a csv with the same header).

    Raises
    ------
    FormatError
        If the file is not such a csv, is truncated (its row count differs
        from ``sph_count``, or its last line is cut), holds a malformed or
        non-finite value, or its metadata is malformed; names the file.
    """
    name = str(path)
    metadata, header, skip = _read_header(path, name)
    if COUNT_KEY in metadata and not ends_with_newline(path):
        # A cut inside the last row's last number would still parse.
        raise FormatError(f"{name!r}: the last row does not end with a newline; "
                          "the file is truncated")
    layout = column_layout(metadata, name)
    table = _read_table(path, name, header, skip, metadata)
    check_count(metadata, len(table), name)
    flat = {column: table[:, k] for k, column in enumerate(header)}
    return build_set(unflatten(flat, layout, name), metadata, name)
