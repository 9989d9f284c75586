"""Which points a mesh holds, and how far they lie from its surface.

Part of :mod:`ase_sph.domains.mesh`: the mixin of
:class:`~ase_sph.domains.Mesh` that answers for points. Far points take
their voxel's code (:mod:`.voxels`); near points are decided exactly: for a
watertight mesh by the sign of the angle-weighted pseudonormal at the
closest point (libigl's signed distance, its AABB tree and normals kept),
for a mesh with holes by libigl's fast winding number of the original
triangles, made exact where it may err.

Lengths in the mesh's unit.
"""

from __future__ import annotations

import math
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .cleaning import _Caps, _MeshData, _require
from . import voxels
from .voxels import _NEAR, _build_grid, _Grid, _lookup

FloatArray = NDArray[np.float64]

# Points decided at once by libigl: bounds its temporaries.
_CHUNK = 1 << 18
# A point this close to the surface (relative to the mesh's size) is on it.
_ON_SURFACE = 1e-13


class _Classification(_MeshData):
    """Mixin of Mesh: the grid, the surface's tree and normals, exact answers near it."""

    @cached_property
    def _grid(self) -> _Grid | None:
        if self._soup:
            return None
        caps: _Caps | None = self._caps_value
        v = self.vertices if caps is None else caps.vertices
        f = self.faces if caps is None else caps.faces
        # Read when the grid is made, so that the size can be set for a while (tests).
        return _build_grid(v, f, caps, self.band, voxels.GRID_VOXELS)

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
