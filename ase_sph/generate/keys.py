"""Integer lattice keys (cell index and site) found again from positions.

Formats that cannot store the keys call :func:`with_lattice_keys` on
reading: every body's particles are keyed on that body's own net and
origin.
"""

from __future__ import annotations

import numpy as np

from ..particles import ParticleSet
from .placement import lattice_keys

__all__ = ["with_lattice_keys"]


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
