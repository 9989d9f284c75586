"""Floating-point error bounds of a convex shape's rows: what lets a fill skip tests.

A fill of a convex shape with an exact signed distance (a
:class:`~ase_sph.domains.ChordDomain` that declares
``signed_distance_is_exact``) tests only a few candidates at the ends of
each row, or none. These bounds say by how much rounding may move a
computed signed distance or a computed chord end, so that what is skipped
is decided the same way the test would decide it. The shape answers its own
part of each bound (``distance_rounding``, ``chord_rounding``).
"""

from __future__ import annotations

import math

import numpy as np

from ..domains.protocol import ChordDomain

__all__ = ["cell_reach", "chord_error", "coordinate_extent", "inner_pad", "is_exact_convex",
           "outer_candidates_out", "rounding_margin"]


def is_exact_convex(domain: object) -> bool:
    """A convex shape that cuts rows itself and whose signed distance is the exact distance.

    The :class:`~ase_sph.domains.protocol.ChordDomain` capability, declared
    exact: the shipped Box, Sphere and Cylinder, or a user's shape that
    offers the same.
    """
    return isinstance(domain, ChordDomain) and domain.signed_distance_is_exact is True


def cell_reach(cell: np.ndarray) -> float:
    """The summed lengths of the cell vectors: how far one cell reaches (length unit)."""
    return float(np.linalg.norm(cell, axis=1).sum())


def coordinate_extent(cell, origin, lo, hi) -> float:
    """A bound on every coordinate a fill of the box [lo, hi] computes (length unit)."""
    return (float(np.abs(np.concatenate([lo, hi, origin])).max() + (hi - lo).max())
            + cell_reach(cell))


def rounding_margin(domain, cell, origin, lo, hi) -> float:
    """A bound, many times over, on how far rounding moves a point's signed distance.

    Covers the rounding of ``base + n2 * cell[2]`` and of the shape's own
    formula, which a :class:`~ase_sph.domains.protocol.ChordDomain` gives
    (``distance_rounding``: a Cylinder's radial distance comes from a
    difference of squares of lengths up to its half length).
    """
    margin = 1e-12 * coordinate_extent(cell, origin, lo, hi)
    if isinstance(domain, ChordDomain):
        margin += domain.distance_rounding(cell_reach(cell))
    return 2.0 * margin


def chord_error(domain: ChordDomain, cell, origin, lo, hi) -> float:
    """A bound on how far an exact convex shape's computed chord ends lie from its grown surface.

    The computed roots of the chord's quadratic (or slab) are exact roots
    of one whose terms differ by a few units in the last place, so the
    exact distance to the grown surface at a computed end is under ``1e-13``
    of ``extent**2 / radius`` (a ball's or cylinder's side) plus ``1e-13``
    of ``extent`` (flat faces), ``extent`` bounding every coordinate
    (length unit).
    """
    extent = coordinate_extent(cell, origin, lo, hi)
    error = 1e-13 * extent
    error += domain.chord_rounding(extent)
    return error


def outer_candidates_out(domain, cell, origin, lo, hi, eps: float, margin: float) -> bool:
    """Whether the candidate just outside each chord of an exact convex shape is not kept.

    A row's stretch starts at the step before ``ceil(t_lo)``, where
    ``t_lo`` is the computed entry of the shape grown by ``2 eps``. The
    exact signed distance at ``t_lo`` is at least ``2 eps - error``
    (:func:`chord_error`). Along the row the distance is convex and falls
    up to the entry, so it is no smaller before ``t_lo``; computed, it is
    within the rounding margin of exact. When ``eps`` exceeds four times
    those errors, the candidate before ``ceil(t_lo)`` (and after
    ``floor(t_hi)``) is outside by more than ``eps`` and need not be tested.
    """
    if not is_exact_convex(domain):
        return False
    return eps > 4.0 * (chord_error(domain, cell, origin, lo, hi) + margin)


def inner_pad(domain, cell, origin, lo, hi, eps: float, margin: float) -> float:
    """The pad of an exact convex shape's chord whose every candidate the fill keeps.

    Within the computed chord of the shape grown by ``pad``, a point lies
    beyond no face pair (nor the side of a ball or cylinder) by more than
    ``pad + error`` (:func:`chord_error`: each part's ends are that close to
    its surface, and each part is convex along the row). The exact signed
    distance of an intersection of at most three such parts (a box's three
    slabs; a cylinder's slab and side; a ball) is then at most
    ``sqrt(3) (pad + error)``. With the pad returned, that is ``eps -
    margin``, and the computed distance, within the rounding margin of
    exact, is at most ``eps``: kept. Called where :func:`outer_candidates_out`
    holds, so that the pad is positive (length unit).
    """
    return (eps - margin) / math.sqrt(3.0) - chord_error(domain, cell, origin, lo, hi)
