"""Triangle meshes as domains: STL, OBJ and PLY files through trimesh.

A :class:`Mesh` is the region whose generalized winding number is at least
1/2 (Jacobson et al. 2013): for a closed, consistently oriented mesh that is
its inside; for a mesh with holes the holes are bridged by the winding
number, which for a planar hole is exactly the region the capped mesh
encloses. A closed mesh whose winding number leaves 0 and 1 somewhere (a
surface that crosses itself, shells nested with the same orientation) is
replaced by the boundary of that region, libigl's exact self-union (CGAL):
the divergence theorem's volume and the pseudonormals' signs hold only
where the winding number is 0 or 1, and the given surface's volume counts
each point by its winding number (two overlapping unit cubes: 2 for a
region of 1.5). The answers come from three layers, so that most points
cost a table look-up:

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
   the plane across them (:mod:`ase_sph.domains.mesh.crossings`): the running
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
:func:`.cleaning._cap_reach` cap radii), where points are decided exactly. Across a
flat hole the winding number's surface lies on or next to the cap, so a
row's stretch that ends on a cap has its end placed there by bisection.
Trimesh's multiple-hit rays skip hits closer than 1e-4 of the mesh's scale
to the previous one: features thinner than that are seen by the samples of
doubtful rows only.

Needs the ``mesh`` extra (``pip install "ase_sph[mesh]"``: trimesh, libigl,
and embreex for the rays of meshes with holes). Lengths in the mesh's unit
times ``unit_scale``; volumes in that unit cubed.

The package, one module a layer: this module is :class:`Mesh` (its fields,
volume, description and every public method); ``cleaning`` the mesh as
given, cleaned, its holes capped; ``voxels`` the classification grid;
``classify`` the answers for points (a mixin of :class:`Mesh`); ``rows``
the answers for rows (a mixin of :class:`Mesh`); ``crossings`` where rows
cross the triangles.

Glossary
--------
winding number
    How many times the surface wraps a point (generalized to meshes with
    holes); the mesh holds the points where it is at least 1/2.
cap
    The fan of triangles closing one hole, around the loop's centroid; the
    *capped mesh* is watertight. A *flat* hole's loop lies in a plane.
voxel code
    What the grid knows of a voxel: far outside or inside, within the
    distance band or beyond it, or *near* the surface (decided point by
    point).
band
    The distance from the surface within which ``signed_distance`` is
    exact (``distance_band``); beyond it, clipped.
crossing
    Where a row passes through a triangle, with its sign (+1 entering, -1
    leaving) and a bound on the error of its t; the running sum of the
    signs is the row's winding number.
doubtful
    A row whose crossings rounding could decide, or whose crossings
    disagree with :meth:`Mesh.contains`: sampled every half step instead.
sure
    A stretch that holds every point within the pad of the mesh, so that a
    fill need test nothing beyond it.
core
    A stretch shrunk by more than its ends' error: every point of it is
    inside (watertight meshes only; :meth:`Mesh.intervals_and_cores`).
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import KW_ONLY, dataclass, field
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ...errors import DomainError, InputError, validate_positive
from ..csg import CSGOperators
from ..growth import checked_open_sides, checked_thickness
from ..protocol import Grown
from .classify import _CHUNK, _Classification
from .cleaning import (_boundary_loops, _cap_reach, _caps, _Caps, _clean, _orient, _points,
                       _readonly, _require, _resolve, _winding_beyond_one)
from .rows import _Rows
from .voxels import _IN_BAND, _NEAR, _OUT_BAND, GRID_VOXELS

__all__ = ["GRID_VOXELS", "Mesh"]

FloatArray = NDArray[np.float64]

#: Samples of the volume correction near the holes of a mesh with holes.
HOLE_SAMPLES = 2**15
# Largest inline spec (faces): beyond it spec() still inlines, but says so.
_INLINE_FACES = 20_000


@dataclass(frozen=True, eq=False, repr=False)
class Mesh(_Rows, _Classification, CSGOperators):
    """Region inside a triangle mesh (closed: the triangles belong to it).

    Parameters
    ----------
    vertices : (v, 3) float
        Vertex positions (length unit).
    faces : (f, 3) int
        Vertex indices of each triangle, counter-clockwise seen from outside
        (a mesh that is inside out as a whole is turned, and faces turned
        against their neighbours are turned back; :attr:`notes` says so).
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
        (the divergence theorem, of the resolved surface where the given
        one crosses itself), a Monte Carlo error near the holes otherwise.

    Notes
    -----
    Vertices closer than trimesh's merge tolerance (1e-8 of the mesh's
    size) are merged and faces of zero area dropped, so that an STL
    triangle soup becomes a connected mesh; faces turned against their
    neighbours are turned back; a closed mesh that crosses itself or holds
    shells nested alike is replaced by the boundary of the region of
    winding number >= 1/2. :attr:`vertices` and :attr:`faces` are the
    cleaned arrays, :attr:`notes` says what was done.

    Raises
    ------
    DomainError
        If the vertices are not finite (naming how many), the faces cannot
        be oriented consistently (naming them), or the mesh encloses no
        volume.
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
        faces, turned = _orient(vertices, faces)
        if turned:
            notes.append(f"{turned} faces turned to agree with their neighbours")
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
        if loops == []:
            reason = _winding_beyond_one(vertices, faces)
            if reason is not None:
                # The divergence theorem counts each point by its winding number
                # (two overlapping unit cubes: 2.0 for a region of 1.5); the
                # resolved surface bounds the region the fill keeps, once.
                counted = closed_volume
                vertices, faces = _resolve(vertices, faces)
                if len(faces) < 4:
                    raise DomainError(f"the mesh encloses no volume: {reason}, and no point "
                                      "has winding number >= 1/2")
                loops = _boundary_loops(faces)
                caps = _caps(vertices, faces, loops) if loops else None
                closed_volume = self._closed_volume(
                    vertices, faces if caps is None else caps.faces, caps)
                notes.append(f"{reason}: replaced by the boundary of the region of winding "
                             f"number >= 1/2 ({len(faces)} faces, volume {closed_volume:.6g}; "
                             f"the given surface's divergence volume {counted:.6g})")
        if loops is None:
            notes.append("not watertight, with touching holes or edges of three faces or "
                         "more: every point decided by the winding number (slow)")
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
            # Unprocessed: trimesh's processing drops the faces of NaN or infinite
            # vertices without a word; the cleaning merges and refuses instead.
            with np.errstate(invalid="ignore"):  # those vertices' normals: refused below
                loaded = trimesh.load(text, force="mesh", process=False)
        except Exception as exc:  # trimesh raises many kinds for a bad file
            raise InputError(f"cannot read a mesh from {text!r}: {exc}") from None
        if not hasattr(loaded, "faces") or len(loaded.faces) == 0:
            raise InputError(f"{text!r} holds no triangles")
        finite = np.asarray(np.isfinite(np.asarray(loaded.vertices, dtype=np.float64)), dtype=bool)
        bad = ~finite[np.asarray(loaded.faces)].all(axis=(1, 2))
        if bad.any():
            raise InputError(f"{text!r}: {int(bad.sum())} of its {bad.size} triangles have NaN "
                             f"or infinite vertices (the first, triangle {int(np.argmax(bad))})")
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
    def convex(self) -> bool:
        """A mesh is not taken to be convex (see ConvexityDomain)."""
        return False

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

    # --- points (the machinery: classify.py) -------------------------------------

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

    @property
    def distance_reach(self) -> float:
        """:attr:`band`: :meth:`signed_distance` is clipped beyond it (see
        BandedDistanceDomain)."""
        return self.band

    # --- walls (the GrowableDomain capability) ----------------------------------

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """None: a wall around a mesh is closed (see GrowableDomain)."""
        return ()

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The points within ``thickness`` (length unit) of the mesh, at any thickness.

        :meth:`signed_distance` is clipped at :attr:`band`; the grown
        boundary's distance measures (libigl's AABB tree, exact at any
        range) the points it clips outside, so that a wall thicker than the
        band is as thick as asked. The shell's volume is not known exactly.
        """
        thickness = checked_thickness(thickness)
        checked_open_sides(self, open_sides)
        lo, hi = self.bounds

        def signed_distance(points: np.ndarray) -> np.ndarray:
            points = _points(points)
            distance = np.asarray(self.signed_distance(points), dtype=np.float64)
            # Outside and clipped: only "at least band" is known; measure it.
            clipped = np.flatnonzero(distance >= self.band)
            for start in range(0, clipped.size, _CHUNK):
                pick = clipped[start:start + _CHUNK]
                distance[pick] = np.maximum(self._distance(points[pick])[0], self.band)
            return distance - thickness

        return Grown(signed_distance, lo - thickness, hi + thickness, None)

    # --- rows (the machinery: rows.py) -------------------------------------------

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
