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

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ..schema import column_spec, flat_names
from ._columns import column_layout, flatten, unflatten
from ._text import FLOAT, metadata_from_json, metadata_to_json, write_rows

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
    def write(temporary: str) -> None:
        flat = flatten(ps)
        table = np.column_stack([np.asarray(a, dtype=np.float64) for a in flat.values()])
        with open(temporary, "w", encoding="ascii") as handle:
            handle.write(_MAGIC + metadata_to_json(ps.metadata()) + "\n")
            handle.write(_units_line(ps))
            handle.write(",".join(flat) + "\n")
            write_rows(handle, table, ",".join([FLOAT] * len(flat)) + "\n")

    return {target: write}


def read(path) -> ParticleSet:
    name = str(path)
    metadata: dict = {}
    header_lines = 0
    header: list[str] | None = None
    with open(path, encoding="ascii", errors="replace") as handle:
        for line in handle:
            header_lines += 1
            if line.startswith(_MAGIC):
                metadata = metadata_from_json(line[len(_MAGIC):], name)
            elif not line.startswith("#"):
                header = line.strip().split(",")
                break
    if header is None:
        raise FormatError(f"{name!r}: no column header; not an ase_sph csv file")
    layout = column_layout(metadata, name)
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=header_lines, ndmin=2)
    except ValueError as exc:
        raise FormatError(f"{name!r}: malformed row ({exc})") from None
    if table.shape[0] == 0 or table.shape[1] != len(header):
        raise FormatError(f"{name!r}: expected {len(header)} columns (as the header "
                          f"{','.join(header)[:80]!r}) and at least one row, got shape {table.shape}")
    flat = {column: table[:, k] for k, column in enumerate(header)}
    return ParticleSet.from_metadata(unflatten(flat, layout, name), metadata, path=name)
