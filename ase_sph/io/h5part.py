"""H5Part (HDF5) in the layout ParaView's H5Part reader expects, with h5py.

One step, ``Step#0``, holding a 1-d dataset for every flat column of the
set (``x``, ``y``, ``z``, ``mass``, ``h``, ``rho``, ``volume``, and any
other column under its schema name); the metadata as attributes of the
root group. A set without ``ids`` gets an ``id`` dataset with the particle
index, which ParaView shows; it is not read back as a column.
"""

from __future__ import annotations

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ._columns import column_layout, flatten, unflatten
from ._optional import require

__all__ = ["files", "read"]


def files(ps: ParticleSet, target):
    h5py = require("h5py", "writing sph-h5part")
    flat = flatten(ps)

    def write(temporary: str) -> None:
        with h5py.File(temporary, "w") as handle:
            for key, value in ps.metadata().items():
                handle.attrs[key] = value
            step = handle.create_group("Step#0")
            for key, value in flat.items():
                step.create_dataset(key, data=np.ascontiguousarray(value))
            if "id" not in flat:
                step.create_dataset("id", data=np.arange(len(ps), dtype=np.int64))

    return {target: write}


def read(path) -> ParticleSet:
    h5py = require("h5py", "reading sph-h5part")
    name = str(path)
    try:
        with h5py.File(path, "r") as handle:
            if "Step#0" not in handle:
                raise FormatError(f"{name!r}: no group Step#0; not an H5Part file")
            metadata = {k: (v.decode() if isinstance(v, bytes) else v)
                        for k, v in handle.attrs.items()}
            layout = column_layout(metadata, name)
            step = handle["Step#0"]
            flat = {key: np.asarray(step[key]) for key in step}
    except OSError as exc:
        raise FormatError(f"cannot read {name!r} as HDF5: {exc}") from None
    return ParticleSet.from_metadata(unflatten(flat, layout, name), metadata, path=name)
