import math

import numpy as np
import pytest
from scipy.spatial.distance import cdist

from ase_sph import InputError, net, neighbour_shells
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph.sph.neighbours import neighbour_counts, neighbour_statistics
from ase_sph import fill


def _brute(positions, radius):
    d = cdist(positions, positions)
    return (d <= radius).sum(axis=1) - 1


@pytest.mark.parametrize("name", ["fcc", "hcp", "cubic", "bcc"])
def test_counts_match_all_pairs(name):
    ps = fill(Sphere([0, 0, 0], 4.0), net(name, spacing=1.0), density=1.0)
    # Radius between shells, so that rounding cannot matter.
    radius = 1.8
    np.testing.assert_array_equal(neighbour_counts(ps, radius=radius), _brute(ps.positions, radius))


def test_cubic_faces_edges_corners_by_hand():
    # A 4x4x4 block of the cubic net, radius c: interior particles have 6
    # neighbours; a face particle lacks the one outside (5), an edge particle
    # two (4), a corner particle three (3).
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=1.0), density=1.0)
    counts = neighbour_counts(ps, radius=1.0)
    outside = ((ps.positions < 1) | (ps.positions > 3)).sum(axis=1)
    np.testing.assert_array_equal(counts, 6 - outside)
    stats = neighbour_statistics(ps, radius=1.0)
    assert stats.expected == 6
    assert dict(zip(stats.values.tolist(), stats.frequencies.tolist())) == {3: 8, 4: 24, 5: 24, 6: 8}
    assert stats.interior_fraction == pytest.approx(8 / 64)
    assert stats.frontier_fraction == pytest.approx(56 / 64)


def test_strict_excludes_the_shell_on_the_cut():
    ps = fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=1.0), density=1.0)
    assert neighbour_counts(ps, radius=1.0, inclusive=False).max() == 0


@pytest.mark.parametrize("name", ["fcc", "hcp", "cubic", "bcc"])
def test_interior_particles_have_the_shell_table_count(name):
    atoms = net(name, spacing=1.0)
    domain = Cylinder([0, 0, 0], [1, 2, 2], 5.0, 12.0)
    ps = fill(domain, atoms, density=1.0)
    stats = neighbour_statistics(ps)
    support = float(ps.support_radius()[0])
    table = neighbour_shells(atoms, r_max=support)
    assert stats.expected == table.count_within_radius(support)
    offset = ps.positions - domain.center
    along = offset @ domain.axis
    radial = np.sqrt(np.maximum((offset**2).sum(axis=1) - along**2, 0))
    to_boundary = np.minimum(domain.length / 2 - np.abs(along), domain.radius - radial)
    deep = to_boundary > support * 1.001
    assert deep.sum() > 10
    assert (stats.counts[deep] == stats.expected).all()
    assert stats.max <= stats.expected


def test_periodic_set_has_no_frontier():
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [3 * a] * 3), net("fcc", spacing=1.0), density=1.0, periodic=True)
    stats = neighbour_statistics(ps)
    assert stats.min == stats.max == 54
    assert neighbour_statistics(ps, inclusive=False).expected == 42
    assert (neighbour_counts(ps, inclusive=False) == 42).all()


def test_statistics_render():
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0)
    stats = neighbour_statistics(ps)
    assert "infinite net: 122" in str(stats)
    assert stats.as_dict()["expected"] == 122


def test_bad_radius():
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0)
    with pytest.raises(InputError, match="radius"):
        neighbour_counts(ps, radius=0.0)
    with pytest.raises(InputError, match="tol"):
        neighbour_counts(ps, tol=-1.0)


def test_periodic_set_anywhere_in_space():
    # A periodic box away from the origin: its images must still be found.
    a = math.sqrt(2)
    lo = np.array([5.0, -7.0, 11.0])
    ps = fill(Box(lo, lo + 3 * a), net("fcc", spacing=1.0), density=1.0, periodic=True)
    assert (neighbour_counts(ps) == 54).all()
    from ase_sph.sph.sums import consistency

    np.testing.assert_allclose(consistency(ps).zeroth, consistency(net("fcc", spacing=1.0)).zeroth[0])


def test_neighbour_counts_refuses_the_tol_fill_refuses():
    # One bound for every tol: fill refused tol=0.5, neighbour_counts took it.
    from ase_sph import Box, fill, neighbour_counts, net

    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0)
    for call in (lambda: fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=1.0,
                              tol=0.5),
                 lambda: neighbour_counts(ps, tol=0.5)):
        with pytest.raises(InputError, match="tol must be below 0.01"):
            call()
    assert neighbour_counts(ps, tol=1e-3).shape == (len(ps),)
