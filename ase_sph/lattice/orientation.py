"""Nets turned to a crystal direction.

:func:`orient` turns a net so that a direction of its cell, ``[u v w]`` in
the basis of the net's own (conventional) cell vectors, points along
Cartesian z (:func:`ase_sph.generate.periodic.periodic_box` then finds a box
that the turned net tiles). Lengths in the net's unit.
"""

from __future__ import annotations

import itertools
import math
from numbers import Real

import numpy as np
from ase import Atoms
from numpy.typing import NDArray

from ..errors import InputError
from .nets import as_atoms

__all__ = ["orient", "orientation_matrix"]

FloatArray = NDArray[np.float64]

# Directions closer than this (sine of the angle) are parallel or perpendicular.
ANGLE_TOL = 1e-9


def _is_number(item: object) -> bool:
    # numpy's bool is no Real, Python's is: both are slips here, as are strings,
    # which float() would read ("1" is not an index).
    return isinstance(item, Real) and not isinstance(item, bool)


def _direction(name: str, value: object, cell: FloatArray) -> FloatArray:
    """The Cartesian vector ``u a + v b + w c`` of ``[u v w]``, of finite non-zero length.

    Parameters
    ----------
    name : str
        The parameter's name, for the error message.
    value : (3,) numbers
        The direction in the basis of the cell vectors.
    cell : (3, 3) float64
        The cell vectors, one a row (length unit).

    Raises
    ------
    InputError
        For anything but three real numbers (booleans and strings too), for
        zero or non-finite ones, and for indices whose Cartesian vector
        overflows or underflows (``(1e308,) * 3``), which has no direction.
    """
    if isinstance(value, np.ndarray):
        # A bool array's .tolist() gives bools, refused below like any other.
        items: list[object] | None = value.reshape(-1).tolist()
    else:
        items = list(value) if isinstance(value, (list, tuple)) else None
    if items is None or len(items) != 3 or not all(_is_number(item) for item in items):
        raise InputError(f"{name} must be three numbers [u, v, w], got {value!r}")
    array = np.array(items, dtype=np.float64)
    if not np.isfinite(array).all() or not array.any():
        raise InputError(f"{name} must be three finite numbers [u, v, w], not all zero, "
                         f"got {value!r}")
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        vector = array @ cell
        squared = float(vector @ vector)
    # The norm is taken from the squared length: unless that is a finite normal
    # float, the unit vector comes out inf, zero or inexact (no rotation at all).
    if not (math.isfinite(squared) and squared >= np.finfo(np.float64).tiny):
        raise InputError(f"{name}={array.tolist()} has no direction in float64: the squared "
                         f"length of u a + v b + w c is {squared:g}; give indices of ordinary "
                         "size")
    return vector


def integer_combinations(reach: int) -> NDArray[np.int64]:
    """Integer vectors n with |n_i| <= reach, n != 0, shortest in index first."""
    values = np.arange(-reach, reach + 1)
    n = np.array(list(itertools.product(values, values, values)), dtype=np.int64)
    n = n[np.abs(n).sum(axis=1) > 0]
    return n[np.argsort(np.abs(n).max(axis=1), kind="stable")]


def _shortest_perpendicular(cell: FloatArray, axis: FloatArray, reach: int = 4) -> FloatArray:
    """The shortest lattice vector ``n @ cell`` perpendicular to ``axis``."""
    vectors = integer_combinations(reach) @ cell
    length = np.linalg.norm(vectors, axis=1)
    cosine = np.abs(vectors @ axis) / length
    candidates = np.flatnonzero(cosine <= ANGLE_TOL)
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
    e3 = _direction("z", z, cell)
    e3 /= np.linalg.norm(e3)
    if x is None:
        e1 = _shortest_perpendicular(cell, e3)
    else:
        e1 = _direction("x", x, cell)
        sine = abs(float(e1 @ e3)) / float(np.linalg.norm(e1))
        if sine > ANGLE_TOL:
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
