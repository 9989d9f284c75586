"""The one schema of per-particle columns.

Every column a :class:`~ase_sph.ParticleSet` holds is a named array of
``n`` rows. The columns below are known to the schema with their dtype,
width, unit and description; users may add columns of their own (numbers
or booleans, one value or a fixed-width vector per particle). Every format
and the Atoms adapter read this module; none lists columns of its own.

Units: any consistent system (SI in the examples); the ``unit`` strings are
dimensions (``length``, ``mass``, ``time``), not a particular system.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Iterable, Mapping

import numpy as np

from ..errors import ColumnError

__all__ = [
    "COLUMNS",
    "is_uniform",
    "uniform",
    "Column",
    "MAX_ATOMIC_NUMBER",
    "REQUIRED",
    "column_spec",
    "flat_names",
    "validate_column",
]


@dataclass(frozen=True)
class Column:
    """What the schema knows about one column.

    Attributes
    ----------
    name : str
        Key in :attr:`ParticleSet.columns`.
    dtype : str
        numpy dtype of the stored array.
    width : int
        1 for an ``(n,)`` column, k for an ``(n, k)`` column.
    unit : str
        Dimension of the values (``'length'``, ``'mass/length^3'``, ``'1'``).
    description : str
        One line for listings and file headers.
    flat : tuple of str
        Names of the components in flat formats (CSV, H5Part, VTU).
    """

    name: str
    dtype: str
    width: int
    unit: str
    description: str
    flat: tuple[str, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        """Trailing shape: ``()`` or ``(width,)``."""
        return () if self.width == 1 else (self.width,)

    @property
    def is_float(self) -> bool:
        return np.dtype(self.dtype).kind == "f"


def _spec(name, dtype, width, unit, description, flat=None) -> Column:
    return Column(name, dtype, width, unit, description, tuple(flat or (name,)))


COLUMNS: dict[str, Column] = {
    c.name: c
    for c in (
        _spec("positions", "float64", 3, "length", "particle position", ("x", "y", "z")),
        _spec("masses", "float64", 1, "mass", "particle mass", ("mass",)),
        _spec("h", "float64", 1, "length", "smoothing length"),
        _spec("rho", "float64", 1, "mass/length^3", "material density"),
        _spec("volume", "float64", 1, "length^3", "volume the particle represents"),
        _spec("type", "int16", 1, "1", "body type (0: the default body)"),
        _spec("ids", "int64", 1, "1", "unique particle id, >= 1", ("id",)),
        _spec("velocity", "float64", 3, "length/time", "velocity", ("vx", "vy", "vz")),
        _spec("internal_energy", "float64", 1, "length^2/time^2",
              "specific internal energy", ("u",)),
        _spec("pressure", "float64", 1, "mass/(length time^2)", "initial pressure"),
        _spec("normal", "float64", 3, "1", "unit normal (walls)", ("nx", "ny", "nz")),
        _spec("site", "int8", 1, "1", "basis site of the net that made the particle"),
        _spec("numbers", "int8", 1, "1",
              "atomic number of the particle's species (0: none, ASE's placeholder X)"),
        _spec("cell_index", "int32", 3, "1", "integer lattice cell of the particle",
              ("cell_i", "cell_j", "cell_k")),
    )
}

#: The largest atomic number ASE knows (``ase.data.chemical_symbols``: X, H ... Og).
MAX_ATOMIC_NUMBER = 118

#: Columns every set has.
REQUIRED: tuple[str, ...] = ("positions", "masses", "h", "rho", "volume")

_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def flat_names(name: str, width: int) -> tuple[str, ...]:
    """Component names of a column in flat formats (``name`` or ``name_0`` ...)."""
    known = COLUMNS.get(name)
    if known is not None:
        return known.flat
    return (name,) if width == 1 else tuple(f"{name}_{k}" for k in range(width))


def _reserved_flat() -> dict[str, str]:
    return {flat: c.name for c in COLUMNS.values() for flat in c.flat if flat != c.name}


def column_spec(name: str, array: np.ndarray | None = None) -> Column:
    """The schema's entry for ``name``, or one made for a user column.

    Raises
    ------
    ColumnError
        If a user column's name is not an identifier, or collides with the
        flat name of a known column (``x``, ``mass``, ...).
    """
    known = COLUMNS.get(name)
    if known is not None:
        return known
    if not isinstance(name, str) or not _NAME.match(name):
        raise ColumnError(f"a column name must be an identifier (letters, digits, _), got {name!r}")
    owner = _reserved_flat().get(name)
    if owner is not None:
        raise ColumnError(f"column name {name!r} is taken: files spell column {owner!r} that way")
    if array is None:
        raise ColumnError(f"unknown column {name!r}")
    width = 1 if array.ndim == 1 else int(np.prod(array.shape[1:]))
    if array.ndim > 2:
        raise ColumnError(f"column {name!r} must be (n,) or (n, k), got shape {array.shape}")
    return Column(name, array.dtype.str, width, "?", "user column", flat_names(name, width))


def as_dtype(name: str, array: np.ndarray, dtype: np.dtype) -> np.ndarray:
    """``array`` as ``dtype``, refusing fractions for integer or boolean columns and overflow.

    Raises
    ------
    ColumnError
        Naming the column.
    """
    if array.dtype == dtype:
        return array
    if dtype.kind in "iub" and array.dtype.kind == "f":
        if not np.isfinite(array).all() or not (array == np.round(array)).all():
            raise ColumnError(f"column {name!r} must hold whole numbers")
    if dtype.kind in "iu":
        info = np.iinfo(dtype)
        if array.size and (array.min() < info.min or array.max() > info.max):
            raise ColumnError(
                f"column {name!r} holds values outside {dtype} ({info.min} .. {info.max})"
            )
    return array.astype(dtype)


def _user_dtype(name: str, array: np.ndarray) -> np.ndarray:
    if array.dtype.kind not in "biuf":
        raise ColumnError(
            f"column {name!r} must hold numbers or booleans, got dtype {array.dtype}"
        )
    return array


def _readonly_copy(array: np.ndarray, copy: bool) -> np.ndarray:
    # A broadcast column (stride 0: one value for every particle) stays 8
    # bytes: copy the value, not n copies of it.
    if array.ndim and array.shape[0] > 1 and array.strides[0] == 0:
        result = np.broadcast_to(np.array(array[0]), array.shape)
    elif copy:
        result = np.array(array, copy=True)
    else:
        result = array.view()
    result.flags.writeable = False
    return result


def validate_column(name: str, value: object, n: int, *, copy: bool = True,
                    check_values: bool = True) -> np.ndarray:
    """Return ``value`` as a read-only column of ``n`` rows, checked against the schema.

    Parameters
    ----------
    name : str
        Column name (a known column or a user's identifier).
    value : array_like
        The values; a scalar is broadcast to every particle.
    n : int
        Number of particles.
    copy : bool
        Copy the values in (the default), so that the caller's array can
        change without changing the set.
    check_values : bool
        Scan the values (finite, positive, unique ids ...). Off only for
        arrays made by ase_sph itself from checked inputs.

    Raises
    ------
    ColumnError
        For a bad name, shape or dtype, non-finite floats, or values that a
        known column forbids (ids < 1 or repeated, negative types or sites).
    """
    array = np.asarray(value)
    spec = COLUMNS.get(name)
    if spec is None:
        spec = column_spec(name, array if array.ndim else array.reshape(1))
        array = _user_dtype(name, array)
    if array.ndim == 0 or (array.ndim == len(spec.shape) and spec.shape):
        array = np.broadcast_to(array, (n, *spec.shape))
    expected = (n, *spec.shape) if name in COLUMNS else (n, *array.shape[1:])
    if array.shape != expected:
        raise ColumnError(f"column {name!r} must have shape {expected}, got {array.shape}")
    if name in COLUMNS:
        array = as_dtype(name, array, np.dtype(spec.dtype))
    if check_values:
        if array.dtype.kind == "f" and not np.isfinite(array).all():
            raise ColumnError(f"column {name!r} must hold finite numbers")
        _check_values(name, array)
    return _readonly_copy(array, copy)


def _check_values(name: str, array: np.ndarray) -> None:
    if name == "ids" and array.size:
        if array.min() < 1:
            raise ColumnError(f"ids must be >= 1, got {int(array.min())}")
        if np.unique(array).size != array.size:
            raise ColumnError("ids must be unique")
    elif name in ("type", "site") and array.size and array.min() < 0:
        raise ColumnError(f"column {name!r} must be >= 0, got {int(array.min())}")
    elif name == "numbers" and array.size:
        bad = array[(array < 0) | (array > MAX_ATOMIC_NUMBER)]
        if bad.size:
            raise ColumnError(f"column 'numbers' holds atomic numbers 0 (X) .. "
                              f"{MAX_ATOMIC_NUMBER}, got {int(bad[0])}")
    elif name in ("masses", "h", "rho", "volume") and array.size and not (array > 0).all():
        raise ColumnError(f"column {name!r} must be positive")


def ordered(names: Iterable[str]) -> list[str]:
    """Column names in schema order, user columns last in the order given."""
    names = list(names)
    known = [c for c in COLUMNS if c in names]
    return known + [c for c in names if c not in COLUMNS]


def dtypes(columns: Mapping[str, np.ndarray]) -> dict[str, list]:
    """``{name: [dtype, width]}`` of the columns, for file metadata."""
    return {
        name: [array.dtype.str, 1 if array.ndim == 1 else int(array.shape[1])]
        for name, array in columns.items()
    }


# --- uniform columns ---------------------------------------------------------


def uniform(value: float, n: int) -> np.ndarray:
    """A read-only (n,) array of one value that takes 8 bytes, not 8 n."""
    return np.broadcast_to(np.float64(value), (n,))


def is_uniform(array: np.ndarray) -> bool:
    """True for a non-empty array whose entries are all equal."""
    array = np.asarray(array)
    if array.size == 0:
        return False
    if array.ndim and array.strides[0] == 0:
        return True
    return bool((array == array.flat[0]).all())
