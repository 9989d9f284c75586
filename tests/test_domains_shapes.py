import math

import numpy as np
import pytest

from ase_sph import InputError
from ase_sph.domains import Box, Cylinder, Domain, Sphere, validate_domain


def test_volumes_are_exact():
    assert Box([0, 0, 0], [1, 2, 3]).volume == pytest.approx(6.0, rel=1e-15)
    assert Sphere([1, 2, 3], 2.0).volume == pytest.approx(32.0 / 3.0 * math.pi, rel=1e-15)
    assert Cylinder([0, 0, 0], [0, 0, 5], 2.0, 3.0).volume == pytest.approx(12 * math.pi)


@pytest.mark.parametrize(
    "domain",
    [
        Sphere([0.5, -1, 2], 1.5),
        Cylinder([0, 0, 0], [1, 2, 3], 0.7, 2.5),
        Cylinder([1, 1, 1], [0, 0, 1], 1.0, 4.0),
    ],
)
def test_volume_and_bounds_by_monte_carlo(domain):
    # Monte Carlo inside a box twice the bounds: every hit must be within
    # the bounds, and the hit fraction estimates the volume.
    lo, hi = domain.bounds
    centre, half = (lo + hi) / 2, (hi - lo)
    rng = np.random.default_rng(3)
    points = centre + (rng.random((400_000, 3)) - 0.5) * 2 * half
    inside = domain.contains(points)
    assert ((points[inside] >= lo) & (points[inside] <= hi)).all()
    box_volume = float(np.prod(2 * half))
    estimate = inside.mean() * box_volume
    sigma = box_volume * math.sqrt(inside.mean() * (1 - inside.mean()) / points.shape[0])
    assert abs(estimate - domain.volume) < 5 * sigma
    # Bounds are tight: hits come within 2% of every face of the bounds.
    reach = (points[inside].max(axis=0) - points[inside].min(axis=0)) / (hi - lo)
    assert (reach > 0.96).all()


def test_cylinder_contains_against_a_rotated_frame():
    rng = np.random.default_rng(11)
    axis = np.array([1.0, -2.0, 0.5])
    cyl = Cylinder([0.2, 0.1, -0.3], axis, 0.8, 2.0)
    points = rng.normal(size=(50_000, 3))
    # Independent construction: an orthonormal frame whose third vector is the axis.
    e3 = axis / np.linalg.norm(axis)
    e1 = np.cross(e3, [0, 0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(e3, e1)
    local = (points - [0.2, 0.1, -0.3]) @ np.stack([e1, e2, e3]).T
    expected = (np.hypot(local[:, 0], local[:, 1]) <= 0.8) & (np.abs(local[:, 2]) <= 1.0)
    assert (cyl.contains(points) == expected).all()


def test_box_is_closed_and_sphere_too():
    box = Box([0, 0, 0], [1, 1, 1])
    assert box.contains(np.array([[0, 0, 0], [1, 1, 1], [1, 1, 1.0000001]])).tolist() == [True, True, False]
    ball = Sphere([0, 0, 0], 1.0)
    assert ball.contains(np.array([[1.0, 0, 0], [0, 0, -1.0], [0.8, 0.61, 0]])).tolist() == [True, True, False]


def test_shapes_follow_the_protocol():
    for domain in (Box([0, 0, 0], [1, 1, 1]), Sphere([0, 0, 0], 1), Cylinder([0, 0, 0], [1, 0, 0], 1, 1)):
        assert isinstance(domain, Domain)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: Box([0, 0, 0], [1, 1, 0]), "hi > lo"),
        (lambda: Box([0, 0], [1, 1, 1]), "lo must be three finite numbers"),
        (lambda: Box([0, 0, float("nan")], [1, 1, 1]), "lo must be three finite"),
        (lambda: Box("abc", [1, 1, 1]), "lo must be three finite"),
        (lambda: Sphere([0, 0, 0], 0.0), "radius must be a positive"),
        (lambda: Sphere([0, 0, 0], float("nan")), "radius must be a positive"),
        (lambda: Sphere([0, 0, float("inf")], 1.0), "center must be three finite"),
        (lambda: Cylinder([0, 0, 0], [0, 0, 0], 1.0, 1.0), "axis must be a non-zero"),
        (lambda: Cylinder([0, 0, 0], [0, 0, 1], -1.0, 1.0), "radius must be a positive"),
        (lambda: Cylinder([0, 0, 0], [0, 0, 1], 1.0, 0.0), "length must be a positive"),
    ],
)
def test_bad_shapes_are_named(build, message):
    with pytest.raises(InputError, match=message):
        build()


def test_contains_needs_n_by_3():
    with pytest.raises(InputError, match=r"\(n, 3\)"):
        Sphere([0, 0, 0], 1).contains(np.zeros((4, 2)))


def test_validate_domain_names_what_is_missing():
    with pytest.raises(InputError, match="lacks contains, volume, bounds"):
        validate_domain(object())

    class Bad:
        volume = -1.0
        bounds = (np.zeros(3), np.ones(3))

        def contains(self, points):
            return np.ones(len(points), bool)

    with pytest.raises(InputError, match="domain volume must be a positive"):
        validate_domain(Bad())


@pytest.mark.parametrize("shape", [
    Box([-1.0, 0.2, -3.0], [2.5, 4.0, 1.0]),
    Sphere([0.3, -0.1, 0.7], 2.9),
    Cylinder([0.1, 0.2, -0.3], [1.0, 2.0, 2.0], 1.7, 5.3),
])
def test_signed_distance_has_the_same_bits_in_any_layout_and_any_split(shape):
    # A fill evaluates candidates as (3, m) columns and in blocks; brute force as (n, 3) rows.
    points = np.random.default_rng(3).uniform(-6.0, 6.0, (5000, 3))
    rows = shape.signed_distance(points)
    assert rows.tobytes() == shape.signed_distance(np.asfortranarray(points)).tobytes()
    assert rows.tobytes() == shape.signed_distance(np.ascontiguousarray(points.T).T).tobytes()
    split = np.concatenate([shape.signed_distance(points[k:k + 777])
                            for k in range(0, len(points), 777)])
    assert rows.tobytes() == split.tobytes()
