import math

import numpy as np
import pytest
from ase.build import bulk
from scipy.spatial import cKDTree

from ase_sph import InputError, NetError, net, neighbour_shells
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph import EmptyDomainError, MemoryLimitError, fill
from ase_sph.generate.collect import filtered_points as _filtered_points
from ase_sph.generate.origin import default_origin
from ase_sph.lattice.basis import basis_fractions


@pytest.mark.parametrize("name, per_cell", [("fcc", 4), ("hcp", 4), ("cubic", 1), ("bcc", 2)])
@pytest.mark.parametrize("multiples", [(1, 1, 1), (3, 2, 5)])
def test_commensurate_box_is_tiled_exactly(name, per_cell, multiples):
    atoms = net(name, spacing=1e-3)
    sides = np.asarray(multiples) * atoms.cell.lengths()
    lo = np.array([0.1, -0.2, 0.3])
    ps = fill(Box(lo, lo + sides), atoms, density=7850.0)
    assert len(ps) == per_cell * int(np.prod(multiples))
    # n * V_p == V: nominal and consistent masses agree.
    assert ps.consistent_mass == pytest.approx(ps.nominal_mass, rel=1e-12)
    assert abs(ps.relative_mass_difference) < 1e-12
    # Half a layer spacing inside every face: the gaps at both ends match.
    gap_lo = ps.positions.min(axis=0) - lo
    gap_hi = lo + sides - ps.positions.max(axis=0)
    np.testing.assert_allclose(gap_lo, gap_hi, rtol=1e-9)


def test_fcc_layers_sit_half_a_layer_inside():
    # fcc layers along x are a/2 apart: the outer ones sit a/4 from the faces.
    atoms = net("fcc", spacing=1.0)
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [2 * a] * 3), atoms, density=1.0)
    np.testing.assert_allclose(ps.positions.min(axis=0), [a / 4] * 3)


def test_masses_both_kept_whichever_is_used():
    atoms = net("fcc", spacing=1.0)
    domain = Sphere([0, 0, 0], 3.3)
    consistent = fill(domain, atoms, density=2.0)
    nominal = fill(domain, atoms, density=2.0, mass="nominal")
    assert consistent.masses[0] == consistent.consistent_mass
    assert nominal.masses[0] == nominal.nominal_mass
    assert consistent.consistent_mass == nominal.consistent_mass
    assert consistent.nominal_mass == pytest.approx(2.0 / math.sqrt(2))
    assert consistent.total_mass == pytest.approx(2.0 * domain.volume, rel=1e-12)
    np.testing.assert_allclose(nominal.volumes, nominal.masses / nominal.density)


@pytest.mark.parametrize(
    "atoms, factor",
    [
        (net("fcc", spacing=1.0), 1.0),
        (net("hcp", spacing=1.0), 1.0),
        (net("cubic", spacing=1.0), 1.5),
        (net("bcc", spacing=1.0), 1.2),
        (bulk("Si", "diamond", a=5.43), 1.2),
    ],
)
def test_default_smoothing_length(atoms, factor):
    nn = neighbour_shells(atoms, n_shells=1).nn_distance
    ps = fill(Sphere([0, 0, 0], 4 * nn), atoms, density=1.0)
    assert ps.h[0] == pytest.approx(factor * nn)
    np.testing.assert_allclose(ps.support_radius(), 2.0 * ps.h)
    np.testing.assert_allclose(ps.support_radius("quintic_spline"), 3.0 * ps.h)


def test_h_factor_and_explicit_h():
    atoms = net("cubic", spacing=2.0)
    box = Box([0, 0, 0], [10, 10, 10])
    assert fill(box, atoms, density=1.0, h_factor=1.25).h[0] == pytest.approx(2.5)
    assert fill(box, atoms, density=1.0, h=0.7, h_factor=1.25).h[0] == 0.7


def test_arrays_are_read_only():
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("fcc", spacing=1.0), density=1.0)
    for name in ("positions", "masses", "h", "density", "volumes"):
        with pytest.raises(ValueError):
            getattr(ps, name)[0] = 1.0


def test_origin_shifts_the_lattice():
    atoms = net("cubic", spacing=1.0)
    ps = fill(Box([0, 0, 0], [2, 2, 2]), atoms, density=1.0, origin=[0, 0, 0])
    # Closed box, lattice through its corners: 3 layers each way, not 2.
    assert len(ps) == 27
    assert ps.consistent_mass == pytest.approx(8 / 27)
    assert ps.nominal_mass == 1.0


def test_sphere_gets_a_particle_at_its_centre():
    atoms = net("fcc", spacing=1.0)
    ps = fill(Sphere([0.3, 0.2, 0.1], 2.5), atoms, density=1.0)
    assert np.isclose(np.linalg.norm(ps.positions - [0.3, 0.2, 0.1], axis=1), 0).sum() == 1
    # The fcc site symmetry survives: the count is the ball's shell sum.
    table = neighbour_shells(atoms, r_max=2.5)
    assert len(ps) == 1 + table.count_within_radius(2.5)


@pytest.mark.parametrize("name", ["fcc", "hcp", "cubic", "bcc"])
def test_fast_box_path_equals_the_general_filter(name):
    # Two constructions of the same set: exact per-axis ranges and filtering.
    atoms = net(name, spacing=0.9)
    box = Box([0.05, -1.0, 0.3], [4.1, 2.7, 5.0])
    ps = fill(box, atoms, density=1.0)
    origin = default_origin(box, atoms)
    general = _filtered_points(np.asarray(atoms.cell[:]), basis_fractions(atoms), origin, box, box.lo, box.hi)
    assert len(general.positions) == len(ps)
    order_a, order_b = np.lexsort(ps.positions.T), np.lexsort(general.positions.T)
    np.testing.assert_allclose(ps.positions[order_a], general.positions[order_b], atol=1e-12)
    # Both paths give every point the same integer key.
    np.testing.assert_array_equal(ps.columns["cell_index"][order_a], general.cell_index[order_b])
    np.testing.assert_array_equal(ps.columns["site"][order_a], general.site[order_b])


def test_rotated_user_net_fills_a_box():
    atoms = net("fcc", spacing=1.0)
    atoms.rotate(30, "z", rotate_cell=True)
    box = Box([0, 0, 0], [6, 6, 6])
    ps = fill(box, atoms, density=1.0)
    assert box.contains(ps.positions).all()
    distances, _ = cKDTree(ps.positions).query(ps.positions, k=2)
    assert distances[:, 1].min() == pytest.approx(1.0)
    assert ps.lattice == "fcc"  # rotated, still fcc
    atoms.positions[0] += 0.01
    assert fill(box, atoms, density=1.0).lattice == "custom"


def test_user_domain():
    class Shell:
        """A spherical shell between two radii: a user's shape."""

        volume = 4 / 3 * math.pi * (4.0**3 - 2.0**3)
        bounds = (np.full(3, -4.0), np.full(3, 4.0))

        def contains(self, points):
            r = np.linalg.norm(points, axis=1)
            return (r >= 2.0) & (r <= 4.0)

    ps = fill(Shell(), net("fcc", spacing=0.5), density=3.0)
    r = np.linalg.norm(ps.positions, axis=1)
    assert (r >= 2.0).all() and (r <= 4.0).all()
    assert len(ps) * ps.consistent_mass == pytest.approx(3.0 * Shell.volume, rel=1e-12)


def test_periodic_box():
    atoms = net("fcc", spacing=1.0)
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [3 * a, 2 * a, 2 * a]), atoms, density=1.0, periodic=True)
    assert ps.periodic and len(ps) == 48
    np.testing.assert_allclose(np.diag(ps.cell), [3 * a, 2 * a, 2 * a])


def test_periodic_needs_a_commensurate_box():
    with pytest.raises(InputError, match="whole lattice vectors"):
        fill(Box([0, 0, 0], [3, 3, 3]), net("fcc", spacing=1.0), density=1.0, periodic=True)
    with pytest.raises(InputError, match="periodic=True needs an axis-aligned box"):
        fill(Sphere([0, 0, 0], 3), net("fcc", spacing=1.0), density=1.0, periodic=True)


def test_empty_domain_names_size_and_spacing():
    with pytest.raises(EmptyDomainError, match=r"size 0.1 x 0.1 x 0.1\).*spacing 1;"):
        fill(Box([0.2, 0.2, 0.2], [0.3, 0.3, 0.3]), net("cubic", spacing=1.0), density=1.0)


def test_memory_limit_is_checked_before_allocating():
    with pytest.raises(MemoryLimitError, match=r"about 1e\+12 particles \(3.45e\+04 GiB.*max_particles=50000000"):
        fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=1e-4), density=1.0)
    ps = fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.1), density=1.0, max_particles=1000)
    assert len(ps) == 1000
    with pytest.raises(MemoryLimitError):
        fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.1), density=1.0, max_particles=999)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"density": 0.0}, "density must be a positive"),
        ({"density": float("nan")}, "density must be a positive"),
        ({"density": -7850.0}, "density must be a positive"),
        ({"density": 1.0, "mass": "average"}, "mass must be one of 'consistent', 'nominal'"),
        ({"density": 1.0, "h": 0.0}, "h must be a positive"),
        ({"density": 1.0, "h_factor": float("inf")}, "h_factor must be a positive"),
        ({"density": 1.0, "origin": [0, 0]}, "origin must be three finite"),
        ({"density": 1.0, "max_particles": 0}, "max_particles must be"),
    ],
)
def test_bad_fill_arguments_are_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        fill(Box([0, 0, 0], [3, 3, 3]), net("fcc", spacing=1.0), **kwargs)


def test_bad_net_and_domain():
    with pytest.raises(NetError):
        fill(Box([0, 0, 0], [3, 3, 3]), "fcc", density=1.0)
    with pytest.raises(InputError, match="lacks"):
        fill([0, 0, 0, 1, 1, 1], net("fcc", spacing=1.0), density=1.0)


def test_cylinder_along_any_axis():
    cyl = Cylinder([1, 2, 3], [1, 1, 1], 2.0, 6.0)
    ps = fill(cyl, net("hcp", spacing=0.5), density=1.0)
    assert cyl.contains(ps.positions).all()
    assert len(ps) * ps.consistent_mass == pytest.approx(cyl.volume, rel=1e-12)
