"""Two-dimensional domains: Rectangle, Disc and Polygon, regions of the plane z = 0.

A two-dimensional domain (``dim = 2``) is a closed region of the plane
z = 0, filled by the two-dimensional nets (``ase_sph.net("hexagonal")``,
``ase_sph.net("square")``). Points are still (n, 3) arrays:

- ``bounds`` are 3-vectors with z = 0 in both corners, ``volume`` is the
  region's area (length unit squared);
- ``contains(points)`` is true only for points in the plane, ``|z|`` at most
  :func:`plane_tolerance` (``1e-12`` times the larger of the region's
  extent and its distance from the origin), whose (x, y) lie in the closed
  region;
- ``signed_distance(points)`` is the *in-plane* signed distance of each
  point's projection onto z = 0 (negative inside): it ignores z, so that
  walls and boundary rules work in the plane;
- ``intervals(origins, direction, pad)`` (:class:`~ase_sph.domains.RowDomain`):
  a row in the plane (``direction[2] == 0``) gets the inside stretches of
  the region grown by ``pad``, unless it lies more than ``pad`` (plus the
  plane tolerance) off the plane, when it gets none; a row that crosses the
  plane gets the single point of its crossing, ``t_lo == t_hi``, where that
  point is within ``pad`` of the region.

Each shape also has ``spec()`` (kinds ``"rectangle"``, ``"disc"``,
``"polygon"`` of :func:`ase_sph.domains.from_spec`), ``convex``, the CSG
operators ``|``, ``&`` and ``-`` (with other two-dimensional domains
only), and the rectangle and the disc their grown selves for walls
(``wall_sides``, ``grown``; see :class:`~ase_sph.domains.GrowableDomain`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..errors import DomainError, InputError, validate_positive
from ._geometry import ball_chord, box_distance, intervals_from_chord, points_array, slab
from .csg import CSGOperators
from .growth import box_sides, checked_open_sides, checked_thickness, grown_box, grown_offset
from .intervals import merge_intervals
from .protocol import Grown, _has_bool, vector3

__all__ = ["Disc", "Polygon", "Rectangle", "plane_tolerance"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

#: Relative tolerance of "in the plane z = 0" (see :func:`plane_tolerance`).
PLANE_RTOL = 1e-12


def _vector2(name: str, value: object) -> FloatArray:
    """``value`` as a read-only (2,) float64 of finite numbers (booleans refused)."""
    message = f"{name} must be two finite numbers (x, y), got {value!r}"
    if _has_bool(value):
        raise DomainError(message)
    try:
        array = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DomainError(message) from None
    if array.shape != (2,) or not np.isfinite(array).all():
        raise DomainError(message)
    array.flags.writeable = False
    return array


def _positive(name: str, value: object) -> float:
    try:
        return validate_positive(name, value)
    except InputError as exc:
        raise DomainError(str(exc)) from None


def _in_plane(lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(2,) corners as read-only (3,) corners with z = 0."""
    out = []
    for corner in (lo, hi):
        c = np.array([corner[0], corner[1], 0.0])
        c.flags.writeable = False
        out.append(c)
    return out[0], out[1]


def plane_tolerance(domain: object) -> float:
    """How far off the plane z = 0 a point may lie and still be in ``domain`` (length unit).

    ``1e-12`` times the larger of the domain's extent and the largest
    coordinate of its bounds, so that rounding of points computed far from
    the origin does not take them out of the plane.
    """
    lo, hi = (np.asarray(v, dtype=np.float64) for v in getattr(domain, "bounds"))
    scale = max(float(np.max(hi - lo)), float(np.abs(np.concatenate([lo, hi])).max()))
    return PLANE_RTOL * scale


def _cross(ax: Any, ay: Any, bx: Any, by: Any) -> Any:
    """z component of the cross product of (ax, ay) and (bx, by), elementwise."""
    return ax * by - ay * bx


class _Planar(CSGOperators):
    """What the two-dimensional shapes share: ``dim = 2``, the plane, rows."""

    dim = 2

    @property
    def convex(self) -> bool:
        """Whether the region is convex (see ConvexityDomain): a rectangle and a disc are."""
        return True

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        raise NotImplementedError  # pragma: no cover - every shape has its own

    @property
    def _tol(self) -> float:
        cached = self.__dict__.get("_tol_cache")
        if cached is None:
            cached = plane_tolerance(self)
            object.__setattr__(self, "_tol_cache", cached)
        return float(cached)

    def _plane_distance(self, xy: FloatArray) -> FloatArray:
        raise NotImplementedError  # pragma: no cover - every shape has its own

    def _plane_contains(self, x: FloatArray, y: FloatArray) -> BoolArray:
        raise NotImplementedError  # pragma: no cover - every shape has its own

    def _chords(self, xy: FloatArray, d: FloatArray, pad: float):
        """Intervals (row, t_lo, t_hi) of in-plane rows ``xy[i] + t * d`` in the region
        grown by ``pad > 0``."""
        raise NotImplementedError  # pragma: no cover - every shape has its own

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which of the (n, 3) points lie in the closed region of the plane z = 0, (n,) bool.

        A point more than :func:`plane_tolerance` off the plane is outside.
        """
        points = points_array(points)
        x, y, z = points[:, 0], points[:, 1], points[:, 2]
        return np.asarray((np.abs(z) <= self._tol) & self._plane_contains(x, y))

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """In-plane signed distance of each point's projection onto z = 0, (n,) float64.

        Exact distance to the region's boundary line, negative inside; the
        z coordinate is ignored (use :meth:`contains` for membership).
        """
        points = points_array(points)
        return np.asarray(self._plane_distance(points[:, :2]), dtype=np.float64)

    def intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        """Inside stretches of the rows ``origins[i] + t * direction`` (see RowDomain).

        Parameters
        ----------
        origins : (m, 3) float64
            One point of each row (length unit).
        direction : (3,) float64
            The rows' common direction (not unit length).
        pad : float
            Grow the region by ``pad`` (length unit), in the plane and off it.

        Returns
        -------
        row : (k,) int64
        t_lo, t_hi : (k,) float64
            In-plane rows more than ``pad`` off the plane get no interval; a
            row crossing the plane gets ``t_lo == t_hi`` at its crossing
            where that point is within ``pad`` of the region.
        """
        origins = points_array(origins)
        d = vector3("direction", direction)
        pad = float(pad)
        reach = pad + self._tol
        if d[2] != 0.0:
            t = -origins[:, 2] / d[2]
            foot = origins[:, :2] + t[:, None] * d[:2]
            rows = np.flatnonzero(self._plane_distance(foot) <= reach)
            return rows.astype(np.int64), t[rows], t[rows].copy()
        near = np.flatnonzero(np.abs(origins[:, 2]) <= reach)
        xy = np.ascontiguousarray(origins[near, :2])
        if not d[:2].any():
            # A zero direction: each row is one point, inside or not for every t.
            inside = np.flatnonzero(self._plane_distance(xy) <= pad)
            return (near[inside].astype(np.int64), np.full(inside.size, -np.inf),
                    np.full(inside.size, np.inf))
        # Grown by the plane tolerance too, so that rounding does not drop a
        # row that touches the boundary (a tangent, a row along an edge).
        row, t_lo, t_hi = self._chords(xy, np.array(d[:2]), reach)
        return near[row].astype(np.int64), t_lo, t_hi


# --- Rectangle -----------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Rectangle(_Planar):
    """Closed axis-aligned rectangle ``lo <= (x, y) <= hi`` of the plane z = 0.

    Parameters
    ----------
    lo, hi : (2,) float
        Opposite corners (x, y) (length unit), ``hi > lo`` in both directions.

    Notes
    -----
    ``bounds`` and ``axis_box()`` give the corners as 3-vectors with z = 0:
    fills by an axis-aligned cell take exact per-axis ranges, and periodic
    fills (``periodic=True``) repeat the rectangle in x and y.
    """

    lo: np.ndarray
    hi: np.ndarray

    def __post_init__(self) -> None:
        lo, hi = _vector2("lo", self.lo), _vector2("hi", self.hi)
        if not (hi > lo).all():
            raise DomainError(
                f"a Rectangle needs hi > lo in x and y, got lo={lo.tolist()}, hi={hi.tolist()}"
            )
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        with np.errstate(over="ignore"):
            area = float(np.prod(hi - lo))
        if not (math.isfinite(area) and area > 0.0):
            raise DomainError(f"a Rectangle with lo={lo.tolist()}, hi={hi.tolist()} has no "
                              f"finite, non-zero area ({area!r})")
        object.__setattr__(self, "_corners", _in_plane(lo, hi))

    @property
    def volume(self) -> float:
        """Area (length unit squared)."""
        return float(np.prod(self.hi - self.lo))

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Corners ``(lo, hi)``, each (3,) with z = 0."""
        corners: tuple[FloatArray, FloatArray] = self.__dict__["_corners"]
        return corners

    def axis_box(self) -> tuple[FloatArray, FloatArray]:
        """The rectangle as a flat box: corners (3,) with z = 0 (see AxisBoxDomain)."""
        return self.bounds

    def _plane_contains(self, x: FloatArray, y: FloatArray) -> BoolArray:
        lo, hi = self.lo, self.hi
        return (x >= lo[0]) & (x <= hi[0]) & (y >= lo[1]) & (y <= hi[1])

    def _plane_distance(self, xy: FloatArray) -> FloatArray:
        return box_distance(xy, self.lo, self.hi, 2)

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """The edges a wall may leave open: ``'-x'``, ``'+x'``, ``'-y'``, ``'+y'`` (see
        GrowableDomain)."""
        return box_sides(2)

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The rectangle grown by ``thickness`` (length unit) at every edge not in
        ``open_sides``: square-edged, with the exact area between (see GrowableDomain)."""
        lo, hi = self.bounds
        return grown_box(lo, hi, 2, thickness, checked_open_sides(self, open_sides))

    def _chords(self, xy: FloatArray, d: FloatArray, pad: float):
        t_lo, t_hi = np.full(len(xy), -np.inf), np.full(len(xy), np.inf)
        for k in range(2):
            a, b = slab(xy[:, k], float(d[k]), self.lo[k] - pad, self.hi[k] + pad)
            t_lo, t_hi = np.maximum(t_lo, a), np.minimum(t_hi, b)
        return intervals_from_chord(t_lo, t_hi)

    def spec(self) -> dict[str, Any]:
        return {"kind": "rectangle", "lo": self.lo.tolist(), "hi": self.hi.tolist()}

    def __repr__(self) -> str:
        return f"Rectangle(lo={self.lo.tolist()}, hi={self.hi.tolist()})"


# --- Disc ------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Disc(_Planar):
    """Closed disc ``|(x, y) - center| <= radius`` of the plane z = 0.

    Parameters
    ----------
    center : (2,) float
        Centre (x, y) (length unit); the attribute ``center`` is kept as a
        (3,) float64 with z = 0 (see CentredDomain: a fill puts a particle there).
    radius : float
        Radius (length unit).
    """

    center: np.ndarray
    radius: float

    def __post_init__(self) -> None:
        xy = _vector2("center", self.center)
        center = np.array([xy[0], xy[1], 0.0])
        center.flags.writeable = False
        object.__setattr__(self, "center", center)
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        area = self.volume
        if not (math.isfinite(area) and area > 0.0):
            raise DomainError(f"a Disc with radius={self.radius!r} has no finite, non-zero "
                              f"area ({area!r})")
        half = np.array([self.radius, self.radius, 0.0])
        lo, hi = center - half, center + half
        lo.flags.writeable = hi.flags.writeable = False
        object.__setattr__(self, "_corners", (lo, hi))

    @property
    def volume(self) -> float:
        """Area ``pi * radius**2`` (length unit squared)."""
        with np.errstate(over="ignore", under="ignore"):
            return float(math.pi * np.float64(self.radius) ** 2)

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Corners ``(lo, hi)``, each (3,) with z = 0."""
        corners: tuple[FloatArray, FloatArray] = self.__dict__["_corners"]
        return corners

    def _plane_contains(self, x: FloatArray, y: FloatArray) -> BoolArray:
        dx, dy = x - self.center[0], y - self.center[1]
        return dx * dx + dy * dy <= self.radius**2

    def _plane_distance(self, xy: FloatArray) -> FloatArray:
        return np.hypot(xy[:, 0] - self.center[0], xy[:, 1] - self.center[1]) - self.radius

    def _chords(self, xy: FloatArray, d: FloatArray, pad: float):
        return intervals_from_chord(*ball_chord(xy - self.center[:2], d, self.radius + pad))

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """None: a wall around a disc is closed (see GrowableDomain)."""
        return ()

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The points within ``thickness`` (length unit) of the disc: its in-plane signed
        distance less the thickness, and the ring's exact area (see GrowableDomain)."""
        thickness = checked_thickness(thickness)
        checked_open_sides(self, open_sides)
        ring = math.pi * ((self.radius + thickness) ** 2 - self.radius**2)
        return grown_offset(self, thickness, ring)

    def spec(self) -> dict[str, Any]:
        return {"kind": "disc", "center": self.center[:2].tolist(), "radius": self.radius}

    def __repr__(self) -> str:
        return f"Disc(center={self.center[:2].tolist()}, radius={self.radius!r})"


# --- Polygon ---------------------------------------------------------------------


def _polygon_vertices(value: object) -> FloatArray:
    message = f"Polygon vertices must be a (k, 2) array of finite numbers, got {value!r:.200}"
    if _has_bool(value):
        raise DomainError(message)
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise DomainError(message) from None
    if array.ndim != 2 or array.shape[1] != 2 or not np.isfinite(array).all():
        raise DomainError(message)
    if len(array) < 3:
        raise DomainError(f"a Polygon needs at least 3 vertices, got {len(array)}: "
                          f"{array.tolist()}")
    following = np.roll(array, -1, axis=0)
    same = np.flatnonzero((array == following).all(axis=1))
    if same.size:
        i = int(same[0])
        j = (i + 1) % len(array)
        raise DomainError(
            f"Polygon vertices {i} and {j} are the same point {array[i].tolist()}; consecutive "
            "vertices must differ (do not repeat the first vertex at the end)"
        )
    array.flags.writeable = False
    return array


def _orientation(px: Any, py: Any, qx: Any, qy: Any, rx: Any, ry: Any) -> Any:
    """Sign of the turn p -> q -> r: +1 left, -1 right, 0 collinear (elementwise)."""
    return np.sign(_cross(qx - px, qy - py, rx - px, ry - py))


def _on_segment(px: Any, py: Any, qx: Any, qy: Any, rx: Any, ry: Any) -> Any:
    """For r collinear with p-q: whether r lies in the segment's bounding box."""
    return ((rx >= np.minimum(px, qx)) & (rx <= np.maximum(px, qx))
            & (ry >= np.minimum(py, qy)) & (ry <= np.maximum(py, qy)))


def _check_simple(v: FloatArray) -> None:
    """Refuse a polygon whose edges cross, touch or fold back; name the edges."""
    k = len(v)
    w = np.roll(v, -1, axis=0)
    ex, ey = w[:, 0] - v[:, 0], w[:, 1] - v[:, 1]

    def edge(i: int) -> str:
        return f"{i} ({v[i].tolist()} to {w[i].tolist()})"

    # Adjacent edges share a vertex; they may not run back along each other.
    nxt = np.roll(np.arange(k), -1)
    folded = (_cross(ex, ey, ex[nxt], ey[nxt]) == 0.0) & (ex * ex[nxt] + ey * ey[nxt] < 0.0)
    if folded.any():
        i = int(np.flatnonzero(folded)[0])
        raise DomainError(f"Polygon edges {edge(i)} and {edge(int(nxt[i]))} overlap: the "
                          "polygon folds back on itself")
    for i in range(k - 2):
        j = np.arange(i + 2, k if i > 0 else k - 1)
        if j.size == 0:
            continue
        px, py, qx, qy = v[i, 0], v[i, 1], w[i, 0], w[i, 1]
        rx, ry, sx, sy = v[j, 0], v[j, 1], w[j, 0], w[j, 1]
        o1 = _orientation(px, py, qx, qy, rx, ry)
        o2 = _orientation(px, py, qx, qy, sx, sy)
        o3 = _orientation(rx, ry, sx, sy, px, py)
        o4 = _orientation(rx, ry, sx, sy, qx, qy)
        hit = (o1 * o2 < 0) & (o3 * o4 < 0)
        hit |= (o1 == 0) & _on_segment(px, py, qx, qy, rx, ry)
        hit |= (o2 == 0) & _on_segment(px, py, qx, qy, sx, sy)
        hit |= (o3 == 0) & _on_segment(rx, ry, sx, sy, px, py)
        hit |= (o4 == 0) & _on_segment(rx, ry, sx, sy, qx, qy)
        if hit.any():
            other = int(j[np.flatnonzero(hit)[0]])
            raise DomainError(f"Polygon edges {edge(i)} and {edge(other)} intersect: a "
                              "polygon must be simple")


@dataclass(frozen=True, eq=False)
class Polygon(_Planar):
    """Closed simple polygon of the plane z = 0.

    Parameters
    ----------
    vertices : (k, 2) float
        Vertices (x, y) in order around the boundary (length unit), either
        orientation, the first not repeated at the end; ``k >= 3``. The
        polygon must be simple (no two edges cross or touch) and enclose a
        non-zero area.

    Notes
    -----
    ``volume`` is the area by the shoelace formula. ``contains`` is a
    crossing (even-odd) test vectorised over the points, with points
    exactly on an edge inside; ``signed_distance`` is the distance to the
    nearest edge, negative inside. Each of them loops over the k edges: a
    polygon of many edges is slow.
    """

    vertices: np.ndarray

    def __post_init__(self) -> None:
        v = _polygon_vertices(self.vertices)
        extent = float(np.max(v.max(axis=0) - v.min(axis=0)))
        rel = v - v[0]
        nxt = np.roll(rel, -1, axis=0)
        signed = 0.5 * float(np.sum(_cross(rel[:, 0], rel[:, 1], nxt[:, 0], nxt[:, 1])))
        if not math.isfinite(signed) or abs(signed) <= 1e-14 * extent * extent:
            raise DomainError(f"a Polygon needs a non-zero area, vertices {v.tolist()} "
                              f"enclose {abs(signed)!r}")
        _check_simple(v)
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "_area", abs(signed))
        turns = _cross(v[:, 0] - np.roll(v[:, 0], 1), v[:, 1] - np.roll(v[:, 1], 1),
                       np.roll(v[:, 0], -1) - v[:, 0], np.roll(v[:, 1], -1) - v[:, 1])
        object.__setattr__(self, "_convex", bool((turns >= 0).all() or (turns <= 0).all()))
        object.__setattr__(self, "_corners", _in_plane(v.min(axis=0), v.max(axis=0)))

    @property
    def volume(self) -> float:
        """Area by the shoelace formula (length unit squared)."""
        return float(self.__dict__["_area"])

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Corners ``(lo, hi)`` of the vertices' bounding box, each (3,) with z = 0."""
        corners: tuple[FloatArray, FloatArray] = self.__dict__["_corners"]
        return corners

    @property
    def is_convex(self) -> bool:
        """Whether the polygon is convex (collinear vertices allowed)."""
        return bool(self.__dict__["_convex"])

    @property
    def convex(self) -> bool:
        """:attr:`is_convex` (see ConvexityDomain)."""
        return self.is_convex

    def _edges(self):
        v = self.vertices
        w = np.roll(v, -1, axis=0)
        for i in range(len(v)):
            yield float(v[i, 0]), float(v[i, 1]), float(w[i, 0]), float(w[i, 1])

    def _parity(self, x: FloatArray, y: FloatArray) -> BoolArray:
        """Even-odd crossing test (half-open rule): the open interior, up to the boundary."""
        odd = np.zeros(x.shape, dtype=bool)
        for ax, ay, bx, by in self._edges():
            if ay == by:
                continue
            straddle = (ay > y) != (by > y)
            with np.errstate(invalid="ignore", divide="ignore"):
                crossing = ax + (y - ay) * ((bx - ax) / (by - ay))
            odd ^= straddle & (x < crossing)
        return odd

    def _on_boundary(self, x: FloatArray, y: FloatArray) -> BoolArray:
        """Points exactly on an edge (the cross product rounds to zero)."""
        on = np.zeros(x.shape, dtype=bool)
        for ax, ay, bx, by in self._edges():
            collinear = _cross(bx - ax, by - ay, x - ax, y - ay) == 0.0
            on |= collinear & _on_segment(ax, ay, bx, by, x, y)
        return on

    def _plane_contains(self, x: FloatArray, y: FloatArray) -> BoolArray:
        return self._parity(x, y) | self._on_boundary(x, y)

    def _edge_distance(self, x: FloatArray, y: FloatArray) -> FloatArray:
        best = np.full(x.shape, np.inf)
        for ax, ay, bx, by in self._edges():
            ex, ey = bx - ax, by - ay
            px, py = x - ax, y - ay
            s = np.clip((px * ex + py * ey) / (ex * ex + ey * ey), 0.0, 1.0)
            best = np.minimum(best, np.hypot(px - s * ex, py - s * ey))
        return best

    def _plane_distance(self, xy: FloatArray) -> FloatArray:
        x, y = xy[:, 0], xy[:, 1]
        distance = self._edge_distance(x, y)
        return np.where(self._parity(x, y), -distance, distance)

    def _chords(self, xy: FloatArray, d: FloatArray, pad: float):
        # The polygon's own chords: the row's crossings with the edges, by
        # the half-open rule on each vertex's side of the row (computed by
        # one formula for both edges that share the vertex), sorted and
        # paired; then the capsules of points within pad of each edge, which
        # also hold rows through a vertex or along an edge.
        ox, oy = xy[:, 0], xy[:, 1]
        dx, dy = float(d[0]), float(d[1])
        rows: list[np.ndarray] = []
        t_cross: list[np.ndarray] = []
        capsules: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        for ax, ay, bx, by in self._edges():
            s_a = _cross(dx, dy, ax - ox, ay - oy)
            s_b = _cross(dx, dy, bx - ox, by - oy)
            ex, ey = bx - ax, by - ay
            crossing = np.flatnonzero((s_a > 0) != (s_b > 0))
            if crossing.size:
                rows.append(crossing)
                t_cross.append(_cross(ax - ox[crossing], ay - oy[crossing], ex, ey)
                               / _cross(dx, dy, ex, ey))
            capsules.append(self._capsule(ox, oy, dx, dy, ax, ay, bx, by, pad))
        if rows:
            row = np.concatenate(rows).astype(np.int64)
            t = np.concatenate(t_cross)
            order = np.lexsort((t, row))
            row, t = row[order], t[order]
            first = np.flatnonzero(np.concatenate(([True], row[1:] != row[:-1])))
            rank = np.arange(row.size) - np.repeat(first, np.diff(np.append(first, row.size)))
            starts = np.flatnonzero(rank % 2 == 0)
            # The half-open rule gives every row an even number of crossings.
            paired = (row[starts], t[starts], t[starts + 1])
        else:
            paired = (np.empty(0, np.int64), np.empty(0), np.empty(0))
        parts = [paired, *capsules]
        return merge_intervals(*(np.concatenate([np.asarray(p[k]) for p in parts])
                                 for k in range(3)))

    @staticmethod
    def _capsule(ox: FloatArray, oy: FloatArray, dx: float, dy: float, ax: float, ay: float,
                 bx: float, by: float, pad: float):
        """Chord of each row in the points within ``pad`` of the edge a-b (a capsule)."""
        length = math.hypot(bx - ax, by - ay)
        ux, uy = (bx - ax) / length, (by - ay) / length
        along = (ox - ax) * ux + (oy - ay) * uy
        across = (ox - ax) * -uy + (oy - ay) * ux
        a_lo, a_hi = slab(along, dx * ux + dy * uy, 0.0, length)
        n_lo, n_hi = slab(across, -dx * uy + dy * ux, -pad, pad)
        pieces = [(np.maximum(a_lo, n_lo), np.minimum(a_hi, n_hi))]
        direction = np.array([dx, dy])
        for cx, cy in ((ax, ay), (bx, by)):
            q = np.column_stack([ox - cx, oy - cy])
            pieces.append(ball_chord(q, direction, pad))
        t_lo = np.min([np.where(lo <= hi, lo, np.inf) for lo, hi in pieces], axis=0)
        t_hi = np.max([np.where(lo <= hi, hi, -np.inf) for lo, hi in pieces], axis=0)
        row = np.flatnonzero(t_lo <= t_hi)
        return row.astype(np.int64), t_lo[row], t_hi[row]

    def spec(self) -> dict[str, Any]:
        return {"kind": "polygon", "vertices": self.vertices.tolist()}

    def __repr__(self) -> str:
        return f"Polygon(vertices={self.vertices.tolist()})"
