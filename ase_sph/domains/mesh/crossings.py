"""Where rows cross a triangle mesh: exact-sign tests in the plane across the rows.

Rows ``origins[i] + t * direction`` are points of the plane across
``direction``; so are the mesh's triangles, projected. A row crosses a
triangle where its point lies inside the projected triangle, and it does
so at the t that the triangle's barycentric weights give. This is the
ray-triangle test of Woop, Benthin and Wald (2013, "Watertight
ray/triangle intersection"), made for many parallel rays at once:

- The rows are sorted into strips across the plane, and each triangle
  meets only the rows of the strips it spans, within its own y-range
  there, so that the work follows the crossings rather than rows times
  triangles.
- Each edge function ``(a - p) x (b - p)`` is computed from the projected
  vertices alone, so that the two triangles of an edge see exactly
  opposite values (the products commute, the differences negate). Its sign
  is *certain* where it exceeds a bound on its rounding (Shewchuk's
  ``orient2d`` bound, tripled); a row for which some triangle's signs
  are neither certainly in nor certainly out is *doubtful*, and left to
  the caller. The certain signs are the exact signs of the projected
  configuration, so that for a closed mesh the crossings of every other
  row are exactly those of a ray through a watertight surface: each
  crossing in or out once, none lost at an edge or a vertex.
- Each crossing carries a bound on the error of its t: the rounding of
  the weights, and the projection's own rounding times the triangle's
  steepness along the row.
- For each triangle a row crosses or may pass within ``reach`` of, the
  row's t-range within a prism that holds every point within ``reach`` of
  the triangle (its plane's slab and its edges' side planes, each moved
  out by ``reach``, and its box grown by ``reach``), computed from the
  mesh's own vertices. Every point of a row within ``reach`` of the
  surface lies in one of these ranges; a triangle a row does not surely
  cross, but whose range is not empty, is *near* the row.

Lengths in the mesh's unit; t in units of ``|direction|``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Rounding bound of an edge function, relative to the sum of its two
# products' magnitudes: Shewchuk's orient2d bound is 3.3e-16.
_EDGE_ROUNDING = 1e-15
# Relative rounding of a projected coordinate (a dot product of three terms).
_PROJECTION_ROUNDING = 1e-15
# A triangle whose unit normal's component along the rows is below this is
# steep: its crossings' ranges come from its prism, not its plane's slab.
_STEEP = 1e-3


class Crossings(NamedTuple):
    """The rows' certain crossings, sorted by row then t, and what is left to the caller."""

    row: IntArray  # (k,) the row of each crossing
    t: FloatArray  # (k,) where along it
    sign: NDArray[np.int8]  # (k,) +1 where the row enters (the face looks against it), -1 leaves
    error: FloatArray  # (k,) bound on |t - the exact crossing| (t units)
    reach_lo: FloatArray  # (k,) the t within reach of the crossing's triangle: from
    reach_hi: FloatArray  # (k,) to
    doubtful: NDArray[np.bool_]  # (n,) rows some triangle's signs did not settle
    near_row: IntArray  # (m,) rows within reach of a triangle they do not surely cross
    near_lo: FloatArray  # (m,) the t within reach of that triangle: from
    near_hi: FloatArray  # (m,) to


def frame_across(direction: FloatArray) -> tuple[FloatArray, FloatArray]:
    """e1, e2 across ``direction``: (e1, e2, direction / |direction|) right-handed, orthonormal."""
    unit = direction / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(unit)))]
    e1 = np.cross(unit, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(unit, e1)


def _projected(points: FloatArray, axes: tuple[FloatArray, ...]) -> list[FloatArray]:
    """Coordinates of the points along each axis, component by component."""
    return [points[:, 0] * a[0] + points[:, 1] * a[1] + points[:, 2] * a[2] for a in axes]


def _strip_pairs(px: FloatArray, py: FloatArray, fx: FloatArray, fy: FloatArray,
                 reach: float) -> tuple[IntArray, IntArray]:
    """(triangle, row) pairs whose row may lie within ``reach`` of the projected triangle.

    Rows are sorted into strips of about one row's width along x, and by y
    within a strip; a triangle meets, in each strip it spans, the rows of
    its y-range over that strip. Every bound is widened by far more than
    its rounding: a pair too many is tested, none is lost.
    """
    n = px.size
    xlo, xhi, ylo, yhi = float(px.min()), float(px.max()), float(py.min()), float(py.max())
    size = max(xhi - xlo, yhi - ylo, abs(xlo), abs(xhi), abs(ylo), abs(yhi), 1e-300)
    width = max(math.sqrt(max((xhi - xlo) * (yhi - ylo), 0.0) / n), (xhi - xlo) / n,
                1e-9 * size)
    strips = int((xhi - xlo) / width) + 1
    strip = np.minimum(((px - xlo) / width).astype(np.int64), strips - 1)
    # Rows sorted by (strip, y) through one key: strip * span + y.
    span = (yhi - ylo) + 4.0 * reach + 2.0 * width
    key = strip * span + (py - ylo)
    order = np.argsort(key, kind="stable")
    sorted_key = key[order]
    guard = reach + 1e-9 * size
    key_guard = 1e-9 * span * strips
    # Triangles whose box misses the rows' box are dropped at once.
    t_xlo, t_xhi = fx.min(axis=1), fx.max(axis=1)
    live = np.flatnonzero((t_xhi >= xlo - guard) & (t_xlo <= xhi + guard)
                          & (fy.max(axis=1) >= ylo - guard) & (fy.min(axis=1) <= yhi + guard))
    with np.errstate(over="ignore"):
        s0 = np.maximum(np.floor((t_xlo[live] - guard - xlo) / width), 0).astype(np.int64)
        s1 = np.minimum(np.floor((t_xhi[live] + guard - xlo) / width), strips - 1).astype(np.int64)
    spanned = np.maximum(s1 - s0 + 1, 0)
    entry = np.repeat(np.arange(live.size), spanned)
    e_strip = s0[entry] + (np.arange(entry.size) - np.repeat(np.cumsum(spanned) - spanned, spanned))
    x0 = xlo + e_strip * width - guard
    x1 = xlo + (e_strip + 1) * width + guard
    ex, ey = fx[live][entry], fy[live][entry]
    y_min = np.full(entry.size, np.inf)
    y_max = np.full(entry.size, -np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, j in ((0, 1), (1, 2), (2, 0)):
            xa, ya, xb, yb = ex[:, i], ey[:, i], ex[:, j], ey[:, j]
            lo = np.maximum(np.minimum(xa, xb), x0)
            hi = np.minimum(np.maximum(xa, xb), x1)
            meets = lo <= hi
            slope = (yb - ya) / (xb - xa)
            upright = ~np.isfinite(slope)
            y_a = np.where(upright, np.minimum(ya, yb), ya + (lo - xa) * slope)
            y_b = np.where(upright, np.maximum(ya, yb), ya + (hi - xa) * slope)
            np.minimum(y_min, np.where(meets, np.minimum(y_a, y_b), np.inf), out=y_min)
            np.maximum(y_max, np.where(meets, np.maximum(y_a, y_b), -np.inf), out=y_max)
    widen = guard + 1e-9 * (np.abs(y_min) + np.abs(y_max))
    base = e_strip * span - ylo
    ok = np.flatnonzero(y_min <= y_max)
    low = (base + y_min - widen - key_guard)[ok]
    # Searched in order (the entries come triangle by triangle): cache-friendly.
    by_low = np.argsort(low, kind="stable")
    ok = ok[by_low]
    first = np.searchsorted(sorted_key, low[by_low], "left")
    stop = np.searchsorted(sorted_key, (base + y_max + widen + key_guard)[ok], "right")
    count = np.maximum(stop - first, 0)
    triangle = np.repeat(live[entry[ok]], count)
    row = order[np.arange(int(count.sum())) + np.repeat(first - (np.cumsum(count) - count), count)]
    return triangle, row


def row_crossings(vertices: FloatArray, faces: IntArray, origins: FloatArray,
                  direction: FloatArray, reach: float) -> Crossings:
    """The certain crossings of the rows ``origins + t * direction`` with the triangles.

    Parameters
    ----------
    vertices : (v, 3) float
        Mesh vertices (length unit).
    faces : (f, 3) int
        Triangles, counter-clockwise seen from outside.
    origins : (n, 3) float
        A point of each row (length unit).
    direction : (3,) float
        The rows' direction; t counts in its length.
    reach : float
        Distance across the rows within which a triangle is *near* a row
        (length unit, >= 0).

    Returns
    -------
    Crossings
        Sorted by row, then t (ties by sign, entries first).
    """
    n = len(origins)
    length = float(np.linalg.norm(direction))
    unit = direction / length
    e1, e2 = frame_across(direction)
    px, py, pw = _projected(origins, (e1, e2, unit))
    qx, qy, qw = _projected(vertices, (e1, e2, unit))
    size = float(np.abs(vertices).max()) + float(np.abs(origins).max()) if n else 1.0
    # The projection moves points by its rounding: a row that close to a
    # triangle may cross it in fact, so it counts as near.
    reach = float(reach) + 8.0 * _PROJECTION_ROUNDING * size
    doubtful = np.zeros(n, dtype=bool)
    empty_i, empty_f = np.empty(0, np.int64), np.empty(0)
    if n == 0 or len(faces) == 0:
        return Crossings(empty_i, empty_f, np.empty(0, np.int8), empty_f, empty_f, empty_f,
                         doubtful, empty_i, empty_f, empty_f)
    fx, fy = qx[faces], qy[faces]
    triangle, row = _strip_pairs(px, py, fx, fy, reach)
    # The corners of each pair's triangle relative to its row: one gather of
    # the triangles' six coordinates, rows of a (6, pairs) array.
    corners = np.take(np.concatenate([fx, fy], axis=1).T, triangle, axis=1)
    corners[:3] -= px[row]
    corners[3:] -= py[row]
    ax, bx, cx, ay, by, cy = corners
    e_ab, r_ab = _edge(ax, ay, bx, by)
    e_bc, r_bc = _edge(bx, by, cx, cy)
    e_ca, r_ca = _edge(cx, cy, ax, ay)
    positive = [e_ab > r_ab, e_bc > r_bc, e_ca > r_ca]
    negative = [e_ab < -r_ab, e_bc < -r_bc, e_ca < -r_ca]
    # Inside: all three certainly of one sign; outside: two certainly opposite.
    cw = negative[0] & negative[1] & negative[2]
    hit = (positive[0] & positive[1] & positive[2]) | cw
    outside = (positive[0] | positive[1] | positive[2]) & (negative[0] | negative[1] | negative[2])
    doubtful[row[~(hit | outside)]] = True
    h = np.flatnonzero(hit)
    sides = _edge_lengths(faces, qx, qy)
    crossing = _crossing_t(h, triangle, faces, row, qw, pw, (e_ab, e_bc, e_ca),
                           _crossing_errors(faces, qx, qy, qw, sides, size), length)
    # A row crosses a triangle counter-clockwise across (e1, e2), whose normal
    # has unit's sense, where it leaves.
    sign = np.where(cw[h], 1, -1).astype(np.int8)
    others = np.flatnonzero(~hit)
    others = others[_maybe_near(others, triangle, (e_ab, e_bc, e_ca), (r_ab, r_bc, r_ca),
                                sides, reach)]
    # Prisms of the triangles some row crosses or passes near: for a mesh far
    # finer than the rows, a few of its faces.
    used = np.zeros(len(faces), dtype=bool)
    used[triangle[h]] = True
    used[triangle[others]] = True
    local = np.cumsum(used) - 1
    prisms = _prisms(vertices, faces[used], direction, reach + 1e-12 * size)
    reach_lo, reach_hi = _crossing_ranges(prisms, local[triangle[h]], origins, row[h], crossing)
    near_lo, near_hi = _prism_ranges(prisms, local[triangle[others]], origins[row[others]])
    near = near_lo <= near_hi
    hit_row, t, error = row[h], crossing[0], crossing[1]
    order = _by_row_then_t(hit_row, t, sign)
    return Crossings(hit_row[order], t[order], sign[order], error[order], reach_lo[order],
                     reach_hi[order], doubtful, row[others[near]], near_lo[near], near_hi[near])


def _edge(ax: FloatArray, ay: FloatArray, bx: FloatArray, by: FloatArray):
    """The edge function ``a x b`` of points relative to the row, and its rounding bound."""
    left, right = ax * by, ay * bx
    bound = np.abs(left)
    bound += np.abs(right)
    bound *= _EDGE_ROUNDING
    left -= right
    return left, bound


def _crossing_errors(faces: IntArray, qx: FloatArray, qy: FloatArray, qw: FloatArray,
                     sides: FloatArray, size: float) -> FloatArray:
    """Per triangle, a bound on the error of w at any crossing of it (length unit).

    For a row inside the triangle every corner lies within the triangle's
    diameter D of it, so each edge function rounds by at most
    ``2 * 1e-15 * D^2`` and their sum ``R`` by three times that, while the
    weights' total is twice the area A to within R. The weights' rounding
    moves w within the triangle's w-range S by ``4 R / (2A - 2R)`` of it;
    the projection's rounding (``size * 1e-15``) moves the point across the
    triangle, and w with it by the slope, ``S * perimeter / 2A``; w, the
    row's base and their difference round by about ``1e-15 * size`` each.
    """
    w = qw[faces]
    x, y = qx[faces], qy[faces]
    spread = w.max(axis=1) - w.min(axis=1)
    diameter = sides.max(axis=1)
    rounding = 6.0 * _EDGE_ROUNDING * diameter * diameter
    twice_area = np.abs((x[:, 1] - x[:, 0]) * (y[:, 2] - y[:, 0])
                        - (y[:, 1] - y[:, 0]) * (x[:, 2] - x[:, 0])) * (1.0 - 1e-12)
    margin = np.maximum(twice_area - 2.0 * rounding, 1e-300)
    perimeter = sides.sum(axis=1)
    error = spread * (4.0 * rounding + 8.0 * _PROJECTION_ROUNDING * size * perimeter) / margin
    return error + 24.0 * _PROJECTION_ROUNDING * size


def _crossing_t(h, triangle, faces, row, qw, pw, edges, errors, length):
    """t of the crossings ``h`` from the barycentric weights, and a bound on its error."""
    e_ab, e_bc, e_ca = (e[h] for e in edges)
    total = e_ab + e_bc + e_ca
    which = triangle[h]
    wa, wb, wc = np.take(qw[faces].T, which, axis=1)
    w = e_bc * wa
    w += e_ca * wb
    w += e_ab * wc
    w /= total
    w -= pw[row[h]]
    w /= length
    return w, errors[which] / length


def _by_row_then_t(row: IntArray, t: FloatArray, sign: NDArray[np.int8]) -> IntArray:
    """``np.lexsort((-sign, t, row))``: a stable sort by row, then the few rows out of order.

    Rows of two crossings (most rows of most parts) are put in order by a
    swap; rows of more are sorted among themselves.
    """
    order = np.argsort(row, kind="stable")
    r, key_t, key_s = row[order], t[order], -sign[order]
    counts = np.bincount(r)
    starts = np.cumsum(counts) - counts
    pair = starts[counts == 2]
    swap = pair[(key_t[pair] > key_t[pair + 1])
                | ((key_t[pair] == key_t[pair + 1]) & (key_s[pair] > key_s[pair + 1]))]
    order[swap], order[swap + 1] = order[swap + 1], order[swap].copy()
    many = np.flatnonzero(counts > 2)
    if many.size:
        at = np.flatnonzero(np.isin(r, many))
        sub = order[at]
        order[at] = sub[np.lexsort((-sign[sub], t[sub], row[sub]))]
    return order


def _edge_lengths(faces: IntArray, qx: FloatArray, qy: FloatArray) -> FloatArray:
    """(f, 3) projected lengths of each triangle's edges ab, bc, ca."""
    x, y = qx[faces], qy[faces]
    return np.stack([np.hypot(x[:, j] - x[:, i], y[:, j] - y[:, i])
                     for i, j in ((0, 1), (1, 2), (2, 0))], axis=1)


def _maybe_near(pairs, triangle, edges, roundings, lengths, reach: float) -> NDArray[np.bool_]:
    """Which pairs may lie within ``reach`` of their triangle across the rows.

    A pair is surely farther where some edge function puts it more than
    ``reach`` (times the edge's length, plus the rounding) beyond that
    edge's line; a triangle whose orientation is uncertain (parallel to
    the rows) may be near any of its pairs.
    """
    e = [edge[pairs] for edge in edges]
    r = [bound[pairs] for bound in roundings]
    total = e[0] + e[1] + e[2]
    orient = np.sign(total)
    flat = np.abs(total) <= 4.0 * (r[0] + r[1] + r[2])
    length = lengths[triangle[pairs]]
    far = np.zeros(pairs.size, dtype=bool)
    for k in range(3):
        far |= orient * e[k] < -(reach * length[:, k] * (1.0 + 1e-9) + 2.0 * r[k])
    return flat | ~far


class _Prisms(NamedTuple):
    """Per triangle, half-spaces ``normal . x <= offset`` holding it grown by a reach."""

    normals: FloatArray  # (f, 5, 3) its plane's two sides, then its edges' outward sides
    offsets: FloatArray  # (f, 5) each moved out by the reach (inf: no plane)
    toward: FloatArray  # (f, 5) normal . direction
    lo: FloatArray  # (f, 3) its box, grown by the reach
    hi: FloatArray  # (f, 3)
    direction: FloatArray  # (3,)
    slab: FloatArray  # (f,) half the t-width of the plane's slab (inf: steep, no plane)


def _prisms(vertices: FloatArray, faces: IntArray, direction: FloatArray,
            reach: float) -> _Prisms:
    """Each triangle's prism (a triangle too thin to have a plane: its box alone)."""
    corner = vertices[faces]
    a, b, c = corner[:, 0], corner[:, 1], corner[:, 2]
    normal = np.cross(b - a, c - a)
    size = np.linalg.norm(normal, axis=1)
    longest = np.max([np.einsum("ij,ij->i", e, e) for e in (b - a, c - b, a - c)], axis=0)
    planar = size > 1e-9 * longest
    normal = np.where(planar[:, None], normal / np.where(planar, size, 1.0)[:, None], 0.0)
    normals, offsets = [normal, -normal], [np.einsum("ij,ij->i", normal, a)]
    offsets.append(-offsets[0])
    for start, end in ((a, b), (b, c), (c, a)):
        # Outward in the plane, for faces counter-clockwise about their normal.
        side = np.cross(end - start, normal)
        side /= np.maximum(np.linalg.norm(side, axis=1), 1e-300)[:, None]
        normals.append(side)
        offsets.append(np.einsum("ij,ij->i", side, start))
    stacked = np.stack(normals, axis=1)
    moved = np.where(planar[:, None], np.stack(offsets, axis=1) + reach, np.inf)
    toward = stacked @ direction
    # Across a plane not steep to the rows, its slab alone bounds a crossing's range.
    with np.errstate(divide="ignore"):
        slab = np.where(np.abs(toward[:, 0]) > _STEEP * np.linalg.norm(direction),
                        reach / np.abs(toward[:, 0]), np.inf)
    return _Prisms(stacked, moved, toward, corner.min(axis=1) - reach,
                   corner.max(axis=1) + reach, direction, slab)


def _prism_ranges(prisms: _Prisms, triangle: IntArray, origins: FloatArray):
    """The t for which ``origins + t * direction`` lies in each triangle's prism (lo > hi: none)."""
    # A half-space n . x <= c holds the row's points where t (n . d) <= c - n . o.
    room = prisms.offsets[triangle] - np.einsum("ikj,ij->ik", prisms.normals[triangle], origins)
    toward = prisms.toward[triangle]
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = room / toward
    t_hi = np.min(np.where(toward > 0.0, bound, np.inf), axis=1)
    t_lo = np.max(np.where(toward < 0.0, bound, -np.inf), axis=1)
    missed = ((toward == 0.0) & (room < 0.0)).any(axis=1)
    d = prisms.direction
    for k in range(3):
        lo = prisms.lo[triangle, k] - origins[:, k]
        hi = prisms.hi[triangle, k] - origins[:, k]
        if d[k] == 0.0:
            missed |= (lo > 0.0) | (hi < 0.0)
            continue
        first, second = lo / d[k], hi / d[k]
        np.maximum(t_lo, np.minimum(first, second), out=t_lo)
        np.minimum(t_hi, np.maximum(first, second), out=t_hi)
    t_lo[missed], t_hi[missed] = np.inf, -np.inf
    return t_lo, t_hi


def _crossing_ranges(prisms: _Prisms, triangle: IntArray, origins: FloatArray, row: IntArray,
                     crossing):
    """The t within reach of each crossing's triangle: its slab about the crossing.

    The row meets the plane at the crossing (to within its error), so its
    slab's range is the crossing plus and minus the half-width; a steep
    triangle's range is its prism's.
    """
    t, error = crossing
    half = prisms.slab[triangle] + error
    lo, hi = t - half, t + half
    steep = np.flatnonzero(~np.isfinite(half))
    if steep.size:
        lo[steep], hi[steep] = _prism_ranges(prisms, triangle[steep], origins[row[steep]])
        lo[steep] = np.minimum(lo[steep], t[steep] - error[steep])
        hi[steep] = np.maximum(hi[steep], t[steep] + error[steep])
    return lo, hi
