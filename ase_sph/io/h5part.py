"""H5Part (HDF5) in the layout ParaView's H5Part reader expects, with h5py.

One step, ``Step#0``, holding a 1-d dataset for every flat column of the
set (``x``, ``y``, ``z``, ``mass``, ``h``, ``rho``, ``volume``, and any
other column under its schema name); the metadata as attributes of the
root group. A set without ``ids`` gets an ``id`` dataset with the particle
index, which ParaView shows; it is not read back as a column.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ._columns import (build_set, check_count, checked_metadata, column_layout, file_metadata,
                       flatten, row_count, unflatten)
from ..extras import require

__all__ = ["files", "read"]


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``.

    The root's ``sph_count`` attribute holds the number of particles; an
    empty set is a step of empty datasets.
    """
    h5py = require("h5py", "writing sph-h5part")
    flat = flatten(ps)

    def write(temporary: str) -> None:
        with h5py.File(temporary, "w") as handle:
            for key, value in file_metadata(ps).items():
                handle.attrs[key] = value
            step = handle.create_group("Step#0")
            for key, value in flat.items():
                step.create_dataset(key, data=np.ascontiguousarray(value))
            if "id" not in flat:
                step.create_dataset("id", data=np.arange(len(ps), dtype=np.int64))

    return {target: write}


def _attribute(value: Any, key: str, name: str) -> Any:
    """An attribute as Python reads it: text as str, other values as h5py gives them."""
    if isinstance(value, bytes):  # a fixed-length string attribute
        try:
            return value.decode()
        except UnicodeDecodeError:
            raise FormatError(f"{name!r}: attribute {key} is not UTF-8 text") from None
    return value


def _datasets(step, h5py, name: str) -> dict[str, np.ndarray]:
    """``{name: 1-d numeric array}`` of every dataset of the step."""
    flat = {}
    for key, item in step.items():
        if not isinstance(item, h5py.Dataset) or item.dtype.kind not in "biuf" or item.ndim != 1:
            shown = (type(item).__name__ if not isinstance(item, h5py.Dataset)
                     else f"dtype {item.dtype}, shape {item.shape}")
            raise FormatError(f"{name!r}: Step#0/{key} must be a 1-d dataset of numbers, "
                              f"got {shown}")
        flat[key] = np.asarray(item)
    return flat


def _contents(path, h5py, name: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The root's attributes and the datasets of ``Step#0``, as read."""
    try:
        with h5py.File(path, "r") as handle:
            step = handle.get("Step#0")
            if not isinstance(step, h5py.Group):
                raise FormatError(f"{name!r}: no group Step#0; not an H5Part file")
            attributes = {k: _attribute(v, k, name) for k, v in handle.attrs.items()}
            return attributes, _datasets(step, h5py, name)
    # What h5py raises for a file that is not HDF5, truncated or damaged:
    # OSError, RuntimeError for a broken group or heap, KeyError for an
    # object whose header it cannot read.
    except (OSError, RuntimeError, KeyError) as exc:
        raise FormatError(f"cannot read {name!r} as HDF5: {exc}") from None


def read(path) -> ParticleSet:
    """Read a set written by :func:`files`.

    Raises
    ------
    FormatError
        If the file is not HDF5, lacks ``Step#0`` or a column's dataset,
        holds fewer particles than ``sph_count`` says, a non-finite value,
        or malformed metadata; names the file.
    """
    h5py = require("h5py", "reading sph-h5part")
    name = str(path)
    attributes, flat = _contents(path, h5py, name)
    metadata = checked_metadata(attributes, name)
    columns = unflatten(flat, column_layout(metadata, name), name)
    check_count(metadata, row_count(columns), name)
    return build_set(columns, metadata, name)
