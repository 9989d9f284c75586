"""Integer lattice keys (cell index and site) found again from positions.

Formats that cannot store the keys call :func:`with_lattice_keys` on
reading: every body's particles are keyed on that body's own net and
origin.
"""

from __future__ import annotations

import numpy as np

from ..particles import ParticleSet
from .points import LatticePoints

__all__ = ["lattice_keys", "with_lattice_keys"]


def with_lattice_keys(ps: ParticleSet) -> ParticleSet:
    """``ps`` with ``site`` and ``cell_index`` found again from each body's net and origin.

    A set some of whose bodies lack a net or an origin, or whose points are
    off their net (moved, edited), is returned without them.
    """
    bodies = ps.provenance.bodies
    if not bodies or any(b.net is None or b.origin is None for b in bodies):
        return ps
    types = ps.columns.get("type")
    if len(bodies) > 1 and types is None:
        return ps
    site = np.zeros(len(ps), dtype=np.int8)
    cell_index = np.zeros((len(ps), 3), dtype=np.int32)
    for body in bodies:
        # One body owns every particle, whatever its type column says.
        mask = (np.ones(len(ps), dtype=bool) if len(bodies) == 1 or types is None
                else np.asarray(types) == body.type)
        keys = lattice_keys(ps.positions[mask], body.net.cell, body.net.basis,  # type: ignore[union-attr]
                            body.origin)  # type: ignore[arg-type]
        if keys is None:
            return ps
        site[mask], cell_index[mask] = keys.site, keys.cell_index
    return ps.with_columns(site=site, cell_index=cell_index)


def lattice_keys(positions: np.ndarray, cell: np.ndarray, fractions: np.ndarray,
                 origin: np.ndarray) -> LatticePoints | None:
    """The integer keys (cell index, site) of points of a net, found from positions.

    Returns None when a point is not a lattice point of the net (to 1e-6 of
    a cell), for instance after the set was moved.
    """
    relative = np.linalg.solve(cell.T, (np.asarray(positions) - origin).T).T
    best = np.full(len(relative), np.inf)
    site = np.zeros(len(relative), dtype=np.int8)
    index = np.zeros((len(relative), 3), dtype=np.int64)
    for b, f in enumerate(fractions):
        n = np.round(relative - f)
        miss = np.abs(relative - f - n).max(axis=1)
        better = miss < best
        best[better], site[better], index[better] = miss[better], b, n[better]
    if len(best) and best.max() > 1e-6:
        return None
    return LatticePoints(np.asarray(positions), index.astype(np.int32), site)
