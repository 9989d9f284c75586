"""VTK XML unstructured grid (.vtu) for ParaView, written with meshio.

Points with one vertex cell each, and point data for every flat column of
the set but the positions (``mass``, ``h``, ``rho``, ``volume``, ...) plus
``tag`` (the particle index). meshio writes no VTK field data, so the
metadata travels in an XML comment after the XML declaration
(``<!--ase_sph particle set BASE64-JSON-->``), which ParaView ignores.
"""

from __future__ import annotations

import base64

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ._columns import column_layout, flatten, unflatten
from ._optional import require
from ._text import metadata_from_json, metadata_to_json

__all__ = ["files", "read"]

_MAGIC = b"<!--ase_sph particle set "
_POSITIONS = ("x", "y", "z")


def _comment(metadata: dict) -> bytes:
    # base64: JSON may hold "--", which an XML comment may not.
    return _MAGIC + base64.b64encode(metadata_to_json(metadata).encode()) + b"-->\n"


def files(ps: ParticleSet, target):
    meshio = require("meshio", "writing sph-vtu")
    n = len(ps)
    flat = flatten(ps)
    # VTK has no boolean arrays: flags travel as uint8 (sph_columns restores them).
    point_data = {k: np.ascontiguousarray(v, dtype=np.uint8 if v.dtype == bool else None)
                  for k, v in flat.items() if k not in _POSITIONS}
    point_data["tag"] = np.arange(n, dtype=np.int64)
    mesh = meshio.Mesh(
        points=np.asarray(ps.positions),
        cells=[("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data=point_data,
    )
    comment = _comment(ps.metadata())

    def write(temporary: str) -> None:
        meshio.write(temporary, mesh, file_format="vtu", binary=True)
        with open(temporary, "rb") as handle:
            declaration = handle.readline()
            rest = handle.read()
        with open(temporary, "wb") as handle:
            handle.write(declaration + comment + rest)

    return {target: write}


def read(path) -> ParticleSet:
    meshio = require("meshio", "reading sph-vtu")
    name = str(path)
    try:
        mesh = meshio.read(path, file_format="vtu")
    except (Exception, SystemExit) as exc:  # meshio exits on some malformed XML
        raise FormatError(f"cannot read {name!r} as VTU: {exc or 'malformed XML'}") from None
    metadata = {}
    with open(path, "rb") as handle:
        for _ in range(4):
            line = handle.readline()
            if line.startswith(_MAGIC):
                encoded = line[len(_MAGIC):].strip().removesuffix(b"-->")
                metadata = metadata_from_json(base64.b64decode(encoded).decode(), name)
    points = np.asarray(mesh.points, dtype=np.float64)
    flat = {**mesh.point_data, **{axis: points[:, k] for k, axis in enumerate(_POSITIONS)}}
    missing = [k for k in ("mass", "h", "rho") if k not in flat]
    if missing:
        raise FormatError(f"{name!r}: not an ase_sph particle set, missing point data {missing}")
    return ParticleSet.from_metadata(unflatten(flat, column_layout(metadata, name), name),
                                     metadata, path=name)
