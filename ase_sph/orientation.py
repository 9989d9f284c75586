"""Nets turned to a crystal direction, and boxes that such nets tile periodically.

:func:`orient` turns a net so that a direction of its cell, ``[u v w]`` in
the basis of the net's own (conventional) cell vectors, points along
Cartesian z; :func:`periodic_box` finds the box nearest a wished size whose
edges are whole lattice vectors of the (turned or not) net, so that
``ase_sph.fill(box, net, periodic=True)`` makes one cell of an infinite
crystal. Lengths in the net's unit.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ase import Atoms
from numpy.typing import NDArray

from .domains.shapes import Box
from .errors import InputError, validate_positive_int
from .nets import as_atoms

__all__ = ["PeriodicBox", "orient", "orientation_matrix", "periodic_box"]

FloatArray = NDArray[np.float64]

# Directions closer than this (sine of the angle) are parallel or perpendicular.
_ANGLE_TOL = 1e-9


def _direction(name: str, value: object) -> FloatArray:
    """Three finite numbers, not all zero (Miller indices of a direction)."""
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} must be three numbers [u, v, w], got {value!r}")
    try:
        array = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be three numbers [u, v, w], got {value!r}") from None
    if array.shape != (3,) or not np.isfinite(array).all() or not array.any():
        raise InputError(f"{name} must be three finite numbers [u, v, w], not all zero, "
                         f"got {value!r}")
    return array


def _combinations(reach: int) -> NDArray[np.int64]:
    """Integer vectors n with |n_i| <= reach, n != 0, shortest in index first."""
    values = np.arange(-reach, reach + 1)
    n = np.array(list(itertools.product(values, values, values)), dtype=np.int64)
    n = n[np.abs(n).sum(axis=1) > 0]
    return n[np.argsort(np.abs(n).max(axis=1), kind="stable")]


def _shortest_perpendicular(cell: FloatArray, axis: FloatArray, reach: int = 4) -> FloatArray:
    """The shortest lattice vector ``n @ cell`` perpendicular to ``axis``."""
    vectors = _combinations(reach) @ cell
    length = np.linalg.norm(vectors, axis=1)
    cosine = np.abs(vectors @ axis) / length
    candidates = np.flatnonzero(cosine <= _ANGLE_TOL)
    if candidates.size == 0:
        raise InputError(
            f"no lattice vector within {reach} cells is perpendicular to z={axis.tolist()}; "
            "give x explicitly"
        )
    # Shortest, then the one nearest +x then +y for a stable choice.
    best = min(candidates.tolist(), key=lambda k: (round(length[k] / length[candidates].min(), 9),
                                                   -vectors[k, 0], -vectors[k, 1]))
    return vectors[best]


def orientation_matrix(net: Atoms, *, z: object, x: object = None) -> FloatArray:
    """Rotation R (3, 3) that turns ``z`` to Cartesian z and ``x`` to Cartesian x.

    Parameters
    ----------
    net : ase.Atoms
        The net; ``z`` and ``x`` are in the basis of its cell vectors.
    z : (3,) numbers
        Direction ``[u v w]``: the Cartesian vector ``u a + v b + w c``.
    x : (3,) numbers, optional
        A direction perpendicular to ``z`` to turn to Cartesian x. Default:
        the shortest lattice vector perpendicular to ``z``.

    Returns
    -------
    (3, 3) float64
        Proper rotation (det +1); a vector v turns to ``R @ v``.

    Raises
    ------
    InputError
        For a zero or non-finite direction, or an ``x`` not perpendicular to ``z``.
    """
    atoms = as_atoms(net)
    cell = np.asarray(atoms.cell[:], dtype=np.float64)
    e3 = _direction("z", z) @ cell
    e3 /= np.linalg.norm(e3)
    if x is None:
        e1 = _shortest_perpendicular(cell, e3)
    else:
        e1 = _direction("x", x) @ cell
        sine = abs(float(e1 @ e3)) / float(np.linalg.norm(e1))
        if sine > _ANGLE_TOL:
            angle = math.degrees(math.acos(min(1.0, sine)))
            raise InputError(f"x={np.asarray(x).tolist()} must be perpendicular to "
                             f"z={np.asarray(z).tolist()}; they are {angle:.6g} degrees apart")
        e1 = e1 - (e1 @ e3) * e3
    e1 = e1 / np.linalg.norm(e1)
    return np.stack([e1, np.cross(e3, e1), e3])


def orient(net: Atoms, *, z: object = None, x: object = None,
           rotation: object = None) -> Atoms:
    """A copy of the net turned so that its direction ``z`` points along Cartesian z.

    Parameters
    ----------
    net : ase.Atoms
        Any periodic net; it is not changed.
    z : (3,) numbers
        Direction ``[u v w]`` in the basis of the net's cell vectors (for
        the cubic nets of :func:`ase_sph.net`, the usual Miller direction).
    x : (3,) numbers, optional
        Direction perpendicular to ``z`` to turn to Cartesian x; default the
        shortest lattice vector perpendicular to ``z``.
    rotation : (3, 3) array, optional
        A proper rotation to apply instead of ``z`` and ``x``.

    Returns
    -------
    ase.Atoms
        Positions and cell turned together: the same net (shells, space
        group, volume per particle) in another frame. ``info["ase_sph_rotation"]``
        holds the rotation.

    Raises
    ------
    InputError
        Unless exactly one of ``z`` and ``rotation`` is given, for a
        rotation that is not proper and orthogonal, or a bad direction.
    """
    atoms = as_atoms(net)
    if (z is None) == (rotation is None):
        raise InputError("orient needs exactly one of z (a direction) and rotation (a matrix)")
    if rotation is None:
        matrix = orientation_matrix(atoms, z=z, x=x)
    else:
        if x is not None:
            raise InputError("x goes with z; a rotation matrix already fixes x")
        matrix = _rotation(rotation)
    if not atoms.pbc[2] and not np.allclose(matrix[2], [0.0, 0.0, 1.0], rtol=0, atol=1e-12):
        raise InputError(
            "a two-dimensional net stays in its plane: orient it with a rotation about z "
            f"(rotation= a matrix whose last row is (0, 0, 1)), got {np.round(matrix, 6).tolist()}"
        )
    turned = atoms.copy()
    turned.set_cell(np.asarray(atoms.cell[:], dtype=np.float64) @ matrix.T, scale_atoms=False)
    turned.positions = np.asarray(atoms.positions, dtype=np.float64) @ matrix.T
    previous = np.asarray(atoms.info.get("ase_sph_rotation", np.eye(3)), dtype=np.float64)
    turned.info["ase_sph_rotation"] = (matrix @ previous).tolist()
    return turned


def _rotation(value: object) -> FloatArray:
    try:
        matrix = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"rotation must be a 3 x 3 matrix, got {value!r}") from None
    if matrix.shape != (3, 3) or not np.isfinite(matrix).all():
        raise InputError(f"rotation must be a 3 x 3 matrix of finite numbers, got {value!r}")
    error = float(np.abs(matrix @ matrix.T - np.eye(3)).max())
    if error > 1e-9 or np.linalg.det(matrix) < 0:
        raise InputError(f"rotation must be proper and orthogonal (R R^T = 1, det R = +1); "
                         f"R R^T is off by {error:.3g}, det R = {np.linalg.det(matrix):.6g}")
    return matrix


# --- periodic boxes -----------------------------------------------------------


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
    n = _combinations(reach)
    vectors = n @ cell
    length = np.linalg.norm(vectors, axis=1)
    chosen = np.empty((3, 3), dtype=np.int64)
    exact = np.zeros(3, dtype=np.int64)
    for k in range(3):
        along = vectors[:, k] / length
        off = np.sqrt(np.clip(1.0 - along**2, 0.0, None))
        candidates = np.flatnonzero((along > 0) & (off <= _ANGLE_TOL))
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
    repeats = np.maximum(np.round(wished / periods), 1).astype(np.int64)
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
