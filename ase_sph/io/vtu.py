"""VTK XML unstructured grid (.vtu) for ParaView, written with meshio.

Points with one vertex cell each, and point data for every flat column of
the set but the positions (``mass``, ``h``, ``rho``, ``volume``, ...) plus
``tag`` (the particle index). meshio writes no VTK field data, so the
metadata travels in an XML comment after the XML declaration
(``<!--ase_sph particle set BASE64-JSON-->``), which ParaView ignores.
"""

from __future__ import annotations

import base64
import binascii

import numpy as np

from ..errors import FormatError, InputError
from ..particles import ParticleSet
from ._columns import (build_set, check_count, checked_metadata, column_layout, file_metadata,
                       flatten, unflatten)
from .registry import FORMATS
from ._text import metadata_from_json, metadata_to_json

# The table's row: the extra a missing package is reported with.
_FORMAT = FORMATS["sph-vtu"]

__all__ = ["files", "read"]

_MAGIC = b"<!--ase_sph particle set "
_POSITIONS = ("x", "y", "z")


def _comment(metadata: dict) -> bytes:
    # base64: JSON may hold "--", which an XML comment may not.
    return _MAGIC + base64.b64encode(metadata_to_json(metadata).encode()) + b"-->\n"


def _refuse_empty(ps: ParticleSet) -> None:
    if not len(ps):
        # meshio writes a VTU without points but cannot read it back (it
        # fails on the empty Points array, compressed, raw or ASCII).
        raise InputError("sph-vtu cannot hold an empty particle set (n = 0): meshio cannot "
                         "read a VTU file without points back; write it as sph-h5part, "
                         "sph-csv or extxyz")


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``.

    Raises
    ------
    InputError
        For an empty set, before anything is written.
    """
    meshio = _FORMAT.require("meshio", "writing sph-vtu")
    _refuse_empty(ps)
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
    comment = _comment(file_metadata(ps))

    def write(temporary: str) -> None:
        meshio.write(temporary, mesh, file_format="vtu", binary=True)
        with open(temporary, "rb") as handle:
            declaration = handle.readline()
            rest = handle.read()
        with open(temporary, "wb") as handle:
            handle.write(declaration + comment + rest)

    return {target: write}


def _metadata(path, name: str) -> dict:
    """The metadata of the comment near the top (checked); {} for a VTU without one."""
    with open(path, "rb") as handle:
        for _ in range(4):
            line = handle.readline()
            if line.startswith(_MAGIC):
                encoded = line[len(_MAGIC):].strip().removesuffix(b"-->")
                try:
                    text = base64.b64decode(encoded, validate=True).decode()
                except (binascii.Error, UnicodeDecodeError):
                    raise FormatError(f"{name!r}: its metadata comment is not base64 "
                                      "JSON") from None
                return checked_metadata(metadata_from_json(text, name), name)
    return {}


def _mesh(meshio, name: str):
    # meshio.vtu.read, not meshio.read: that one prints and calls sys.exit
    # where the VTU reader raises.
    try:
        return meshio.vtu.read(name)
    except Exception as exc:  # meshio raises many types for malformed files
        # meshio's ReadError is often empty (bad XML, an unexpected tag).
        reason = str(exc) or f"malformed VTU XML ({type(exc).__name__})"
        raise FormatError(f"cannot read {name!r} as VTU: {reason}") from None


def read(path) -> ParticleSet:
    """Read a set written by :func:`files` (or a VTU with the same point data).

    Raises
    ------
    FormatError
        If the file is not a VTU particle set, holds fewer points than
        ``sph_count`` says, a non-finite value, or malformed metadata;
        names the file.
    """
    meshio = _FORMAT.require("meshio", "reading sph-vtu")
    name = str(path)
    metadata = _metadata(path, name)
    mesh = _mesh(meshio, name)
    points = np.asarray(mesh.points)
    if points.ndim != 2 or points.shape[1] != 3 or points.dtype.kind not in "iuf":
        raise FormatError(f"{name!r}: points must be (n, 3) numbers, got {points.dtype} "
                          f"{points.shape}")
    check_count(metadata, len(points), name)
    flat = {**mesh.point_data, **{axis: points[:, k] for k, axis in enumerate(_POSITIONS)}}
    missing = [k for k in ("mass", "h", "rho") if k not in flat]
    if missing:
        raise FormatError(f"{name!r}: not an ase_sph particle set, missing point data {missing}")
    return build_set(unflatten(flat, column_layout(metadata, name), name), metadata, name)
