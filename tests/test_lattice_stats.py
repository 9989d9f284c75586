"""Lattice-aware neighbour counts and kernel sums equal the k-d tree's, on every kind of fill."""

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from brute import named_nets, rotated_net

import ase_sph
from ase_sph import InputError, fill, particles_from_atoms
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph.sph.neighbours import lattice_for_set, neighbour_counts, neighbour_statistics, site_offsets
from ase_sph.sph.sums import consistency, summation_density


NETS = named_nets()
DOMAINS = {
    "box": lambda: Box([0.1, -0.3, 0.2], [5.1, 4.0, 4.3]),
    "sphere": lambda: Sphere([0.03, -0.02, 0.05], 4.1),
    "cylinder": lambda: Cylinder([0.3, 0.1, -0.2], [1, 2, 2], 2.6, 7.0),
    "cylinder-z": lambda: Cylinder([0.0, 0.0, 0.0], [0, 0, 1], 3.1, 5.0),
}


def _periodic(case):
    a = math.sqrt(2)
    if case == "fcc":
        return Box([5.0, -7.0, 11.0], [5 + 3 * a, -7 + 2 * a, 11 + 3 * a]), NETS["fcc"]()
    if case == "hcp":
        atoms = NETS["hcp"]()
        return Box([0, 0, 0], 2 * atoms.cell.lengths()), atoms
    if case == "cubic":
        return Box([0.5, 0.5, 0.5], [4.5, 3.5, 5.5]), NETS["cubic"]()
    # An oblique primitive cell: the row path, its upper faces cut.
    from ase.build import bulk

    return Box([0.1, 0.2, 0.3], [4.7, 2.5, 2.6]), bulk("Si", "diamond", a=2.3)


def _close(a, b, scale, rel=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert float(np.abs(a - b).max(initial=0.0)) <= rel * scale


def _assert_lattice_equals_tree(ps, *, kernels=("cubic_spline", "quintic_spline"), periodic=None):
    assert lattice_for_set(ps, 2.0, images=bool(ps.periodic))[0] is not None
    for kw in ({}, {"inclusive": False}, {"radius": 1.7}, {"kernel": "quintic_spline"}):
        np.testing.assert_array_equal(neighbour_counts(ps, method="lattice", **kw),
                                      neighbour_counts(ps, method="tree", **kw))
    for kernel in kernels:
        tree = summation_density(ps, kernel=kernel, periodic=periodic, method="tree")
        lattice = summation_density(ps, kernel=kernel, periodic=periodic, method="lattice")
        _close(lattice, tree, float(np.abs(tree).max()))
        a = consistency(ps, kernel=kernel, periodic=periodic, method="tree")
        b = consistency(ps, kernel=kernel, periodic=periodic, method="lattice")
        _close(b.zeroth, a.zeroth, float(np.abs(a.zeroth).max()))
        _close(b.first, a.first, float(np.abs(a.zeroth).max()) * float(ps.h[0]))
        _close(b.gradient, a.gradient, float(np.abs(a.gradient).max()))
        assert (a.h, a.kernel, a.source) == (b.h, b.kernel, b.source)


@pytest.mark.parametrize("net_name", list(NETS))
@pytest.mark.parametrize("domain_name", list(DOMAINS))
def test_lattice_equals_tree_on_finite_fills(domain_name, net_name):
    ps = fill(DOMAINS[domain_name](), NETS[net_name](), density=7.0,
              origin=None if net_name != "bcc" else [0.0123, -0.0456, 0.0789])
    _assert_lattice_equals_tree(ps)


@pytest.mark.parametrize("case", ["fcc", "hcp", "cubic", "diamond"])
def test_lattice_equals_tree_on_periodic_fills(case):
    box, atoms = _periodic(case)
    ps = fill(box, atoms, density=3.0, periodic=True)
    _assert_lattice_equals_tree(ps)
    # Without images the same set is a finite block: its faces are frontiers.
    _assert_lattice_equals_tree(ps, kernels=("cubic_spline",), periodic=False)


def test_periodic_set_smaller_than_the_support():
    # One conventional fcc cube per side: the support reaches many images of each particle.
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [a, a, a]), NETS["fcc"](), density=1.0, periodic=True,
              h_factor=1.5)
    _assert_lattice_equals_tree(ps)


def test_statistics_and_counts_default_to_the_lattice():
    ps = fill(Sphere([0, 0, 0], 5.0), NETS["fcc"](), density=1.0)
    stats = neighbour_statistics(ps)
    tree = neighbour_statistics(ps, method="tree")
    np.testing.assert_array_equal(stats.counts, tree.counts)
    assert stats.as_dict() == tree.as_dict()
    np.testing.assert_array_equal(neighbour_counts(ps), tree.counts)


def test_site_offsets_are_the_shell_table():
    atoms = NETS["hcp"]()
    table = ase_sph.neighbour_shells(atoms, r_max=2.5)
    for offsets in site_offsets(np.asarray(atoms.cell[:]),
                                atoms.get_scaled_positions(), 2.5 + 1e-9):
        assert len(offsets) == table.count_within_radius(2.5)
        np.testing.assert_allclose(offsets.distance, np.linalg.norm(offsets.separation, axis=1))


# --- sets the lattice cannot serve keep the tree ----------------------------------


def _not_lattice(ps, match):
    with pytest.raises(InputError, match=match):
        neighbour_counts(ps, method="lattice")
    with pytest.raises(InputError, match=match):
        summation_density(ps, method="lattice")
    # 'auto' falls back to the tree, and agrees with it.
    np.testing.assert_array_equal(neighbour_counts(ps), neighbour_counts(ps, method="tree"))
    np.testing.assert_array_equal(summation_density(ps), summation_density(ps, method="tree"))


def test_a_selection_keeps_the_tree():
    ps = fill(Sphere([0, 0, 0], 4.0), NETS["fcc"](), density=1.0)
    _not_lattice(ps[np.arange(len(ps)) % 3 != 0], "a selection")


def test_edited_positions_keep_the_tree():
    ps = fill(Sphere([0, 0, 0], 4.0), NETS["fcc"](), density=1.0)
    moved = np.array(ps.positions)
    moved[17] += 1e-7
    _not_lattice(ps.with_columns(positions=moved), "off its lattice point")


def test_a_shuffled_or_doubled_set():
    ps = fill(Sphere([0, 0, 0], 4.0), NETS["fcc"](), density=1.0)
    order = np.random.default_rng(1).permutation(len(ps))
    # A permutation of the fill is still the fill: the lattice serves it.
    shuffled = ps[order]
    np.testing.assert_array_equal(neighbour_counts(shuffled, method="lattice"),
                                  neighbour_counts(ps, method="lattice")[order])
    keys = np.array(ps.columns["cell_index"])
    keys[1] = keys[0]
    site = np.array(ps.columns["site"])
    site[1] = site[0]
    doubled = ps.with_columns(cell_index=keys, site=site, positions=np.array(ps.positions))
    with pytest.raises(InputError):
        neighbour_counts(doubled, method="lattice")


def test_clusters_and_user_domains_keep_the_tree():
    atoms = NETS["fcc"]().repeat(2)
    atoms.pbc = False
    _not_lattice(particles_from_atoms(atoms, density=1.0, volume=8.0), "net, domain or origin")
    _not_lattice(particles_from_atoms(NETS["fcc"]().repeat(2), density=1.0),
                 "net, domain or origin")

    class Ball:
        volume = 4 / 3 * math.pi * 27
        bounds = (np.full(3, -3.0), np.full(3, 3.0))

        def contains(self, points):
            return (np.asarray(points) ** 2).sum(axis=1) <= 9

    _not_lattice(fill(Ball(), NETS["fcc"](), density=1.0), "signed distance")


def test_uneven_h_keeps_the_tree():
    ps = fill(Sphere([0, 0, 0], 3.0), NETS["fcc"](), density=1.0)
    h = np.array(ps.h)
    h[0] *= 1.1
    _not_lattice(ps.with_columns(h=h), "differ")


def test_bad_method():
    ps = fill(Sphere([0, 0, 0], 3.0), NETS["fcc"](), density=1.0)
    with pytest.raises(InputError, match="method must be one of"):
        neighbour_counts(ps, method="fast")
    with pytest.raises(InputError, match="method must be one of"):
        consistency(ps, method=None)


# --- any domain, net, origin and h ---------------------------------------------


@st.composite
def fills(draw):
    name = draw(st.sampled_from(["fcc", "hcp", "cubic", "bcc", "rotated-fcc"]))
    spacing = draw(st.floats(1e-3, 1e2))
    atoms = rotated_net("fcc", spacing) if name == "rotated-fcc" else ase_sph.net(name, spacing=spacing)
    kind = draw(st.sampled_from(["box", "sphere", "cylinder", "periodic"]))
    centre = np.array(draw(st.lists(st.floats(-10, 10), min_size=3, max_size=3))) * spacing
    h_factor = draw(st.sampled_from([None, 1.3, 1.7]))
    periodic = False
    if kind == "periodic":
        assume(name != "rotated-fcc")
        multiples = np.array(draw(st.lists(st.integers(1, 3), min_size=3, max_size=3)))
        domain = Box(centre, centre + multiples * atoms.cell.lengths())
        periodic = True
    elif kind == "box":
        sides = np.array(draw(st.lists(st.floats(1.5, 6), min_size=3, max_size=3))) * spacing
        domain = Box(centre, centre + sides)
    elif kind == "sphere":
        domain = Sphere(centre, draw(st.floats(1.0, 4.5)) * spacing)
    else:
        axis = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
        assume(np.linalg.norm(axis) > 0.1)
        domain = Cylinder(centre, axis, draw(st.floats(1.0, 3.5)) * spacing,
                          draw(st.floats(1.5, 6)) * spacing)
    origin = None
    if not periodic and draw(st.booleans()):
        shift = np.array(draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3))) * spacing
        origin = np.asarray(domain.bounds[0]) + shift
    try:
        return fill(domain, atoms, density=draw(st.floats(1e-2, 1e4)), origin=origin,
                    periodic=periodic, h_factor=h_factor)
    except ase_sph.EmptyDomainError:
        assume(False)


@given(ps=fills())
def test_lattice_equals_tree_for_any_fill(ps):
    np.testing.assert_array_equal(neighbour_counts(ps, method="lattice"),
                                  neighbour_counts(ps, method="tree"))
    np.testing.assert_array_equal(neighbour_counts(ps, method="lattice", inclusive=False),
                                  neighbour_counts(ps, method="tree", inclusive=False))
    tree = summation_density(ps, method="tree")
    _close(summation_density(ps, method="lattice"), tree, float(np.abs(tree).max()))
    a, b = consistency(ps, method="tree"), consistency(ps, method="lattice")
    _close(b.zeroth, a.zeroth, float(np.abs(a.zeroth).max()))
    _close(b.gradient, a.gradient, float(np.abs(a.gradient).max()))


@pytest.mark.parametrize("seed", [175, 182, 185, 191, 7, 42])
def test_sites_a_rounding_error_off_a_cell_face(seed):
    # Random rotations of fcc leave some basis fractions at 1 - 1e-16 (found
    # by hypothesis: 24 of 200 such rotations once broke the lattice keys).
    from scipy.spatial.transform import Rotation

    from ase_sph.lattice.orientation import orient

    atoms = orient(ase_sph.net("fcc", spacing=88.76385180072107),
                   rotation=Rotation.random(random_state=seed).as_matrix())
    ps = fill(Box([0, 0, 0], [177.5277036] * 3), atoms, density=1.0)
    np.testing.assert_array_equal(neighbour_counts(ps, method="lattice"),
                                  neighbour_counts(ps, method="tree"))
