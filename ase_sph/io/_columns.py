"""Columns as flat, named 1-d arrays, and the checks every format makes of its metadata.

A (n, k) column becomes k flat arrays named by the schema (``x``, ``y``,
``z`` for positions; ``name_0`` ... for a user's vector column); the
metadata's ``sph_columns`` says how to put them together again.

A file's metadata is read from text or attributes that anyone may have
edited, so :func:`checked_metadata` checks the type of every ``sph_*`` value
before :meth:`ParticleSet.from_metadata` sees it, and :func:`build_set`
turns what the set itself refuses (a NaN column, a bad cell) into a
:class:`~ase_sph.errors.FormatError` that names the file.
"""

from __future__ import annotations

from numbers import Integral, Real
from typing import Any, Mapping, cast

import numpy as np

from ..particles.metadata import CELL_KEY, COLUMNS_KEY, COUNT_KEY, FORMAT_KEY, PROVENANCE_KEY, UNIFORM_KEY
from ..errors import FormatError
from ..particles import ParticleSet
from ..particles.metadata import decode_json
from ..particles.schema import REQUIRED, flat_names

__all__ = [
    "COUNT_KEY",
    "build_set",
    "check_count",
    "checked_metadata",
    "column_layout",
    "file_metadata",
    "flatten",
    "row_count",
    "unflatten",
]

# Keys whose value is JSON text (see ase_sph.particles.metadata.encode_json).
_JSON_KEYS = (PROVENANCE_KEY, COLUMNS_KEY, UNIFORM_KEY)
_INTEGER_KEYS = {FORMAT_KEY: 1, COUNT_KEY: 0}  # key: smallest allowed value


def flatten(ps: ParticleSet) -> dict[str, np.ndarray]:
    """``{flat name: (n,) array}`` of every column, in the set's column order."""
    flat: dict[str, np.ndarray] = {}
    for name, array in ps.columns.items():
        array = np.asarray(array)
        width = 1 if array.ndim == 1 else array.shape[1]
        parts = [array] if array.ndim == 1 else [array[:, k] for k in range(width)]
        flat.update(zip(flat_names(name, width), parts))
    return flat


def file_metadata(ps: ParticleSet) -> dict[str, Any]:
    """:meth:`ParticleSet.metadata` plus ``sph_count``, the number of particles.

    The count lets a reader tell a file cut short at a line (or dataset)
    boundary from a smaller set.
    """
    return {**ps.metadata(), COUNT_KEY: len(ps)}


# --- checking metadata read from a file -----------------------------------


def _bad(path: str, key: str, expected: str, value: object) -> FormatError:
    shown = repr(value)
    if len(shown) > 80:
        shown = shown[:77] + "..."
    return FormatError(f"{path!r}: metadata {key} must be {expected}, got "
                       f"{type(value).__name__} {shown}")


def _is_integer(value: object) -> bool:
    # bool is an Integral; a count of True is a slip, not a number.
    return isinstance(value, Integral) and not isinstance(value, (bool, np.bool_))


def _is_number(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, (bool, np.bool_))


def _check_integer(metadata: Mapping[str, Any], key: str, path: str) -> None:
    value = metadata[key]
    if isinstance(value, np.ndarray) and value.shape == ():
        value = value[()]
    smallest = _INTEGER_KEYS[key]
    if not _is_integer(value) or int(cast(Integral, value)) < smallest:
        raise _bad(path, key, f"a whole number of at least {smallest}", metadata[key])


def _json_value(metadata: Mapping[str, Any], key: str, path: str) -> Any:
    text = metadata[key]
    if not isinstance(text, str):
        raise _bad(path, key, "JSON text (a string)", text)
    return decode_json(text, path)


def _check_columns(kinds: object, path: str) -> None:
    if not isinstance(kinds, dict):
        raise _bad(path, COLUMNS_KEY, "a JSON object {name: [dtype, width]}", kinds)
    for name, kind in kinds.items():
        if (not isinstance(kind, list) or len(kind) != 2 or not isinstance(kind[0], str)
                or not _is_integer(kind[1]) or kind[1] < 1):
            raise _bad(path, f"{COLUMNS_KEY}[{name!r}]", "[dtype, width >= 1]", kind)
        try:
            dtype = np.dtype(kind[0])
        except (TypeError, ValueError):
            raise _bad(path, f"{COLUMNS_KEY}[{name!r}]", "a numpy dtype", kind[0]) from None
        if dtype.kind not in "biuf":
            raise _bad(path, f"{COLUMNS_KEY}[{name!r}]", "a number or boolean dtype", kind[0])


def _check_uniform(values: object, path: str) -> None:
    if not isinstance(values, dict) or not all(_is_number(v) for v in values.values()):
        raise _bad(path, UNIFORM_KEY, "a JSON object {name: number}", values)


def _check_provenance(data: object, path: str) -> None:
    # Deeper values (numbers, the net's cell, the domain) are checked by
    # Provenance.from_dict itself; these are the levels it takes as mappings.
    if not isinstance(data, dict):
        raise _bad(path, PROVENANCE_KEY, 'a JSON object {"bodies": [...]}', data)
    bodies = data.get("bodies", [])
    if not isinstance(bodies, list) or not all(isinstance(b, dict) for b in bodies):
        raise _bad(path, f"{PROVENANCE_KEY} bodies", "a list of JSON objects", bodies)
    for body in bodies:
        if not isinstance(body.get("net"), (dict, type(None))):
            raise _bad(path, f"{PROVENANCE_KEY} net", "a JSON object or null", body["net"])


def _check_cell(value: object, path: str) -> None:
    array = None
    if isinstance(value, (list, tuple, np.ndarray)):
        try:
            array = np.asarray(value)
        except ValueError:  # a ragged list
            pass
    if array is None or array.dtype.kind not in "iuf" or array.size != 9:
        raise _bad(path, CELL_KEY, "9 numbers (the cell vectors, flat)", value)


_JSON_CHECKS = {COLUMNS_KEY: _check_columns, UNIFORM_KEY: _check_uniform,
                PROVENANCE_KEY: _check_provenance}


def checked_metadata(metadata: Mapping[str, Any], path: str) -> dict[str, Any]:
    """Check the type of every ``sph_*`` value that ase_sph reads back.

    ``sph_format`` and ``sph_count`` must be whole numbers; ``sph_columns``,
    ``sph_uniform`` and ``sph_provenance`` JSON text of an object of the
    right shape; ``sph_cell`` nine numbers. Other keys are passed on.

    Parameters
    ----------
    metadata : mapping
        The metadata as the file gave it.
    path : str
        The file, named in every message.

    Returns
    -------
    dict
        A copy of ``metadata``.

    Raises
    ------
    FormatError
        For a value of the wrong type or shape; names the file, the key and
        the value.
    """
    info = dict(metadata)
    for key in _INTEGER_KEYS:
        if key in info:
            _check_integer(info, key, path)
    for key in _JSON_KEYS:
        if key in info:
            _JSON_CHECKS[key](_json_value(info, key, path), path)
    if info.get(CELL_KEY) is not None:
        _check_cell(info[CELL_KEY], path)
    return info


def check_count(metadata: Mapping[str, Any], n: int, path: str) -> None:
    """Refuse a file whose ``sph_count`` is not the ``n`` particles it holds.

    Files written before ``sph_count`` existed are taken as they are.

    Raises
    ------
    FormatError
        Naming the file and both counts.
    """
    if COUNT_KEY in metadata and int(metadata[COUNT_KEY]) != n:
        raise FormatError(f"{path!r}: holds {n} particles but was written with "
                          f"{int(metadata[COUNT_KEY])} ({COUNT_KEY}); the file is truncated "
                          "or was edited")


def build_set(columns: Mapping[str, np.ndarray], metadata: Mapping[str, Any],
              path: str) -> ParticleSet:
    """:meth:`ParticleSet.from_metadata`, with every complaint naming the file.

    The set refuses non-finite or non-positive values with ColumnError and
    a bad cell with InputError; read from a file, those are the file's
    faults. ``metadata`` should have passed :func:`checked_metadata`.

    Raises
    ------
    FormatError
        For a bad column or metadata value; names the file.
    """
    try:
        return ParticleSet.from_metadata(columns, metadata, path=path)
    except FormatError:
        raise  # names the file already
    except ValueError as exc:
        raise FormatError(f"{path!r}: {exc}") from exc
    except (TypeError, KeyError) as exc:
        # checked_metadata should have caught these; keep the cause chained
        # so that a slip in ase_sph itself still shows where it happened.
        raise FormatError(f"{path!r}: malformed metadata ({type(exc).__name__}: {exc})") from exc


# --- flat arrays back to columns ------------------------------------------


def column_layout(metadata: Mapping[str, Any], path: str) -> dict[str, int]:
    """``{column: width}`` that a file holds: from ``sph_columns``, else the required five.

    Raises
    ------
    FormatError
        If ``sph_columns`` is not JSON text of ``{name: [dtype, width]}``.
    """
    if COLUMNS_KEY in metadata:
        kinds = _json_value(metadata, COLUMNS_KEY, path)
        _check_columns(kinds, path)
        return {str(name): int(kind[1]) for name, kind in kinds.items()}
    return {name: (3 if name == "positions" else 1) for name in REQUIRED}


def unflatten(flat: Mapping[str, np.ndarray], layout: Mapping[str, int], path: str,
              *, optional: tuple[str, ...] = ("volume",)) -> dict[str, np.ndarray]:
    """Put flat arrays together into the columns of ``layout``.

    Raises
    ------
    FormatError
        If a column's flat array is missing (except those in ``optional``),
        is not one-dimensional, or the arrays differ in length; names ``path``.
    """
    columns: dict[str, np.ndarray] = {}
    for name, width in layout.items():
        names = flat_names(name, width)
        missing = [flat_name for flat_name in names if flat_name not in flat]
        if missing:
            if name in optional:
                continue
            raise FormatError(f"{path!r}: column {name!r} lacks {missing}")
        parts = [np.asarray(flat[flat_name]) for flat_name in names]
        shapes = {flat_name: part.shape for flat_name, part in zip(names, parts) if part.ndim != 1}
        if shapes:
            raise FormatError(f"{path!r}: column {name!r} must be flat arrays, got shapes {shapes}")
        sizes = {flat_name: len(part) for flat_name, part in zip(names, parts)}
        if len(set(sizes.values())) > 1:
            raise FormatError(f"{path!r}: column {name!r} has parts of different lengths {sizes}")
        columns[name] = parts[0] if width == 1 else np.column_stack(parts)
    lengths = {name: len(array) for name, array in columns.items()}
    if len(set(lengths.values())) > 1:
        raise FormatError(f"{path!r}: columns of different lengths {lengths}")
    return columns


def row_count(columns: Mapping[str, np.ndarray]) -> int:
    """Number of rows of the columns :func:`unflatten` made (0 for none)."""
    return len(next(iter(columns.values()))) if columns else 0
