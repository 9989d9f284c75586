"""A mesh as given, cleaned: checked arrays, merged vertices, boundary loops, caps.

Part of :mod:`ase_sph.domains.mesh`. The given vertices and faces are
checked and cleaned by trimesh (duplicate vertices merged, faces of zero
area dropped, both relative to the mesh's size); faces turned against
their neighbours are turned back (:func:`_orient`); a closed mesh whose
winding number leaves 0 and 1 (:func:`_winding_beyond_one`) is replaced
by the boundary of its region of winding number >= 1/2 (:func:`_resolve`);
the boundary loops of a mesh with holes are found and each
closed by a fan of triangles around its centroid (a *cap*), so that the
capped mesh is watertight. Also the optional-dependency import the package
shares (:func:`_require`) and :class:`_MeshData`, what the parts of
:class:`~ase_sph.domains.Mesh` read of it.

Lengths in the mesh's unit.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ...errors import DomainError
from ...extras import require

FloatArray = NDArray[np.float64]

#: A hole whose loop lies within this fraction of its radius of a plane is
#: flat: rows are cut at the cap (the winding number's surface differs from
#: the cap by about that fraction of the radius).
FLAT_HOLE = 1e-6


def _require(module: str) -> Any:
    """Import ``module`` or raise MissingExtraError (an ImportError) naming the ``mesh`` extra."""
    return require(module, "mesh domains", extra="mesh")


def _points(points: object) -> FloatArray:
    array = np.asarray(points, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != 3:
        raise DomainError(f"points must be an (n, 3) array, got shape {array.shape}")
    return np.ascontiguousarray(array)


def _readonly(array: np.ndarray) -> np.ndarray:
    array = np.ascontiguousarray(array)
    array.flags.writeable = False
    return array


def _clean(vertices: object, faces: object) -> tuple[FloatArray, NDArray[np.int64]]:
    """Vertices and faces checked, duplicate vertices merged, degenerate faces dropped.

    trimesh merges vertices closer than its ``tol.merge`` (1e-8) and drops
    faces lower than that, both absolute: a unit cube scaled by 1e-9 lost
    every face, and at 1e11 the rounding to 1e-8 overflowed. The mesh is
    cleaned scaled by a power of two to an extent in [0.5, 1) (exact: the
    merged vertices, copies of scaled rows, scale back to the given
    coordinates bit for bit), so that the tolerance is 1e-8 of its size.
    """
    trimesh = _require("trimesh")
    try:
        v = np.array(vertices, dtype=np.float64)
    except (TypeError, ValueError):
        raise DomainError(f"vertices must be an (n, 3) array of numbers, got {vertices!r:.80}") from None
    if v.ndim != 2 or v.shape[1] != 3:
        raise DomainError(f"vertices must be an (n, 3) array of finite numbers, got shape {v.shape}")
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise DomainError(f"vertices must be finite: {int(bad.sum())} of {len(v)} vertices are "
                          f"NaN or infinite (the first, vertex {int(np.argmax(bad))}: "
                          f"{v[np.argmax(bad)].tolist()})")
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3 or f.dtype.kind not in "iu":
        raise DomainError(f"faces must be an (m, 3) array of vertex indices, got shape {f.shape} "
                          f"dtype {f.dtype}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise DomainError(f"faces index vertices 0..{len(v) - 1}, got indices "
                          f"{int(f.min())}..{int(f.max())}")
    extent = float(np.max(v.max(axis=0) - v.min(axis=0))) if len(v) else 0.0
    # 2**-k with extent = m * 2**k, 0.5 <= m < 1; a flat or empty set of vertices keeps 1.
    power = math.frexp(extent)[1] if extent > 0.0 else 0
    mesh = trimesh.Trimesh(np.ldexp(v, -power), f.astype(np.int64), process=True, validate=False)
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.faces) < 4:
        raise DomainError(f"a mesh domain needs at least 4 non-degenerate faces, got {len(mesh.faces)}")
    return (np.ascontiguousarray(np.ldexp(np.asarray(mesh.vertices, dtype=np.float64), power)),
            np.ascontiguousarray(mesh.faces, dtype=np.int64))


def _edge_uses(faces: NDArray[np.int64]):
    """Each face's directed edges (ab, bc, ca of every face, (3f, 2)), the undirected edge
    each is (index into the distinct edges), and how many faces use each distinct edge."""
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    _, inverse, counts = np.unique(np.sort(directed, axis=1), axis=0, return_inverse=True,
                                   return_counts=True)
    return directed, inverse.reshape(-1), counts


def _misoriented_edges(faces: NDArray[np.int64]) -> NDArray[np.bool_] | None:
    """Which distinct edges two faces run the same way; None if an edge has three faces or more.

    The two faces of an inner edge of a consistently oriented mesh run it
    in opposite directions.
    """
    directed, inverse, counts = _edge_uses(faces)
    if (counts > 2).any():
        return None
    forward = np.where(directed[:, 0] < directed[:, 1], 1, -1)
    return (np.bincount(inverse, weights=forward, minlength=counts.size) != 0) & (counts == 2)


def _orient(vertices: FloatArray, faces: NDArray[np.int64]) -> tuple[NDArray[np.int64], int]:
    """Faces turned to agree with their neighbours, and how many were turned.

    A face turned against its neighbours made the mesh a soup whose winding
    number drops a slab of the body near it (a unit cube with one turned
    face lost 7 % of its volume, and said so only in its notes). Where
    every edge has at most two faces, each patch of faces joined by edges is
    oriented by libigl's breadth-first walk, then turned as a whole to
    agree with the larger area of its faces as given: a few stray faces are
    turned, a shell meant to face inward (a cavity) stays so. Meshes with
    an edge of three faces or more are left to the winding number.

    Raises
    ------
    DomainError
        If a patch cannot be oriented (a one-sided surface, such as a
        Moebius strip), naming its faces.
    """
    wrong = _misoriented_edges(faces)
    if wrong is None or not wrong.any():
        return faces, 0
    igl = _require("igl")
    oriented, patch = igl.bfs_orient(np.ascontiguousarray(faces))
    oriented = np.asarray(oriented, dtype=np.int64)
    patch = np.asarray(patch, dtype=np.int64).reshape(-1)
    still = _misoriented_edges(oriented)
    if still is not None and still.any():
        directed, inverse, _ = _edge_uses(oriented)
        bad = np.unique(np.flatnonzero(still[inverse]) % len(faces))
        centres = vertices[faces[bad[:3]]].mean(axis=1)
        raise DomainError(
            f"the mesh's faces cannot be oriented consistently (a one-sided surface): "
            f"{int(still.sum())} edges join faces that run them the same way, at faces "
            f"{bad[:5].tolist()}{' ...' if bad.size > 5 else ''} of the cleaned mesh "
            f"(centroids {np.round(centres, 6).tolist()})")

    def kept(turned: NDArray[np.int64]) -> NDArray[np.bool_]:
        # A face keeps its orientation where the vertex after turned[:, 0] in
        # the given face is turned[:, 1].
        at = np.argmax(faces == turned[:, :1], axis=1)
        return faces[np.arange(len(faces)), (at + 1) % 3] == turned[:, 1]

    same = kept(oriented)
    tri = vertices[faces]
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    n_patches = int(patch.max()) + 1
    agree = np.bincount(patch, weights=area * same, minlength=n_patches)
    disagree = np.bincount(patch, weights=area * ~same, minlength=n_patches)
    back = (disagree > agree)[patch]
    oriented[back] = oriented[back, ::-1]
    return np.ascontiguousarray(oriented), int((~kept(oriented)).sum())


def _boundary_loops(faces: NDArray[np.int64]) -> list[np.ndarray] | None:
    """Loops of boundary edges, each in the direction its faces run; None if not simple.

    A boundary edge is used by one face only. Returns None when a vertex
    starts two boundary edges (the holes touch), an edge is used by more
    than two faces or twice in the same direction: the fan caps would not
    close such a mesh.
    """
    wrong = _misoriented_edges(faces)
    if wrong is None or wrong.any():
        return None
    directed, inverse, counts = _edge_uses(faces)
    edges = directed[counts[inverse] == 1]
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


def _solid_angles(points: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """Winding number of each triangle (a, b, c) about its point, (n,): solid angle / 4 pi.

    Van Oosterom and Strackee's formula; a triangle with a corner at its
    point adds 0 (atan2(0, 0)), as in libigl's sum.
    """
    a, b, c = a - points, b - points, c - points
    la, lb, lc = (np.linalg.norm(x, axis=1) for x in (a, b, c))
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    dot = (la * lb * lc + np.einsum("ij,ij->i", a, b) * lc + np.einsum("ij,ij->i", b, c) * la
           + np.einsum("ij,ij->i", c, a) * lb)
    return np.arctan2(det, dot) / (2.0 * np.pi)


def _winding_beyond_one(vertices: FloatArray, faces: NDArray[np.int64]) -> str | None:
    """Why a watertight mesh's winding number leaves {0, 1} somewhere, or None if it does not.

    Where the winding number is 0 or 1 everywhere, the divergence theorem's
    volume of the surface is the volume of the region it keeps (winding
    number >= 1/2), and the signs of its pseudonormals are the winding
    number's; elsewhere neither. It is so when the surface does not cross
    itself (libigl's exact-predicate test of every pair of faces near each
    other) and its closed components nest only as a body and its cavities
    do: a component's side just outside it has the winding number of the
    others at one of its vertices, an integer, and its side just inside
    that plus its orientation (+1 outward, -1 inward), both 0 or 1.
    """
    predicates = _require("igl.predicates")
    sparse = _require("scipy.sparse")
    csgraph = _require("scipy.sparse.csgraph")
    igl = _require("igl")
    v, f = np.ascontiguousarray(vertices), np.ascontiguousarray(faces, dtype=np.int64)
    if predicates.find_self_intersections(v, f, True)[0]:
        return "the surface crosses itself"
    n = len(v)
    edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]]])
    graph = sparse.coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    count, label = csgraph.connected_components(graph, directed=False)
    owner = label[f[:, 0]]
    if count == 1:
        return None
    # One vertex of each component with faces (isolated vertices have none).
    comps, first = np.unique(owner, return_index=True)
    points = v[f[first, 0]]
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    tri = v[f] - centre
    signed = np.bincount(owner, weights=np.einsum("ij,ij->i", tri[:, 0],
                                                  np.cross(tri[:, 1], tri[:, 2])),
                         minlength=count)[comps]
    slot = np.searchsorted(comps, owner)
    own = np.bincount(slot, weights=_solid_angles(points[slot], v[f[:, 0]], v[f[:, 1]],
                                                  v[f[:, 2]]), minlength=comps.size)
    # libigl's fast sum errs by about 1e-3 and is exact near the point: the others'
    # share is an integer, and one further than a quarter from one is not trusted.
    others = igl.fast_winding_number(v, f, np.ascontiguousarray(points)) - own
    outside = np.rint(others)
    inside = outside + np.sign(signed)
    if (np.abs(others - outside) > 0.25).any() or (signed == 0.0).any():
        return "its shells' winding numbers are not integers"
    if ((outside < 0) | (outside > 1) | (inside < 0) | (inside > 1)).any():
        return "shells nest with the same orientation (winding number beyond 0 and 1)"
    return None


def _resolve(vertices: FloatArray, faces: NDArray[np.int64]) -> tuple[FloatArray, NDArray[np.int64]]:
    """The boundary of the region of winding number >= 1/2: libigl's exact self-union (CGAL).

    The surface is cut where it crosses itself and the pieces whose two
    sides are both kept or both left are dropped, in exact arithmetic; the
    new vertices are rounded to the nearest doubles.
    """
    cgal = _require("igl.copyleft.cgal")
    none_v, none_f = np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    v, f, _ = cgal.mesh_boolean(np.ascontiguousarray(vertices),
                                np.ascontiguousarray(faces, dtype=np.int64), none_v, none_f,
                                "union")
    v, f = np.asarray(v, dtype=np.float64), np.asarray(f, dtype=np.int64)
    used = np.unique(f)
    renumber = np.zeros(len(v), dtype=np.int64)
    renumber[used] = np.arange(used.size)
    return np.ascontiguousarray(v[used]), np.ascontiguousarray(renumber[f])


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


class _MeshData:
    """What the parts of :class:`~ase_sph.domains.Mesh` read of it.

    The classification (:mod:`.classify`) and the rows (:mod:`.rows`) are
    mixins of ``Mesh``; these are the fields and properties of ``Mesh``
    they use, declared for the type checker only (``Mesh`` defines them).
    """

    if TYPE_CHECKING:
        vertices: np.ndarray
        faces: np.ndarray
        _caps_value: _Caps | None
        _soup: bool

        @property
        def bounds(self) -> tuple[np.ndarray, np.ndarray]: ...

        @property
        def band(self) -> float: ...

        @property
        def watertight(self) -> bool: ...

        @property
        def _surface(self) -> tuple[FloatArray, NDArray[np.int64]]: ...

        def contains(self, points: np.ndarray) -> np.ndarray: ...
