"""Triangle meshes as domains: STL, OBJ and PLY files through trimesh.

A :class:`Mesh` is the region whose generalized winding number is at least
1/2 (Jacobson et al. 2013): for a closed, consistently oriented mesh that is
its inside; for a mesh with holes the holes are bridged by the winding
number, which for a planar hole is exactly the region the capped mesh
encloses. The answers come from three layers, so that most points cost a
table look-up:

1. A voxel grid over the bounds (about :data:`GRID_VOXELS` voxels). Voxels
   that a triangle may touch (found by sampling every triangle finer than
   a voxel) and their neighbours are *near*; the others form connected
   regions that no surface crosses, each inside or outside as a whole (one
   exact winding number per region). A far voxel also knows whether it lies
   within ``distance_band`` of the surface, beyond which the signed distance
   is clipped.
2. Points in near voxels are decided exactly: for a watertight mesh by the
   sign of the angle-weighted pseudonormal at the closest point (libigl's
   signed distance; the winding-number test for a closed mesh free of
   self-intersections), for a mesh with holes by libigl's fast winding
   number of the original triangles.
3. Rows (:meth:`Mesh.intervals`) of a watertight mesh are cut where they
   cross its triangles, found for all rows at once by exact-sign tests in
   the plane across them (:mod:`ase_sph.domains.crossings`): the running
   sum of the crossings' signs is the row's winding number, each stretch
   is checked at its midpoint by :meth:`Mesh.contains`, and each end
   carries its error and the t-range within the pad of its triangle, so
   that the stretches hold every point within the pad (*sure*). Rows
   whose signs rounding could decide (through an edge or a vertex, in a
   face's plane), or whose crossings disagree with :meth:`Mesh.contains`,
   are sampled every half step instead, their stretches' ends placed by
   bisection. The inside stretches of the other rows, shrunk by more than
   their ends' error, are *cores* (:meth:`Mesh.intervals_and_cores`):
   every point of them is inside, so that a fill tests only the
   candidates between a core and its stretch's ends, which are rare.
   A mesh with holes is cut by one ray per row (trimesh's ray
   intersector, Embree through ``embreex`` where it is installed), each
   segment between hits classified at its midpoint, doubtful rows
   sampled as above.

A mesh with holes is capped for the rays, the grid and the distances: each
boundary loop is closed by a fan of triangles around its centroid. The
capped mesh is watertight; the winding number of the original triangles
differs from its integer winding number only near the caps (within
:func:`_cap_reach` cap radii), where points are decided exactly. Across a
flat hole the winding number's surface lies on or next to the cap, so a
row's stretch that ends on a cap has its end placed there by bisection.
Trimesh's multiple-hit rays skip hits closer than 1e-4 of the mesh's scale
to the previous one: features thinner than that are seen by the samples of
doubtful rows only.

Needs the ``mesh`` extra (``pip install "ase_sph[mesh]"``: trimesh, libigl,
and embreex for the rays of meshes with holes). Lengths in the mesh's unit
times ``unit_scale``; volumes in that unit cubed.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import math
import os
from dataclasses import KW_ONLY, dataclass, field
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import DomainError, InputError, validate_positive
from .crossings import frame_across, row_crossings
from .csg import CSGOperators
from .intervals import merge_intervals

__all__ = ["GRID_VOXELS", "Mesh"]

FloatArray = NDArray[np.float64]

#: Voxels of the classification grid (about; fewer for a small mesh).
GRID_VOXELS = 2**22
#: Samples of the volume correction near the holes of a mesh with holes.
HOLE_SAMPLES = 2**15
#: A hole whose loop lies within this fraction of its radius of a plane is
#: flat: rows are cut at the cap (the winding number's surface differs from
#: the cap by about that fraction of the radius).
FLAT_HOLE = 1e-6

# Voxel codes: far outside / inside beyond the band, within the band, near.
_OUT, _IN, _OUT_BAND, _IN_BAND, _NEAR = 0, 1, 2, 3, 4
# Triangles are sampled this finely, in voxel sizes: under one voxel, so that
# the voxel of any triangle point neighbours the voxel of a sample.
_SAMPLING = 0.9
# A point of a near voxel is at most this many voxel sizes from the surface:
# two voxel diagonals (the dilation) plus the sampling's spacing.
_NEAR_REACH = 2.0 * math.sqrt(3.0) + 1.0
# Largest inline spec (faces): beyond it spec() still inlines, but says so.
_INLINE_FACES = 20_000
# Points decided at once by libigl: bounds its temporaries.
_CHUNK = 1 << 18
# A point this close to the surface (relative to the mesh's size) is on it.
_ON_SURFACE = 1e-13
# Rows times planes parallel to them beyond which _in_face_planes picks candidates first.
_PLANE_PAIRS = 1 << 21
# A core keeps this far (relative to the mesh's scale) from its crossings,
# beyond their error: the projection of the rows moves them by about 1e-15.
_CORE_MARGIN = 1e-12
# Halvings that place an interval's end where a hole's winding number crosses 1/2.
_BISECTIONS = 40


def _require(module: str) -> Any:
    """Import ``module`` or raise ImportError naming the ``mesh`` extra."""
    if importlib.util.find_spec(module) is None:
        raise ImportError(
            f'mesh domains need {module}: pip install "ase_sph[mesh]" (trimesh, libigl, embreex)'
        )
    return importlib.import_module(module)


def _points(points: object) -> FloatArray:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise DomainError(f"points must be an (n, 3) array, got shape {array.shape}")
    return np.ascontiguousarray(array)


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.flags.writeable = False
    return array


# --- the mesh as given, cleaned ---------------------------------------------


def _clean(vertices: object, faces: object) -> tuple[FloatArray, NDArray[np.int64]]:
    """Vertices and faces checked, duplicate vertices merged, degenerate faces dropped."""
    trimesh = _require("trimesh")
    try:
        v = np.array(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise DomainError(f"vertices must be an (n, 3) array of numbers, got {vertices!r:.80}") from None
    if v.ndim != 2 or v.shape[1] != 3 or not np.isfinite(v).all():
        raise DomainError(f"vertices must be an (n, 3) array of finite numbers, got shape {v.shape}")
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
        raise DomainError(f"faces must be an (m, 3) array of vertex indices, got shape {f.shape} "
                          f"dtype {f.dtype}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise DomainError(f"faces index vertices 0..{len(v) - 1}, got indices "
                          f"{int(f.min())}..{int(f.max())}")
    mesh = trimesh.Trimesh(v, f.astype(np.int64), process=True, validate=False)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) < 4:
        raise DomainError(f"a mesh domain needs at least 4 non-degenerate faces, got {len(mesh.faces)}")
    return (np.ascontiguousarray(mesh.vertices, dtype=np.float64),
            np.ascontiguousarray(mesh.faces, dtype=np.int64))


def _boundary_loops(faces: NDArray[np.int64]) -> list[np.ndarray] | None:
    """Loops of boundary edges, each in the direction its faces run; None if not simple.

    A boundary edge is used by one face only. Returns None when a vertex
    starts two boundary edges (the holes touch), an edge is used by more
    than two faces or twice in the same direction: the fan caps would not
    close such a mesh.
    """
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, inverse, counts = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True,
                                   return_counts=True)
    if (counts > 2).any():
        return None
    # The two faces of an inner edge must run it in opposite directions.
    forward = np.where(directed[:, 0] < directed[:, 1], 1, -1)
    if np.bincount(inverse.reshape(-1), weights=forward)[counts == 2].any():
        return None
    edges = directed[counts[inverse.reshape(-1)] == 1]
    if edges.size == 0:
        return []
    starts, first = np.unique(edges[:, 0], return_index=True)
    if starts.size != len(edges):
        return None
    following = dict(zip(starts.tolist(), edges[first, 1].tolist()))
    loops, seen = [], set()
    for start in starts.tolist():
        if start in seen:
            continue
        loop = [start]
        seen.add(start)
        vertex = following[start]
        while vertex != start:
            if vertex in seen or vertex not in following:
                return None
            loop.append(vertex)
            seen.add(vertex)
            vertex = following[vertex]
        loops.append(np.array(loop, dtype=np.int64))
    return loops


class _Caps(NamedTuple):
    """Fans closing the holes of a mesh: the capped mesh and each cap's ball."""

    vertices: FloatArray  # (v + k, 3) the mesh's vertices, then one centroid per cap
    faces: NDArray[np.int64]  # (f + c, 3) the mesh's faces, then the caps'
    centres: FloatArray  # (k, 3) each cap's centroid
    radii: FloatArray  # (k,) each cap's largest vertex distance from its centroid
    flat: NDArray[np.bool_]  # (k,) the loop lies within FLAT_HOLE * radius of a plane


def _caps(vertices: FloatArray, faces: NDArray[np.int64], loops: list[np.ndarray]) -> _Caps:
    """Close each loop by a fan around its centroid, oriented against the loop."""
    centres = np.array([vertices[loop].mean(axis=0) for loop in loops]).reshape(-1, 3)
    radii = np.array([np.linalg.norm(vertices[loop] - c, axis=1).max()
                      for loop, c in zip(loops, centres)])
    flat = np.array([np.linalg.svd(vertices[loop] - c, compute_uv=False)[-1]
                     <= FLAT_HOLE * r * math.sqrt(len(loop)) for loop, c, r in
                     zip(loops, centres, radii)], dtype=bool)
    fans = []
    for k, loop in enumerate(loops):
        centre = len(vertices) + k
        # The mesh runs a -> b along its boundary; the cap runs b -> a.
        fans.append(np.column_stack([np.roll(loop, -1), loop, np.full(len(loop), centre)]))
    return _Caps(np.vstack([vertices, centres]), np.vstack([faces, *fans]), centres, radii, flat)


def _cap_reach(count: int) -> float:
    """Cap radii beyond which the caps' winding numbers sum to less than 1/4.

    A surface inside a ball of radius R subtends, from a point at distance
    D > R from the centre, a winding number of at most (1 - sqrt(1 - R²/D²))/2.
    """
    share = 0.25 / max(count, 1)
    # (1 - sqrt(1 - 1/k^2)) / 2 = share  =>  1/k^2 = 1 - (1 - 2 share)^2
    return 1.0 / math.sqrt(1.0 - (1.0 - 2.0 * share) ** 2)


# --- the classification grid --------------------------------------------------


class _Grid(NamedTuple):
    lo: FloatArray  # (3,) corner of voxel (0, 0, 0)
    step: float  # voxel size
    code: NDArray[np.uint8]  # (nx, ny, nz) voxel codes
    reach: float  # largest distance of a near point from the surface


def _grid_shape(lo: FloatArray, hi: FloatArray, band: float, voxels: int):
    """Voxel size and grid corner: about ``voxels`` voxels over the bounds grown by the band."""
    extent = np.maximum(hi - lo, 1e-9 * float(np.max(hi - lo)))
    step = float(np.prod(extent) / voxels) ** (1.0 / 3.0)
    step = max(step, float(extent.max()) / 1024.0)
    margin = band + (_NEAR_REACH + 2.0) * step
    corner = lo - margin
    shape = np.ceil((hi + margin - corner) / step).astype(np.int64) + 1
    return corner, step, tuple(int(s) for s in shape)


def _surface_samples(vertices: FloatArray, faces: NDArray[np.int64], spacing: float):
    """Points on every triangle, each triangle point within ``spacing`` of one; in chunks."""
    tri = vertices[faces]
    lengths = np.linalg.norm(tri[:, [1, 2, 0]] - tri[:, [2, 0, 1]], axis=2)  # edge opposite k
    apex = np.argmin(lengths, axis=1)  # the vertex opposite the shortest edge
    rows = np.arange(len(faces))
    a = tri[rows, apex]
    p = tri[rows, (apex + 1) % 3]
    q = tri[rows, (apex + 2) % 3]
    n_s = np.ceil(np.maximum(np.linalg.norm(p - a, axis=1), np.linalg.norm(q - a, axis=1))
                  / spacing).astype(np.int64)
    n_t = np.ceil(lengths[rows, apex] / spacing).astype(np.int64)
    counts = (n_s + 1) * (n_t + 1)
    start = 0
    while start < len(faces):
        stop = int(np.searchsorted(np.cumsum(counts[start:]), 1 << 22, "right")) + start + 1
        stop = min(stop, len(faces))
        block = slice(start, stop)
        per = counts[block]
        owner = np.repeat(np.arange(stop - start), per)
        local = np.arange(int(per.sum())) - np.repeat(np.cumsum(per) - per, per)
        width = n_t[block][owner] + 1
        s = (local // width) / n_s[block][owner]
        t = (local % width) / n_t[block][owner].clip(min=1)
        ab = a[block][owner]
        along = (p[block][owner] - ab) + t[:, None] * (q[block][owner] - p[block][owner])
        yield ab + s[:, None] * along
        start = stop


def _build_grid(vertices: FloatArray, faces: NDArray[np.int64], caps: _Caps | None,
                band: float, voxels: int) -> _Grid:
    """Classify the voxels of the (capped) mesh; see the module's description."""
    ndimage = _require("scipy.ndimage")
    igl = _require("igl")
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    corner, step, shape = _grid_shape(lo, hi, band, voxels)
    surface = np.zeros(shape, dtype=bool)
    # Every triangle point lies within 0.9 step of a sample, so its voxel is
    # next to (or is) the sample's: the dilation below marks it near.
    for samples in _surface_samples(vertices, faces, _SAMPLING * step):
        index = np.floor((samples - corner) / step).astype(np.int64)
        surface[index[:, 0], index[:, 1], index[:, 2]] = True
    near = ndimage.binary_dilation(surface, structure=np.ones((3, 3, 3), dtype=bool))
    if caps is not None:
        reach = _cap_reach(len(caps.radii))
        for centre, radius in zip(caps.centres, caps.radii):
            _mark_ball(near, corner, step, centre, reach * radius + math.sqrt(3.0) * step)
    labels, count = ndimage.label(~near)
    code = np.full(shape, _NEAR, dtype=np.uint8)
    if count:
        flat = labels.reshape(-1)
        _, first = np.unique(flat, return_index=True)
        first = first[flat[first] > 0]
        centres = corner + (np.column_stack(np.unravel_index(first, shape)) + 0.5) * step
        winding = igl.winding_number(vertices, faces, np.ascontiguousarray(centres))
        state = np.zeros(count + 1, dtype=np.uint8)
        state[flat[first]] = winding >= 0.5
        # Within the band: Chebyshev distance to a surface voxel of at most K voxels.
        k = int(math.ceil(band / step + 2.0))
        in_band = ndimage.maximum_filter(surface.view(np.uint8), size=2 * k + 1).view(bool)
        far = labels > 0
        code[far] = state[labels[far]] + 2 * in_band[far]
    return _Grid(corner, step, code, _NEAR_REACH * step)


def _mark_ball(mask: np.ndarray, corner: FloatArray, step: float, centre: FloatArray,
               radius: float) -> None:
    """Set the voxels whose centre lies within ``radius`` of ``centre``."""
    first = np.maximum(np.floor((centre - radius - corner) / step).astype(np.int64), 0)
    last = np.minimum(np.ceil((centre + radius - corner) / step).astype(np.int64),
                      np.array(mask.shape) - 1)
    if (last < first).any():
        return
    axes = [corner[k] + (np.arange(first[k], last[k] + 1) + 0.5) * step - centre[k] for k in range(3)]
    inside = (axes[0][:, None, None] ** 2 + axes[1][None, :, None] ** 2
              + axes[2][None, None, :] ** 2) <= radius**2
    view = mask[first[0]:last[0] + 1, first[1]:last[1] + 1, first[2]:last[2] + 1]
    view |= inside


def _lookup(grid: _Grid, points: FloatArray) -> NDArray[np.uint8]:
    """Code of each point's voxel; points off the grid are far outside."""
    shape = grid.code.shape
    strides = (shape[1] * shape[2], shape[2], 1)
    # One flat voxel number a point, component by component (long loops).
    flat = np.zeros(len(points), dtype=np.int64)
    on = np.ones(len(points), dtype=bool)
    for k in range(3):
        index = np.floor((points[:, k] - grid.lo[k]) / grid.step)
        on &= (index >= 0) & (index < shape[k])
        np.clip(index, 0, shape[k] - 1, out=index)
        flat += index.astype(np.int64) * strides[k]
    codes = np.take(grid.code.reshape(-1), flat)
    codes[~on] = _OUT
    return codes


# --- rays -----------------------------------------------------------------------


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


# --- the domain ------------------------------------------------------------------


@dataclass(frozen=True, eq=False, repr=False)
class Mesh(CSGOperators):
    """Region inside a triangle mesh (closed: the triangles belong to it).

    Parameters
    ----------
    vertices : (v, 3) float
        Vertex positions (length unit).
    faces : (f, 3) int
        Vertex indices of each triangle, counter-clockwise seen from outside
        (a mesh that is inside out as a whole is turned, and says so).
    distance_band : float, optional
        :meth:`signed_distance` is clipped at this distance from the surface
        (length unit): exact within it, ``+-distance_band`` beyond. Default:
        2% of the largest extent. Walls thicker than the band need a larger
        one; the cost grows with the band.

    Attributes
    ----------
    watertight : bool
        Every edge is shared by exactly two triangles; otherwise the domain
        is the winding number's fill of the holes.
    notes : tuple of str
        What was done to the mesh (merged vertices, turned faces, holes
        filled by winding number), for the provenance.
    volume_rel_error : float
        Relative standard error of :attr:`volume`: 0 for a watertight mesh
        (the divergence theorem), a Monte Carlo error near the holes otherwise.

    Notes
    -----
    Vertices closer than trimesh's merge tolerance are merged and faces of
    zero area dropped, so that an STL triangle soup becomes a connected
    mesh; :attr:`vertices` and :attr:`faces` are the cleaned arrays.
    """

    vertices: np.ndarray
    faces: np.ndarray
    _: KW_ONLY
    distance_band: float | None = None
    source: str | None = field(default=None, init=False)
    unit_scale: float = field(default=1.0, init=False)
    source_sha256: str | None = field(default=None, init=False)
    notes: tuple[str, ...] = field(default=(), init=False)
    _band: float = field(default=0.0, init=False)
    _caps_value: _Caps | None = field(default=None, init=False)
    _soup: bool = field(default=False, init=False)
    _closed_volume_value: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        given = len(np.asarray(self.faces)) if np.ndim(self.faces) == 2 else 0
        vertices, faces = _clean(self.vertices, self.faces)
        notes: list[str] = []
        if len(faces) != given:
            notes.append(f"{given - len(faces)} degenerate faces dropped")
        loops = _boundary_loops(faces)
        caps = _caps(vertices, faces, loops) if loops else None
        closed_volume = self._closed_volume(vertices, faces if caps is None else caps.faces,
                                            caps)
        if closed_volume < 0.0:
            faces = faces[:, ::-1].copy()
            loops = _boundary_loops(faces)
            caps = _caps(vertices, faces, loops) if loops else None
            closed_volume = -closed_volume
            notes.append("faces were inside out: turned")
        if loops is None:
            notes.append("not watertight, with touching holes or inconsistently oriented "
                         "faces: every point decided by the winding number (slow)")
        elif loops:
            edges = sum(len(loop) for loop in loops)
            notes.append(f"not watertight ({edges} boundary edges in {len(loops)} holes): "
                         "holes filled by winding number")
        object.__setattr__(self, "vertices", _readonly(vertices))
        object.__setattr__(self, "faces", _readonly(faces))
        extent = float(np.max(vertices.max(axis=0) - vertices.min(axis=0)))
        band = 0.02 * extent if self.distance_band is None else validate_positive(
            "distance_band", self.distance_band)
        object.__setattr__(self, "_band", band)
        object.__setattr__(self, "_caps_value", caps)
        object.__setattr__(self, "_soup", loops is None)
        object.__setattr__(self, "_closed_volume_value", closed_volume)
        object.__setattr__(self, "notes", tuple(notes))
        if not (math.isfinite(closed_volume) and closed_volume > 0.0):
            raise DomainError(f"the mesh encloses no volume (volume {closed_volume!r})")

    @staticmethod
    def _closed_volume(vertices: FloatArray, faces: NDArray[np.int64], caps: _Caps | None) -> float:
        v = vertices if caps is None else caps.vertices
        # About the mesh's own centre: about a far origin the triple products
        # cancel to rounding noise (at 1e6 a unit capsule's volume was 415).
        v = v - 0.5 * (v.min(axis=0) + v.max(axis=0))
        a, b, c = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
        return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)

    @classmethod
    def from_file(cls, path: str | os.PathLike, *, unit_scale: float = 1.0,
                  distance_band: float | None = None) -> "Mesh":
        """Read a mesh from an STL, OBJ or PLY file.

        Parameters
        ----------
        path : str or path-like
            The file; trimesh picks the format from its extension.
        unit_scale : float
            Length unit of the result per unit of the file (e.g. 1e-3 for a
            file in millimetres filled in metres).
        distance_band : float, optional
            See :class:`Mesh` (length unit of the result).

        Raises
        ------
        InputError
            If the file is missing or trimesh cannot read a mesh from it.
        """
        trimesh = _require("trimesh")
        scale = validate_positive("unit_scale", unit_scale)
        text = os.fspath(path)
        try:
            with open(text, "rb") as stream:
                data = stream.read()
        except OSError as exc:
            raise InputError(f"cannot read mesh file {text!r}: {exc.strerror or exc}") from None
        try:
            loaded = trimesh.load(text, force="mesh", process=True)
        except Exception as exc:  # trimesh raises many kinds for a bad file
            raise InputError(f"cannot read a mesh from {text!r}: {exc}") from None
        if not hasattr(loaded, "faces") or len(loaded.faces) == 0:
            raise InputError(f"{text!r} holds no triangles")
        mesh = cls(np.asarray(loaded.vertices) * scale, np.asarray(loaded.faces),
                   distance_band=distance_band)
        object.__setattr__(mesh, "source", text)
        object.__setattr__(mesh, "unit_scale", scale)
        object.__setattr__(mesh, "source_sha256", hashlib.sha256(data).hexdigest())
        return mesh

    # --- Domain ---------------------------------------------------------------

    dim = 3

    @property
    def watertight(self) -> bool:
        """Every edge is shared by exactly two triangles."""
        return self._caps_value is None and not self._soup

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    @property
    def volume(self) -> float:
        """Volume inside the mesh (length unit cubed); see :attr:`volume_rel_error`."""
        return self._volume[0]

    @property
    def volume_rel_error(self) -> float:
        """Relative standard error of :attr:`volume` (0 for a watertight mesh)."""
        return self._volume[1]

    @property
    def band(self) -> float:
        """Distance from the surface within which :meth:`signed_distance` is exact."""
        return float(self._band)

    @cached_property
    def _volume(self) -> tuple[float, float]:
        closed = float(self._closed_volume_value)
        caps: _Caps | None = self._caps_value
        if self._soup:
            return self._monte_carlo_volume()
        if caps is None:
            return closed, 0.0
        correction, error = self._hole_correction(caps)
        volume = closed + correction
        return volume, error / volume

    def _hole_correction(self, caps: _Caps) -> tuple[float, float]:
        """Volume the winding number adds to or takes from the capped mesh near the holes.

        Uniform samples in each cap's ball (the only place the two can
        differ), weighted by the number of balls holding them. Returns the
        correction and its standard error, the latter at least one sample's
        share of the balls' volume.
        """
        igl = _require("igl")
        rng = np.random.default_rng(20240611)
        reach = _cap_reach(len(caps.radii))
        radii = reach * caps.radii + 1e-12
        ball_volumes = 4.0 / 3.0 * math.pi * radii**3
        share = np.maximum((HOLE_SAMPLES * ball_volumes / ball_volumes.sum()).astype(int), 64)
        total, variance = 0.0, 0.0
        for centre, radius, ball_volume, n in zip(caps.centres, radii, ball_volumes, share):
            direction = rng.normal(size=(n, 3))
            direction /= np.linalg.norm(direction, axis=1)[:, None]
            points = centre + direction * (radius * rng.uniform(size=(n, 1)) ** (1.0 / 3.0))
            holders = (np.linalg.norm(points[:, None, :] - caps.centres[None], axis=2)
                       <= radii[None]).sum(axis=1)
            ours = self.contains(points).astype(float)
            capped = igl.fast_winding_number(caps.vertices, caps.faces, points) >= 0.5
            value = (ours - capped) / holders
            total += ball_volume * float(value.mean())
            variance += ball_volume**2 * float(value.var()) / n
        floor = float(ball_volumes.sum()) / float(share.sum())
        return total, math.sqrt(variance + floor**2)

    def _monte_carlo_volume(self) -> tuple[float, float]:
        """Volume of a mesh whose holes could not be capped: Monte Carlo over the bounds."""
        rng = np.random.default_rng(20240611)
        lo, hi = self.bounds
        n = 8 * HOLE_SAMPLES
        inside = self.contains(rng.uniform(lo, hi, size=(n, 3)))
        fraction = float(inside.mean())
        box = float(np.prod(hi - lo))
        if fraction == 0.0:
            raise DomainError("the mesh encloses no volume: no sample has winding number >= 1/2")
        error = box * max(math.sqrt(fraction * (1.0 - fraction) / n), 1.0 / n)
        return box * fraction, error / (box * fraction)

    # --- classification ---------------------------------------------------------

    @cached_property
    def _grid(self) -> _Grid | None:
        if self._soup:
            return None
        caps: _Caps | None = self._caps_value
        v = self.vertices if caps is None else caps.vertices
        f = self.faces if caps is None else caps.faces
        return _build_grid(v, f, caps, self.band, GRID_VOXELS)

    @cached_property
    def _surface(self) -> tuple[FloatArray, NDArray[np.int64]]:
        """The triangles distances are measured to: the capped mesh where there is one."""
        caps: _Caps | None = self._caps_value
        return (self.vertices, self.faces) if caps is None else (caps.vertices, caps.faces)

    def _codes(self, points: FloatArray) -> NDArray[np.uint8]:
        grid = self._grid
        return np.full(len(points), _NEAR, np.uint8) if grid is None else _lookup(grid, points)

    def _reach(self) -> float:
        grid = self._grid
        extent = float(np.max(self.bounds[1] - self.bounds[0]))
        return max(self.band, grid.reach if grid is not None else extent)

    @cached_property
    def _tree(self) -> Any:
        """libigl's AABB tree of the (capped) surface, built once (3 ms for 5 000 faces)."""
        igl = _require("igl")
        v, f = self._surface
        tree = igl.AABB()
        tree.init(v, f)
        return tree

    @cached_property
    def _pseudonormals(self) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.int64]]:
        """Face, angle-weighted vertex and edge normals, and the face-edge map: libigl's."""
        igl = _require("igl")
        v, f = self._surface
        faces = igl.per_face_normals(v, f, np.full(3, 1.0 / math.sqrt(3.0)))
        vertices = igl.per_vertex_normals(v, f, igl.PER_VERTEX_NORMALS_WEIGHTING_TYPE_ANGLE)
        edges, _, emap = igl.per_edge_normals(v, f, igl.PER_EDGE_NORMALS_WEIGHTING_TYPE_UNIFORM)
        return faces, vertices, edges, emap

    def __getstate__(self) -> dict[str, Any]:
        # The AABB tree is native and not picklable: rebuilt where it is next used.
        state = dict(self.__dict__)
        state.pop("_tree", None)
        return state

    def _distance(self, points: FloatArray) -> tuple[FloatArray, NDArray[np.int64], FloatArray]:
        """Distance to the (capped) surface, the nearest face and the nearest point."""
        v, f = self._surface
        squared, face, closest = self._tree.squared_distance(v, f, np.ascontiguousarray(points))
        return np.sqrt(squared), face, closest

    def _signed(self, points: FloatArray) -> FloatArray:
        """Signed distance by the pseudonormal at the nearest point: libigl's, bit for bit.

        libigl's ``signed_distance`` builds its tree and normals at every
        call (6 ms for 5 000 faces); the tree and the normals are kept here.
        Its test: the nearest point's barycentric coordinates at most 1e-12
        name the vertex (two) or the edge (one) whose normal decides.
        """
        igl = _require("igl")
        v, f = self._surface
        face_n, vertex_n, edge_n, emap = self._pseudonormals
        distance, face, closest = self._distance(points)
        corner = v[f[face]]
        weights = igl.barycentric_coordinates(
            closest, *(np.ascontiguousarray(corner[:, k]) for k in range(3)))
        small = weights <= 1e-12
        kind = small.sum(axis=1)
        normal = face_n[face]
        on_edge = np.flatnonzero(kind == 1)
        normal[on_edge] = edge_n[emap[face[on_edge] + len(f) * np.argmax(small[on_edge], axis=1)]]
        at_vertex = np.flatnonzero(kind == 2)
        normal[at_vertex] = vertex_n[f[face[at_vertex], np.argmax(~small[at_vertex], axis=1)]]
        side = np.einsum("ij,ij->i", points - closest, normal)
        return np.where(side >= 0.0, distance, -distance)

    def _near(self, points: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Exact distance and membership of points near the surface.

        A point within ``1e-13`` of the mesh's size of the surface is on it,
        and in the (closed) domain whatever the rounding of its side.
        """
        extent = float(np.max(self.bounds[1] - self.bounds[0]))
        distance = np.empty(len(points))
        inside = np.empty(len(points), dtype=bool)
        for start in range(0, len(points), _CHUNK):
            chunk = points[start:start + _CHUNK]
            part = slice(start, start + len(chunk))
            if self.watertight:
                signed = self._signed(chunk)
                distance[part], inside[part] = np.abs(signed), signed <= _ON_SURFACE * extent
            else:
                unsigned = self._distance(chunk)[0]
                distance[part] = unsigned
                inside[part] = (self._winding(chunk, unsigned) >= 0.5) | (
                    unsigned <= _ON_SURFACE * extent)
        return distance, inside

    def _winding(self, points: FloatArray, distance: FloatArray) -> FloatArray:
        """Winding number of the mesh's own triangles: fast, made exact where it may err.

        libigl's fast winding number errs by a few thousandths, and drops
        triangles closer than about 1e-8 of the size; points it puts within
        0.05 of 1/2, and points within 1e-6 of the size of the (capped)
        surface, get the exact sum of solid angles.
        """
        igl = _require("igl")
        extent = float(np.max(self.bounds[1] - self.bounds[0]))
        winding = igl.fast_winding_number(self.vertices, self.faces, points)
        doubtful = np.flatnonzero((np.abs(winding - 0.5) < 0.05) | (distance < 1e-6 * extent))
        if doubtful.size:
            winding[doubtful] = igl.winding_number(self.vertices, self.faces,
                                                   np.ascontiguousarray(points[doubtful]))
        return winding

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Which of the (n, 3) points have winding number >= 1/2, (n,) bool."""
        points = _points(points)
        codes = self._codes(points)
        inside = (codes & 1).astype(bool)
        near = np.flatnonzero(codes == _NEAR)
        if near.size:
            inside[near] = self._near(points[near])[1]
        return inside

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """Distance to the surface clipped at :attr:`band`, negative inside, (n,) float64.

        ``sign * min(distance, band)``: exact (libigl's AABB tree) within
        :attr:`band` of the surface, ``-band`` or ``+band`` beyond, with the
        sign of :meth:`contains`. For a mesh with holes the distance is to
        the capped mesh (the caps stand for the winding number's surface
        across each hole).
        """
        points = _points(points)
        codes = self._codes(points)
        band = self.band
        sign = np.where(codes & 1, -1.0, 1.0)
        result = sign * band
        banded = np.flatnonzero((codes == _IN_BAND) | (codes == _OUT_BAND))
        for start in range(0, banded.size, _CHUNK):
            pick = banded[start:start + _CHUNK]
            result[pick] = sign[pick] * np.minimum(self._distance(points[pick])[0], band)
        near = np.flatnonzero(codes == _NEAR)
        if near.size:
            distance, inside = self._near(points[near])
            clipped = np.minimum(distance, band)
            result[near] = np.where(inside, -clipped, clipped)
        return result

    # --- rows -------------------------------------------------------------------

    @cached_property
    def _rays(self) -> Any:
        """trimesh's ray intersector of the (capped) mesh: Embree where embreex imports."""
        trimesh = _require("trimesh")
        v, f = self._surface
        return trimesh.Trimesh(v, f, process=False).ray

    def intervals(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        """Inside stretches of the rows ``origins[i] + t * direction`` (see RowDomain).

        With ``pad > 0``, the mesh grown by ``pad`` as seen from the row.
        For a watertight mesh the stretches hold every point within ``pad``
        of the mesh, except on rows left to samples (see
        :meth:`intervals_and_cores`); for a mesh with holes, the stretches
        of the row and of four rows offset by ``pad`` across it, each
        lengthened by ``pad``, to within the offsets' spread.
        """
        origins = _points(origins)
        direction = np.asarray(direction, dtype=np.float64).reshape(-1)
        if direction.shape != (3,) or not np.isfinite(direction).all() or not direction.any():
            raise DomainError(f"direction must be a non-zero 3-vector, got {direction!r}")
        return self._intervals(origins, direction, float(pad))[0]

    @property
    def exact_intervals(self) -> bool:
        """Whether :meth:`intervals_and_cores` gives cores: for a watertight mesh.

        Between two crossings of a row whose winding numbers agree with
        their segments' midpoints, a watertight mesh's row is inside; a mesh
        with holes is cut at caps the winding number's surface only
        approaches.
        """
        return self.watertight

    def intervals_and_cores(self, origins: np.ndarray, direction: np.ndarray, pad: float = 0.0):
        """:meth:`intervals`, the *cores*: stretches whose every point is in the (closed)
        domain, and *sure*.

        A core is a stretch between two crossings of a row that is not
        doubtful (see the module's description), shrunk at each end by more
        than the crossings' error; empty unless :attr:`exact_intervals`.
        ``sure`` (one bool a stretch of :meth:`intervals`) marks the
        stretches that hold every point within ``pad`` of the mesh, so that
        a fill need test nothing beyond them: those of a watertight mesh's
        rows that the crossings settle. Returns two (row, t_lo, t_hi)
        triples and ``sure``.
        """
        origins = _points(origins)
        direction = np.asarray(direction, dtype=np.float64).reshape(-1)
        if direction.shape != (3,) or not np.isfinite(direction).all() or not direction.any():
            raise DomainError(f"direction must be a non-zero 3-vector, got {direction!r}")
        return self._intervals(origins, direction, float(pad), cores=self.exact_intervals)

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

    # --- description --------------------------------------------------------------

    @cached_property
    def _inline(self) -> tuple[tuple, tuple]:
        """The vertices and faces as nested tuples: made once (every fill describes its
        domain), and immutable, so that descriptions may share them."""
        return (tuple(map(tuple, self.vertices.tolist())),
                tuple(map(tuple, self.faces.tolist())))

    def spec(self) -> dict[str, Any]:
        """``{"kind": "mesh", ...}``: the file and unit scale, or the arrays inline."""
        spec: dict[str, Any] = {"kind": "mesh"}
        if self.source is not None:
            spec.update(path=self.source, unit_scale=self.unit_scale, sha256=self.source_sha256)
        else:
            spec.update(vertices=self._inline[0], faces=self._inline[1])
            if len(self.faces) > _INLINE_FACES:
                spec["note"] = f"{len(self.faces)} faces inline: save the mesh to a file"
        if self.distance_band is not None:
            spec["distance_band"] = self.band
        if self.notes:
            spec["notes"] = list(self.notes)
        return spec

    def __repr__(self) -> str:
        where = f"{self.source!r}, unit_scale={self.unit_scale!r}" if self.source else "inline"
        state = "watertight" if self.watertight else "; ".join(self.notes)
        error = "" if self.watertight else f" +- {self.volume_rel_error:.2g} (relative)"
        return (f"Mesh({where}, {len(self.faces)} faces, {state}, "
                f"volume {self.volume:.6g}{error})")
