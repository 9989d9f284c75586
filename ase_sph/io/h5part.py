"""H5Part (HDF5) in the layout ParaView's H5Part reader expects, with h5py.

One step, ``Step#0``, holding 1-d datasets ``x``, ``y``, ``z``, ``mass``,
``h``, ``rho``, ``volume`` and ``id``; the metadata as attributes of the
root group.
"""

from __future__ import annotations

import numpy as np

from ..particles import ParticleSet
from ._optional import require
from ._text import FormatError

__all__ = ["files", "read"]

_DATASETS = ("x", "y", "z", "mass", "h", "rho", "volume")


def files(ps: ParticleSet, target):
    h5py = require("h5py", "writing sph-h5part")
    positions = np.asarray(ps.positions)
    columns = {
        "x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
        "mass": ps.masses, "h": ps.h, "rho": ps.density, "volume": ps.volumes,
    }

    def write(temporary: str) -> None:
        with h5py.File(temporary, "w") as handle:
            for key, value in ps.metadata().items():
                handle.attrs[key] = value
            step = handle.create_group("Step#0")
            for key, value in columns.items():
                step.create_dataset(key, data=np.ascontiguousarray(value, dtype=np.float64))
            step.create_dataset("id", data=np.arange(len(ps), dtype=np.int64))

    return {target: write}


def read(path) -> ParticleSet:
    h5py = require("h5py", "reading sph-h5part")
    name = str(path)
    try:
        with h5py.File(path, "r") as handle:
            if "Step#0" not in handle:
                raise FormatError(f"{name!r}: no group Step#0; not an H5Part file")
            step = handle["Step#0"]
            missing = [k for k in _DATASETS if k not in step]
            if missing:
                raise FormatError(f"{name!r}: Step#0 lacks datasets {missing}")
            data = {k: np.asarray(step[k], dtype=np.float64) for k in _DATASETS}
            metadata = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in handle.attrs.items()}
    except OSError as exc:
        raise FormatError(f"cannot read {name!r} as HDF5: {exc}") from None
    sizes = {k: v.shape for k, v in data.items()}
    if len(set(sizes.values())) != 1:
        raise FormatError(f"{name!r}: datasets of different lengths {sizes}")
    metadata = {k: (str(v) if isinstance(v, str) else v) for k, v in metadata.items()}
    return ParticleSet.from_columns(
        positions=np.column_stack([data["x"], data["y"], data["z"]]), masses=data["mass"],
        h=data["h"], density=data["rho"], volumes=data["volume"], metadata=metadata,
    )
