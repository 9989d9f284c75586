"""Rows crossing a mesh by exact-sign projection (``ase_sph.domains.mesh.crossings``).

Checked against independent constructions:

- every (row, triangle) pair solved as a 3x3 linear system (Moller-Trumbore
  in numpy's LU solve): the certain crossings are the pairs whose
  barycentric coordinates are clearly inside, at the same t within the
  stated error, with the sign of the face's normal along the row;
- watertightness: rows through the vertices and along the edges of a
  cube and of a jittered icosphere either balance their crossings or are
  called doubtful, and a fill of them is brute force's;
- *sure* stretches: points within ``pad`` of the surface (sampled on the
  triangles, pushed off by up to ``pad``) lie in a sure stretch of a row
  through them, or their row is not sure.
"""

from __future__ import annotations

import numpy as np
import pytest

from brute import kept_lattice_points
from conftest import optional

trimesh = optional("trimesh")
optional("igl")

import ase_sph  # noqa: E402
from ase_sph.domains import Mesh  # noqa: E402
from ase_sph.domains.mesh.crossings import row_crossings  # noqa: E402

pytestmark = pytest.mark.usefixtures("small_mesh_grid")


def _jittered_sphere(seed=0, subdivisions=3):
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    rng = np.random.default_rng(seed)
    v = np.asarray(sphere.vertices) * (1.0 + 0.05 * rng.standard_normal((len(sphere.vertices), 1)))
    return v + [0.1, -0.2, 0.3], np.asarray(sphere.faces, dtype=np.int64)


def _solved(vertices, faces, origins, direction):
    """Every pair's (t, u, v) from a 3x3 solve: o + t d = a + u (b - a) + v (c - a)."""
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    n, f = len(origins), len(faces)
    matrix = np.empty((n, f, 3, 3))
    matrix[..., 0] = -direction
    matrix[..., 1] = (b - a)[None]
    matrix[..., 2] = (c - a)[None]
    rhs = origins[:, None, :] - a[None]
    with np.errstate(all="ignore"):
        solution = np.linalg.solve(matrix.reshape(-1, 3, 3), rhs.reshape(-1, 3, 1))
    return solution.reshape(n, f, 3)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_crossings_are_the_solved_pairs(seed):
    vertices, faces = _jittered_sphere(seed)
    rng = np.random.default_rng(10 + seed)
    direction = rng.standard_normal(3)
    direction *= 0.07 / np.linalg.norm(direction)
    origins = rng.uniform(-1.3, 1.3, size=(400, 3))
    cross = row_crossings(vertices, faces, origins, direction, 0.0)
    solved = _solved(vertices, faces, origins, direction)
    t, u, v = solved[..., 0], solved[..., 1], solved[..., 2]
    w = 1.0 - u - v
    clear = 1e-9
    inside = (u > clear) & (v > clear) & (w > clear)
    unclear = ~inside & (u > -clear) & (v > -clear) & (w > -clear)
    rows_unclear = unclear.any(axis=1)
    settled = ~cross.doubtful & ~rows_unclear
    assert settled.mean() > 0.95
    expected_row, expected_face = np.nonzero(inside & settled[:, None])
    got = settled[cross.row]
    assert np.array_equal(np.sort(cross.row[got]), np.sort(expected_row))
    order = np.lexsort((t[expected_row, expected_face], expected_row))
    expected_t = t[expected_row, expected_face][order]
    assert np.all(np.abs(cross.t[got] - expected_t) <= cross.error[got] + 1e-9)
    # Entering where the outward normal looks against the row.
    a, b, c = (vertices[faces[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    expected_sign = np.where(normal[expected_face] @ direction < 0, 1, -1)[order]
    assert np.array_equal(cross.sign[got], expected_sign)
    # A closed surface is left as often as it is entered, row by row.
    assert not np.bincount(cross.row[got], weights=cross.sign[got]).any()


def _rows_through_features(vertices, faces, direction, spread):
    """Rows through every vertex, every edge's midpoint, and a little off them."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    points = np.concatenate([vertices, 0.5 * (vertices[edges[:, 0]] + vertices[edges[:, 1]])])
    rng = np.random.default_rng(7)
    off = points + spread * rng.standard_normal(points.shape)
    return np.concatenate([points, off]) - 3.0 * direction


@pytest.mark.parametrize("shape", ["cube", "sphere"])
@pytest.mark.parametrize("direction", [(0.0, 0.0, 0.1), (0.1, 0.0, 0.0), (0.03, 0.05, 0.07)])
def test_rows_through_vertices_and_edges_balance_or_are_doubtful(shape, direction):
    if shape == "cube":
        box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
        vertices, faces = np.asarray(box.vertices), np.asarray(box.faces, dtype=np.int64)
    else:
        vertices, faces = _jittered_sphere(3, subdivisions=2)
    direction = np.asarray(direction)
    origins = _rows_through_features(vertices, faces, direction, 1e-13)
    cross = row_crossings(vertices, faces, origins, direction, 0.0)
    balance = np.bincount(cross.row, weights=cross.sign, minlength=len(origins))
    assert not balance[~cross.doubtful].any()
    # The rows the signs do settle are most of those off the features.
    assert (~cross.doubtful[len(origins) // 2:]).mean() > 0.5
    # Where the signs settle a row, its crossings alternate in and out.
    settled = ~cross.doubtful[cross.row]
    row, sign = cross.row[settled], cross.sign[settled]
    running = np.cumsum(sign)
    starts = np.flatnonzero(np.concatenate(([True], row[1:] != row[:-1])))
    before = np.repeat(running[starts] - sign[starts], np.diff(np.append(starts, row.size)))
    assert set(np.unique(running - before)) <= {0, 1}


def _near_surface_points(vertices, faces, pad, count, rng):
    face = rng.integers(0, len(faces), count)
    u, v = rng.random(count), rng.random(count)
    flip = u + v > 1.0
    u[flip], v[flip] = 1.0 - u[flip], 1.0 - v[flip]
    a, b, c = (vertices[faces[face, k]] for k in range(3))
    on = a + u[:, None] * (b - a) + v[:, None] * (c - a)
    push = rng.standard_normal((count, 3))
    push *= (pad * rng.random(count) ** (1 / 3) / np.linalg.norm(push, axis=1))[:, None]
    return on + push


@pytest.mark.parametrize("mesh_name", ["sphere", "cube", "torus"])
def test_sure_stretches_hold_every_point_within_pad(mesh_name):
    if mesh_name == "sphere":
        vertices, faces = _jittered_sphere(4)
    elif mesh_name == "cube":
        box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
        vertices, faces = np.asarray(box.vertices), np.asarray(box.faces)
    else:
        torus = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35)
        vertices, faces = np.asarray(torus.vertices), np.asarray(torus.faces)
    mesh = Mesh(vertices, faces)
    rng = np.random.default_rng(11)
    pad = 1e-3
    for direction in (np.array([0.0, 0.0, 0.05]), np.array([0.02, -0.03, 0.04])):
        points = _near_surface_points(mesh.vertices, mesh.faces, pad, 3000, rng)
        # Each point is t = 0 of its own row.
        (row, lo, hi), _, sure = mesh.intervals_and_cores(points, direction, pad)
        covered = np.zeros(len(points), dtype=bool)
        covered[row[(lo <= 0.0) & (hi >= 0.0)]] = True
        row_sure = np.zeros(len(points), dtype=bool)
        row_sure[row[sure]] = True
        unsure = np.zeros(len(points), dtype=bool)
        unsure[row[~sure]] = True
        assert (covered | unsure).all()
        assert (row_sure & ~unsure).mean() > 0.9


def test_grazing_rows_near_a_vertex_are_kept_by_the_fill():
    """A net whose rows pass within the boundary rule of the mesh's vertices."""
    vertices, faces = _jittered_sphere(5, subdivisions=2)
    mesh = Mesh(vertices, faces)
    atoms = ase_sph.net("cubic", spacing=0.05)
    # The origin puts a lattice point at the vertex farthest along x: the
    # rows along z through it and next to it graze the sphere there.
    side = mesh.vertices[np.argmax(mesh.vertices[:, 0])]
    ps = ase_sph.fill(mesh, atoms, density=1.0, origin=side)
    reach = ase_sph.lattice.shells.DEFAULT_TOL * 0.05
    keys, _ = kept_lattice_points(mesh, atoms, side, reach)
    got = np.column_stack([np.asarray(ps.columns["cell_index"]), np.asarray(ps.columns["site"])])
    assert len(ps) == len(keys)
    assert np.array_equal(np.unique(got, axis=0), np.unique(keys, axis=0))
