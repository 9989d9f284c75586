"""PySPH's HDF5 output layout, written with h5py, that ``pysph.solver.utils.load`` reads.

The layout of PySPH's own writer and reader (``pysph/solver/output.py``,
``HDFOutput._dump`` and ``HDFOutput._load``, which ``pysph.solver.utils``
re-exports as ``dump`` and ``load``):

``/solver_data``
    Attributes ``t``, ``dt`` and ``count`` (0, 0 and 0: a start).
``/particles/<array>/constants``
    A group of constant datasets (empty here; PySPH needs the group).
``/particles/<array>/arrays/<property>``
    One 1-d dataset a property, ``n * stride`` long, with the attributes
    ``name``, ``type`` (PySPH's C type: ``double``, ``float``, ``long``,
    ``int``, ``unsigned int``), ``default``, ``stride`` and ``stored``
    (PySPH loads the data of stored properties only).

One particle array per body type: its name is the provenance body's
(``ps.provenance.bodies[i].name`` for the body whose ``.type`` it is:
``fluid``, ``wall`` ... as :func:`ase_sph.bodies` names them), or
``type<k>`` for a type no body claims. PySPH's properties ``x y z`` (the
positions), ``u v w`` (the velocity; zeros if the set has none), ``m``,
``h`` (support ``2 h`` for the cubic spline, as in PySPH), ``rho``, ``tag``
(0: a real particle), ``pid`` (0) and ``gid`` (0, 1, ... within the array)
are always there; ``e`` holds the specific internal energy, and ``ids``,
``volume``, ``normal`` (stride 3), ``site``, ``cell_index`` (stride 3) and
user columns are properties of their own names. The rows' order is kept
in ``ase_sph_index`` when the arrays reorder them, each array's body type
in its group's ``ase_sph_type`` attribute, and ase_sph's metadata in the
root group's attributes (PySPH reads none of these).

PySPH's ``load`` picks the format by the name's ending (``hdf5``): the
extension ``.pysph-hdf5`` ends so and leaves ``.hdf5`` to SWIFT / GADGET-4
initial conditions; a file named ``*.hdf5`` is read with
``format="pysph-hdf5"``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..particles.metadata import COLUMNS_KEY
from ..errors import FormatError, InputError
from ..particles import ParticleSet
from ..particles.schema import REQUIRED
from ._columns import build_set, check_count, checked_metadata, column_layout, file_metadata
from .registry import FORMATS
from .swift import _text

# The table's row: the extra a missing package is reported with.
_FORMAT = FORMATS["pysph-hdf5"]

__all__ = ["PYSPH_NAMES", "files", "read"]

#: PySPH's names for ase_sph's columns; the rest keep their own names.
PYSPH_NAMES: dict[str, tuple[str, ...]] = {
    "positions": ("x", "y", "z"), "velocity": ("u", "v", "w"), "masses": ("m",), "h": ("h",),
    "rho": ("rho",), "internal_energy": ("e",),
}
#: PySPH's bookkeeping properties, written for every array.
_BOOKKEEPING = ("tag", "pid", "gid")
_INDEX, _TYPE_KEY = "ase_sph_index", "ase_sph_type"
#: numpy dtype kind and size -> PySPH's C type (its carrays: double, float, long, int, uint).
_C_TYPES = {("f", 8): "double", ("f", 4): "float", ("i", 8): "long", ("u", 4): "unsigned int"}
_C_DTYPES = {"double": np.float64, "float": np.float32, "long": np.int64, "int": np.int32,
             "unsigned int": np.uint32}


def _c_type(name: str, array: np.ndarray) -> str:
    """The PySPH type that holds ``array`` exactly."""
    key = (array.dtype.kind, array.dtype.itemsize)
    if key in _C_TYPES:
        return _C_TYPES[key]
    if array.dtype.kind in "biu" and array.dtype.itemsize <= 4 and key != ("u", 4):
        return "int"  # int8, int16, int32, uint8, uint16 and booleans
    if array.dtype.kind == "u" and (not array.size or array.max() <= np.iinfo(np.int64).max):
        return "long"
    raise InputError(f"PySPH has no type for column {name!r} ({array.dtype} values up to "
                     f"{array.max()}); convert it to int64 first")


# --- arrays and their names ------------------------------------------------

def _array_names(ps: ParticleSet, types: np.ndarray) -> dict[int, str]:
    """``{body type: array name}``: the first body of that type, else ``type<k>``."""
    names: dict[int, str] = {}
    for kind in np.unique(types).tolist():
        owners = [body.name for body in ps.provenance.bodies if body.type == kind]
        names[kind] = owners[0] if owners else f"type{kind}"
    bad = [name for name in names.values() if not name or "/" in name or name in (".", "..")]
    repeated = sorted({name for name in names.values() if list(names.values()).count(name) > 1})
    if bad or repeated:
        raise InputError(f"PySPH particle arrays need distinct names without '/'; this set's "
                         f"body types {sorted(names)} would be named {list(names.values())}; "
                         "rename its bodies (ase_sph.bodies(fluid=..., wall=...))")
    return names


def _properties(ps: ParticleSet) -> dict[str, tuple[np.ndarray, int]]:
    """``{property: (values (n,) or (n, stride), stride)}`` of every row."""
    n = len(ps)
    columns = dict(ps.columns)
    columns.setdefault("velocity", np.zeros((n, 3)))
    properties: dict[str, tuple[np.ndarray, int]] = {}
    taken = {name for names in PYSPH_NAMES.values() for name in names} | set(_BOOKKEEPING)
    for column, values in columns.items():
        array = np.asarray(values)
        if column == "type":
            continue  # the array a particle is in says it
        if column in PYSPH_NAMES:
            for name, part in zip(PYSPH_NAMES[column], array.reshape(n, -1).T):
                properties[name] = (part, 1)
            continue
        if column in taken or column in (_INDEX,):
            raise InputError(f"column {column!r} has the name of a PySPH property ase_sph "
                             f"writes; rename it (ps.with_columns({column}_=...))")
        properties[column] = (array, 1 if array.ndim == 1 else array.shape[1])
    properties["tag"] = (np.zeros(n, dtype=np.int32), 1)
    properties["pid"] = (np.zeros(n, dtype=np.int32), 1)
    return properties


def _write_array(group, rows: np.ndarray, properties: Mapping[str, tuple[np.ndarray, int]],
                 index: np.ndarray | None) -> None:
    group.create_group("constants")
    arrays = group.create_group("arrays")
    chosen = {name: (values[rows], stride) for name, (values, stride) in properties.items()}
    chosen["gid"] = (np.arange(len(rows), dtype=np.uint32), 1)
    if index is not None:
        chosen[_INDEX] = (index[rows].astype(np.int64), 1)
    for name, (values, stride) in chosen.items():
        c_type = _c_type(name, values)
        data = np.ascontiguousarray(values, dtype=_C_DTYPES[c_type]).reshape(-1)
        dataset = arrays.create_dataset(name, data=data)
        dataset.attrs.update({"name": name, "type": c_type, "stride": np.int64(stride),
                              "default": _C_DTYPES[c_type](0), "stored": True})


def files(ps: ParticleSet, target: str | os.PathLike) -> dict[Path, Callable[[str], None]]:
    """The one file this format writes: ``{target: write}``.

    Parameters
    ----------
    ps : ParticleSet
        The set; it must have particles.
    target : path-like
        The file; PySPH's ``load`` needs a name ending in ``hdf5``.

    Raises
    ------
    InputError
        For an empty set, body names PySPH cannot tell apart, a column named
        like a PySPH property, or a column PySPH has no type for.
    """
    if len(ps) == 0:
        raise InputError("this set has no particles; a PySPH file needs at least one")
    h5py = _FORMAT.require("h5py", "writing pysph-hdf5")
    column = ps.columns.get("type")
    types = np.zeros(len(ps), dtype=np.int64) if column is None else np.asarray(column, np.int64)
    names = _array_names(ps, types)
    properties = _properties(ps)
    order = np.argsort(types, kind="stable")
    index = None if np.array_equal(order, np.arange(len(ps))) else np.arange(len(ps))
    root = file_metadata(ps)

    def write(temporary: str) -> None:
        with h5py.File(temporary, "w") as handle:
            handle.attrs.update(root)
            solver = handle.create_group("solver_data")
            solver.attrs.update({"t": np.float64(0.0), "dt": np.float64(0.0),
                                 "count": np.int64(0)})
            particles = handle.create_group("particles")
            for kind, name in names.items():
                group = particles.create_group(name)
                group.attrs[_TYPE_KEY] = np.int64(kind)
                _write_array(group, order[types[order] == kind], properties, index)

    return {Path(target): write}


# --- reading --------------------------------------------------------------

def _array_data(group, h5py, name: str) -> dict[str, np.ndarray]:
    """``{property: values (n,) or (n, stride)}`` of one particle array's stored properties."""
    if "arrays" not in group or not isinstance(group["arrays"], h5py.Group):
        raise FormatError(f"{name!r}: {group.name} has no 'arrays' group; not PySPH output")
    data: dict[str, np.ndarray] = {}
    # A list first: a raise inside h5py's iteration would keep its lock (see h5part).
    for key, item in list(group["arrays"].items()):
        if not isinstance(item, h5py.Dataset) or item.dtype.kind not in "biuf" or item.ndim != 1:
            raise FormatError(f"{name!r}: {item.name} must be a 1-d dataset of numbers")
        if not bool(item.attrs.get("stored", True)):
            continue
        stride = int(item.attrs.get("stride", 1))
        if stride < 1 or item.shape[0] % stride:
            raise FormatError(f"{name!r}: {item.name} holds {item.shape[0]} values, not a "
                              f"multiple of its stride {stride}")
        values = np.asarray(item)
        data[key] = values if stride == 1 else values.reshape(-1, stride)
    lengths = {key: len(values) for key, values in data.items()}
    if len(set(lengths.values())) > 1:
        raise FormatError(f"{name!r}: the properties of {group.name} differ in length {lengths}")
    return data


def _particle_arrays(path, h5py, name: str) -> tuple[dict[str, Any], list[tuple[int, dict]]]:
    with h5py.File(path, "r") as handle:
        if "particles" not in handle or not isinstance(handle["particles"], h5py.Group):
            raise FormatError(f"{name!r}: no /particles group; not PySPH output")
        metadata = checked_metadata({k: _text(v, k, name) for k, v in handle.attrs.items()}, name)
        arrays = []
        for position, group in enumerate(handle["particles"].values()):
            kind = int(np.asarray(group.attrs.get(_TYPE_KEY, position)))
            arrays.append((kind, _array_data(group, h5py, name)))
    return metadata, sorted(arrays, key=lambda item: item[0])


def _joined(arrays: list[tuple[int, dict]], name: str) -> dict[str, np.ndarray]:
    """The arrays' properties end to end, with the body type of each row as ``type``."""
    keys = set.intersection(*(set(data) for _, data in arrays)) if arrays else set()
    joined = {key: np.concatenate([data[key] for _, data in arrays]) for key in sorted(keys)}
    counts = [len(next(iter(data.values()))) if data else 0 for _, data in arrays]
    joined["type"] = np.repeat([kind for kind, _ in arrays], counts)
    if _INDEX in joined:
        index = joined.pop(_INDEX).astype(np.int64)
        if not np.array_equal(np.sort(index), np.arange(len(index))):
            raise FormatError(f"{name!r}: {_INDEX} is not a permutation of the rows")
        joined = {key: values[np.argsort(index)] for key, values in joined.items()}
    return joined


def _layout(metadata: Mapping[str, Any], arrays: list, name: str) -> dict[str, int]:
    if COLUMNS_KEY in metadata:
        return column_layout(metadata, name)
    # PySPH output from elsewhere: what every array holds.
    layout = {**{key: (3 if key == "positions" else 1) for key in REQUIRED}, "velocity": 3}
    return {**layout, "type": 1} if len(arrays) > 1 else layout


def _column(joined: Mapping[str, np.ndarray], column: str, width: int, name: str) -> np.ndarray:
    keys = PYSPH_NAMES.get(column, (column,))
    missing = [key for key in keys if key not in joined]
    if missing:
        raise FormatError(f"{name!r}: column {column!r} lacks the PySPH properties {missing} "
                          "in some particle array")
    values = joined[keys[0]] if len(keys) == 1 else np.column_stack([joined[k] for k in keys])
    shape = (len(values),) if width == 1 else (len(values), width)
    if values.shape != shape:
        raise FormatError(f"{name!r}: column {column!r} has shape {values.shape}, not {shape}")
    return values


def read(path: str | os.PathLike) -> ParticleSet:
    """Read a file written by :func:`files` (or PySPH output with ``x y z m h rho``).

    Raises
    ------
    FormatError
        If the file is not HDF5, lacks ``/particles`` or a property, holds
        properties of different lengths, fewer particles than ``sph_count``
        says, a non-finite value or malformed metadata; names the file.
    """
    h5py = _FORMAT.require("h5py", "reading pysph-hdf5")
    name = str(path)
    try:
        metadata, arrays = _particle_arrays(path, h5py, name)
    except OSError as exc:  # not HDF5, truncated, or a damaged chunk
        raise FormatError(f"cannot read {name!r} as HDF5: {exc}") from None
    joined = _joined(arrays, name)
    columns = {}
    for column, width in _layout(metadata, arrays, name).items():
        if column == "volume" and "volume" not in joined:
            continue  # m / rho
        columns[column] = _column(joined, column, width, name)
    check_count(metadata, len(joined["type"]), name)
    return build_set(columns, metadata, name)
