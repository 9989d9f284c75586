"""Point groups of filled sets (issue 16), each against an independent count.

The reference counts try candidate operations built here by hand (the 48
signed permutation matrices of the cube, the 24 operations of 6/mmm about
z) on the positions by brute force: every particle against every particle,
no grid, no tree, no spglib.
"""

import itertools
import json
import math

import numpy as np
from scipy.spatial import cKDTree
import pytest
from ase import Atoms

from ase_sph import InputError, concat, fill, net, particles_from_atoms
from ase_sph.cli import main
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph.sph import pointgroup as pg
from ase_sph.sph.pointgroup import PointGroupReport, expected_point_group, point_group

A = math.sqrt(2.0)  # side of the fcc cube at spacing 1


# --- independent references ----------------------------------------------------------


def signed_permutations() -> np.ndarray:
    """The 48 operations of m-3m in a cubic frame."""
    out = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1.0, -1.0), repeat=3):
            matrix = np.zeros((3, 3))
            matrix[range(3), perm] = signs
            out.append(matrix)
    return np.array(out)


def hexagonal_operations() -> np.ndarray:
    """The 24 operations of 6/mmm with the six-fold axis along z."""
    out = []
    for k in range(6):
        t = k * math.pi / 3
        out.append([[math.cos(t), -math.sin(t), 0], [math.sin(t), math.cos(t), 0], [0, 0, 1]])
        t = k * math.pi / 6  # two-fold axes in the plane, every 30 degrees
        axis = np.array([math.cos(t), math.sin(t), 0.0])
        out.append(2 * np.outer(axis, axis) - np.eye(3))
    proper = np.array(out)
    return np.concatenate([proper, -proper])


def brute_failures(ps, candidates, center, tol=1e-6) -> np.ndarray:
    """Particles that fail to map, per candidate: all pairs, by hand."""
    u = np.asarray(ps.positions) - center
    masses = np.asarray(ps.masses)
    types = ps.columns.get("type")
    out = []
    for matrix in candidates:
        images = u @ matrix.T
        distance = np.linalg.norm(images[:, None, :] - u[None, :, :], axis=-1)
        nearest = distance.argmin(axis=1)
        ok = distance[np.arange(len(u)), nearest] <= tol * ps.spacing
        ok &= masses[nearest] == masses
        if types is not None:
            ok &= types[nearest] == types
        out.append(int((~ok).sum()))
    return np.array(out)


def index_of(matrices, candidates) -> list[int]:
    """Where each matrix sits among the candidates."""
    found = []
    for matrix in matrices:
        hits = [k for k, c in enumerate(candidates) if np.allclose(matrix, c, atol=1e-9)]
        assert len(hits) == 1, matrix
        found.append(hits[0])
    return found


def check_against_brute_force(report: PointGroupReport, ps, candidates) -> np.ndarray:
    """The report's kept and lost operations and failure counts are the brute force's."""
    failures = brute_failures(ps, candidates, report.center)
    assert report.order + len(report.lost_labels) == len(candidates)
    assert sorted(index_of(report.operations, candidates)) == sorted(
        np.flatnonzero(failures == 0).tolist())
    lost = index_of(report.lost_operations, candidates)
    np.testing.assert_array_equal(report.failures, failures[lost])
    assert report.order == int((failures == 0).sum())
    return failures


def fcc_ball(**options):
    return fill(Sphere([0, 0, 0], 3.0), net("fcc", spacing=1.0), density=1.0, **options)


# --- sets --------------------------------------------------------------------------------


def test_fcc_ball_centred_on_a_site_keeps_m3m():
    ps = fcc_ball()
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order, report.net_symbol) == ("m-3m", 48, "m-3m")
    assert report.lost_labels == () and report.failures.shape == (0,)
    np.testing.assert_array_equal(report.center, [0, 0, 0])
    assert report.labels[0] == "1" and report.n == len(ps)


def test_fcc_ball_a_quarter_spacing_off_its_site_keeps_4mm_about_x():
    # The lattice seen from the centre is L + v, v = (1/4, 0, 0): an operation
    # survives when R v - v is a lattice vector, here only when R v = v.
    ps = fcc_ball(origin=[0.25, 0.0, 0.0])
    report = point_group(ps)
    failures = check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("4mm", 8)
    np.testing.assert_allclose(report.operations @ [1.0, 0, 0],
                               np.tile([1.0, 0, 0], (8, 1)), atol=1e-12)
    assert "4+ [1 0 0]" in report.labels and "m [1 0 0]" in report.lost_labels
    assert (failures[failures > 0] == len(ps)).all()  # no particle maps under a lost one


def test_cubic_cylinder_along_z_keeps_4_over_mmm():
    ps = fill(Cylinder([0, 0, 0], [0, 0, 1], 3.0, 5.0), net("cubic", spacing=1.0), density=1.0)
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("4/mmm", 16)
    assert "4+ [0 0 1]" in report.labels and "4+ [1 0 0]" in report.lost_labels


def test_hcp_ball_on_a_site_keeps_the_site_symmetry_6m2():
    hcp = net("hcp", spacing=1.0)
    ps = fill(Sphere([0, 0, 0], 3.0), hcp, density=1.0)
    report = point_group(ps)
    check_against_brute_force(report, ps, hexagonal_operations())
    assert (report.symbol, report.order, report.net_symbol) == ("-6m2", 12, "6/mmm")
    assert "m [0 0 1]" in report.labels and "-1" in report.lost_labels
    # The domain allows all of 6/mmm; the site does not.
    expected = expected_point_group(Sphere([0, 0, 0], 3.0), hcp)
    assert (expected.symbol, expected.order) == ("6/mmm", 24)


def test_fcc_cube_with_a_site_at_its_centre_keeps_m3m():
    box = Box([0, 0, 0], [3 * A] * 3)
    ps = fill(box, net("fcc", spacing=1.0), density=1.0, origin=[1.5 * A] * 3)
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("m-3m", 48)
    np.testing.assert_allclose(report.center, [1.5 * A] * 3)


def test_fcc_cube_by_default_placement_is_centred_on_a_tetrahedral_hole():
    # The default origin puts the layers half a layer inside the faces: the
    # box centre is then (a/4, a/4, a/4) off a site, where fcc has -43m.
    ps = fill(Box([0, 0, 0], [3 * A] * 3), net("fcc", spacing=1.0), density=1.0)
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("-43m", 24)
    assert "-1" in report.lost_labels


def test_fcc_box_with_unequal_sides_keeps_mmm():
    sides = np.array([3, 4, 5]) * A
    ps = fill(Box([0, 0, 0], sides), net("fcc", spacing=1.0), density=1.0, origin=sides / 2)
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("mmm", 8)


def test_a_type_column_breaks_symmetry():
    ps = fcc_ball()
    half = ps.with_columns(type=(ps.positions[:, 0] > 0.1).astype(np.int32))
    report = point_group(half)
    check_against_brute_force(report, half, signed_permutations())
    assert (report.symbol, report.order) == ("4mm", 8)  # the operations that keep +x


def test_masses_break_symmetry():
    ps = fcc_ball()
    masses = np.where(ps.positions[:, 2] > 0.1, 2.0, 1.0) * ps.masses
    heavy = ps.with_columns(masses=masses, volume=masses / ps.density)
    report = point_group(heavy)
    check_against_brute_force(report, heavy, signed_permutations())
    assert (report.symbol, report.order) == ("4mm", 8)
    assert "4+ [0 0 1]" in report.labels


def test_one_odd_particle_leaves_the_operations_that_fix_it():
    ps = fcc_ball()
    odd = np.flatnonzero(np.all(np.isclose(ps.positions, [A / 2, A / 2, 0]), axis=1))
    assert odd.size == 1
    types = np.zeros(len(ps), np.int32)
    types[odd] = 1
    marked = ps.with_columns(type=types)
    report = point_group(marked)
    failures = check_against_brute_force(report, marked, signed_permutations())
    assert (report.symbol, report.order) == ("mm2", 4)  # the stabiliser of [110]
    assert set(failures[failures > 0].tolist()) == {2}  # the odd one and the one it lands on


def test_42m_and_4m2_are_told_apart_by_the_cube_edges():
    # sign(z (x^2 - y^2)): -4 along z, mirrors normal to x and y, two-folds along [110].
    ps = fill(Sphere([0, 0, 0], 3.0), net("cubic", spacing=1.0), density=1.0)
    x, y, z = ps.positions.T
    mirrors = ps.with_columns(type=(z * (x * x - y * y) > 0.01).astype(np.int32))
    report = point_group(mirrors)
    check_against_brute_force(report, mirrors, signed_permutations())
    assert (report.symbol, report.order) == ("-4m2", 8)
    assert "m [1 0 0]" in report.labels and "2 [1 1 0]" in report.labels
    # xyz > 0 away from the z = 0 layers: two-folds along x and y, mirrors normal to [110].
    edges = ps.with_columns(type=((x * y * z > 0) & (np.abs(z) > 1.5)).astype(np.int32))
    report = point_group(edges)
    check_against_brute_force(report, edges, signed_permutations())
    assert (report.symbol, report.order) == ("-42m", 8)
    assert "2 [1 0 0]" in report.labels and "m [1 1 0]" in report.labels


def test_an_fcc_block_off_its_tetrahedral_centre_keeps_42m():
    ps = fill(Box([0, 0, 0], [3 * A, 3 * A, 4 * A]), net("fcc", spacing=1.0), density=1.0)
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("-42m", 8)


def test_two_balls_far_apart_share_one_net_and_their_centre_of_mass():
    # Sparse in its bounding box: the grid gives way to the tree.
    left = fill(Sphere([-20 * A, 0, 0], 2.0), net("fcc", spacing=1.0), density=1.0)
    right = fill(Sphere([20 * A, 0, 0], 2.0), net("fcc", spacing=1.0), density=1.0)
    both = concat(left, right)
    report = point_group(both)
    np.testing.assert_allclose(report.center, [0, 0, 0], atol=1e-12)
    check_against_brute_force(report, both, signed_permutations())
    assert (report.symbol, report.order) == ("4/mmm", 16)


def test_domain_without_a_centre_uses_the_centre_of_mass():
    class Slab:
        dim = 3
        volume = 6.0 ** 3
        bounds = (np.array([-3.0] * 3), np.array([3.0] * 3))

        def contains(self, points):
            return (np.abs(np.asarray(points)) <= 3.0).all(axis=1)

    ps = fill(Slab(), net("cubic", spacing=1.0), density=1.0, origin=[0.5, 0.5, 0.5])
    report = point_group(ps)
    np.testing.assert_allclose(report.center, ps.positions.mean(axis=0))
    assert report.order == 48


def test_centre_given_by_the_caller():
    ps = fcc_ball()
    report = point_group(ps, center=[A / 2, 0, 0])  # an octahedral hole: the ball is off it
    check_against_brute_force(report, ps, signed_permutations())
    assert report.order < 48


# --- the two matchers ---------------------------------------------------------------------


def test_grid_and_tree_agree(monkeypatch):
    ps = fill(Sphere([0.3, -0.2, 0.1], 5.0), net("bcc", spacing=1.0), density=1.0,
              origin=[0.1, 0.05, 0.0])
    ps = ps.with_columns(type=(ps.positions[:, 1] > 0.5).astype(np.int32))
    grid = point_group(ps)
    monkeypatch.setattr(pg, "_matcher", lambda points, eps, spacing: pg._TreeMatcher(points, eps))
    tree = point_group(ps)
    assert (grid.symbol, grid.order) == (tree.symbol, tree.order)
    np.testing.assert_array_equal(grid.failures, tree.failures)


def test_chunks_and_threads_do_not_change_the_answer(monkeypatch):
    ps = fcc_ball(origin=[0.1, 0.0, 0.0])
    ps = ps.with_columns(type=(ps.positions[:, 2] > 0.5).astype(np.int32))
    whole = point_group(ps)
    monkeypatch.setattr(pg, "_CHUNK", 37)
    monkeypatch.setattr(pg, "_THREADS", 1)
    chunked = point_group(ps)
    assert (chunked.symbol, chunked.order) == (whole.symbol, whole.order)
    np.testing.assert_array_equal(chunked.failures, whole.failures)
    check_against_brute_force(chunked, ps, signed_permutations())


def test_images_on_cell_faces_are_looked_up_in_the_tree(monkeypatch):
    # Cells of half the spacing and no shift: every particle of a cubic net
    # at spacing 1 lies on cell faces, so nearly every lookup is in doubt.
    monkeypatch.setattr(pg, "_CELL", 0.5)
    monkeypatch.setattr(pg, "_GRID_SHIFT", np.zeros(3))
    ps = fill(Sphere([0, 0, 0], 4.0), net("cubic", spacing=1.0), density=1.0,
              origin=[0.0, 0.0, 0.5])
    points = np.ascontiguousarray(ps.positions.T)
    matcher = pg._matcher(points, 1e-6, 1.0)
    assert isinstance(matcher, pg._GridMatcher)
    swap = np.array([[0.0, 1, 0], [1, 0, 0], [0, 0, 1]])
    # Images a hair off the particles, on either side of the faces they sit on.
    jitter = np.random.default_rng(1).uniform(-1e-8, 1e-8, size=points.shape)
    partners = matcher.partners(swap @ points + jitter)
    assert matcher._tree is not None
    np.testing.assert_array_equal(partners, matcher._tree.partners(swap @ points + jitter))
    assert (partners >= 0).all()
    report = point_group(ps)
    check_against_brute_force(report, ps, signed_permutations())
    assert (report.symbol, report.order) == ("4/mmm", 16)


def test_near_coincident_particles_are_not_shared_with_the_inverse():
    # Two particles 4e-7 apart, astride a cell face: in two cells, yet not one-to-one.
    face = (1.0 - pg._GRID_SHIFT[0]) * pg._CELL
    points = np.array([[-2.0, 0.0, 0.0], [face - 2e-7, 0.0, 0.0], [face + 2e-7, 0.0, 0.0]])
    matcher = pg._GridMatcher(np.ascontiguousarray(points.T), 1e-6, 1.0)
    assert not matcher.injective
    assert pg._GridMatcher(np.ascontiguousarray(points[:2].T), 1e-6, 1.0).injective


def test_a_large_ball_goes_through_the_grid():
    radius = (1e5 / math.sqrt(2) / (4 / 3 * math.pi)) ** (1 / 3)
    ps = fill(Sphere([0, 0, 0], radius), net("fcc", spacing=1.0), density=1.0)
    points = np.ascontiguousarray(ps.positions.T)
    assert isinstance(pg._matcher(points, 1e-6, 1.0), pg._GridMatcher)
    assert point_group(ps).order == 48


# --- what a domain allows ---------------------------------------------------------------------


@pytest.mark.parametrize("domain, name, symbol, order, method", [
    (Sphere([1, 2, 3], 4.0), "fcc", "m-3m", 48, "sphere"),
    (Sphere([0, 0, 0], 4.0), "hcp", "6/mmm", 24, "sphere"),
    (Cylinder([0, 0, 0], [0, 0, 1], 3.0, 5.0), "cubic", "4/mmm", 16, "cylinder"),
    (Cylinder([0, 0, 0], [1, 1, 1], 3.0, 5.0), "fcc", "-3m", 12, "cylinder"),
    (Cylinder([0, 0, 0], [1, 2, 3], 3.0, 5.0), "fcc", "-1", 2, "cylinder"),
    (Cylinder([0, 0, 0], [0, 0, 1], 3.0, 5.0), "hcp", "6/mmm", 24, "cylinder"),
    (Box([0, 0, 0], [2, 2, 2]), "fcc", "m-3m", 48, "box"),
    (Box([0, 0, 0], [2, 2, 3]), "fcc", "4/mmm", 16, "box"),
    (Box([0, 0, 0], [2, 3, 4]), "bcc", "mmm", 8, "box"),
    (Box([0, 0, 0], [2, 3, 4]), "hcp", "mmm", 8, "box"),
])
def test_expected_point_group_of_the_shapes(domain, name, symbol, order, method):
    report = expected_point_group(domain, net(name, spacing=1.0))
    assert (report.symbol, report.order, report.method) == (symbol, order, method)
    assert report.failures is None and report.n is None


def test_expected_point_group_matches_brute_force_on_the_corners():
    box = Box([0, 0, 0], [2, 2, 3])
    corners = np.array(list(itertools.product((-1, 1), (-1, 1), (-1.5, 1.5))))
    kept = [m for m in signed_permutations()
            if all(np.isclose(corners, c @ m.T).all(axis=1).any() for c in corners)]
    report = expected_point_group(box, net("cubic", spacing=1.0))
    assert sorted(index_of(report.operations, signed_permutations())) == sorted(
        index_of(kept, signed_permutations()))


def test_expected_point_group_about_another_centre():
    report = expected_point_group(Sphere([0, 0, 1], 3.0), net("fcc", spacing=1.0),
                                  center=[0, 0, 0])
    assert (report.symbol, report.order) == ("4mm", 8)


def test_expected_point_group_of_a_shape_that_only_has_contains():
    class Spheroid:
        """x^2 + y^2 + (z / 2)^2 <= 1: round about z, stretched along it."""

        dim = 3
        volume = 4.0 / 3.0 * math.pi * 2.0
        bounds = (np.array([-1.0, -1.0, -2.0]), np.array([1.0, 1.0, 2.0]))

        def contains(self, points):
            p = np.asarray(points)
            return p[:, 0] ** 2 + p[:, 1] ** 2 + (p[:, 2] / 2) ** 2 <= 1.0

    report = expected_point_group(Spheroid(), net("cubic", spacing=1.0))
    assert (report.symbol, report.order, report.method) == ("4/mmm", 16, "sampled")
    np.testing.assert_array_equal(report.center, [0, 0, 0])


def test_a_user_shape_that_describes_itself_as_a_cylinder_is_tested_exactly():
    class Tube:
        dim = 3
        volume = math.pi * 9.0 * 5.0
        bounds = (np.array([-3.0, -3.0, -2.5]), np.array([3.0, 3.0, 2.5]))

        def contains(self, points):
            return Cylinder([0, 0, 0], [0, 0, 1], 3.0, 5.0).contains(points)

        def spec(self):
            return {"kind": "cylinder", "center": [0, 0, 0], "axis": [0, 0, 2],
                    "radius": 3.0, "length": 5.0}

    report = expected_point_group(Tube(), net("cubic", spacing=1.0))
    assert (report.symbol, report.order, report.method) == ("4/mmm", 16, "cylinder")


def test_filled_sets_keep_a_subgroup_of_what_their_domain_allows():
    for domain in (Sphere([0, 0, 0], 3.0), Cylinder([0, 0, 0], [0, 0, 1], 3.0, 5.0)):
        ps = fill(domain, net("fcc", spacing=1.0), density=1.0)
        found, allowed = point_group(ps), expected_point_group(domain, net("fcc", spacing=1.0))
        assert (found.symbol, found.order) == (allowed.symbol, allowed.order)


# --- the report and bad input --------------------------------------------------------------


def test_report_reads_and_serialises():
    report = point_group(fcc_ball(origin=[0.25, 0, 0]))
    assert repr(report).startswith("PointGroupReport('4mm', order=8, of the net's 'm-3m' (48)")
    text = str(report)
    assert text.startswith("point group 4mm (order 8) of ") and "lost 40" in text
    data = json.loads(json.dumps(report.as_dict()))
    assert data["symbol"] == "4mm" and len(data["kept"]) == 8 and len(data["lost"]) == 40
    assert data["lost"][0]["failures"] == report.failures[0]
    with pytest.raises(ValueError):
        report.operations[0, 0, 0] = 2.0  # read-only


def test_a_cluster_without_a_net_is_refused():
    cluster = particles_from_atoms(Atoms("X4", positions=np.eye(4, 3)), density=1.0, volume=1.0)
    with pytest.raises(InputError, match="carries no net"):
        point_group(cluster)


def test_a_periodic_set_is_refused():
    box = Box([0, 0, 0], [2 * A] * 3)
    ps = fill(box, net("fcc", spacing=1.0), density=1.0, periodic=True)
    with pytest.raises(InputError, match="periodic"):
        point_group(ps)


@pytest.mark.parametrize("options, fragment", [
    ({"tol": 0.0}, "tol must be a positive"),
    ({"tol": 0.5}, "tol must be below 0.01"),
    ({"center": [0, 0]}, "center must be three finite numbers"),
    ({"center": [0, 0, float("nan")]}, "center must be three finite numbers"),
    ({"symprec": -1.0}, "symprec"),
])
def test_bad_options_name_the_value(options, fragment):
    with pytest.raises(InputError, match=fragment):
        point_group(fcc_ball(), **options)


def test_not_a_set_is_refused():
    with pytest.raises(InputError, match="takes a ParticleSet"):
        point_group(net("fcc", spacing=1.0))


def test_expected_point_group_bad_samples():
    with pytest.raises(InputError, match="samples"):
        expected_point_group(Sphere([0, 0, 0], 1.0), net("fcc", spacing=1.0), samples=0)


# --- the command line ---------------------------------------------------------------------------


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_point_group_of_a_set_file(capsys, tmp_path):
    path = tmp_path / "ball.extxyz"
    fill(Sphere([0, 0, 0], 3.0), net("hcp", spacing=1.0), density=1.0).write(path)
    code, out, err = run(capsys, "symmetry", str(path), "--expected")
    assert code == 0 and err == ""
    assert out.startswith("point group -6m2 (order 12) of 159 particles about [0, 0, 0]")
    assert "expected from the domain 6/mmm (order 24, sphere test)" in out
    code, out, _ = run(capsys, "symmetry", str(path), "--json", "--expected")
    data = json.loads(out)
    assert data["point_group"]["order"] == 12 and data["expected"]["order"] == 24


def test_cli_space_group_of_a_net_still_works(capsys):
    code, out, _ = run(capsys, "symmetry", "--lattice", "fcc", "--spacing", "1")
    assert code == 0 and out.startswith("Fm-3m (No. 225)")


@pytest.mark.parametrize("argv, fragment", [
    (["symmetry", "--expected"], "--expected needs a SET_FILE"),
    (["symmetry", "SET", "--lattice", "fcc"], "drop --lattice"),
    (["symmetry", "SET", "--tol", "0.5"], "tol must be below 0.01"),
    (["symmetry", "CLUSTER"], "carries no net"),
    (["symmetry", "CLUSTER", "--expected"], "carries no net"),
    (["symmetry", "/no/such/set.extxyz"], "no such file"),
])
def test_cli_bad_input_is_one_line_and_exit_2(capsys, tmp_path, argv, fragment):
    ball = tmp_path / "ball.extxyz"
    fill(Sphere([0, 0, 0], 2.0), net("fcc", spacing=1.0), density=1.0).write(ball)
    cluster = tmp_path / "cluster.extxyz"
    particles_from_atoms(Atoms("X4", positions=np.eye(4, 3)), density=1.0,
                         volume=1.0).write(cluster)
    argv = [{"SET": str(ball), "CLUSTER": str(cluster)}.get(word, word) for word in argv]
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("ase-sph: error: ") and fragment in err


# --- not built yet ------------------------------------------------------------------------------


def test_fcc_oriented_111_in_a_cylinder_along_z_keeps_minus_3m():
    """fcc turned so that [111] is along z, in a cylinder along z: -3m (12), counted by hand."""
    from ase_sph import Cylinder
    from ase_sph.lattice.orientation import orient

    turned = orient(net("fcc", spacing=1.0), z=(1, 1, 1))
    ps = fill(Cylinder([0, 0, 0], [0, 0, 1], 3.0, 4.0), turned, density=1.0)
    report = point_group(ps)
    assert (report.symbol, report.order) == ("-3m", 12)
    # Independently: the 12 operations of -3m about z (3-fold about z, 2-fold axes and
    # mirrors normal to the plane, the inversion), tried particle against particle.
    rotations = []
    for k in range(3):
        c, s = np.cos(2 * np.pi * k / 3), np.sin(2 * np.pi * k / 3)
        rotations.append(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]))
    kept = 0
    for r in rotations:
        for extra in (np.eye(3), -np.eye(3), np.diag([1, -1, -1]), np.diag([-1, 1, 1]),
                      np.diag([-1, 1, -1]), np.diag([1, -1, 1])):
            moved = ps.positions @ (extra @ r).T
            d = cKDTree(ps.positions).query(moved)[0]
            kept += bool((d < 1e-6).all())
    assert kept == 12


# Two-dimensional sets (hexagonal and square discs): tests/test_two_dimensional.py.
