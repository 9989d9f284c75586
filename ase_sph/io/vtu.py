"""VTK XML unstructured grid (.vtu) for ParaView, written with meshio.

Points with one vertex cell each and point data ``mass``, ``h``, ``rho``,
``volume`` and ``tag`` (the particle index). meshio writes no VTK field
data, so the metadata travels in an XML comment after the XML declaration
(``<!--ase_sph particle set BASE64-JSON-->``), which ParaView ignores.
"""

from __future__ import annotations

import base64

import numpy as np

from ..particles import ParticleSet
from ._optional import require
from ._text import FormatError, metadata_from_json, metadata_to_json

__all__ = ["files", "read"]

_MAGIC = b"<!--ase_sph particle set "


def _comment(metadata: dict) -> bytes:
    # base64: JSON may hold "--", which an XML comment may not.
    return _MAGIC + base64.b64encode(metadata_to_json(metadata).encode()) + b"-->\n"


def files(ps: ParticleSet, target):
    meshio = require("meshio", "writing sph-vtu")
    n = len(ps)
    mesh = meshio.Mesh(
        points=np.asarray(ps.positions),
        cells=[("vertex", np.arange(n, dtype=np.int64).reshape(-1, 1))],
        point_data={
            "mass": np.asarray(ps.masses, dtype=np.float64),
            "h": np.asarray(ps.h, dtype=np.float64),
            "rho": np.asarray(ps.density, dtype=np.float64),
            "volume": np.asarray(ps.volumes, dtype=np.float64),
            "tag": np.arange(n, dtype=np.int64),
        },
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
    missing = [k for k in ("mass", "h", "rho") if k not in mesh.point_data]
    if missing:
        raise FormatError(f"{name!r}: not an ase_sph particle set, missing point data {missing}")
    metadata = {}
    with open(path, "rb") as handle:
        for _ in range(4):
            line = handle.readline()
            if line.startswith(_MAGIC):
                encoded = line[len(_MAGIC):].strip().removesuffix(b"-->")
                metadata = metadata_from_json(base64.b64decode(encoded).decode(), name)
    data = mesh.point_data
    return ParticleSet.from_columns(
        positions=mesh.points, masses=data["mass"], h=data["h"], density=data["rho"],
        volumes=data.get("volume"), metadata=metadata,
    )
