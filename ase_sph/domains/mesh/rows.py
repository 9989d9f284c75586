"""Rows through a mesh: inside stretches from crossings, rays or samples; cores.

Part of :mod:`ase_sph.domains.mesh`: the mixin of
:class:`~ase_sph.domains.Mesh` that cuts rows. A watertight mesh's rows are
cut at their exact-sign crossings with the triangles (:mod:`.crossings`);
a mesh with holes is cut by one ray per row (trimesh's intersector, Embree
where ``embreex`` is installed); doubtful rows are sampled every half step,
their stretches' ends placed by bisection. The package's docstring names
the vocabulary (crossing, doubtful, sure, core).

Lengths in the mesh's unit; t in units of the rows' direction.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..intervals import merge_intervals
from .classify import _CHUNK
from .cleaning import _cap_reach, _Caps, _MeshData, _require
from .crossings import frame_across, row_crossings

FloatArray = NDArray[np.float64]

# Rows times planes parallel to them beyond which _in_face_planes picks candidates first.
_PLANE_PAIRS = 1 << 21
# A core keeps this far (relative to the mesh's scale) from its crossings,
# beyond their error: the projection of the rows moves them by about 1e-15.
_CORE_MARGIN = 1e-12
# Halvings that place an interval's end where a hole's winding number crosses 1/2.
_BISECTIONS = 40


def _box_chords(origins: FloatArray, direction: FloatArray, lo: FloatArray, hi: FloatArray):
    """Interval of t for which ``origins + t * direction`` lies in the box [lo, hi]."""
    t_lo = np.full(len(origins), -np.inf)
    t_hi = np.full(len(origins), np.inf)
    for k in range(3):
        if direction[k] == 0.0:
            outside = (origins[:, k] < lo[k]) | (origins[:, k] > hi[k])
            t_lo[outside], t_hi[outside] = np.inf, -np.inf
            continue
        a = (lo[k] - origins[:, k]) / direction[k]
        b = (hi[k] - origins[:, k]) / direction[k]
        t_lo, t_hi = np.maximum(t_lo, np.minimum(a, b)), np.minimum(t_hi, np.maximum(a, b))
    return t_lo, t_hi


def _ray_order(ray: np.ndarray, t: np.ndarray) -> np.ndarray:
    """``np.lexsort((t, ray))`` for hits (no NaN), fast when each ray's hits come in t order.

    The intersector reports the hits round by round, each round farther
    along its rays: a stable sort by ray then leaves every ray's hits in t
    order, and is the lexsort's permutation (both stable). Checked; where
    some ray's hits are out of order, the lexsort itself.
    """
    order = np.argsort(ray, kind="stable")
    by_ray, by_t = ray[order], t[order]
    if ((by_t[1:] < by_t[:-1]) & (by_ray[1:] == by_ray[:-1])).any():
        return np.lexsort((t, ray))
    return order


def _joined_singles(parts, n_rows: int):
    """The parts' intervals, those of rows with one in each part that overlap joined in one.

    Where every part holds exactly one interval of a row and all of them
    share a point (the largest start is at most the smallest end),
    :func:`merge_intervals` makes one interval of them, from the smallest
    start to the largest end: it is made here, so that the merge sorts a
    fifth as many. The union, and so the merge's result, is unchanged.
    """
    # Where each row's interval sits in each part; -1: none, -2: several.
    at = np.full((len(parts), n_rows), -1, dtype=np.int64)
    for k, (row, _, _) in enumerate(parts):
        counts = np.bincount(row, minlength=n_rows)
        at[k, row] = np.arange(row.size)
        at[k, counts > 1] = -2
    single = np.flatnonzero((at >= 0).all(axis=0))
    lo = np.stack([parts[k][1][at[k, single]] for k in range(len(parts))])
    hi = np.stack([parts[k][2][at[k, single]] for k in range(len(parts))])
    low, high = lo.min(axis=0), hi.max(axis=0)
    joined = lo.max(axis=0) <= hi.min(axis=0)
    taken = np.zeros(n_rows, dtype=bool)
    taken[single[joined]] = True
    rest = [(row[~taken[row]], a[~taken[row]], b[~taken[row]]) for row, a, b in parts]
    pieces = [(single[joined], low[joined], high[joined]), *rest]
    return tuple(np.concatenate([p[k] for p in pieces]) for k in range(3))


def _lying(bases: FloatArray, normal: FloatArray, offset: FloatArray, parallel: np.ndarray,
           tol: float) -> NDArray[np.bool_]:
    """Rows within ``tol`` of one of the planes ``parallel``: every row against every plane."""
    lying = np.zeros(len(bases), dtype=bool)
    for start in range(0, parallel.size, 64):
        pick = parallel[start:start + 64]
        gap = np.abs(bases @ normal[pick].T - offset[pick])
        lying |= (gap <= tol).any(axis=1)
    return lying


def _run_bounds(owner: np.ndarray, inside: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and last index of each run of inside entries, entries sorted by owner."""
    same = owner[1:] == owner[:-1]
    before = np.concatenate(([False], inside[:-1] & same))
    after = np.concatenate((inside[1:] & same, [False]))
    return np.flatnonzero(inside & ~before), np.flatnonzero(inside & ~after)


class _Rows(_MeshData):
    """Mixin of Mesh: the rows' stretches, their cores and which are sure."""

    @cached_property
    def _rays(self) -> Any:
        """trimesh's ray intersector of the (capped) mesh: Embree where embreex imports."""
        trimesh = _require("trimesh")
        v, f = self._surface
        return trimesh.Trimesh(v, f, process=False).ray

    def _intervals(self, origins: FloatArray, direction: FloatArray, pad: float,
                   cores: bool = False):
        """The merged stretches grown by ``pad``, the cores when asked (else empty), and
        which stretches are sure (hold every point within ``pad`` of the mesh)."""
        if self.watertight:
            return self._crossed_intervals(origins, direction, pad, cores)
        own = self._row_intervals(origins, direction)
        no_cores = (np.empty(0, np.int64), np.empty(0), np.empty(0))
        if pad <= 0.0:
            merged = merge_intervals(*own)
            return merged, no_cores, np.zeros(merged[0].size, dtype=bool)
        e1, e2 = frame_across(direction)
        # The offset rows only widen the row's own stretches: their hits suffice.
        parts = [own]
        parts += [self._row_intervals(origins + shift, direction, sample=False)
                  for shift in (pad * e1, -pad * e1, pad * e2, -pad * e2)]
        stretch = pad / float(np.linalg.norm(direction))
        grown = [(p[0], p[1] - stretch, p[2] + stretch) for p in parts]
        merged = merge_intervals(*_joined_singles(grown, len(origins)))
        return merged, no_cores, np.zeros(merged[0].size, dtype=bool)

    def _crossed_intervals(self, origins: FloatArray, direction: FloatArray, pad: float,
                           cores: bool):
        """A watertight mesh's stretches from the rows' exact-sign crossings.

        Between crossings a row's winding number is the running sum of
        their signs; a stretch of winding number >= 1, checked at its
        midpoint by :meth:`contains`, is inside. Its ends are widened by
        their crossings' error and a margin, and joined with the t-ranges
        within ``pad`` of each triangle the row crosses or passes near: the
        stretches then hold every point within ``pad`` of the mesh (sure).
        Rows the signs did not settle, whose crossings do not balance, reach
        a winding number beyond 0 and 1 (a surface that crosses itself) or
        disagree with :meth:`contains`, are sampled (not sure). Cores are
        the inside stretches shrunk by their ends' error and the margin.
        """
        n = len(origins)
        length = float(np.linalg.norm(direction))
        stretch = pad / length
        cross = row_crossings(self.vertices, self.faces, origins, direction, pad)
        row, t, error = cross.row, cross.t, cross.error
        doubtful = cross.doubtful.copy()
        counts = np.bincount(row, minlength=n)
        crossed = np.flatnonzero(counts)
        first = (np.cumsum(counts) - counts)[crossed]
        winding = np.cumsum(cross.sign, dtype=np.int64)
        winding -= np.repeat(winding[first] - cross.sign[first], counts[crossed])
        # A closed surface is left as often as it is entered.
        doubtful[crossed[winding[first + counts[crossed] - 1] != 0]] = True
        paired = np.flatnonzero(row[1:] == row[:-1])
        seg_row = row[paired]
        inside = winding[paired] >= 1
        mid = 0.5 * (t[paired] + t[paired + 1])
        checked = self.contains(origins[seg_row] + mid[:, None] * direction)
        doubtful[seg_row[checked != inside]] = True
        # A winding number beyond 0 and 1: the surface crosses itself (or shells
        # nest alike), and the pseudonormals' sign near it is not the winding's.
        doubtful[seg_row[(winding[paired] > 1) | (winding[paired] < 0)]] = True
        run_first, run_last = _run_bounds(seg_row, inside & ~doubtful[seg_row])
        run_row = seg_row[run_first]
        enter, leave = paired[run_first], paired[run_last] + 1
        margin = _CORE_MARGIN * self._scale / length
        t_in, t_out = t[enter], t[leave]
        widen_in, widen_out = error[enter] + margin, error[leave] + margin
        # A stretch's ends take their triangles' ranges; other crossings add theirs.
        ends = np.zeros(row.size, dtype=bool)
        ends[enter] = ends[leave] = True
        others = np.flatnonzero(~ends)
        parts = [(run_row, np.minimum(t_in - widen_in, cross.reach_lo[enter]),
                  np.maximum(t_out + widen_out, cross.reach_hi[leave])),
                 (row[others], cross.reach_lo[others], cross.reach_hi[others]),
                 (cross.near_row, cross.near_lo, cross.near_hi)]
        suspect = np.flatnonzero(doubtful)
        if suspect.size:
            parts.append(self._sampled_suspects(origins, direction, suspect, seg_row, mid,
                                                stretch))
        if all(p[0].size == 0 for p in parts[1:]) and bool((run_row[1:] > run_row[:-1]).all()):
            # One stretch a row and nothing else (a convex part): merged as they are.
            merged = parts[0]
        else:
            rows_all = np.concatenate([p[0] for p in parts]).astype(np.int64, copy=False)
            merged = merge_intervals(rows_all, np.concatenate([p[1] for p in parts]),
                                     np.concatenate([p[2] for p in parts]))
        sure = ~doubtful[merged[0]]
        if not cores:
            return merged, (np.empty(0, np.int64), np.empty(0), np.empty(0)), sure
        c_lo, c_hi = t_in + widen_in, t_out - widen_out
        keep = c_lo < c_hi
        return merged, (run_row[keep], c_lo[keep], c_hi[keep]), sure

    def _bounds_chords(self, origins: FloatArray, direction: FloatArray):
        """Each row's t-range within the mesh's bounds, grown by 1e-6 of its size."""
        lo, hi = self.bounds
        margin = 1e-6 * float(np.max(hi - lo)) + 1e-300
        return _box_chords(origins, direction, lo - margin, hi + margin)

    def _sampled_suspects(self, origins, direction, suspect, seg_row, mid, stretch):
        """Stretches of the doubtful rows ``suspect`` from samples (with the segments' midpoints)."""
        t_lo, t_hi = self._bounds_chords(origins[suspect], direction)
        meets = np.flatnonzero(t_lo < t_hi)
        rows = suspect[meets]
        mine = np.isin(seg_row, rows)
        row, a, b = self._sampled_rows(origins[rows], direction, t_lo[meets], t_hi[meets],
                                       mid[mine], np.searchsorted(rows, seg_row[mine]))
        return rows[row], a - stretch, b + stretch

    @cached_property
    def _scale(self) -> float:
        """The mesh's size and distance from the origin: the scale of its rounding."""
        lo, hi = self.bounds
        return float(np.max(hi - lo)) + float(np.abs(np.concatenate([lo, hi])).max())

    def _row_intervals(self, origins: FloatArray, direction: FloatArray, sample: bool = True):
        """Unmerged inside stretches of a mesh with holes, from the rays' hits or samples.

        With ``sample=False`` doubtful rows keep their hits' segments too.
        """
        t_lo, t_hi = self._bounds_chords(origins, direction)
        rows = np.flatnonzero(t_lo < t_hi)
        if rows.size == 0:
            empty = np.empty(0)
            return np.empty(0, np.int64), empty, empty
        chord_lo, chord_hi = t_lo[rows], t_hi[rows]
        bases = origins[rows]
        start = bases + chord_lo[:, None] * direction
        length = float(np.linalg.norm(direction))
        unit = direction / length
        tri, ray, where = self._rays.intersects_id(start, np.tile(unit, (rows.size, 1)),
                                                   multiple_hits=True, return_locations=True)
        t = chord_lo[ray] + ((where - start[ray]) @ unit) / length
        keep = t <= chord_hi[ray]
        tri, ray, t = tri[keep], ray[keep], t[keep]
        order = _ray_order(ray, t)
        tri, ray, t = tri[order], ray[order], t[order]
        # Segments between consecutive hits of one ray, decided at their midpoints.
        paired = np.flatnonzero(ray[1:] == ray[:-1])
        mid = 0.5 * (t[paired] + t[paired + 1])
        seg_ray = ray[paired]
        inside = self.contains(bases[seg_ray] + mid[:, None] * direction)
        counts = np.bincount(ray, minlength=rows.size)
        first = np.cumsum(counts) - counts
        parity = (paired - first[seg_ray]) % 2 == 0
        doubtful = np.zeros(rows.size, dtype=bool)
        doubtful[seg_ray[inside != parity]] = True
        if sample:
            doubtful |= counts % 2 == 1
            doubtful |= self._near_holes(bases, unit)
            doubtful |= self._in_face_planes(bases, unit)
        else:
            doubtful[:] = False
        run_first, run_last = _run_bounds(seg_ray, inside & ~doubtful[seg_ray])
        run_ray = seg_ray[run_first]
        t_start, t_end = t[paired[run_first]], t[paired[run_last] + 1]
        # An end on a cap: the winding number's surface is near it, not on it.
        caps = tri >= len(self.faces)
        if sample and caps.any():
            before = run_first - 1
            outer = np.where((before >= 0) & (seg_ray[np.maximum(before, 0)] == run_ray),
                             mid[np.maximum(before, 0)], chord_lo[run_ray])
            fix = np.flatnonzero(caps[paired[run_first]])
            t_start[fix] = self._bisect(bases[run_ray[fix]], direction, mid[run_first[fix]],
                                        outer[fix])
            after = np.minimum(run_last + 1, mid.size - 1)
            outer = np.where((run_last + 1 < mid.size) & (seg_ray[after] == run_ray),
                             mid[after], chord_hi[run_ray])
            fix = np.flatnonzero(caps[paired[run_last] + 1])
            t_end[fix] = self._bisect(bases[run_ray[fix]], direction, mid[run_last[fix]],
                                      outer[fix])
        parts = [(rows[run_ray], t_start, t_end)]
        suspect = np.flatnonzero(doubtful)
        if suspect.size:
            row, a, b = self._sampled_rows(bases[suspect], direction, chord_lo[suspect],
                                           chord_hi[suspect], mid[doubtful[seg_ray]],
                                           np.searchsorted(suspect, seg_ray[doubtful[seg_ray]]))
            parts.append((rows[suspect][row], a, b))
        return tuple(np.concatenate([p[k] for p in parts]) for k in range(3))

    @cached_property
    def _planes(self) -> tuple[FloatArray, FloatArray]:
        """Unit normals (p, 3) and offsets (p,) of the distinct planes of the faces."""
        v, f = self._surface
        tri = v[f]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        offset = np.einsum("ij,ij->i", normal, tri[:, 0])
        extent = float(np.max(self.bounds[1] - self.bounds[0]))
        key = np.round(np.column_stack([normal, offset / extent]) * 1e9)
        _, first = np.unique(key, axis=0, return_index=True)
        return normal[first], offset[first]

    def _in_face_planes(self, bases: FloatArray, unit: FloatArray) -> NDArray[np.bool_]:
        """Rows lying in the plane of a face: rays along a face report no sure hits.

        A row lies in a plane parallel to it where ``|bases @ normal - offset|``
        is at most ``1e-12`` of the mesh's size (:func:`_lying`). With many
        rows and planes only the rows of the cells of a coarse grid across
        the rows that the plane's slab may cross are measured, and only the
        rows whose gap is within rounding of the bound are measured again
        as :func:`_lying` does, so that the answer is its answer.
        """
        normal, offset = self._planes
        extent = float(np.max(self.bounds[1] - self.bounds[0]))
        tol = 1e-12 * extent
        parallel = np.flatnonzero(np.abs(normal @ unit) <= 1e-12)
        if parallel.size * len(bases) <= _PLANE_PAIRS:
            return _lying(bases, normal, offset, parallel, tol)
        normal_p, offset_p = normal[parallel], offset[parallel]
        # Cells of a G x G grid across the rows (frame e1, e2, unit), each
        # with its rows' box in that frame.
        e1, e2 = frame_across(unit)
        frame = np.stack([e1, e2, unit])
        local = bases @ frame.T
        side = max(1, int(math.sqrt(len(bases) / 16.0)))
        lo, hi = local[:, :2].min(axis=0), local[:, :2].max(axis=0)
        index = np.clip(((local[:, :2] - lo) / np.maximum(hi - lo, 1e-300) * side).astype(np.int64),
                        0, side - 1)
        cell = index[:, 0] * side + index[:, 1]
        order = np.argsort(cell, kind="stable")
        counts = np.bincount(cell, minlength=side * side)
        filled = np.flatnonzero(counts)
        starts = (np.cumsum(counts) - counts)[filled]
        box_lo = np.minimum.reduceat(local[order], starts, axis=0)
        box_hi = np.maximum.reduceat(local[order], starts, axis=0)
        # A row's gap, b @ n - offset, is its frame coordinates dotted with the
        # normal's, to rounding: a cell is a candidate where its box's range
        # of that, widened by far more than the rounding, reaches the bound.
        scale = 3.0 * float(np.abs(bases).max()) + float(np.abs(offset_p).max())
        slack = 1e-10 * scale
        normal_f = normal_p @ frame.T
        centre = 0.5 * (box_lo + box_hi) @ normal_f.T - offset_p
        spread = 0.5 * (box_hi - box_lo) @ np.abs(normal_f).T
        pair_cell, pair_plane = np.nonzero(np.abs(centre) <= spread + tol + slack)
        # The (row, plane) pairs of the candidate cells.
        n_rows = counts[filled][pair_cell]
        first = np.repeat(starts[pair_cell] - (np.cumsum(n_rows) - n_rows), n_rows)
        row = order[np.arange(int(n_rows.sum())) + first]
        plane = np.repeat(pair_plane, n_rows)
        b, n = bases[row], normal_p[plane]
        gap = np.abs(b[:, 0] * n[:, 0] + b[:, 1] * n[:, 1] + b[:, 2] * n[:, 2] - offset_p[plane])
        # That sum rounds otherwise than the product of matrices by a few
        # units in the last place of the terms' size: far within 1e-14 of it.
        lying = np.zeros(len(bases), dtype=bool)
        lying[row[gap <= tol - 1e-14 * scale]] = True
        doubt = np.unique(row[np.abs(gap - tol) <= 1e-14 * scale])
        doubt = doubt[~lying[doubt]]
        if doubt.size:
            # Measured as _lying does (two rows at least: a product of matrices).
            again = _lying(bases[np.append(doubt, doubt[:1])], normal, offset, parallel, tol)
            lying[doubt] = again[:-1]
        return lying

    def _bisect(self, bases: FloatArray, direction: FloatArray, t_in: FloatArray,
                t_out: FloatArray) -> FloatArray:
        """Where each row crosses the boundary between an inside and an outside t."""
        t_in, t_out = t_in.copy(), t_out.copy()
        for _ in range(_BISECTIONS):
            open_ = np.flatnonzero(np.abs(t_out - t_in) > 1e-13 * (1.0 + np.abs(t_in)))
            if open_.size == 0:
                break
            half = 0.5 * (t_in[open_] + t_out[open_])
            inside = self.contains(bases[open_] + half[:, None] * direction)
            t_in[open_[inside]] = half[inside]
            t_out[open_[~inside]] = half[~inside]
        return t_in

    def _near_holes(self, origins: FloatArray, unit: FloatArray) -> NDArray[np.bool_]:
        """Rows through the ball of a cap that is not flat, where the winding number leaves it.

        Across a flat hole the winding number's surface is the cap itself
        (each cap's winding number stays below 1/2 off its plane), so the
        rays' hits on the cap cut such rows right.
        """
        if self._soup:
            return np.ones(len(origins), dtype=bool)
        caps: _Caps | None = self._caps_value
        near = np.zeros(len(origins), dtype=bool)
        if caps is None:
            return near
        reach = _cap_reach(len(caps.radii))
        for centre, radius, flat in zip(caps.centres, caps.radii, caps.flat):
            if flat:
                continue
            offset = centre - origins
            across = offset - (offset @ unit)[:, None] * unit
            near |= np.einsum("ij,ij->i", across, across) <= (reach * radius * 1.01) ** 2
        return near

    def _sampled_rows(self, bases, direction, t_lo, t_hi, extra_t, extra_owner):
        """Stretches of doubtful rows from samples every half step (and ``extra_t``).

        Each stretch's ends are placed by bisection between its outermost
        inside sample and the outside sample next to it.
        """
        parts = []
        steps = np.ceil(2.0 * (t_hi - t_lo)).astype(np.int64) + 1
        per_chunk = max(1, _CHUNK // max(1, int(steps.max())))
        for first in range(0, len(bases), per_chunk):
            block = np.arange(first, min(first + per_chunk, len(bases)))
            n = steps[block]
            owner = np.repeat(block, n)
            local = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
            sample_t = np.repeat(t_lo[block], n) + 0.5 * local
            mine = (extra_owner >= block[0]) & (extra_owner <= block[-1])
            owner = np.concatenate([owner, extra_owner[mine]])
            sample_t = np.concatenate([sample_t, extra_t[mine]])
            order = np.lexsort((sample_t, owner))
            owner, sample_t = owner[order], sample_t[order]
            inside = self.contains(bases[owner] + sample_t[:, None] * direction)
            run_first, run_last = _run_bounds(owner, inside)
            row = owner[run_first]
            before, after = run_first - 1, np.minimum(run_last + 1, owner.size - 1)
            outer_lo = np.where((run_first > 0) & (owner[np.maximum(before, 0)] == row),
                                sample_t[np.maximum(before, 0)], t_lo[row])
            outer_hi = np.where((run_last + 1 < owner.size) & (owner[after] == row),
                                sample_t[after], t_hi[row])
            a = self._bisect(bases[row], direction, sample_t[run_first], outer_lo)
            b = self._bisect(bases[row], direction, sample_t[run_last], outer_hi)
            parts.append((row, a, b))
        return tuple(np.concatenate([p[k] for p in parts]) for k in range(3))
