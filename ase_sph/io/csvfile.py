"""Comma-separated columns with a commented header.

Layout::

    # ase_sph particle set {json metadata}
    # units: any consistent system; x, y, z, h: length; mass: mass;
    #        rho: mass/length^3; volume: length^3
    x,y,z,mass,h,rho,volume
    ...one row per particle, 17 significant digits...
"""

from __future__ import annotations

import numpy as np

from ..particles import ParticleSet
from ._text import FLOAT, FormatError, metadata_from_json, metadata_to_json, write_rows

__all__ = ["files", "read"]

COLUMNS = ("x", "y", "z", "mass", "h", "rho", "volume")
_MAGIC = "# ase_sph particle set "


def files(ps: ParticleSet, target):
    def write(temporary: str) -> None:
        table = np.column_stack(
            [ps.positions, ps.masses, ps.h, ps.density, ps.volumes]
        ).astype(np.float64)
        with open(temporary, "w", encoding="ascii") as handle:
            handle.write(_MAGIC + metadata_to_json(ps.metadata()) + "\n")
            handle.write("# units: any consistent system; x, y, z, h: length; mass: mass; "
                         "rho: mass/length^3; volume: length^3\n")
            handle.write(",".join(COLUMNS) + "\n")
            write_rows(handle, table, ",".join([FLOAT] * len(COLUMNS)) + "\n")

    return {target: write}


def read(path) -> ParticleSet:
    name = str(path)
    metadata: dict = {}
    header_lines = 0
    with open(path, encoding="ascii", errors="replace") as handle:
        for line in handle:
            header_lines += 1
            if line.startswith(_MAGIC):
                metadata = metadata_from_json(line[len(_MAGIC):], name)
            elif not line.startswith("#"):
                if line.strip().split(",") != list(COLUMNS):
                    raise FormatError(
                        f"{name!r}: expected the column header {','.join(COLUMNS)!r}, "
                        f"got {line.strip()[:80]!r}"
                    )
                break
        else:
            raise FormatError(f"{name!r}: no column header; not an ase_sph csv file")
    try:
        table = np.loadtxt(path, delimiter=",", skiprows=header_lines, ndmin=2)
    except ValueError as exc:
        raise FormatError(f"{name!r}: malformed row ({exc})") from None
    if table.shape[0] == 0 or table.shape[1] != len(COLUMNS):
        raise FormatError(f"{name!r}: expected {len(COLUMNS)} columns and at least one row, "
                          f"got shape {table.shape}")
    return ParticleSet.from_columns(
        positions=table[:, :3], masses=table[:, 3], h=table[:, 4], density=table[:, 5],
        volumes=table[:, 6], metadata=metadata,
    )
