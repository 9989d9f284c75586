"""Comma-separated columns, one header row, as ``pandas.read_csv`` and ``sarracen.read_csv`` read them.

Layout::

    x,y,z,mass,h,rho,volume,...,sph_metadata:BASE64-JSON
    ...one row per particle, 17 significant digits...

The first line is the header row (no comment lines, which ``pandas.read_csv``
with its default arguments would take for rows); every column of the set is
written under the flat names of :mod:`ase_sph.particles.schema` (``x``, ``y``, ``z``
for positions, ``vx`` ... for velocity, ``name_0`` ... for a user's vector
column), which are also the names sarracen looks for (``x``, ``y``, ``z``,
``h``, ``mass``, ``rho``). The last header field names one more column,
``sph_metadata:`` followed by the set's metadata (provenance, dtypes, the
particle count, the units of every column) as base64 of JSON, so that it is
one field without commas or quotes. The rows have no value for it:
``pandas.read_csv`` and ``sarracen.read_csv`` give an empty (NaN) column,
and the header holds the metadata even for an empty set.

Files written by ase_sph 0.2 and before (``# ase_sph particle set {json}``
and ``# units:`` comment lines before the header) are read too.
"""

from __future__ import annotations

import base64
import binascii
import warnings

import numpy as np

from ..particles.metadata import CSV_FIELD, UNITS_KEY
from ..errors import FormatError
from ..particles import ParticleSet
from ..particles.schema import column_spec, flat_names
from ._columns import (COUNT_KEY, build_set, check_count, checked_metadata, column_layout,
                       file_metadata, flatten, unflatten)
from ._text import FLOAT, ends_with_newline, metadata_from_json, metadata_to_json, write_rows

__all__ = ["METADATA_FIELD", "files", "read"]

#: The last header field: this prefix, then base64 of the metadata's JSON.
METADATA_FIELD = CSV_FIELD
#: The first line of files written by ase_sph 0.2 and before.
_MAGIC = "# ase_sph particle set "


def _units(ps: ParticleSet) -> dict[str, str]:
    units = {}
    for name, array in ps.columns.items():
        spec = column_spec(name, np.asarray(array))
        width = 1 if np.ndim(array) == 1 else np.shape(array)[1]
        units.update(dict.fromkeys(flat_names(name, width), spec.unit))
    return units


def metadata_field(metadata: dict) -> str:
    """The header field that carries ``metadata``: :data:`METADATA_FIELD` and base64 JSON."""
    text = metadata_to_json(metadata)  # ASCII: json.dumps escapes the rest
    return METADATA_FIELD + base64.b64encode(text.encode("ascii")).decode("ascii")


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``.

    The metadata holds ``sph_count``, so that a file cut short at a line
    boundary is refused on reading; an empty set is a header without rows.
    """

    def write(temporary: str) -> None:
        flat = flatten(ps)
        metadata = {**file_metadata(ps), UNITS_KEY: _units(ps)}
        with open(temporary, "w", encoding="ascii") as handle:
            handle.write(",".join([*flat, metadata_field(metadata)]) + "\n")
            write_rows(handle, list(flat.values()), ",".join([FLOAT] * len(flat)) + "\n")

    return {target: write}


def _field_metadata(field: str, name: str) -> dict:
    """The metadata of the header's last field (checked)."""
    encoded = field[len(METADATA_FIELD):]
    try:
        text = base64.b64decode(encoded, validate=True).decode("ascii")
    except (binascii.Error, UnicodeDecodeError):
        raise FormatError(f"{name!r}: its {METADATA_FIELD} header field is not base64 "
                          "JSON") from None
    return checked_metadata(metadata_from_json(text, name), name)


def _read_header(path, name: str) -> tuple[dict, list[str], int]:
    """The metadata (checked), the column names and the number of lines before the rows."""
    metadata: dict = {}
    commented = False
    header_lines = 0
    # errors="replace": a binary file shows up as a bad header, not a UnicodeDecodeError.
    with open(path, encoding="ascii", errors="replace") as handle:
        for line in handle:
            header_lines += 1
            if line.startswith(_MAGIC):  # written by ase_sph 0.2 or before
                metadata = checked_metadata(metadata_from_json(line[len(_MAGIC):], name), name)
                commented = True
            elif not line.startswith("#"):
                header = _column_names(line, name)
                if header and header[-1].startswith(METADATA_FIELD):
                    if commented:
                        raise FormatError(f"{name!r}: holds metadata twice (a comment line "
                                          f"and a {METADATA_FIELD} header field)")
                    metadata = _field_metadata(header.pop(), name)
                return metadata, header, header_lines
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
