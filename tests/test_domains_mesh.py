"""Mesh domains: the domain contract, fills against analytic shapes, holes, files.

The references here are written without trimesh's or libigl's distance
code: point-triangle distances by projection and clamping (brute force over
the triangles near each point), signs from the convexity of an icosphere or
from a brute-force winding number (solid angles, van Oosterom and
Strackee's formula).
"""

import contextlib
import hashlib
import json
import math
import pickle
from pathlib import Path

import numpy as np
import pytest

from brute import separated_faces
from conftest import optional
from test_domains_contract import EITHER, MUST_CONTAIN, MUST_NOT_CONTAIN, DomainContract

trimesh = optional("trimesh")
optional("igl")

import ase_sph  # noqa: E402
from ase_sph.domains import Mesh, RowDomain, Sphere, from_spec  # noqa: E402
from ase_sph.errors import DomainError, InputError  # noqa: E402
from ase_sph.domains.mesh import voxels as mesh_voxels  # noqa: E402

DATA = Path(__file__).parent / "data"


# --- independent references ------------------------------------------------------


def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def _triangle_distance(p, a, b, c):
    """Distance of points p to triangles (a, b, c), pair by pair (all (k, 3))."""
    n = np.cross(b - a, c - a)
    n /= np.linalg.norm(n, axis=1)[:, None]
    height = np.einsum("ij,ij->i", p - a, n)
    q = p - height[:, None] * n
    inside = np.ones(len(p), dtype=bool)
    for u, v in ((a, b), (b, c), (c, a)):
        inside &= np.einsum("ij,ij->i", np.cross(v - u, q - u), n) >= 0
    edges = np.minimum(np.minimum(_segment_distance(p, a, b), _segment_distance(p, b, c)),
                       _segment_distance(p, c, a))
    return np.where(inside, np.abs(height), edges)


def _surface_points(vertices, faces, spacing):
    """Points on every triangle, each point of the triangle within ``spacing`` of one."""
    out = []
    for a, b, c in vertices[faces]:
        n = int(math.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - a),
                              np.linalg.norm(c - b)) / spacing)) + 1
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = i + j <= n
        out.append(a + (i[keep, None] * (b - a) + j[keep, None] * (c - a)) / n)
    return np.vstack(out)


_SAMPLE_TREES: dict = {}


def _sample_tree(vertices, faces, spacing):
    """A k-d tree of a mesh's surface samples at ``spacing``, made once for each."""
    from scipy.spatial import cKDTree

    v, f = np.ascontiguousarray(vertices, dtype=float), np.ascontiguousarray(faces, dtype=np.int64)
    key = (hashlib.sha256(v.tobytes() + f.tobytes()).hexdigest(), v.shape, f.shape, spacing)
    if key not in _SAMPLE_TREES:
        _SAMPLE_TREES[key] = cKDTree(np.unique(_surface_points(v, f, spacing), axis=0))
    return _SAMPLE_TREES[key]


def brute_distance(vertices, faces, points, clip=np.inf):
    """Unsigned distance of points to a triangle mesh, exact to rounding, clipped at ``clip``.

    Surface samples bound the distance from above (and, less their
    spacing, from below); the triangles whose bounding balls come within
    the upper bound are measured exactly.
    """
    from scipy.spatial import cKDTree

    tri = vertices[faces]
    centroid = tri.mean(axis=1)
    radius = np.linalg.norm(tri - centroid[:, None], axis=2).max(axis=1)
    size = float(np.max(vertices.max(axis=0) - vertices.min(axis=0)))
    spacing = min(clip / 2, size / 50) if math.isfinite(clip) else size / 50
    bound = clip + 2 * spacing if math.isfinite(clip) else np.inf
    upper = _sample_tree(vertices, faces, spacing).query(points, distance_upper_bound=bound)[0] \
        + 1e-12 * size
    result = np.full(len(points), float(clip))
    todo = np.flatnonzero(upper - spacing < clip)
    # Small triangles through a k-d tree of centroids; the few large ones against every point.
    small = radius <= 2.0 * np.median(radius)
    large = np.flatnonzero(~small)
    tree = cKDTree(centroid[small])
    small_index = np.flatnonzero(small)
    reach = radius[small].max()
    for start in range(0, todo.size, 2000):
        pick = todo[start:start + 2000]
        lists = tree.query_ball_point(points[pick], upper[pick] + reach)
        owner = np.repeat(np.arange(pick.size), [len(x) for x in lists])
        which = small_index[np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])]
        owner = np.concatenate([owner, np.repeat(np.arange(pick.size), large.size)])
        which = np.concatenate([which, np.tile(large, pick.size)])
        near = np.linalg.norm(points[pick][owner] - centroid[which], axis=1) - radius[which] \
            <= upper[pick][owner]
        owner, which = owner[near], which[near]
        d = _triangle_distance(points[pick][owner], tri[which, 0], tri[which, 1], tri[which, 2])
        best = np.full(pick.size, np.inf)
        np.minimum.at(best, owner, d)
        result[pick] = np.minimum(best, clip)
    return result


def brute_winding(vertices, faces, points):
    """Generalized winding number by summing triangles' solid angles."""
    tri = vertices[faces]
    total = np.zeros(len(points))
    for first in range(0, len(points), 2000):
        p = points[first:first + 2000]
        for start in range(0, len(faces), 128):
            a, b, c = (tri[start:start + 128, k][None] - p[:, None] for k in range(3))
            la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
            det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
            den = (la * lb * lc + np.einsum("pfi,pfi->pf", a, b) * lc
                   + np.einsum("pfi,pfi->pf", b, c) * la + np.einsum("pfi,pfi->pf", c, a) * lb)
            total[first:first + 2000] += (2.0 * np.arctan2(det, den)).sum(axis=1)
    return total / (4.0 * math.pi)


def icosphere(center, radius, subdivisions=2):
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.asarray(sphere.vertices) * radius + np.asarray(center), np.asarray(sphere.faces)


def _reference_mesh(params):
    """Vertices and faces of the closed mesh the case stands for."""
    if params["kind"] == "file":
        mesh = trimesh.load(DATA / params["file"], force="mesh")
        return np.asarray(mesh.vertices) * params["unit_scale"], np.asarray(mesh.faces)
    return icosphere(params["center"], params["radius"], params["subdivisions"])


@contextlib.contextmanager
def grid_voxels(voxels):
    """Meshes classify points on a grid of about ``voxels`` voxels meanwhile (None: as shipped)."""
    if voxels is None:
        yield
        return
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(mesh_voxels, "GRID_VOXELS", voxels)
        yield


@pytest.fixture(scope="class")
def mesh_of_case(params):
    """A case's Mesh, built once for the class: a Mesh is frozen, its grid, tree and volume made once."""
    with grid_voxels(params["voxels"]):
        yield TestMeshContract.build(params)


class TestMeshContract(DomainContract):
    cases = {
        "icosphere": dict(kind="sphere", center=[0.5, -1.0, 2.0], radius=1.5, subdivisions=2,
                          holes=0),
        "icosphere-with-holes": dict(kind="sphere", center=[0.1, 0.2, 0.3], radius=0.77,
                                     subdivisions=2, holes=5),
        "angle-block-file": dict(kind="file", file="angle_block.STL", unit_scale=1.0),
    }
    # The contract holds whatever the classification grid's size: by default
    # on a grid of 2**16 voxels, built in 0.06 s; each case on the shipped
    # grid (2**22 voxels, 2 s to build) under slow.
    small_grid = 2**16

    def pytest_generate_tests(self, metafunc):
        # Class scope: each case's mesh is built once for all the tests of the class.
        if "params" in metafunc.fixturenames:
            cases = metafunc.cls.cases
            values = [pytest.param(dict(params, voxels=self.small_grid), id=name)
                      for name, params in cases.items()]
            values += [pytest.param(dict(params, voxels=None), id=f"{name}-shipped-grid",
                                    marks=pytest.mark.slow) for name, params in cases.items()]
            metafunc.parametrize("params", values, scope="class")

    @pytest.fixture
    def domain(self, mesh_of_case):
        return mesh_of_case

    @staticmethod
    def build(params):
        if params["kind"] == "file":
            return Mesh.from_file(DATA / params["file"], unit_scale=params["unit_scale"])
        v, f = icosphere(params["center"], params["radius"], params["subdivisions"])
        if params["holes"]:
            keep = np.ones(len(f), dtype=bool)
            keep[separated_faces(f, params["holes"])] = False
            f = f[keep]
        return Mesh(v, f)

    @staticmethod
    def _kept_faces(params):
        v, f = _reference_mesh(params)
        if params.get("holes"):
            keep = np.ones(len(f), dtype=bool)
            keep[separated_faces(f, params["holes"])] = False
            return v, f[keep]
        return v, f

    @classmethod
    def boundary(cls, params):
        # Face centroids are on the surface (either answer); pushed a
        # relative 1e-12 along the face normal they fall on their own side.
        v, f = cls._kept_faces(params)
        tri = v[f]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        size = float(np.max(v.max(axis=0) - v.min(axis=0)))
        centroid = tri.mean(axis=1)
        pick = np.arange(0, len(f), max(1, len(f) // 60))
        push = 1e-12 * size * normal[pick]
        points = np.vstack([v[:20], centroid[pick], centroid[pick] - push, centroid[pick] + push])
        labels = np.concatenate([np.full(20 + len(pick), EITHER), np.full(len(pick), MUST_CONTAIN),
                                 np.full(len(pick), MUST_NOT_CONTAIN)])
        return points, labels

    @classmethod
    def distance_cases(cls, params):
        # Off a face's centroid along its normal by a thousandth of the size:
        # the face is the nearest surface there (checked by brute force).
        v, f = cls._kept_faces(params)
        tri = v[f]
        normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        normal /= np.linalg.norm(normal, axis=1)[:, None]
        size = float(np.max(v.max(axis=0) - v.min(axis=0)))
        step = 1e-3 * size
        centroid = tri.mean(axis=1)
        points = np.vstack([centroid + step * normal, centroid - step * normal])
        expected = np.concatenate([np.full(len(f), step), np.full(len(f), -step)])
        valid = np.abs(brute_distance(*_reference_mesh(params), points, clip=0.02 * size)
                       - step) < 1e-12 * size
        pick = np.flatnonzero(valid)[:: max(1, valid.sum() // 40)]
        assert pick.size >= 20
        return points[pick], expected[pick]

    @staticmethod
    def reference_distance(params, points):
        v, f = _reference_mesh(params)
        size = float(np.max(v.max(axis=0) - v.min(axis=0)))
        band = 0.02 * size
        distance = brute_distance(v, f, points, clip=band)
        if params["kind"] == "sphere":
            # Convex: inside every face's plane.
            tri = v[f]
            normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
            inside = ((points @ normal.T) <= np.einsum("ij,ij->i", tri[:, 0], normal)).all(axis=1)
        else:
            inside = np.zeros(len(points), dtype=bool)
            near = distance < 1e-3 * size
            # Away from the surface the sign is trimesh's ray test; near it, brute force.
            inside[~near] = trimesh.Trimesh(v, f).contains(points[~near])
            inside[near] = brute_winding(v, f, points[near]) >= 0.5
        clipped = np.minimum(distance, band)
        return np.where(inside, -clipped, clipped)

    def test_watertight_flag_and_notes(self, domain, params):
        assert domain.watertight == (not params.get("holes"))
        if params.get("holes"):
            assert any("not watertight" in note for note in domain.notes)
            assert "not watertight" in repr(domain)
            assert domain.volume_rel_error > 0
        else:
            assert domain.volume_rel_error == 0.0


# --- fills ---------------------------------------------------------------------


def _faceting(vertices, faces, center, radius):
    """Largest gap between the sphere and its inscribed icosphere."""
    tri = vertices[faces] - center
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    return radius - float(np.abs(np.einsum("ij,ij->i", tri[:, 0], normal)).min())


def _keys(ps, origin, half):
    keys = np.round((np.asarray(ps.positions) - origin) / half).astype(np.int64)
    return {tuple(k) for k in keys}


@pytest.mark.parametrize("subdivisions", [3, 4])
@pytest.mark.usefixtures("small_mesh_grid")  # the grid is not the subject
def test_mesh_sphere_fill_matches_analytic_sphere(subdivisions):
    center, radius, spacing = np.array([0.03, -0.02, 0.05]), 1.0, 0.06
    v, f = icosphere(center, radius, subdivisions)
    mesh, sphere = Mesh(v, f), Sphere(center, radius)
    net = ase_sph.net("fcc", spacing=spacing)
    origin = center + [0.0123, -0.0456, 0.0789]
    by_mesh = ase_sph.fill(mesh, net, density=1.0, origin=origin)
    by_sphere = ase_sph.fill(sphere, net, density=1.0, origin=origin)
    half = float(np.asarray(net.cell[:])[0, 0]) / 2
    a, b = _keys(by_mesh, origin, half), _keys(by_sphere, origin, half)
    differ = np.array(sorted(a ^ b), dtype=float).reshape(-1, 3) * half + origin
    faceting = _faceting(v, f, center, radius)
    eps = 1e-6 * spacing  # the fill's boundary rule
    gap = np.abs(np.linalg.norm(differ - center, axis=1) - radius)
    # Points farther than the faceting from the sphere are classified the same.
    assert (gap <= faceting + eps).all(), f"{(gap > faceting + eps).sum()} points differ"
    # And the mesh's points are all inside the sphere, which holds the mesh.
    assert a - b == set() or (np.linalg.norm(
        np.array(sorted(a - b), float) * half + origin - center, axis=1) <= radius + eps).all()
    assert len(b) > 10_000 and len(a ^ b) < 0.1 * len(b)


@pytest.mark.usefixtures("small_mesh_grid")  # the grid is not the subject
def test_mesh_with_holes_fills_the_closed_interior():
    center, radius, spacing = np.array([0.2, 0.1, -0.3]), 1.0, 0.08
    v, f = icosphere(center, radius, 3)
    keep = np.ones(len(f), dtype=bool)
    keep[separated_faces(f, 12)] = False
    closed, holed = Mesh(v, f), Mesh(v, f[keep])
    assert closed.watertight and not holed.watertight
    net = ase_sph.net("fcc", spacing=spacing)
    one = ase_sph.fill(closed, net, density=1.0)
    two = ase_sph.fill(holed, net, density=1.0)
    np.testing.assert_array_equal(np.sort(one.positions, axis=0), np.sort(two.positions, axis=0))
    # Flat holes: the winding number's surface is the cap, the volume that of the closed mesh.
    assert abs(holed.volume - closed.volume) <= 4 * holed.volume_rel_error * holed.volume + 1e-12


# The brute-force winding number takes 0.2 ms a sample: 10 000 by default, 40 000 under slow.
@pytest.mark.parametrize("samples", [10_000, pytest.param(40_000, marks=pytest.mark.slow)])
@pytest.mark.usefixtures("small_mesh_grid")  # the grid is not the subject
def test_teapot_with_holes_fills_and_states_its_error(samples):
    teapot = Mesh.from_file(DATA / "teapot.stl", unit_scale=0.01)
    assert not teapot.watertight
    assert "6 holes" in " ".join(teapot.notes) and "not watertight" in repr(teapot)
    # The volume against an independent Monte Carlo of the brute-force winding number.
    rng = np.random.default_rng(9)
    lo, hi = teapot.bounds
    points = rng.uniform(lo, hi, size=(samples, 3))
    inside = brute_winding(teapot.vertices, teapot.faces, points) >= 0.5
    box = float(np.prod(hi - lo))
    fraction = inside.mean()
    error = box * math.sqrt(fraction * (1 - fraction) / len(points))
    combined = math.hypot(error, teapot.volume_rel_error * teapot.volume)
    assert abs(box * fraction - teapot.volume) <= 4 * combined
    # contains agrees with the brute-force winding number away from the surface.
    distance = brute_distance(teapot.vertices, teapot.faces, points, clip=0.01)
    far = distance > 1e-6
    mismatch = (teapot.contains(points) != inside) & far
    assert mismatch.sum() == 0, f"{mismatch.sum()} of {far.sum()} points misclassified"
    ps = ase_sph.fill(teapot, ase_sph.net("fcc", spacing=0.02), density=1000.0)
    assert ps.provenance.single.domain_spec["kind"] == "mesh"
    assert "not watertight" in ps.provenance.single.domain_text


@pytest.mark.parametrize("case", ["angle_block.STL", "icosphere", "teapot.stl"])
@pytest.mark.usefixtures("small_mesh_grid")  # the grid is not the subject
def test_mass_is_density_times_volume(case):
    if case == "icosphere":
        mesh = Mesh(*icosphere([0, 0, 0], 1.0, 3))
        true_volume = mesh.volume
    else:
        mesh = Mesh.from_file(DATA / case, unit_scale=1.0 if "angle" in case else 0.02)
        true_volume = None
    spacing = float(np.max(mesh.bounds[1] - mesh.bounds[0])) / 25
    ps = ase_sph.fill(mesh, ase_sph.net("fcc", spacing=spacing), density=2.5)
    total = float(np.sum(ps.columns["masses"]) if "masses" in ps.columns else np.sum(ps.masses))
    np.testing.assert_allclose(total, 2.5 * mesh.volume, rtol=1e-12)
    if mesh.watertight:
        assert mesh.volume_rel_error == 0.0
        np.testing.assert_allclose(mesh.volume, trimesh.load(DATA / case, force="mesh").volume
                                   if case != "icosphere" else true_volume, rtol=1e-12)


@pytest.mark.usefixtures("small_mesh_grid")  # the grid is not the subject
def test_rows_cut_through_vertices_and_edges():
    # Rows along the cube's edges, faces and diagonals: rays through edges
    # and vertices must still give the cube's rows exactly.
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    mesh = Mesh(box.vertices, box.faces)
    grid = np.stack(np.meshgrid(*[np.linspace(-1.0, 1.0, 9)] * 2, indexing="ij"), -1).reshape(-1, 2)
    origins = np.column_stack([grid, np.full(len(grid), -3.0)])
    for direction in ([0.0, 0.0, 0.25], [0.0, 0.0, -0.125]):
        row, t_lo, t_hi = mesh.intervals(origins, np.array(direction))
        assert np.array_equal(np.unique(row), np.arange(len(origins)))
        step = abs(direction[2])
        z_lo = origins[row, 2] + t_lo * direction[2]
        z_hi = origins[row, 2] + t_hi * direction[2]
        np.testing.assert_allclose(np.sort([z_lo, z_hi], axis=0), [[-1.0] * len(row), [1.0] * len(row)],
                                   atol=step)
    # A row through the cube's diagonal, corner to corner.
    row, t_lo, t_hi = mesh.intervals(np.array([[-2.0, -2.0, -2.0]]), np.array([0.1, 0.1, 0.1]))
    assert row.tolist() == [0]
    np.testing.assert_allclose([t_lo[0], t_hi[0]], [10.0, 30.0], atol=1.0)


@pytest.mark.usefixtures("small_mesh_grid")  # the grid is not the subject
def test_pad_reaches_grazing_rows():
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    mesh = Mesh(box.vertices, box.faces)
    # Rows passing 1e-3 outside a face: nothing without pad, a stretch with it.
    origins = np.array([[1.001, 0.0, -3.0], [0.0, -1.001, -3.0]])
    assert mesh.intervals(origins, np.array([0.0, 0.0, 0.1]))[0].size == 0
    row, _, _ = mesh.intervals(origins, np.array([0.0, 0.0, 0.1]), pad=0.002)
    assert sorted(set(row.tolist())) == [0, 1]


def test_spec_of_a_file_names_it_and_round_trips(tmp_path):
    source = (DATA / "angle_block.STL").read_bytes()
    path = tmp_path / "part.stl"
    path.write_bytes(source)
    mesh = Mesh.from_file(path, unit_scale=1e-3)
    spec = json.loads(json.dumps(mesh.spec()))
    assert spec["path"] == str(path) and spec["unit_scale"] == 1e-3 and "vertices" not in spec
    again = from_spec(spec)
    assert again.volume == mesh.volume
    np.testing.assert_allclose(mesh.volume, 1.1455225425305322e-9, rtol=1e-9)
    path.write_bytes((DATA / "teapot.stl").read_bytes())
    with pytest.raises(DomainError, match="changed"):
        from_spec(spec)


def test_bad_input_is_named(tmp_path):
    v, f = icosphere([0, 0, 0], 1.0, 1)
    with pytest.raises(DomainError, match="faces"):
        Mesh(v, f + len(v))
    with pytest.raises(DomainError, match="vertices"):
        Mesh(v[:, :2], f)
    with pytest.raises(InputError, match="unit_scale"):
        Mesh.from_file(DATA / "angle_block.STL", unit_scale=-1.0)
    with pytest.raises(InputError, match="cannot read"):
        Mesh.from_file(tmp_path / "missing.stl")
    with pytest.raises(InputError, match="distance_band"):
        Mesh(v, f, distance_band=0.0)


def test_inside_out_mesh_is_turned():
    v, f = icosphere([0, 0, 0], 1.0, 2)
    turned = Mesh(v, f[:, ::-1])
    assert turned.volume > 0 and any("inside out" in note for note in turned.notes)
    assert turned.contains(np.zeros((1, 3)))[0]


def test_protocols_and_operators():
    mesh = Mesh(*icosphere([0, 0, 0], 1.0, 2))
    assert isinstance(mesh, RowDomain)
    both = mesh | Sphere([1.5, 0, 0], 0.5)
    assert both.contains(np.array([[1.8, 0.0, 0.0], [0.0, 0.0, 0.0]])).all()


# The grid only sorts points near and far here: a small one by default, the shipped one under slow.
@pytest.mark.parametrize("voxels", [2**16, pytest.param(None, marks=pytest.mark.slow)],
                         ids=["small-grid", "shipped-grid"])
@pytest.mark.parametrize("name", ["sphere", "box", "torus"])
def test_signed_distance_is_libigls_with_its_tree_kept(name, voxels):
    """The kept tree and normals give libigl's own signed distance, bit for bit.

    Points at, near and between the vertices, edges and faces, where the
    pseudonormal of a vertex or an edge decides the sign.
    """
    with grid_voxels(voxels):
        _signed_distance_is_libigls_with_its_tree_kept(name)


def _signed_distance_is_libigls_with_its_tree_kept(name):
    import igl

    shape = {"sphere": lambda: trimesh.creation.icosphere(subdivisions=3),
             "box": lambda: trimesh.creation.box(extents=(1.0, 2.0, 3.0)),
             "torus": lambda: trimesh.creation.torus(major_radius=1.0, minor_radius=0.3)}[name]()
    mesh = Mesh(shape.vertices, shape.faces)
    v, f = mesh.vertices, mesh.faces
    rng = np.random.default_rng(4)
    edges = 0.5 * (v[f[:, 0]] + v[f[:, 1]])
    points = np.concatenate([v, edges, v + 1e-3 * rng.standard_normal(v.shape),
                             edges + 1e-4 * rng.standard_normal(edges.shape),
                             rng.uniform(-2.0, 2.0, size=(5000, 3))])
    expected = igl.signed_distance(points, np.asarray(v), np.asarray(f),
                                   igl.SIGNED_DISTANCE_TYPE_PSEUDONORMAL)[0]
    assert np.array_equal(mesh._signed(points), expected)
    # A pickled mesh rebuilds its tree where it is next used.
    again = pickle.loads(pickle.dumps(mesh))
    assert np.array_equal(again.signed_distance(points), mesh.signed_distance(points))
