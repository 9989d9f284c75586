"""The fast row fill of a watertight Mesh: cores kept whole, only the row ends tested.

A watertight mesh names, with its rows' intervals, *cores*: stretches between
two crossings of a row that is not doubtful, shrunk by more than the
crossings' error, whose every point is inside; and which stretches are
*sure* (hold every point the rule keeps). The fill tests only the
candidates outside the cores (none at the ends of a sure stretch, a few at
each end of others, and the whole of rows without a core) and writes the
rest in place. Checked against two references:

- the candidate-by-candidate row path (``_RowPath.tested_pieces``, the rule
  on every candidate): the same points, bit for bit and in order;
- brute force: every lattice point of a generous integer range, kept where
  the mesh's signed distance is within the boundary rule.

Meshes: an icosphere, a cube (rows along its edges and in its faces' planes),
a torus (several stretches a row), the angle block file, and meshes with holes
(an icosphere with holes, the teapot), which take the old path; on nets
aligned and turned, at several origins.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from brute import kept_lattice_points, separated_faces
from conftest import optional

trimesh = optional("trimesh")
optional("igl")

import ase_sph  # noqa: E402
from ase_sph.domains import Mesh  # noqa: E402
from ase_sph.generate import paths  # noqa: E402
from ase_sph.generate.plan import count, plan_fill  # noqa: E402
from ase_sph.generate.points import LatticePoints  # noqa: E402
from ase_sph.lattice.shells import DEFAULT_TOL  # noqa: E402

pytestmark = pytest.mark.usefixtures("small_mesh_grid")

DATA = Path(__file__).parent / "data"


def _meshes():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    v, f = np.asarray(sphere.vertices) + [0.03, -0.02, 0.05], np.asarray(sphere.faces)
    keep = np.ones(len(f), dtype=bool)
    keep[separated_faces(f, 12)] = False
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    torus = trimesh.creation.torus(major_radius=1.0, minor_radius=0.35)
    # Its axis near x: rows along z cross the tube twice.
    torus.apply_transform(trimesh.transformations.rotation_matrix(1.4, [0.1, 1.0, 0.2]))
    return {
        "icosphere": lambda: Mesh(v, f),
        "cube": lambda: Mesh(box.vertices, box.faces),
        "torus": lambda: Mesh(torus.vertices, torus.faces),
        "angle-block": lambda: Mesh.from_file(DATA / "angle_block.STL", unit_scale=0.05),
        "icosphere-holes": lambda: Mesh(v, f[keep]),
        "teapot": lambda: Mesh.from_file(DATA / "teapot.stl", unit_scale=0.02),
    }


MESHES = _meshes()


def _turned(name: str, spacing: float, angle: float, axis) -> object:
    atoms = ase_sph.net(name, spacing=spacing).copy()
    atoms.rotate(angle, axis, rotate_cell=True)
    return atoms


def _net(name: str, mesh: Mesh) -> object:
    spacing = float(np.max(mesh.bounds[1] - mesh.bounds[0])) / 14.0
    if name == "fcc-turned":
        return _turned("fcc", spacing, 23.0, (1, 2, 3))
    if name == "hcp-turned":
        return _turned("hcp", spacing, 71.0, (-2, 1, 0.5))
    return ase_sph.net(name, spacing=spacing)


NETS = ["fcc", "cubic", "fcc-turned", "hcp-turned"]


def _origin(name: str, mesh: Mesh):
    """None (the default), a generic point near the mesh, or one many cells away."""
    if name == "default":
        return None
    lo, hi = mesh.bounds
    size = float(np.max(hi - lo))
    if name == "generic":
        return (0.5 * (lo + hi) + np.array([0.0123, -0.0456, 0.0789]) * size).tolist()
    return (0.5 * (lo + hi) + np.array([40.31, -17.9, 8.05]) * size).tolist()


ORIGINS = ["default", "generic", "far"]


def brute_force(mesh, atoms, origin, reach):
    """Keys (n0, n1, n2, site) of every lattice point within ``reach`` (the rule's) of the mesh."""
    return kept_lattice_points(mesh, atoms, origin, reach)[0]


def _keys(ps) -> np.ndarray:
    return np.column_stack([np.asarray(ps.columns["cell_index"], dtype=np.int64),
                            np.asarray(ps.columns["site"], dtype=np.int64)])


def _sorted(keys: np.ndarray) -> np.ndarray:
    return keys[np.lexsort(keys.T[::-1])]


def _assert_same_bits(ps, points: LatticePoints):
    assert len(ps) == len(points.site)
    assert np.asarray(ps.positions).tobytes() == points.positions.tobytes()
    assert np.asarray(ps.columns["cell_index"]).tobytes() == points.cell_index.tobytes()
    assert np.asarray(ps.columns["site"]).tobytes() == points.site.tobytes()


@pytest.fixture(scope="module")
def meshes():
    return {name: make() for name, make in MESHES.items()}


# Meshes with holes take the old path, candidate by candidate: by default on an
# aligned net at the default origin and a turned one far away; on every net at
# every origin under slow.
HOLED = {"icosphere-holes", "teapot"}
HOLED_BY_DEFAULT = {("fcc", "default"), ("hcp-turned", "far")}
FILL_CASES = [
    pytest.param(mesh_name, net_name, origin, id=f"{mesh_name}-{net_name}-{origin}",
                 marks=[pytest.mark.slow] if mesh_name in HOLED
                 and (net_name, origin) not in HOLED_BY_DEFAULT else [])
    for mesh_name in MESHES for net_name in NETS for origin in ORIGINS
]


@pytest.mark.parametrize("mesh_name, net_name, origin", FILL_CASES)
def test_fast_mesh_fill_is_the_row_path_and_brute_force(meshes, mesh_name, net_name, origin):
    mesh = meshes[mesh_name]
    atoms = _net(net_name, mesh)
    where = _origin(origin, mesh)
    plan = plan_fill(mesh, atoms, origin=where)
    path = plan.path
    assert isinstance(path, paths.RowPath)
    runs = path.runs()
    if mesh.watertight:
        # The fast path is taken, and its cores hold most of the points.
        assert runs is not None
        rows = path.rows
        has = rows.core_last >= rows.core_first
        assert (rows.core_last - rows.core_first + 1)[has].sum() > 0.3 * runs.kept.sum()
    else:
        assert not mesh.exact_intervals and runs is None
    ps = ase_sph.fill(mesh, atoms, density=1.0, origin=where)
    _assert_same_bits(ps, LatticePoints.join(list(path.tested_pieces())))
    assert np.array_equal(_sorted(_keys(ps)),
                          _sorted(brute_force(mesh, atoms, plan.setup.origin, plan.setup.eps)))
    assert count(mesh, atoms, origin=where) == len(ps)


def test_cores_are_inside_and_sure_stretches_end_where_the_rule_does(meshes):
    """Cores are inside; a sure stretch (no slack) has its neighbours beyond the rule.

    The torus's rows through its hole hold several stretches; a stretch that
    is not sure leaves its first and last candidate to the test.
    """
    mesh = meshes["torus"]
    atoms = _net("fcc", mesh)
    path = plan_fill(mesh, atoms).path
    rows = path.rows
    cell = np.asarray(atoms.cell[:])
    has = rows.core_last >= rows.core_first
    assert has.any()
    assert np.unique(rows.keys, axis=0).shape[0] < rows.keys.shape[0]
    owner = np.repeat(np.flatnonzero(has), (rows.core_last - rows.core_first + 1)[has])
    steps = np.concatenate([np.arange(a, b + 1) for a, b in
                            zip(rows.core_first[has], rows.core_last[has])])
    assert (mesh.signed_distance(rows.bases[owner] + steps[:, None] * cell[2]) < 0).all()
    sure = ~rows.edge_start & ~rows.edge_end
    assert sure.mean() > 0.9
    tested = ~sure & has
    assert (rows.core_first[tested] > rows.first[tested]).all()
    # The candidates next to a sure stretch, where no other stretch of the row lies.
    last = rows.first + rows.lengths - 1
    keys = [tuple(k) for k in rows.keys]
    taken = {(key, n2) for key, a, b in zip(keys, rows.first, last) for n2 in range(a, b + 1)}
    outer = [(i, n2) for i in np.flatnonzero(sure) for n2 in (rows.first[i] - 1, last[i] + 1)
             if (keys[i], n2) not in taken]
    at = np.array([i for i, _ in outer])
    n2 = np.array([n for _, n in outer], dtype=float)
    distance = mesh.signed_distance(rows.bases[at] + n2[:, None] * cell[2])
    assert (distance > path.eps).all()


def test_mesh_with_holes_gives_no_cores(meshes):
    mesh = meshes["icosphere-holes"]
    origins = np.array([[0.0, 0.0, -3.0], [0.1, 0.2, -3.0]])
    (row, _, _), (core_row, _, _), sure = mesh.intervals_and_cores(origins,
                                                                   np.array([0, 0, 0.1]))
    assert row.size == 2 and core_row.size == 0 and not sure.any()
    closed = meshes["icosphere"]
    (row, t_lo, t_hi), (core_row, c_lo, c_hi), sure = closed.intervals_and_cores(
        origins, np.array([0, 0, 0.1]))
    assert sure.all()
    assert core_row.tolist() == row.tolist()
    assert (c_lo > t_lo).all() and (c_hi < t_hi).all() and (c_hi - c_lo > 15).all()


class _WideCores:
    """A watertight mesh whose cores (and sure stretches) claim three steps too much."""

    def __init__(self, mesh):
        self.mesh = mesh

    def __getattr__(self, name):
        return getattr(self.mesh, name)

    exact_intervals = True

    def intervals(self, origins, direction, pad=0.0):
        return self.mesh.intervals(origins, direction, pad)

    def signed_distance(self, points):
        return self.mesh.signed_distance(points)

    def contains(self, points):
        return self.mesh.contains(points)

    def intervals_and_cores(self, origins, direction, pad=0.0):
        (row, lo, hi), (c_row, c_lo, c_hi), sure = self.mesh.intervals_and_cores(
            origins, direction, pad)
        # A sure stretch bounds its core: both claim too much.
        return (row, lo - 3.0, hi + 3.0), (c_row, c_lo - 3.0, c_hi + 3.0), sure


def test_the_comparison_sees_wrong_cores(meshes):
    """Cores that reach outside the mesh change the fill: the references catch it."""
    mesh = meshes["icosphere"]
    atoms = _net("fcc", mesh)
    wide = _WideCores(mesh)
    origin = np.asarray(plan_fill(mesh, atoms).setup.origin)
    path = paths.make_path(atoms, wide, origin, *mesh.bounds, eps=DEFAULT_TOL)
    wrong = path.runs()
    assert wrong is not None
    right = plan_fill(mesh, atoms).path.runs()
    assert int(wrong.kept.sum()) > int(right.kept.sum())


@pytest.mark.parametrize("mesh_name", ["icosphere", "cube"])
def test_rows_in_face_planes_by_cells_are_every_row_against_every_plane(meshes, mesh_name,
                                                                         monkeypatch):
    from ase_sph.domains.mesh import rows as mesh_module

    mesh = meshes[mesh_name]
    normal, offset = mesh._planes
    extent = float(np.max(mesh.bounds[1] - mesh.bounds[0]))
    tol = 1e-12 * extent
    rng = np.random.default_rng(5)
    monkeypatch.setattr(mesh_module, "_PLANE_PAIRS", 0)
    for unit in (np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0])):
        parallel = np.flatnonzero(np.abs(normal @ unit) <= 1e-12)
        bases = rng.random((4000, 3)) * 2.0 - 1.0
        # Rows on, near and just beyond the bound of a face plane.
        p = parallel[0]
        bases[::3] -= (bases[::3] @ normal[p] - offset[p])[:, None] * normal[p]
        bases[1::3] += ((rng.integers(-40, 40, bases[1::3].shape[0]) * 2.2e-16 + 1.0) * tol
                        - (bases[1::3] @ normal[p] - offset[p]))[:, None] * normal[p]
        expected = mesh_module._lying(bases, normal, offset, parallel, tol)
        found = mesh._in_face_planes(bases, unit)
        assert expected.any()
        assert np.array_equal(found, expected)


class _BadSure(_WideCores):
    """A cored domain whose ``sure`` is not one bool a stretch."""

    def __init__(self, mesh, spoil):
        super().__init__(mesh)
        self.spoil = spoil

    def intervals_and_cores(self, origins, direction, pad=0.0):
        result, cores, sure = self.mesh.intervals_and_cores(origins, direction, pad)
        return result, cores, self.spoil(sure)


@pytest.mark.parametrize("spoil", [lambda s: s[:-1], lambda s: s.astype(np.int8),
                                   lambda s: s[:, None]])
def test_a_bad_sure_is_named(meshes, spoil):
    from ase_sph.errors import DomainError

    mesh = meshes["icosphere"]
    atoms = _net("fcc", mesh)
    origin = np.asarray(plan_fill(mesh, atoms).setup.origin)
    with pytest.raises(DomainError, match=r"_BadSure.intervals_and_cores\(\) returned sure as"):
        paths.make_path(atoms, _BadSure(mesh, spoil), origin, *mesh.bounds, eps=DEFAULT_TOL)
