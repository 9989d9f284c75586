"""Columns as the flat, named 1-d arrays that tables and HDF5 files hold.

A (n, k) column becomes k flat arrays named by the schema (``x``, ``y``,
``z`` for positions; ``name_0`` ... for a user's vector column); the
metadata's ``sph_columns`` says how to put them together again.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from ..errors import FormatError
from ..particles import ParticleSet
from ..provenance import decode_json
from ..schema import REQUIRED, flat_names

__all__ = ["column_layout", "flatten", "unflatten"]


def flatten(ps: ParticleSet) -> dict[str, np.ndarray]:
    """``{flat name: (n,) array}`` of every column, in the set's column order."""
    flat: dict[str, np.ndarray] = {}
    for name, array in ps.columns.items():
        array = np.asarray(array)
        width = 1 if array.ndim == 1 else array.shape[1]
        parts = [array] if array.ndim == 1 else [array[:, k] for k in range(width)]
        flat.update(zip(flat_names(name, width), parts))
    return flat


def column_layout(metadata: Mapping[str, Any], path: str) -> dict[str, int]:
    """``{column: width}`` that a file holds: from ``sph_columns``, else the required five."""
    if "sph_columns" in metadata:
        kinds = decode_json(str(metadata["sph_columns"]), path)
        try:
            return {str(name): int(kind[1]) for name, kind in kinds.items()}
        except (AttributeError, IndexError, TypeError, ValueError):
            raise FormatError(f"{path!r}: malformed sph_columns {kinds!r}") from None
    return {name: (3 if name == "positions" else 1) for name in REQUIRED}


def unflatten(flat: Mapping[str, np.ndarray], layout: Mapping[str, int], path: str,
              *, optional: tuple[str, ...] = ("volume",)) -> dict[str, np.ndarray]:
    """Put flat arrays together into the columns of ``layout``.

    Raises
    ------
    FormatError
        If a column's flat array is missing (except those in ``optional``)
        or the arrays differ in length; names ``path``.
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
        columns[name] = parts[0] if width == 1 else np.column_stack(parts)
    lengths = {name: len(array) for name, array in columns.items()}
    if len(set(lengths.values())) > 1:
        raise FormatError(f"{path!r}: columns of different lengths {lengths}")
    return columns
