"""A net's basis in fractional coordinates of its cell.

This is lattice knowledge, owned here rather than by the fill engine: the
value of a net (:class:`ase_sph.particles.provenance.Net`), the default
origin of a fill and the lattice paths all read the basis the same way, and
the net's value sits below the engine.
"""

from __future__ import annotations

import numpy as np
from ase import Atoms

__all__ = ["basis_fractions"]


def basis_fractions(net: Atoms) -> np.ndarray:
    """Return the basis particles' fractional coordinates wrapped into [0, 1).

    Parameters
    ----------
    net : ase.Atoms
        A periodic unit cell; its positions (length unit) are the basis.

    Returns
    -------
    numpy.ndarray
        ``(s, 3)`` float64 fractions of the cell vectors, each in ``[0, 1)``,
        one row per basis particle in the order of ``net.positions``.
    """
    cell = np.asarray(net.cell[:], dtype=np.float64)
    fractions = np.linalg.solve(cell.T, np.asarray(net.positions, dtype=np.float64).T).T
    # A site a rounding error off a cell face (0.9999999999999999 from a
    # rotated cell) is on it: wrapped to 0, or its key and the fill's rows
    # would disagree by one cell.
    nearest = np.round(fractions)
    fractions = np.where(np.abs(fractions - nearest) <= 1e-12, nearest, fractions)
    fractions -= np.floor(fractions)
    # floor can leave exactly 1.0 after rounding of tiny negatives.
    fractions[fractions >= 1.0] = 0.0
    return fractions
