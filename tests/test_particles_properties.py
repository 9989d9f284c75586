"""Property-based tests of fill() over random domains, nets, spacings and densities."""

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from ase_sph import net
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph.sph.neighbours import neighbour_statistics
from ase_sph import fill
from ase_sph.generate.origin import default_origin
from brute import lattice_candidates

NAMES = st.sampled_from(["fcc", "hcp", "cubic", "bcc"])
SPACING = st.floats(1e-4, 1e3)
DENSITY = st.floats(1e-3, 1e5)
SETTINGS = settings()


@st.composite
def domains(draw, spacing):
    kind = draw(st.sampled_from(["box", "sphere", "cylinder"]))
    centre = np.array(draw(st.lists(st.floats(-10, 10), min_size=3, max_size=3))) * spacing
    if kind == "box":
        sides = np.array(draw(st.lists(st.floats(1.5, 8), min_size=3, max_size=3))) * spacing
        return Box(centre, centre + sides)
    radius = draw(st.floats(1.5, 5)) * spacing
    if kind == "sphere":
        return Sphere(centre, radius)
    axis = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
    assume(np.linalg.norm(axis) > 0.1)
    return Cylinder(centre, axis, radius, draw(st.floats(2, 8)) * spacing)


def _to_boundary(domain, points):
    """Distance from each point to the domain's boundary, computed here."""
    if isinstance(domain, Box):
        return np.minimum(points - domain.lo, domain.hi - points).min(axis=1)
    offset = points - domain.center
    if isinstance(domain, Sphere):
        return domain.radius - np.linalg.norm(offset, axis=1)
    along = offset @ domain.axis
    radial = np.sqrt(np.maximum((offset**2).sum(axis=1) - along**2, 0))
    return np.minimum(domain.length / 2 - np.abs(along), domain.radius - radial)


@SETTINGS
@given(data=st.data(), name=NAMES, spacing=SPACING, density=DENSITY)
def test_fill_invariants(data, name, spacing, density):
    domain = data.draw(domains(spacing))
    atoms = net(name, spacing=spacing)
    ps = fill(domain, atoms, density=density)
    # Every particle inside its domain, by the boundary rule: on the boundary
    # means within tol * spacing (1e-6) of it.
    assert (domain.signed_distance(ps.positions) <= 1e-6 * spacing).all()
    assert domain.contains(ps.positions[domain.signed_distance(ps.positions) < -1e-9]).all()
    # Mass is conserved exactly by the consistent mass.
    assert math.isclose(len(ps) * ps.consistent_mass, density * domain.volume, rel_tol=1e-12)
    assert math.isclose(ps.total_mass, density * domain.volume, rel_tol=1e-9)
    # No two particles closer than the net's spacing, and some pair at it.
    if len(ps) >= 2:
        distances, _ = cKDTree(ps.positions).query(ps.positions, k=2)
        assert math.isclose(distances[:, 1].min(), spacing, rel_tol=1e-9)
    # Interior particles have the infinite net's count.
    stats = neighbour_statistics(ps)
    deep = _to_boundary(domain, ps.positions) > float(ps.support_radius()[0]) * (1 + 1e-6)
    assert (stats.counts[deep] == stats.expected).all()
    assert stats.max <= stats.expected


@SETTINGS
@given(name=NAMES, spacing=SPACING, density=DENSITY,
       multiples=st.lists(st.integers(1, 4), min_size=3, max_size=3),
       corner=st.lists(st.floats(-100, 100), min_size=3, max_size=3))
def test_commensurate_boxes_give_nominal_equal_consistent(name, spacing, density, multiples, corner):
    atoms = net(name, spacing=spacing)
    lo = np.array(corner) * spacing
    box = Box(lo, lo + np.array(multiples) * atoms.cell.lengths())
    ps = fill(box, atoms, density=density)
    assert len(ps) == len(atoms) * int(np.prod(multiples))
    assert math.isclose(ps.consistent_mass, ps.nominal_mass, rel_tol=1e-9)


def _translated(domain, t):
    """The same shape moved by t, built again from its description."""
    from ase_sph.domains import from_spec

    spec = domain.spec()
    for key in ("lo", "hi", "center"):
        if key in spec:
            spec[key] = (np.asarray(spec[key]) + t).tolist()
    return from_spec(spec)


@SETTINGS
@given(data=st.data(), name=NAMES, spacing=SPACING, density=DENSITY,
       shift=st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3),
       explicit=st.booleans())
def test_counts_are_invariant_under_translation(data, name, spacing, density, shift, explicit):
    domain = data.draw(domains(spacing))
    atoms = net(name, spacing=spacing)
    t = np.asarray(shift) * spacing
    moved = _translated(domain, t)
    origin = None
    if explicit:
        delta = np.array(data.draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3))) * spacing
        origin = domain.bounds[0] + delta
    # A lattice point at exactly the boundary rule's reach (tol * spacing) from
    # the boundary is decided by rounding, and rounding moves with the domain:
    # no threshold is invariant there, so such draws (an origin offset of
    # exactly 1e-6 spacing, say) are left out.
    placed = default_origin(domain, atoms) if origin is None else origin
    reach = np.asarray(domain.signed_distance(lattice_candidates(domain, atoms, placed)[1]))
    rounding = 1e-9 * spacing + 1e-15 * float(np.abs(t).max())
    assume(not (np.abs(reach - 1e-6 * spacing) <= rounding).any())
    a = fill(domain, atoms, density=density, origin=origin)
    b = fill(moved, atoms, density=density, origin=None if origin is None else origin + t)
    # The same lattice points, wherever the domain sits.
    assert len(a) == len(b)
    np.testing.assert_array_equal(a.columns["site"], b.columns["site"])
    np.testing.assert_allclose(b.positions - t, a.positions, rtol=0, atol=1e-8 * spacing
                               + 4e-16 * float(np.abs(t).max()))
    for ps, shape in ((a, domain), (b, moved)):
        assert math.isclose(len(ps) * ps.consistent_mass, density * shape.volume, rel_tol=1e-12)
        assert (shape.signed_distance(ps.positions) <= 1e-6 * spacing).all()
        if len(ps) >= 2:
            distances, _ = cKDTree(ps.positions).query(ps.positions, k=2)
            assert distances[:, 1].min() >= spacing * (1 - 1e-9)
