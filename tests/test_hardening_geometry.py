"""Issue 24, second hardening round: the geometry causes (CSG rows and volumes, mesh walls).

Every expected value here is derived independently of the code under test:
lattice points filtered coordinate by coordinate, volumes by a second
construction or on a grid, shell volumes from the formula of a ball.
"""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest

import ase_sph
from ase_sph import Box, Rectangle, Union
from brute import lattice_candidates, named_nets

# The grid is not the subject here (see conftest.small_mesh_grid).
pytestmark = pytest.mark.usefixtures("small_mesh_grid")


# --- cause 8: Box - Box with the lattice on a face of the subtrahend -----------


def _box_minus_box_by_coordinates(a_lo, a_hi, b_lo, b_hi, atoms, origin, eps, dim=3):
    """Lattice points of box a less box b, closed as a solid is, by coordinates.

    The difference is the closure of a's interior less closed b: a point of
    closed a is left out where every point of a's interior near it lies in
    closed b. Near a point, a's interior and b are boxes, so this holds axis
    by axis: along an axis where the point is inside a, b must hold a whole
    step either way (b_lo < x < b_hi); on a's low face, a step up
    (b_lo <= x < b_hi); on its high face, a step down (b_lo < x <= b_hi).
    So a face the two boxes share holds no point of the difference (it was
    kept: 1,007 particles for a unit cube less its half, 726 right), while
    the rim where b opens a pocket in a's face does.
    """
    _, points = lattice_candidates(Box(a_lo, a_hi) if dim == 3 else Rectangle(a_lo[:2], a_hi[:2]),
                                   atoms, origin)
    a_lo, a_hi, b_lo, b_hi = (np.asarray(v, float)[:dim] for v in (a_lo, a_hi, b_lo, b_hi))
    xy = points[:, :dim]
    in_a = ((xy >= a_lo - eps) & (xy <= a_hi + eps)).all(axis=1)
    if dim == 2:
        in_a &= np.abs(points[:, 2]) <= eps
    on_lo, on_hi = np.abs(xy - a_lo) <= eps, np.abs(xy - a_hi) <= eps
    above_lo, below_hi = xy - b_lo > eps, b_hi - xy > eps
    step_up = (xy >= b_lo - eps) & below_hi
    step_down = above_lo & (xy <= b_hi + eps)
    held = np.where(on_lo, step_up, np.where(on_hi, step_down, above_lo & below_hi))
    return points[in_a & ~held.all(axis=1)]


# Subtrahends whose faces lie on lattice planes of a net at the origins below:
# through the base, poking out of a face, flush with a face and at a corner.
BOX_PAIRS = [
    ([4, 3, 5], [1, -1, 1], [3, 2, 6]),
    ([4, 4, 4], [1, 1, 1], [3, 3, 3]),
    ([5, 5, 5], [0, 0, 0], [2, 2, 2]),
    ([3, 3, 3], [0, 1, 1], [3, 2, 2]),
    ([4, 4, 4], [1.3, 0.7, 2.1], [2.9, 3.3, 5]),
]
# On a corner, on an edge, on faces of the base; origins, not the boxes, move.
ORIGINS = [[0, 0, 0], [0, 1.7, 2.3], [4, 0, 1.1], [0, 0, 2.5]]


@pytest.mark.parametrize("net_name", ["fcc", "hcp", "cubic", "bcc", "rotated-fcc"])
def test_box_minus_box_fills_the_lattice_points_by_coordinates(net_name):
    """Issue 24, cause 8: fill(Box - Box) is the brute-force filter at origins on faces."""
    atoms = named_nets()[net_name]()
    eps = 1e-6 * 1.0  # the default tol times the spacing, 1
    for (a_hi, b_lo, b_hi), origin in itertools.product(BOX_PAIRS, ORIGINS):
        domain = Box([0, 0, 0], a_hi) - Box(b_lo, b_hi)
        ps = ase_sph.fill(domain, atoms, density=1.0, origin=origin)
        want = _box_minus_box_by_coordinates([0, 0, 0], a_hi, b_lo, b_hi, atoms,
                                             np.asarray(origin, float), eps)
        assert len(ps) == len(want), (a_hi, b_lo, b_hi, origin)
        got = ps.positions[np.lexsort(ps.positions.T[::-1])]
        np.testing.assert_allclose(got, want[np.lexsort(want.T[::-1])], rtol=0, atol=1e-9)


def test_rectangle_minus_rectangle_fills_the_lattice_points_by_coordinates():
    """Cause 8 in the plane: a 2D difference whose subtrahend's edges hold lattice rows."""
    for name in ("square", "hexagonal", "triangular"):
        atoms = ase_sph.net(name, spacing=1.0)
        for origin in ([0, 0, 0], [4, 0, 0], [0, 3, 0]):
            domain = Rectangle([0, 0], [4, 3]) - Rectangle([1, -1], [3, 2])
            ps = ase_sph.fill(domain, atoms, density=1.0, origin=origin)
            want = _box_minus_box_by_coordinates([0, 0, 0], [4, 3, 0], [1, -1, 0], [3, 2, 0],
                                                 atoms, np.asarray(origin, float), 1e-6, dim=2)
            assert len(ps) == len(want), (name, origin)


@pytest.mark.parametrize("net_name", ["cubic", "fcc", "bcc", "hcp"])
def test_a_box_less_its_flush_half_holds_the_other_half_only(net_name):
    """The second audit: 1,007 particles (281 on the faces of the half taken away, up to
    0.5 from the body) for 726 on the cubic net, origin on the faces; by coordinates."""
    net = ase_sph.net(net_name, spacing=0.1)
    ps = ase_sph.fill(Box([0, 0, 0], [1, 1, 1]) - Box([0, 0, 0], [0.5, 1, 1]), net,
                      density=1.0, origin=[0, 0, 0])
    _, points = lattice_candidates(Box([0, 0, 0], [1, 1, 1]), net, np.zeros(3))
    eps = 1e-7
    want = ((points >= [0.5 - eps, -eps, -eps]) & (points <= 1 + eps)).all(axis=1).sum()
    assert len(ps) == want
    assert ps.positions[:, 0].min() >= 0.5 - eps


def test_a_pocket_and_a_flush_bore_leave_no_particle_over_their_opening():
    """The second audit: 9 particles floated over a pocket's opening, 26 stood inside a
    bore whose ends lie on the box's faces; the rim of each stays."""
    net = ase_sph.net("cubic", spacing=0.125)
    pocket = Box([0, 0, 0], [1, 1, 1]) - Box([0.25, 0.25, 0.5], [0.75, 0.75, 1])
    x = ase_sph.fill(pocket, net, density=1.0, origin=[0, 0, 0]).positions
    over = (x[:, 2] > 0.5 + 1e-9) & (np.abs(x[:, :2] - 0.5) < 0.25 - 1e-9).all(axis=1)
    assert not over.any()
    rim = ((np.abs(x[:, 2] - 1) < 1e-9) & (np.abs(np.abs(x[:, 0] - 0.5) - 0.25) < 1e-9)
           & (np.abs(x[:, 1] - 0.5) <= 0.25 + 1e-9))
    assert rim.sum() == 2 * 5  # x = 0.25 and 0.75, y = 0.25 ... 0.75
    bore = Box([0, 0, 0], [1, 1, 1]) - ase_sph.Cylinder([0.5, 0.5, 0.5], [0, 0, 1], 0.25, 1.0)
    x = ase_sph.fill(bore, net, density=1.0, origin=[0, 0, 0]).positions
    assert (np.hypot(x[:, 0] - 0.5, x[:, 1] - 0.5) >= 0.25 - 1e-9).all()
    # The bore's rim on each face: the lattice points at radius 0.25 exactly (4 a face).
    on_rim = np.abs(np.hypot(x[:, 0] - 0.5, x[:, 1] - 0.5) - 0.25) < 1e-9
    assert on_rim.sum() == 4 * 9  # every plane z = 0, 0.125, ..., 1


def test_a_difference_removes_the_interior_of_its_subtrahend_only():
    """The row in a subtrahend's face keeps its points; the row just inside loses them."""
    domain = Box([0, 0, 0], [4, 4, 4]) - Box([1, 1, 1], [3, 3, 3])
    origins = np.array([[1.0, 2.0, 0.0], [1.5, 2.0, 0.0]])
    row, t_lo, t_hi = domain.intervals(origins, np.array([0.0, 0.0, 1.0]), 2e-6)
    # Row 0 lies in the face x = 1: one stretch, the whole height.
    assert row.tolist() == [0, 1, 1]
    np.testing.assert_allclose([t_lo[0], t_hi[0]], [-2e-6, 4 + 2e-6], atol=1e-12)
    # Row 1 is cut at the faces z = 1 and z = 3, shrunk by the pad.
    np.testing.assert_allclose(t_hi[1], 1 + 2e-6, atol=1e-12)
    np.testing.assert_allclose(t_lo[2], 3 - 2e-6, atol=1e-12)


# --- cause 10: the exact volume of a union of boxes in polynomial time ---------


def _inclusion_exclusion(boxes):
    """Union volume of boxes (lo, hi) over every subset: the second construction, small n."""
    total = 0.0
    for size in range(1, len(boxes) + 1):
        for chosen in itertools.combinations(boxes, size):
            lo = np.max([b[0] for b in chosen], axis=0)
            hi = np.min([b[1] for b in chosen], axis=0)
            if (hi > lo).all():
                total += (-1) ** (size + 1) * float(np.prod(hi - lo))
    return total


def _random_boxes(rng, n, integer=False):
    lo = rng.integers(0, 16, (n, 3)) if integer else rng.uniform(0, 4, (n, 3))
    size = rng.integers(1, 8, (n, 3)) if integer else rng.uniform(0.3, 2.5, (n, 3))
    return [(np.asarray(a, float), np.asarray(a + s, float)) for a, s in zip(lo, size)]


def test_a_union_of_a_few_boxes_has_the_inclusion_exclusion_volume():
    rng = np.random.default_rng(24)
    for n in (2, 3, 5, 8):
        boxes = _random_boxes(rng, n)
        union = Union(*(Box(lo, hi) for lo, hi in boxes))
        assert union.volume == pytest.approx(_inclusion_exclusion(boxes), rel=1e-12)
        assert union.volume_rel_error == 0.0


@pytest.mark.parametrize("n", [24, 60])
def test_a_union_of_many_integer_boxes_is_fast_and_counts_its_unit_cells(n):
    """Issue 24, cause 10: 24 boxes took about 5 minutes (every subset); now well under 1 s."""
    boxes = _random_boxes(np.random.default_rng(n), n, integer=True)
    # Integer corners: the union is a set of unit cells, counted on a grid.
    grid = np.zeros((24, 24, 24), dtype=bool)
    for lo, hi in boxes:
        grid[int(lo[0]):int(hi[0]), int(lo[1]):int(hi[1]), int(lo[2]):int(hi[2])] = True
    union = Union(*(Box(lo, hi) for lo, hi in boxes))
    start = time.perf_counter()
    volume = union.volume
    assert time.perf_counter() - start < 1.0
    assert volume == float(grid.sum())


def test_a_staircase_of_boxes_has_its_triangular_number_of_unit_cells():
    """Step j of 200 boxes [0, j + 1] x [0, n - j] x [0, 1]: area n (n + 1) / 2."""
    n = 200
    union = Union(*(Box([0, 0, 0], [j + 1, n - j, 1]) for j in range(n)))
    start = time.perf_counter()
    assert union.volume == pytest.approx(n * (n + 1) / 2, rel=1e-12)
    assert time.perf_counter() - start < 1.0


def test_a_union_of_rectangles_has_its_area():
    """Two dimensions: the x-y area of rectangles, checked against inclusion and exclusion."""
    rng = np.random.default_rng(5)
    corners = rng.uniform(0, 3, (6, 2))
    sizes = rng.uniform(0.5, 2.0, (6, 2))
    union = Union(*(Rectangle(c, c + s) for c, s in zip(corners, sizes)))
    boxes = [(np.append(c, 0.0)[:2], (c + s)[:2]) for c, s in zip(corners, sizes)]
    assert union.volume == pytest.approx(_inclusion_exclusion(boxes), rel=1e-12)


def test_a_union_of_boxes_too_fine_for_its_grid_is_refused_before_allocating(monkeypatch):
    from ase_sph.domains import csg

    monkeypatch.setattr(csg, "UNION_GRID_CELLS", 50)
    boxes = _random_boxes(np.random.default_rng(1), 12)
    with pytest.raises(ase_sph.MemoryLimitError, match="union of 12 boxes needs"):
        Union(*(Box(lo, hi) for lo, hi in boxes)).volume


def test_a_union_counted_a_slab_at_a_time_has_the_same_volume(monkeypatch):
    """A grid held a few slabs at a time (a small cap) gives the volume the unit cells do."""
    from ase_sph.domains import csg

    boxes = _random_boxes(np.random.default_rng(7), 30, integer=True)
    grid = np.zeros((24, 24, 24), dtype=bool)
    for lo, hi in boxes:
        grid[int(lo[0]):int(hi[0]), int(lo[1]):int(hi[1]), int(lo[2]):int(hi[2])] = True
    monkeypatch.setattr(csg, "UNION_GRID_CELLS", 3 * 24 * 24)
    assert Union(*(Box(lo, hi) for lo, hi in boxes)).volume == float(grid.sum())


# --- cause 6: walls around a mesh thicker than its distance band ---------------


@pytest.fixture(scope="module")
def icosphere():
    """An r = 1 icosphere (trimesh) and the Mesh of it: band 2% of its extent, 0.04."""
    trimesh = pytest.importorskip("trimesh")
    pytest.importorskip("igl")
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    return sphere, ase_sph.Mesh(np.asarray(sphere.vertices), np.asarray(sphere.faces))


def _steiner_shell(polyhedron, t):
    """Volume within ``t`` of a convex polyhedron, outside it: A t + M t^2 + 4 pi t^3 / 3.

    ``M`` is half the sum over edges of length times the angle between the
    two faces' normals (Steiner's formula).
    """
    v = np.asarray(polyhedron.vertices)
    edges = np.asarray(polyhedron.face_adjacency_edges)
    lengths = np.linalg.norm(v[edges[:, 0]] - v[edges[:, 1]], axis=1)
    m = 0.5 * float((lengths * np.asarray(polyhedron.face_adjacency_angles)).sum())
    return float(polyhedron.area) * t + m * t * t + 4.0 / 3.0 * math.pi * t**3


@pytest.mark.parametrize("net_name", ["fcc", "bcc"])
def test_walls_around_a_mesh_are_as_thick_as_asked_beyond_its_band(icosphere, net_name):
    """Issue 24, cause 6: 0.3 thick walls around an r = 1 mesh sphere (band 0.04) went
    out to r = 2.2 (the bounding box); now to 1.3, with the shell's count of points."""
    sphere, mesh = icosphere
    assert mesh.band < 0.3
    atoms = ase_sph.net(net_name, spacing=0.1)
    wall = ase_sph.walls(mesh, atoms, density=1.0, thickness=0.3, normals=False)
    radius = np.linalg.norm(wall.positions, axis=1)
    # The polyhedron lies in the unit ball: no wall point is beyond 1 + 0.3.
    assert radius.max() <= 1.3 + 1e-6
    # ... nor inside the polyhedron's inscribed ball (its faces' nearest points).
    face_centres = np.asarray(sphere.triangles_center)
    inradius = float(np.min(np.abs(np.einsum("ij,ij->i", face_centres,
                                             np.asarray(sphere.face_normals)))))
    assert radius.min() >= inradius - 1e-9
    expected = _steiner_shell(sphere, 0.3) / ase_sph.volume_per_particle(atoms)
    assert len(wall) == pytest.approx(expected, rel=0.015)


def test_walls_beyond_the_band_of_a_combination_with_a_mesh_are_refused(icosphere):
    """A union with a mesh offsets the mesh's clipped distance: refused, naming both."""
    _, mesh = icosphere
    domain = mesh | ase_sph.Sphere([3.0, 0.0, 0.0], 0.5)
    with pytest.raises(ase_sph.DomainError, match=r"thickness 0\.3 .* beyond 0\.04"):
        ase_sph.walls(domain, ase_sph.net("fcc", spacing=0.1), density=1.0, thickness=0.3)
    # Within the band the union's walls are made.
    wall = ase_sph.walls(domain, ase_sph.net("fcc", spacing=0.05), density=1.0,
                         thickness=0.03, normals=False)
    assert len(wall) > 0


# --- a user's intervals() that leaves rows holding points empty ----------------


class _UserRowBall:
    """A user's ball with intervals(): exact chords, or with every other row dropped."""

    def __init__(self, radius, skip_odd_rows):
        self.r, self.skip = float(radius), skip_odd_rows

    volume = property(lambda self: 4.0 / 3.0 * math.pi * self.r**3)
    bounds = property(lambda self: (np.full(3, -self.r), np.full(3, self.r)))

    def contains(self, points):
        return (np.asarray(points) ** 2).sum(axis=1) <= self.r**2

    def intervals(self, origins, direction, pad=0.0):
        # |o + t d|^2 = (r + pad)^2, solved for t.
        a = float(direction @ direction)
        b = origins @ direction
        c = (origins**2).sum(axis=1) - (self.r + pad) ** 2
        disc = b * b - a * c
        rows = np.flatnonzero(disc >= 0)
        if self.skip:
            rows = rows[rows % 2 == 0]
        root = np.sqrt(disc[rows])
        return rows, (-b[rows] - root) / a, (-b[rows] + root) / a


def test_a_user_intervals_that_skips_rows_is_refused_by_name():
    atoms = ase_sph.net("fcc", spacing=0.2)
    with pytest.raises(ase_sph.DomainError, match=r"_UserRowBall\.intervals\(\) gives no stretch"):
        ase_sph.fill(_UserRowBall(1.0, skip_odd_rows=True), atoms, density=1.0)


def test_a_user_intervals_that_is_right_fills_the_lattice_points_of_its_ball():
    atoms = ase_sph.net("fcc", spacing=0.2)
    ps = ase_sph.fill(_UserRowBall(1.0, skip_odd_rows=False), atoms, density=1.0,
                      origin=[0.01, 0.02, 0.03])
    _, points = lattice_candidates(ase_sph.Sphere([0, 0, 0], 1.0), atoms,
                                   np.array([0.01, 0.02, 0.03]))
    assert len(ps) == int(((points**2).sum(axis=1) <= 1.0).sum())
