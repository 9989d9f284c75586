"""What a user's domain answers, checked: membership, signed distances, intervals.

Every answer a domain gives the engine goes through one of these checks, so
that a malformed answer (a wrong shape or dtype, NaN, row numbers out of
range, intervals that miss points) is a :class:`DomainError` naming the
method, never a wrong fill.

Membership rule: domains are closed, and a lattice point within
``tol * spacing`` of the boundary lies *on* it and belongs to the domain
(decided by the signed distance where the domain has one, else by
``contains``). Rounding then cannot decide a boundary point, so the count
does not depend on where the domain sits.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..domains import DistanceDomain, RowDomain
from ..domains.protocol import CoredRowDomain
from ..errors import DomainError
from .bounds import is_exact_convex

__all__ = ["SLACK", "check_empty_rows", "checked_distance", "checked_intervals", "checked_sure", "checked_triple",
           "describe", "has_cores", "inside_by_rule", "missed_points"]

# Steps of slack beyond each interval a RowDomain returns: its promise is
# "right to within one step", so the outermost candidate must be outside.
SLACK = 2


def inside_by_rule(domain: object, points: np.ndarray, eps: float) -> np.ndarray:
    """Membership with the boundary rule: within ``eps`` of the boundary is inside."""
    name = type(domain).__name__
    if isinstance(domain, DistanceDomain):
        return checked_distance(domain, points) <= eps
    inside = np.asarray(getattr(domain, "contains")(points))
    if inside.shape != (len(points),) or inside.dtype != np.bool_:
        raise DomainError(
            f"{name}.contains() returned {describe(inside)}; it must return a "
            f"({len(points)},) bool array"
        )
    return inside


def describe(value: np.ndarray) -> str:
    return f"shape {value.shape} dtype {value.dtype}" if value.ndim else f"the scalar {value.item()!r}"


def checked_intervals(domain: RowDomain, bases: np.ndarray, direction: np.ndarray,
                       pad: float):
    """A row domain's intervals, checked; a user's rows left empty sampled against contains.

    ``pad`` is twice the boundary rule's reach (the fill's pad).
    """
    triple = checked_triple(domain, bases, domain.intervals(bases, direction, pad))
    if _user_made(domain):
        check_empty_rows(domain, bases, direction, triple[0], 0.5 * pad)
    return triple


#: Rows sampled among those a user's intervals() leaves empty, and lattice
#: points tested on each: a bounded cost (at most their product per call).
EMPTY_ROWS_SAMPLED = 16
EMPTY_ROW_POINTS = 64


def _user_made(domain: object) -> bool:
    """Whether the domain, or a part of a combination, is defined outside ase_sph.

    The shipped shapes' intervals are tested by the suite; a user's are
    sampled at every fill.
    """
    if not type(domain).__module__.startswith("ase_sph."):
        return True
    return any(_user_made(part) for part in getattr(domain, "parts", ()))


def check_empty_rows(domain: object, bases: np.ndarray, direction: np.ndarray,
                     rows: np.ndarray, eps: float) -> None:
    """Refuse intervals that leave empty a row holding points of the domain.

    Of the rows ``bases[i] + n * direction`` (n integer) with no interval,
    :data:`EMPTY_ROWS_SAMPLED` spread evenly are tested at
    :data:`EMPTY_ROW_POINTS` lattice points each, spread over the part of
    the row within the domain's bounds, by the fill's rule (``eps``, length
    unit). A sample: intervals wrong on few rows may pass.

    Raises
    ------
    DomainError
        Naming the domain, the row and the point found inside.
    """
    empty = np.ones(len(bases), dtype=bool)
    empty[rows] = False
    where = np.flatnonzero(empty)
    if where.size == 0:
        return
    pick = where[np.unique(np.linspace(0, where.size - 1, EMPTY_ROWS_SAMPLED).astype(np.int64))]
    lo, hi = (np.asarray(v, dtype=np.float64) for v in getattr(domain, "bounds"))
    corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(3, -1).T
    d = np.asarray(direction, dtype=np.float64)
    # The steps n of each row between the projections of the bounds' corners.
    t = ((corners[None, :, :] - bases[pick][:, None, :]) @ d) / float(d @ d)
    first, last = np.floor(t.min(axis=1)), np.ceil(t.max(axis=1))
    fraction = np.linspace(0.0, 1.0, EMPTY_ROW_POINTS)
    steps = np.round(first[:, None] + fraction[None, :] * (last - first)[:, None])
    points = (bases[pick][:, None, :] + steps[:, :, None] * d).reshape(-1, 3)
    inside = inside_by_rule(domain, points, eps)
    if inside.any():
        k = int(np.argmax(inside))
        raise DomainError(
            f"{type(domain).__name__}.intervals() gives no stretch for a row that holds "
            f"points of the domain (row {int(pick[k // EMPTY_ROW_POINTS])}, point "
            f"{points[k].tolist()}); it misses particles")


def has_cores(domain: object) -> bool:
    """The domain gives cores (stretches surely inside) with its intervals."""
    return isinstance(domain, CoredRowDomain) and bool(domain.exact_intervals)


def checked_sure(domain: object, sure: Any, count: int) -> np.ndarray:
    sure = np.asarray(sure)
    if sure.shape != (count,) or sure.dtype != np.bool_:
        raise DomainError(
            f"{type(domain).__name__}.intervals_and_cores() returned sure as {describe(sure)}; "
            f"it must be a ({count},) bool array, one an interval")
    return sure


def checked_triple(domain: object, bases: np.ndarray, result: Any):
    name = type(domain).__name__
    try:
        row, t_lo, t_hi = (np.asarray(part) for part in result)
    except (TypeError, ValueError):
        raise DomainError(
            f"{name}.intervals() returned {result!r:.80}; it must return three arrays "
            "(row, t_lo, t_hi)"
        ) from None
    if not (row.ndim == t_lo.ndim == t_hi.ndim == 1 and row.size == t_lo.size == t_hi.size):
        raise DomainError(f"{name}.intervals() returned arrays of shapes "
                          f"{row.shape}, {t_lo.shape}, {t_hi.shape}; they must be (k,) each")
    if row.size and (row.dtype.kind not in "iu" or row.min() < 0 or row.max() >= len(bases)):
        raise DomainError(f"{name}.intervals() returned row numbers outside 0..{len(bases) - 1}")
    if np.isnan(t_lo).any() or np.isnan(t_hi).any():
        raise DomainError(f"{name}.intervals() returned NaN")
    return row.astype(np.int64), t_lo.astype(np.float64), t_hi.astype(np.float64)


def missed_points(domain) -> DomainError:
    return DomainError(
        f"{type(domain).__name__}.intervals() misses points that the domain holds: a "
        f"candidate {SLACK} steps beyond a returned interval is inside; intervals must be "
        "right to within one step"
    )


# Points whose signed distance a shipped shape computes at once: its dozen
# temporaries then stay in the cache (three times faster for a Cylinder
# than one pass over a few hundred thousand points).
_DISTANCE_POINTS = 1 << 14


def _signed_distance(domain: object, points: np.ndarray) -> np.ndarray:
    function = getattr(domain, "signed_distance")
    if not is_exact_convex(domain) or len(points) <= _DISTANCE_POINTS:
        return np.asarray(function(points))
    distance = np.empty(len(points))
    for start in range(0, len(points), _DISTANCE_POINTS):
        stop = start + _DISTANCE_POINTS
        distance[start:stop] = function(points[start:stop])
    return distance


def checked_distance(domain: object, points: np.ndarray) -> np.ndarray:
    name = type(domain).__name__
    distance = _signed_distance(domain, points)
    if distance.shape != (len(points),) or distance.dtype.kind != "f":
        raise DomainError(
            f"{name}.signed_distance() returned {describe(distance)}; it must return "
            f"a ({len(points)},) float array"
        )
    if np.isnan(distance).any():
        raise DomainError(f"{name}.signed_distance() returned NaN")
    if getattr(domain, "dim", 3) == 2:
        # A plane's distance is measured in the plane: a point off it is
        # outside by its height, whatever its projection says.
        plane = float(np.asarray(getattr(domain, "bounds")[0], dtype=np.float64)[2])
        distance = np.maximum(distance, np.abs(points[:, 2] - plane))
    return distance
