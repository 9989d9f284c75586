"""CSG domains: the domain contract for each operator, volumes exact or within their error."""

import math

import numpy as np
import pytest

import ase_sph
from ase_sph.domains import (Box, CSGOperators, Cylinder, Difference, DistanceDomain, Intersection, RowDomain,
                             Sphere, Union, describe, difference, from_spec, intersection, union)
from ase_sph.errors import DomainError
from test_domains_contract import DomainContract, UserBall, combination_boundary, combined_distance

# Meshes here are not about the grid (see conftest.small_mesh_grid).
pytestmark = pytest.mark.usefixtures("small_mesh_grid")


# --- independent references of the parts ------------------------------------------


def _box_reference(lo, hi, points):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    outside = np.linalg.norm(points - np.clip(points, lo, hi), axis=1)
    depth = np.minimum(points - lo, hi - points).min(axis=1)
    return np.where(outside > 0, outside, -depth)


def _sphere_reference(center, radius, points):
    return np.linalg.norm(points - np.asarray(center, float), axis=1) - radius


def _part_reference(part, points):
    kind, values = part
    return _box_reference(*values, points) if kind == "box" else _sphere_reference(*values, points)


def _build_part(part):
    kind, values = part
    return Box(*values) if kind == "box" else Sphere(*values)


def _surface(part, rng, n=240):
    """Points on a part's surface with their outward normals."""
    kind, values = part
    if kind == "sphere":
        c, r = np.asarray(values[0], float), float(values[1])
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        return c + r * u, u
    lo, hi = (np.asarray(v, float) for v in values)
    points, normals = [], []
    for k in range(3):
        for face, sign in ((lo[k], -1.0), (hi[k], 1.0)):
            p = rng.uniform(lo, hi, size=(n // 6, 3))
            p[:, k] = face
            normal = np.zeros((n // 6, 3))
            normal[:, k] = sign
            points.append(p)
            normals.append(normal)
    return np.vstack(points), np.vstack(normals)


OPERATIONS = {"union": Union, "intersection": Intersection, "difference": Difference}


def _reference(op, parts, points):
    return combined_distance(op, [_part_reference(p, points) for p in parts])


class CSGContract(DomainContract):
    op = ""

    @classmethod
    def build(cls, params):
        return OPERATIONS[cls.op](*(_build_part(p) for p in params["parts"]))

    @classmethod
    def reference_distance(cls, params, points):
        return _reference(cls.op, params["parts"], points)

    @classmethod
    def boundary(cls, params):
        parts = params["parts"]
        size = max(float(np.max(_build_part(p).bounds[1] - _build_part(p).bounds[0]))
                   for p in parts)
        return combination_boundary(cls.op, parts, _surface, _part_reference, size,
                                    np.random.default_rng(43))

    @classmethod
    def distance_cases(cls, params):
        return np.array(params["hand"][0], float), np.array(params["hand"][1], float)


BOX = ("box", ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]))
CAP = ("sphere", ([1.0, 0.5, 0.5], 0.4))
HOLE = ("sphere", ([0.5, 0.5, 0.5], 0.25))
FAR = ("sphere", ([3.0, 0.5, 0.5], 0.5))
SLAB = ("box", ([0.5, -0.5, 0.25], [2.0, 0.5, 0.75]))


class TestUnionContract(CSGContract):
    op = "union"
    cases = {
        "box-and-sphere": dict(parts=[BOX, CAP], hand=(
            [[-0.25, 0.5, 0.5], [1.6, 0.5, 0.5], [0.5, 0.5, 0.5]], [0.25, 0.2, -0.5])),
        "disjoint": dict(parts=[BOX, FAR], hand=(
            [[-0.5, 0.5, 0.5], [3.0, 0.5, 0.5], [1.5, 0.5, 0.5]], [0.5, -0.5, 0.5])),
        "three-parts": dict(parts=[BOX, CAP, SLAB], hand=(
            [[-0.25, 0.5, 0.5], [2.25, 0.0, 0.5]], [0.25, 0.25])),
    }


class TestIntersectionContract(CSGContract):
    op = "intersection"
    cases = {
        "box-and-sphere": dict(parts=[BOX, CAP], hand=(
            [[0.9, 0.5, 0.5], [0.5, 0.5, 0.5]], [-0.1, 0.1])),
        "box-and-box": dict(parts=[BOX, SLAB], hand=(
            [[0.75, 0.25, 0.5], [0.75, 0.25, 1.0]], [-0.25, 0.25])),
    }


class TestDifferenceContract(CSGContract):
    op = "difference"
    cases = {
        "box-minus-cap": dict(parts=[BOX, CAP], hand=(
            [[0.5, 0.5, 0.5], [1.2, 0.5, 0.5], [0.25, 0.5, 0.5]], [-0.1, 0.2, -0.25])),
        "box-minus-inner-hole": dict(parts=[BOX, HOLE], hand=(
            [[0.5, 0.5, 0.5], [0.5, 0.5, 0.85], [0.5, 0.5, 1.25]], [0.25, -0.1, 0.25])),
        "box-minus-two": dict(parts=[BOX, HOLE, SLAB], hand=(
            [[0.5, 0.5, 0.5], [0.25, 0.75, 0.1]], [0.25, -0.1])),
    }


# --- volumes ---------------------------------------------------------------------


def _lens(r1, r2, d):
    """Volume of the intersection of two balls (closed form)."""
    return math.pi * (r1 + r2 - d) ** 2 * (d * d + 2 * d * r2 - 3 * r2 * r2 + 2 * d * r1
                                           + 6 * r1 * r2 - 3 * r1 * r1) / (12 * d)


def test_exact_volumes_where_they_follow():
    box, far, hole = Box([0, 0, 0], [1, 1, 1]), Sphere([3, 0.5, 0.5], 0.5), Sphere([0.5] * 3, 0.25)
    assert union(box, far).volume == box.volume + far.volume
    assert union(box, far).volume_rel_error == 0
    assert difference(box, hole).volume == box.volume - hole.volume
    assert difference(box, hole).volume_rel_error == 0
    assert intersection(box, hole).volume == hole.volume
    slab = Box([0.5, -0.5, 0.25], [2.0, 0.5, 0.75])
    assert intersection(box, slab).volume == pytest.approx(0.5 * 0.5 * 0.5, rel=1e-15)
    assert union(box, slab).volume == pytest.approx(1.0 + 0.75 - 0.125, rel=1e-15)
    assert difference(box, slab).volume == pytest.approx(1.0 - 0.125, rel=1e-15)
    assert difference(box, slab).volume_rel_error == 0.0


class _ConvexUserBall(UserBall):
    """A user's ball that says it is convex (ConvexityDomain)."""

    convex = True


def test_a_domain_that_says_it_is_convex_holds_a_part_exactly():
    # Combinations ask the part's ``convex``, not its class.
    hole = Box([-0.2, -0.2, -0.2], [0.2, 0.2, 0.2])
    said, unsaid = _ConvexUserBall([0, 0, 0], 1.0), UserBall([0, 0, 0], 1.0)
    assert difference(said, hole).volume == said.volume - hole.volume
    assert difference(said, hole).volume_rel_error == 0.0
    assert difference(unsaid, hole).volume_rel_error > 0.0
    # An intersection of convex parts is convex; a union is not taken to be.
    ball = Sphere([0, 0, 0], 1.0)
    assert intersection(ball, Box([-0.5, -0.5, -0.5], [2, 2, 2])).convex
    assert not union(ball, Box([0.5, 0.5, 0.5], [2, 2, 2])).convex
    assert not intersection(ball, union(ball, Box([0.5, 0.5, 0.5], [2, 2, 2]))).convex


@pytest.mark.parametrize("d", [0.3, 0.7, 1.0])
def test_estimated_volume_within_its_error(d):
    a, b = Sphere([0, 0, 0], 0.6), Sphere([d, 0, 0], 0.5)
    lens = _lens(0.6, 0.5, d)
    for domain, exact in ((intersection(a, b), lens), (union(a, b), a.volume + b.volume - lens),
                          (difference(a, b), a.volume - lens)):
        assert domain.volume_rel_error > 0
        assert abs(domain.volume - exact) <= 4 * domain.volume_rel_error * domain.volume, (
            f"{domain!r}: {domain.volume} vs {exact} +- {domain.volume_rel_error}")
        assert domain.volume_rel_error < 0.01


def test_mass_is_density_times_volume_for_every_operator():
    net = ase_sph.net("fcc", spacing=0.05)
    box, cap = Box([0, 0, 0], [1, 1, 1]), Sphere([1, 0.5, 0.5], 0.4)
    for domain in (union(box, cap), intersection(box, cap), difference(box, cap),
                   difference(box, Sphere([0.5] * 3, 0.25))):
        ps = ase_sph.fill(domain, net, density=3.0)
        np.testing.assert_allclose(np.sum(ps.masses), 3.0 * domain.volume, rtol=1e-12)
        # The fill keeps what contains keeps (the boundary rule aside).
        assert np.asarray(domain.contains(ps.positions)).mean() > 0.99


def test_row_fill_matches_filtered_fill():
    # The user's ball has no intervals: the union falls back to filtering.
    box, ball = Box([0, 0, 0], [1, 1, 1]), Sphere([1, 0.5, 0.5], 0.4)
    user = UserBall([1, 0.5, 0.5], 0.4)
    fast, slow = union(box, ball), union(box, user)
    assert isinstance(fast, RowDomain) and not isinstance(slow, RowDomain)
    assert isinstance(fast, DistanceDomain) and not isinstance(slow, DistanceDomain)
    net = ase_sph.net("fcc", spacing=0.05)
    origin = [0.0123, -0.0456, 0.0789]
    a = ase_sph.fill(fast, net, density=1.0, origin=origin)
    b = ase_sph.fill(slow, net, density=1.0, origin=origin)
    assert len(a.positions) == len(b.positions)
    np.testing.assert_allclose(np.sort(a.positions, axis=0), np.sort(b.positions, axis=0),
                               rtol=0, atol=1e-12)
    assert describe(slow) is None and describe(fast)["kind"] == "union"


def test_operators_functions_and_nesting():
    box, ball, cyl = Box([0, 0, 0], [1, 1, 1]), Sphere([1, 0.5, 0.5], 0.4), \
        Cylinder([0.5, 0.5, 0.5], [0, 0, 1], 0.2, 2.0)
    u = union(box, ball)
    assert isinstance(u | cyl, Union) and len((u | cyl).parts) == 3  # flattened
    assert isinstance(u & cyl, Intersection) and isinstance(u - cyl, Difference)
    assert isinstance(cyl | u, Union)  # a shape on the left: the combination's __ror__
    assert isinstance(cyl - u, Difference) and isinstance(cyl & u, Intersection)
    assert isinstance(intersection(box, ball), Intersection)
    assert isinstance(difference(box, ball, cyl), Difference)
    spec = describe(u - cyl)
    again = from_spec(spec)
    assert repr(again) == repr(u - cyl) and again.volume == (u - cyl).volume
    with pytest.raises(DomainError, match="empty"):
        Intersection(box, Sphere([5, 5, 5], 0.5))
    with pytest.raises(DomainError, match="at least 2"):
        Union(box)
    with pytest.raises(DomainError, match="part 1"):
        Union(box, object())
    with pytest.raises(DomainError):
        from_spec({"kind": "union", "domains": "box"})


@pytest.mark.skipif(not issubclass(Box, CSGOperators),
                    reason="shapes.py does not yet inherit CSGOperators")
def test_operators_on_shapes():
    box, ball = Box([0, 0, 0], [1, 1, 1]), Sphere([1, 0.5, 0.5], 0.4)
    assert isinstance(box | ball, Union) and isinstance(box & ball, Intersection)
    assert isinstance(box - ball, Difference)
    assert (box - ball).volume == difference(box, ball).volume


def test_mesh_in_a_combination():
    from conftest import optional

    trimesh = optional("trimesh")
    optional("igl")
    from ase_sph.domains import Mesh

    sphere = trimesh.creation.icosphere(subdivisions=3)
    mesh = Mesh(sphere.vertices, sphere.faces)
    cut = mesh - Box([0.0, -2.0, -2.0], [2.0, 2.0, 2.0])
    ps = ase_sph.fill(cut, ase_sph.net("fcc", spacing=0.1), density=1.0)
    assert (ps.positions[:, 0] <= 1e-6).all()
    assert abs(cut.volume - mesh.volume / 2) <= 4 * cut.volume_rel_error * cut.volume + 1e-3
