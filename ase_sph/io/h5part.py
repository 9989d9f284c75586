"""H5Part (HDF5) in the layout ParaView's H5Part reader expects, with h5py.

One step, ``Step#0``, holding a 1-d dataset for every flat column of the
set (``x``, ``y``, ``z``, ``mass``, ``h``, ``rho``, ``volume``, and any
other column under its schema name); the metadata as attributes of the
root group. A set without ``ids`` gets an ``id`` dataset with the particle
index, which ParaView shows; it is not read back as a column.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ._columns import (build_set, check_count, checked_metadata, column_layout, file_metadata,
                       flatten, row_count, unflatten)
from .registry import FORMATS

# The table's row: the extra a missing package is reported with.
_FORMAT = FORMATS["sph-h5part"]

__all__ = ["Dataset", "files", "read", "writer"]

#: Flat columns, a chunk of particles: ``(start, {flat name: (m,) array})``.
Chunk = tuple[int, Mapping[str, np.ndarray]]


@dataclass(frozen=True)
class Dataset:
    """One 1-d dataset of ``Step#0``.

    Attributes
    ----------
    name : str
        The flat column name (``x``, ``mass``, ...).
    dtype : numpy.dtype
        Its dtype.
    fill : float, optional
        One value for every particle: the dataset's fill value, and no data
        is written (it takes no space). Otherwise the chunks bring its data.
    """

    name: str
    dtype: np.dtype
    fill: float | None = None


def writer(attributes: Mapping[str, Any], n: int, datasets: Sequence[Dataset],
           chunks: Iterable[Chunk]) -> Callable[[str], None]:
    """``write(temporary)`` of an H5Part file, its particles taken chunk by chunk.

    The one H5Part writer: :func:`files` gives it a set as one chunk,
    :func:`ase_sph.store.write_h5part` a store's chunks in turn, so that
    both make the same file of the same particles.

    Parameters
    ----------
    attributes : mapping
        The root's attributes: the metadata, ``sph_count`` included.
    n : int
        The number of particles.
    datasets : sequence of Dataset
        Every dataset but ``id``, in order; an ``id`` dataset of the
        particle index is added unless one is named.
    chunks : iterable of (start, {flat name: (m,) array})
        The data of every dataset without a fill value, chunk by chunk; a
        chunk without arrays stands for the particles from ``start`` on.

    Raises
    ------
    MissingExtraError
        If h5py is missing (raised here, before any file is made).
    """
    h5py = _FORMAT.require("h5py", "writing sph-h5part")
    names = [d.name for d in datasets]

    def write(temporary: str) -> None:
        with h5py.File(temporary, "w") as handle:
            for key, value in attributes.items():
                handle.attrs[key] = value
            step = handle.create_group("Step#0")
            targets = {}
            for dataset in datasets:
                if dataset.fill is not None:
                    step.create_dataset(dataset.name, shape=(n,), dtype=dataset.dtype,
                                        fillvalue=dataset.fill)
                else:
                    targets[dataset.name] = step.create_dataset(dataset.name, shape=(n,),
                                                                dtype=dataset.dtype)
            ids = None if "id" in names else step.create_dataset("id", shape=(n,),
                                                                 dtype=np.int64)
            for start, block in chunks:
                stop = start + len(next(iter(block.values()))) if block else n
                for name, target in targets.items():
                    target[start:stop] = block[name]
                if ids is not None:
                    ids[start:stop] = np.arange(start, stop, dtype=np.int64)

    return write


def files(ps: ParticleSet, target):
    """The one file this format writes: ``{target: write}``.

    The root's ``sph_count`` attribute holds the number of particles; an
    empty set is a step of empty datasets.
    """
    flat = {key: np.ascontiguousarray(value) for key, value in flatten(ps).items()}
    datasets = [Dataset(key, value.dtype) for key, value in flat.items()]
    return {target: writer(file_metadata(ps), len(ps), datasets, [(0, flat)])}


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
    # A list first: a raise inside h5py's own iteration leaves it suspended,
    # holding h5py's global lock, and the next thread to touch HDF5 waits.
    for key, item in list(step.items()):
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
            attributes = {k: _attribute(v, k, name) for k, v in list(handle.attrs.items())}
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
    h5py = _FORMAT.require("h5py", "reading sph-h5part")
    name = str(path)
    attributes, flat = _contents(path, h5py, name)
    metadata = checked_metadata(attributes, name)
    columns = unflatten(flat, column_layout(metadata, name), name)
    check_count(metadata, row_count(columns), name)
    return build_set(columns, metadata, name)
