"""Joining particle sets: one set of many bodies."""

from __future__ import annotations

import numpy as np

from ..errors import ColumnError, InputError
from .provenance import Provenance
from .schema import COLUMNS, ordered
from .set import ParticleSet

__all__ = ["concat"]


#: Columns a part of a concat may lack: it gets zeros (at rest, no normal, no
#: species: ASE's placeholder X).
_ZERO_BY_DEFAULT = ("velocity", "internal_energy", "pressure", "normal", "numbers")


def concat(*sets: ParticleSet) -> ParticleSet:
    """Join particle sets into one.

    Every part keeps its ``type`` column (a part without one takes its
    body's type, 0 by default) and its bodies; ``ids``, where any part has
    them, are renumbered part by part so that they stay unique (a part
    without ids gets 1..n first). A part without ``velocity``,
    ``internal_energy``, ``pressure``, ``normal`` or ``numbers`` gets zeros
    (``numbers`` 0: ASE's placeholder ``X``, a part made from a named net);
    other optional columns must be in every part.

    Raises
    ------
    InputError
        For no sets, or periodic parts with different cells.
    ColumnError
        If an optional column is in some parts only.
    """
    if not sets:
        raise InputError("concat needs at least one particle set")
    for ps in sets:
        if not isinstance(ps, ParticleSet):
            raise InputError(f"concat joins ParticleSets, got {type(ps).__name__}")
    cell = _common_cell(sets)
    names = ordered(dict.fromkeys(name for ps in sets for name in ps.columns))
    columns: dict[str, np.ndarray] = {}
    for name in names:
        columns[name] = np.concatenate([_part_column(ps, name) for ps in sets])
    if "ids" in names:
        columns["ids"] = _renumbered_ids(sets)
    dims = sorted({ps.dim for ps in sets})
    if len(dims) > 1:
        raise InputError(f"concat cannot join sets of different dimensions, got dim {dims}")
    bodies = tuple(body for ps in sets for body in ps.provenance.bodies)
    return ParticleSet._adopt(columns, cell=cell, provenance=Provenance(bodies), dim=dims[0])


def _part_column(ps: ParticleSet, name: str) -> np.ndarray:
    if name in ps.columns:
        return np.asarray(ps.columns[name])
    if name == "type":
        body = ps.provenance.single
        return np.full(len(ps), 0 if body is None else body.type, dtype=COLUMNS["type"].dtype)
    if name == "ids":
        return np.arange(1, len(ps) + 1, dtype=np.int64)
    if name in _ZERO_BY_DEFAULT:
        # A fluid at rest with no normals beside a wall that has them.
        spec = COLUMNS[name]
        return np.zeros((len(ps), *spec.shape), dtype=spec.dtype)
    raise ColumnError(f"column {name!r} is in some of the sets only; add it to every set "
                      "with with_columns() first")


def _renumbered_ids(sets: tuple[ParticleSet, ...]) -> np.ndarray:
    parts, offset = [], 0
    for ps in sets:
        ids = _part_column(ps, "ids")
        parts.append(ids + offset)
        offset += int(ids.max()) if ids.size else 0
    return np.concatenate(parts)


def _common_cell(sets: tuple[ParticleSet, ...]) -> np.ndarray | None:
    cells = [ps.cell for ps in sets if ps.cell is not None]
    if not cells:
        return None
    if len(cells) < len(sets) or any(not np.array_equal(c, cells[0]) for c in cells):
        raise InputError("concat joins periodic sets only when they share one cell")
    return cells[0]
