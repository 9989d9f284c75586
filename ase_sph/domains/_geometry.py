"""Geometry the shipped shapes share: chords of lines through slabs and balls, distances.

Private to :mod:`ase_sph.domains`: the solid shapes (:mod:`.shapes`) and the
plane regions (:mod:`.planar`) build their chords, row intervals and signed
distances from these, so that both compute them by the same operations.

Glossary
--------
chord
    The interval of ``t`` for which a line ``p + t * d`` lies in a convex
    shape: ``(t_lo, t_hi)``, empty (``t_lo > t_hi``) where the line misses.
slab
    The points between two parallel planes, ``lo <= x_k <= hi`` along one
    axis (or one direction): a box is three slabs, a capped cylinder a slab
    and an infinite cylinder.
excess
    How far a point lies beyond one pair of faces (negative inside): the
    terms from which :func:`capped_distance` makes an exact distance.

Lengths in any consistent unit; ``t`` in units of the direction's length.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..errors import DomainError

__all__ = [
    "ball_chord",
    "ball_chords",
    "box_distance",
    "capped_distance",
    "chord_roots",
    "intervals_from_chord",
    "points_array",
    "slab",
]

FloatArray = NDArray[np.float64]

#: The chord of a line that misses: ``t_lo > t_hi``.
EMPTY = (np.inf, -np.inf)


def points_array(points: np.ndarray) -> np.ndarray:
    """``points`` as an (n, 3) float64 array.

    Raises
    ------
    DomainError
        Unless ``points`` has shape (n, 3).
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise DomainError(f"points must be an (n, 3) array, got shape {points.shape}")
    return points


def slab(p: np.ndarray, d: float, lo: float, hi: float):
    """Interval of t with lo <= p + t d <= hi, for arrays p and a scalar d."""
    if d == 0.0:
        inside = (p >= lo) & (p <= hi)
        return np.where(inside, -np.inf, np.inf), np.where(inside, np.inf, -np.inf)
    # A direction nearly parallel to the slab overflows to +-inf: still right.
    with np.errstate(over="ignore"):
        a, b = (lo - p) / d, (hi - p) / d
    return np.minimum(a, b), np.maximum(a, b)


def ball_chords(q: np.ndarray, d: np.ndarray, radii: tuple[float, ...]):
    """Intervals of t with |q + t d| <= radius, rows of q against one d, for each radius."""
    a = float(d @ d)
    qq = np.einsum("ij,ij->i", q, q)
    if a == 0.0:
        inside = [qq <= radius**2 for radius in radii]
        return [(np.where(i, -np.inf, np.inf), np.where(i, np.inf, -np.inf)) for i in inside]
    b = q @ d
    return [chord_roots(b, qq, a, radius) for radius in radii]


def ball_chord(q: np.ndarray, d: np.ndarray, radius: float):
    """Interval of t with |q + t d| <= radius, rows of q against one d."""
    return ball_chords(q, d, (radius,))[0]


def chord_roots(b: np.ndarray, qq: np.ndarray, a: float, radius: float):
    """Roots t of ``a t^2 + 2 b t + qq = radius^2``: the chord of a ball (a > 0)."""
    disc = b * b - a * (qq - radius**2)
    root = np.sqrt(np.maximum(disc, 0.0))
    missed = disc < 0
    return (
        np.where(missed, EMPTY[0], (-b - root) / a),
        np.where(missed, EMPTY[1], (-b + root) / a),
    )


def intervals_from_chord(t_lo: np.ndarray, t_hi: np.ndarray):
    """A convex shape's chords as intervals: one per row that meets the shape."""
    rows = np.flatnonzero(t_lo <= t_hi)
    return rows.astype(np.int64), t_lo[rows], t_hi[rows]


def capped_distance(outside: list[np.ndarray]) -> np.ndarray:
    """Signed distance of an intersection of slabs, from each slab's excess.

    ``outside[k]`` is how far a point lies beyond the k-th pair of faces
    (negative inside). Exact for boxes and capped cylinders.
    """
    # The sums and maxima run pair by pair in the order given: the same
    # operations as a reduction over a stacked (k, n) array, without the stack.
    square = np.zeros_like(outside[0])
    largest = np.full_like(outside[0], -np.inf)
    for excess in outside:
        positive = np.maximum(excess, 0.0)
        square += positive * positive
        np.maximum(largest, excess, out=largest)
    return np.sqrt(square) + np.minimum(largest, 0.0)


def box_distance(points: np.ndarray, lo: np.ndarray, hi: np.ndarray, dim: int) -> np.ndarray:
    """Exact signed distance to the axis box ``lo <= x <= hi`` over the first ``dim`` axes.

    Parameters
    ----------
    points : (n, >= dim) float64
        The points (length unit).
    lo, hi : (>= dim,) float64
        The box's corners (length unit).
    dim : int
        Axes measured: 3 for a box, 2 for a rectangle of the plane (in-plane
        distance).

    Returns
    -------
    (n,) float64
        Negative inside.
    """
    center, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return capped_distance([np.abs(points[:, k] - center[k]) - half[k] for k in range(dim)])
