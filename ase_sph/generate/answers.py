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

__all__ = ["SLACK", "checked_distance", "checked_intervals", "checked_sure", "checked_triple",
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
    return checked_triple(domain, bases, domain.intervals(bases, direction, pad))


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
