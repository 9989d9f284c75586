"""Boxes that a net tiles periodically.

:func:`periodic_box` finds the box nearest a wished size whose edges are
whole lattice vectors of a (turned, :func:`ase_sph.orient`, or not) net, so
that ``ase_sph.fill(box, net, periodic=True)`` makes one cell of an infinite
crystal. Lengths in the net's unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ase import Atoms
from numpy.typing import NDArray

from ..domains.shapes import Box
from ..errors import InputError, validate_positive_int
from ..lattice.nets import as_atoms
from ..lattice.orientation import ANGLE_TOL, integer_combinations

__all__ = ["PeriodicBox", "periodic_box"]

FloatArray = NDArray[np.float64]

# Cells a supercell may hold (log2): its count and entries stay exact in int64.
_LOG2_MAX_CELLS = 62.0


@dataclass(frozen=True, eq=False)
class PeriodicBox:
    """A box that whole lattice vectors of a net span, with how it was found.

    Attributes
    ----------
    box : Box
        The box, ``lo`` to ``lo + edges``; pass it to ``fill(..., periodic=True)``.
    supercell : (3, 3) int64
        Rows: the box's edge vectors as integer combinations of the net's
        cell vectors (``supercell @ cell``).
    strain : (3, 3) float64
        Small strain that would turn the supercell's vectors into the box's
        edges; zero (to rounding) when the lattice fits exactly.
    exact : bool
        The lattice fits: every edge vector is along its axis to 1e-9.
    """

    box: Box
    supercell: np.ndarray
    strain: np.ndarray

    @property
    def exact(self) -> bool:
        return self.max_strain <= 1e-9

    @property
    def max_strain(self) -> float:
        """Largest strain component (dimensionless)."""
        return float(np.abs(self.strain).max())

    @property
    def cells(self) -> int:
        """Cells of the net the box holds (times the net's basis: its particle count)."""
        return int(round(abs(np.linalg.det(self.supercell))))

    def as_dict(self) -> dict[str, Any]:
        return {"lo": self.box.lo.tolist(), "hi": self.box.hi.tolist(),
                "supercell": self.supercell.tolist(), "strain": self.strain.tolist(),
                "exact": self.exact}

    def __repr__(self) -> str:
        fit = "exact" if self.exact else f"strain {self.max_strain:.3g}"
        return f"PeriodicBox({self.box!r}, supercell={self.supercell.tolist()}, {fit})"


def _axis_vectors(cell: FloatArray, reach: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """For each axis, the shortest combination along it, or the nearest to it.

    Returns the (3, 3) integer combinations and, per axis, whether it is exact.
    """
    n = integer_combinations(reach)
    vectors = n @ cell
    length = np.linalg.norm(vectors, axis=1)
    chosen = np.empty((3, 3), dtype=np.int64)
    exact = np.zeros(3, dtype=np.int64)
    for k in range(3):
        along = vectors[:, k] / length
        off = np.sqrt(np.clip(1.0 - along**2, 0.0, None))
        candidates = np.flatnonzero((along > 0) & (off <= ANGLE_TOL))
        if candidates.size:
            chosen[k] = n[candidates[np.argmin(length[candidates])]]
            exact[k] = 1
        else:
            forward = np.flatnonzero(along > 0)
            chosen[k] = n[forward[np.argmin(off[forward] + 1e-6 * length[forward] / length.max())]]
    return chosen, exact


def periodic_box(net: Atoms, *, lo: object = (0.0, 0.0, 0.0), size: object,
                 max_cells: int = 6) -> PeriodicBox:
    """The box nearest ``size`` whose edges are whole lattice vectors of the net.

    Searches the integer combinations ``n @ cell`` (``|n_i| <= max_cells``)
    for the shortest vector along each Cartesian axis and repeats it to the
    wished length. Where no combination lies along an axis (a net turned to
    an irrational direction, or too few cells searched) the nearest one is
    taken and the strain that would make it fit is reported.

    Parameters
    ----------
    net : ase.Atoms
        Any periodic net, turned or not (:func:`orient`).
    lo : (3,) float
        The box's lower corner (length unit).
    size : (3,) float or float
        The wished edge lengths (length unit); each edge is the whole number
        of periods (at least one) nearest to it.
    max_cells : int
        How far the search goes, in cells along each cell vector.

    Returns
    -------
    PeriodicBox
        The box, the supercell matrix and the strain.

    Raises
    ------
    InputError
        For a bad ``lo``, ``size`` or ``max_cells``.
    """
    atoms = as_atoms(net)
    if not atoms.pbc[2]:
        raise InputError("periodic_box fits three-dimensional nets; for a two-dimensional net "
                         "take a Rectangle of whole cells (periodic=True checks it)")
    reach = validate_positive_int("max_cells", max_cells)
    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    corner = _point("lo", lo)
    wished = np.broadcast_to(np.asarray(size, dtype=np.float64), (3,)).copy() \
        if np.ndim(np.asarray(size, dtype=object)) == 0 else _point("size", size)
    if not (np.isfinite(wished).all() and (wished > 0).all()):
        raise InputError(f"size must be positive finite lengths, got {size!r}")
    combination, _ = _axis_vectors(cell, reach)
    vectors = combination @ cell
    periods = np.linalg.norm(vectors, axis=1)
    periods_wished = np.maximum(np.round(wished / periods), 1.0)
    # The supercell's entries and its cell count are int64: a size of so many
    # periods that they would wrap is refused before any integer is made.
    # (Counted in logarithms: the count itself may overflow a float.)
    log_cells = float(np.log2(periods_wished).sum()) + math.log2(abs(np.linalg.det(combination)))
    if not log_cells < _LOG2_MAX_CELLS:
        raise InputError(f"size {size!r} is 2**{log_cells:.4g} cells of the net, more than a "
                         f"supercell can count (2**{_LOG2_MAX_CELLS:g}); give a smaller size")
    repeats = periods_wished.astype(np.int64)
    supercell = combination * repeats[:, None]
    edges = supercell @ cell
    lengths = np.linalg.norm(edges, axis=1)
    # Strain taking the supercell's edge vectors to the box's: edges @ G = diag(lengths).
    deformation = np.linalg.solve(edges, np.diag(lengths))
    strain = 0.5 * (deformation + deformation.T) - np.eye(3)
    strain[np.abs(strain) < 1e-12] = 0.0
    # The box's edges are the supercell's diagonal: exactly what fill checks.
    diagonal = np.where(np.abs(strain).max() <= 1e-9, np.diag(edges), lengths)
    return PeriodicBox(Box(corner, corner + diagonal), supercell, strain)


def _point(name: str, value: object) -> FloatArray:
    try:
        array = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be three finite numbers, got {value!r}") from None
    if array.shape != (3,) or not np.isfinite(array).all():
        raise InputError(f"{name} must be three finite numbers, got {value!r}")
    return array
