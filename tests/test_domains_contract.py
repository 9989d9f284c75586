"""One contract every shipped domain must meet; each shape's tests subclass it.

In the style of freud's neighbour-query tests (``NeighborQueryTest``): :class:`DomainContract` holds
the tests, and each subclass only says which domains to build (``cases``,
``build``) and supplies the data an independent check needs (boundary points
placed by hand, distances worked out by hand, a reference signed distance
written without the library's formulas). The base class has no ``Test``
prefix, so pytest collects it only through its subclasses.
"""

import json
import math

import numpy as np
import pytest

from brute import UserBall

import ase_sph
from ase_sph.domains import (
    AxisBoxDomain,
    Box,
    CentredDomain,
    Cylinder,
    DescribedDomain,
    Disc,
    DistanceDomain,
    Domain,
    GrowableDomain,
    Polygon,
    Rectangle,
    RowDomain,
    Sphere,
    from_spec,
    is_convex,
)

# Labels of DomainContract.boundary(): what a closed domain must say of a point.
MUST_CONTAIN, MUST_NOT_CONTAIN, EITHER = 1, 0, -1


def _size(domain) -> float:
    lo, hi = domain.bounds
    return float(np.max(np.asarray(hi) - np.asarray(lo)))


def _around_bounds(domain, rng, n, factor=1.5):
    """n uniform points in a box ``factor`` times the bounds, same centre."""
    lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
    mid, half = 0.5 * (lo + hi), 0.5 * factor * (hi - lo)
    return rng.uniform(mid - half, mid + half, size=(n, 3))


def _frame(axis):
    """Orthonormal (e1, e2, e3) with e3 along ``axis``, built by cross products."""
    e3 = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(e3[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(e3, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(e3, e1), e3


def combined_distance(op, distances):
    """The signed distance of a union, intersection or difference, from its parts' (min / max)."""
    if op == "union":
        return np.min(distances, axis=0)
    if op == "intersection":
        return np.max(distances, axis=0)
    return np.max([distances[0]] + [-d for d in distances[1:]], axis=0)


def combination_boundary(op, parts, surface, reference, size, rng):
    """Boundary points of a combination, pushed 1e-12 of ``size`` in and out, with labels.

    ``surface(part, rng)`` gives points on a part's boundary and their
    outward normals, ``reference(part, points)`` a part's signed distance
    (in any dimension). A part's point is on the combination's boundary when
    the other parts lie clearly on the right side of it; edges, where parts
    meet, stay out, and only the pushes are labelled.
    """
    margin = 1e-6 * size
    keep_points, keep_normals = [], []
    for k, part in enumerate(parts):
        points, normals = surface(part, rng)
        others = [reference(p, points) for j, p in enumerate(parts) if j != k]
        if op == "union":
            ok = np.all([o > margin for o in others], axis=0)
        elif op == "intersection":
            ok = np.all([o < -margin for o in others], axis=0)
        elif k == 0:
            ok = np.all([o > margin for o in others], axis=0)
        else:
            rest = [reference(p, points) for j, p in enumerate(parts) if j not in (0, k)]
            ok = (reference(parts[0], points) < -margin) & np.all(
                [o > margin for o in rest] or [np.ones(len(points), bool)], axis=0)
            normals = -normals  # the difference's outward normal on a subtrahend
        keep_points.append(points[ok])
        keep_normals.append(normals[ok])
    points, normals = np.vstack(keep_points), np.vstack(keep_normals)
    push = 1e-12 * size * normals
    assert len(points) > 10
    labels = np.concatenate([np.full(len(points), EITHER), np.full(len(points), MUST_CONTAIN),
                             np.full(len(points), MUST_NOT_CONTAIN)])
    return np.vstack([points, points - push, points + push]), labels


def _unit_vectors(rng, n):
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


class DomainContract:
    """Subclasses set ``cases`` (name -> constructor keywords) and define
    ``build(params)``, ``boundary(params)`` -> (points, labels),
    ``distance_cases(params)`` -> (points, expected signed distances) and
    ``reference_distance(params, points)``; ``axis_box`` and ``centred`` say
    which optional capabilities the shape must (and must not) have."""

    cases: dict = {}
    axis_box = False
    centred = False

    def pytest_generate_tests(self, metafunc):
        # Every test of a subclass runs once per domain of its ``cases``.
        if "params" in metafunc.fixturenames:
            metafunc.parametrize("params", list(metafunc.cls.cases.values()),
                                 ids=list(metafunc.cls.cases))

    @staticmethod
    def build(params):  # pragma: no cover - every subclass overrides
        raise NotImplementedError

    def special_directions(self, params):
        """Row directions the shape makes awkward (say, along its own axis)."""
        return []

    @pytest.fixture
    def domain(self, params):
        return self.build(params)

    # 1. bounds
    def test_contains_stays_inside_bounds(self, domain):
        points = _around_bounds(domain, np.random.default_rng(1), 200_000)
        inside = np.asarray(domain.contains(points))
        assert inside.shape == (len(points),) and inside.dtype == np.bool_
        # The sample must reach beyond the domain for the test to mean anything.
        assert 0 < inside.sum() < len(points)
        lo, hi = domain.bounds
        slack = 1e-12 * _size(domain)
        hits = points[inside]
        assert (hits >= np.asarray(lo) - slack).all() and (hits <= np.asarray(hi) + slack).all()

    # 2. volume
    def test_volume_against_monte_carlo(self, domain):
        n = 400_000
        lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
        points = np.random.default_rng(2).uniform(lo, hi, size=(n, 3))
        fraction = float(np.mean(domain.contains(points)))
        box_volume = float(np.prod(hi - lo))
        estimate = box_volume * fraction
        standard_error = box_volume * math.sqrt(fraction * (1.0 - fraction) / n)
        # The floor only absorbs rounding when the fraction is exactly 1 (a box).
        assert abs(estimate - domain.volume) <= 4.0 * standard_error + 1e-12 * box_volume, (
            f"volume {domain.volume!r}, Monte Carlo {estimate!r} +- {standard_error!r}"
        )

    # 3. intervals
    def _directions(self, domain, params, rng):
        size = _size(domain)
        fcc = ase_sph.net("fcc", spacing=0.15 * size)
        bcc = ase_sph.net("bcc", spacing=0.15 * size)
        directions = [np.asarray(fcc.cell[:])[k] for k in range(3)]  # axis-aligned cell vectors
        directions.append(np.asarray(fcc.positions[1]))  # a nearest-neighbour vector (0, a/2, a/2)
        directions.append(np.asarray(bcc.positions[1]))  # the body diagonal (a/2, a/2, a/2)
        directions += [0.12 * size * u for u in _unit_vectors(rng, 3)]
        directions += [np.asarray(d, dtype=float) for d in self.special_directions(params)]
        return fcc, directions

    def _origins(self, domain, fcc, direction, rng):
        """Random origins, the row bases of an fcc net cornered at ``lo``, and
        rows built to pass outside the bounding ball (they must miss)."""
        lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
        random = _around_bounds(domain, rng, 150)
        cell = np.asarray(fcc.cell[:])
        counts = np.ceil((hi - lo) / np.diag(cell)).astype(int) + 1
        n0, n1 = np.meshgrid(np.arange(-1, counts[0]), np.arange(-1, counts[1]), indexing="ij")
        lattice = (
            lo
            + (n0.reshape(-1, 1) * cell[0] + n1.reshape(-1, 1) * cell[1])[:, None, :]
            + np.asarray(fcc.positions)[None, :, :]
        ).reshape(-1, 3)
        mid, reach = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        unit = direction / np.linalg.norm(direction)
        normals = _unit_vectors(rng, 40)
        normals -= (normals @ unit)[:, None] * unit
        normals /= np.linalg.norm(normals, axis=1)[:, None]
        misses = (mid + (1.1 * reach) * normals
                  + rng.uniform(-3, 3, size=(40, 1)) * reach * unit)
        return np.vstack([random, lattice, misses]), len(random) + len(lattice)

    def test_intervals_cover_contains_along_rows(self, domain, params):
        rng = np.random.default_rng(3)
        fcc, directions = self._directions(domain, params, rng)
        lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
        mid, reach = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        far = 1e-9 * _size(domain)
        for direction in directions:
            origins, first_miss = self._origins(domain, fcc, direction, rng)
            m = len(origins)
            row, t_lo, t_hi = domain.intervals(origins, direction)
            row, t_lo, t_hi = np.asarray(row), np.asarray(t_lo), np.asarray(t_hi)
            assert row.dtype == np.int64 and row.shape == t_lo.shape == t_hi.shape
            assert ((row >= 0) & (row < m)).all()
            # A grid of t, 1/16 of a step apart (so it holds the integer steps
            # of a lattice row), over every t whose point can be in the bounds.
            d2 = float(direction @ direction)
            centre_t = (mid - origins) @ direction / d2
            span = reach / math.sqrt(d2)
            t0 = np.floor(centre_t - span) - 1.0
            steps = int(math.ceil(2 * span)) + 3
            t = t0[:, None] + np.arange(16 * steps + 1) / 16.0
            points = origins[:, None, :] + t[:, :, None] * direction
            inside = np.asarray(domain.contains(points.reshape(-1, 3))).reshape(t.shape)
            assert inside.any(), "the rows never meet the domain: the test is void"

            # Every contained point lies within one step of an interval of its row.
            covered = np.zeros(t.shape, dtype=bool)
            np.logical_or.at(covered, row,
                             (t[row] >= t_lo[:, None] - 1) & (t[row] <= t_hi[:, None] + 1))
            bad = np.argwhere(inside & ~covered)
            assert bad.size == 0, (
                f"direction {direction.tolist()}: point at t={t[tuple(bad[0])]!r} of row "
                f"{origins[bad[0][0]].tolist()} is contained but no interval covers it "
                f"(intervals {[(a, b) for r, a, b in zip(row, t_lo, t_hi) if r == bad[0][0]]})"
            )
            # Every point well inside an interval and away from the boundary is contained.
            margin = 1e-9 * (1.0 + np.abs(t[row]))
            deep = (t[row] > t_lo[:, None] + margin) & (t[row] < t_hi[:, None] - margin)
            # The reference's distance tells the boundary's points (either answer) from
            # wrong ones; it is needed only where a deep point is not contained.
            wrong = deep & ~inside[row]
            suspect = np.nonzero(wrong)
            if suspect[0].size:
                wrong[suspect] = np.abs(self.reference_distance(
                    params, points[row[suspect[0]], suspect[1]])) > far
            bad = np.argwhere(wrong)
            assert bad.size == 0, (
                f"direction {direction.tolist()}: interval "
                f"[{t_lo[bad[0][0]]!r}, {t_hi[bad[0][0]]!r}] of row "
                f"{origins[row[bad[0][0]]].tolist()} holds t={t[row[bad[0][0]], bad[0][1]]!r}, "
                f"which is not contained"
            )
            # Rows passing outside the bounding ball: no interval, or empty ones.
            missed = row >= first_miss
            assert (t_lo[missed] > t_hi[missed]).all(), (
                f"direction {direction.tolist()}: rows that miss the domain got intervals "
                f"{list(zip(row[missed], t_lo[missed], t_hi[missed]))[:3]}"
            )

    # 4. memory layout
    def test_membership_independent_of_memory_layout(self, domain, params):
        boundary, _ = self.boundary(params)
        random = _around_bounds(domain, np.random.default_rng(4), 2000, factor=1.1)
        points = np.ascontiguousarray(np.vstack([boundary, random]))
        n = len(points)
        expected = np.asarray(domain.contains(points))
        bigger = np.full((2 * n, 3), np.nan)
        bigger[::2] = points
        transposed = np.full((3, 3 * n), np.nan)
        transposed[:, ::3] = points.T
        layouts = {
            "fortran": np.asfortranarray(points),
            "every other row": bigger[::2],
            "columns of a transposed array": transposed[:, ::3].T,
            "reversed": points[::-1],
        }
        for name, view in layouts.items():
            got = np.asarray(domain.contains(view))
            if name == "reversed":
                got = got[::-1]
            mismatch = np.flatnonzero(got != expected)
            assert mismatch.size == 0, (
                f"{name}: contains differs at {points[mismatch[:3]].tolist()} "
                f"(C order says {expected[mismatch[:3]].tolist()})"
            )

    def test_closed_on_boundary_points(self, domain, params):
        # Points exactly on the boundary (exact in floating point) belong to the
        # closed set; points a relative 1e-12 off it fall on their own side.
        points, labels = self.boundary(params)
        inside = np.asarray(domain.contains(points))
        for label, want in ((MUST_CONTAIN, True), (MUST_NOT_CONTAIN, False)):
            bad = np.flatnonzero((labels == label) & (inside != want))
            assert bad.size == 0, f"contains({points[bad[:3]].tolist()}) should be {want}"

    # 5. signed distance
    def test_signed_distance_agrees_with_contains(self, domain):
        points = _around_bounds(domain, np.random.default_rng(5), 100_000)
        distance = np.asarray(domain.signed_distance(points))
        assert distance.shape == (len(points),) and distance.dtype == np.float64
        inside = np.asarray(domain.contains(points))
        eps = 1e-9 * _size(domain)
        assert inside[distance < -eps].all()
        assert not inside[distance > eps].any()

    def test_signed_distance_by_hand(self, domain, params):
        points, expected = self.distance_cases(params)
        np.testing.assert_allclose(domain.signed_distance(points), expected,
                                   rtol=0, atol=1e-12 * _size(domain))

    def test_signed_distance_against_reference(self, domain, params):
        points = _around_bounds(domain, np.random.default_rng(6), 20_000)
        np.testing.assert_allclose(domain.signed_distance(points),
                                   self.reference_distance(params, points),
                                   rtol=0, atol=1e-12 * _size(domain))

    # 6. spec
    def test_spec_round_trip(self, domain):
        spec = json.loads(json.dumps(domain.spec()))  # JSON-able, and survives a file
        again = from_spec(spec)
        assert type(again) is type(domain)
        assert again.volume == domain.volume
        for a, b in zip(again.bounds, domain.bounds):
            np.testing.assert_array_equal(a, b)
        points = _around_bounds(domain, np.random.default_rng(7), 50_000, factor=1.2)
        np.testing.assert_array_equal(again.contains(points), domain.contains(points))

    # 7. protocols
    def test_protocols(self, domain):
        assert domain.dim == 3
        assert isinstance(domain, Domain)
        assert isinstance(domain, RowDomain)
        assert isinstance(domain, DistanceDomain)
        assert isinstance(domain, DescribedDomain)

    def test_axis_box_capability_only_when_exact(self, domain):
        # A fill by an axis-aligned cell takes the whole box of an AxisBoxDomain:
        # a shape that is not its box must not claim it.
        assert isinstance(domain, AxisBoxDomain) == self.axis_box
        if self.axis_box:
            lo, hi = (np.asarray(a) for a in domain.axis_box())
            points = _around_bounds(domain, np.random.default_rng(8), 50_000)
            np.testing.assert_array_equal(domain.contains(points),
                                          ((points >= lo) & (points <= hi)).all(axis=1))

    def test_centre_capability(self, domain):
        assert isinstance(domain, CentredDomain) == self.centred
        if self.centred:
            centre = np.asarray(domain.center, dtype=float)
            assert domain.contains(centre[None, :])[0]
            lo, hi = domain.bounds
            np.testing.assert_allclose(centre, 0.5 * (np.asarray(lo) + np.asarray(hi)),
                                       rtol=0, atol=1e-12 * _size(domain))


class TestBoxContract(DomainContract):
    # Dyadic corners (exact sides) and a box of decimal corners.
    cases = {
        "unequal-sides": dict(lo=[0.25, -0.5, 1.0], hi=[1.5, 0.25, 3.0]),
        "thin-slab": dict(lo=[-2.0, 3.0, 0.5], hi=[-1.375, 4.5, 0.625]),
        "decimal": dict(lo=[0.1, 0.2, 0.3], hi=[0.7, 1.9, 0.45]),
    }
    axis_box = True

    @staticmethod
    def build(params):
        return Box(params["lo"], params["hi"])

    @staticmethod
    def boundary(params):
        lo, hi = np.array(params["lo"], float), np.array(params["hi"], float)
        rng = np.random.default_rng(40)
        corners = np.array([[(lo, hi)[i][0], (lo, hi)[j][1], (lo, hi)[k][2]]
                            for i in (0, 1) for j in (0, 1) for k in (0, 1)])
        on_faces, off_faces = [], []
        for k in range(3):
            for face, outward in ((lo[k], -np.inf), (hi[k], np.inf)):
                p = rng.uniform(lo, hi, size=(20, 3))
                p[:, k] = face
                on_faces.append(p)
                q = p.copy()
                q[:, k] = np.nextafter(face, outward)  # the next double beyond the face
                off_faces.append(q)
        beyond_corners = np.nextafter(corners, np.where(corners == lo, -np.inf, np.inf))
        points = np.vstack([corners, *on_faces, beyond_corners, *off_faces])
        labels = np.full(len(points), MUST_NOT_CONTAIN)
        labels[: 8 + 120] = MUST_CONTAIN
        return points, labels

    @staticmethod
    def distance_cases(params):
        lo, hi = np.array(params["lo"], float), np.array(params["hi"], float)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        points, expected = [mid], [-half.min()]  # the centre: the nearest face
        for k in range(3):
            beyond = mid.copy()
            beyond[k] = hi[k] + 0.25  # straight outside the upper face
            below = mid.copy()
            below[k] = lo[k] - 0.125
            points += [beyond, below]
            expected += [0.25, 0.125]
        points.append(hi + [0.3, 0.4, 0.0])  # beyond an edge: a 3-4-5 triangle
        expected.append(0.5)
        points.append(lo - [0.2, 0.3, 0.6])  # beyond a corner: 2-3-6-7
        expected.append(0.7)
        inner = lo + 0.25 * half  # nearer the lower faces; the smallest gap wins
        points.append(inner)
        expected.append(-0.25 * half.min())
        return np.array(points), np.array(expected)

    @staticmethod
    def reference_distance(params, points):
        # Outside: distance to the nearest point of the box (a clip); inside:
        # minus the gap to the nearest face.
        lo, hi = np.array(params["lo"], float), np.array(params["hi"], float)
        outside = np.linalg.norm(points - np.clip(points, lo, hi), axis=1)
        depth = np.minimum(points - lo, hi - points).min(axis=1)
        return np.where(outside > 0, outside, -depth)


class TestSphereContract(DomainContract):
    cases = {
        "off-origin": dict(center=[0.5, -1.0, 2.0], radius=1.5),
        "small-far": dict(center=[-3.25, 0.125, 7.0], radius=0.375),
        "decimal": dict(center=[0.1, 0.2, 0.3], radius=0.77),
    }
    centred = True

    @staticmethod
    def build(params):
        return Sphere(params["center"], params["radius"])

    @staticmethod
    def boundary(params):
        c, r = np.array(params["center"], float), float(params["radius"])
        axes = np.vstack([np.eye(3), -np.eye(3)])
        on_axes = c + r * axes
        # On the sphere in exact arithmetic only where the offset comes back exactly.
        exact = ((on_axes - c) == r * axes).all(axis=1)
        units = _unit_vectors(np.random.default_rng(41), 50)
        points = np.vstack([on_axes, c + r * units,
                            c + r * (1 - 1e-12) * np.vstack([axes, units]),
                            c + r * (1 + 1e-12) * np.vstack([axes, units])])
        labels = np.concatenate([np.where(exact, MUST_CONTAIN, EITHER), np.full(50, EITHER),
                                 np.full(56, MUST_CONTAIN), np.full(56, MUST_NOT_CONTAIN)])
        return points, labels

    @staticmethod
    def distance_cases(params):
        c, r = np.array(params["center"], float), float(params["radius"])
        u = np.array([2.0, -3.0, 6.0]) / 7.0
        points = np.array([c, c + 2 * r * u, c + 0.5 * r * u, c + [0.0, 0.0, 3 * r]])
        return points, np.array([-r, r, -0.5 * r, 2 * r])

    @staticmethod
    def reference_distance(params, points):
        return np.linalg.norm(points - np.array(params["center"]), axis=1) - params["radius"]


class TestCylinderContract(DomainContract):
    cases = {
        "axis-z": dict(center=[0.5, -0.25, 1.0], axis=[0.0, 0.0, 1.0], radius=0.75, length=2.5),
        "oblique": dict(center=[0.1, 0.2, -0.3], axis=[1.0, 2.0, 3.0], radius=0.6, length=1.7),
        "flat-disc-minus-z": dict(center=[0.0, 2.0, -1.0], axis=[0.0, 0.0, -2.0], radius=1.25,
                                  length=0.5),
        "long-along-x": dict(center=[1.0, 2.0, 3.0], axis=[3.0, 0.0, 0.0], radius=0.5, length=3.0),
    }
    centred = True

    @staticmethod
    def build(params):
        return Cylinder(params["center"], params["axis"], params["radius"], params["length"])

    def special_directions(self, params):
        # Rows parallel to the axis: the radial chord degenerates.
        e1, _, e3 = _frame(params["axis"])
        scale = 0.1 * max(params["radius"], params["length"])
        return [scale * e3, scale * e1]

    @staticmethod
    def boundary(params):
        c, r, half = np.array(params["center"], float), params["radius"], 0.5 * params["length"]
        e1, e2, e3 = _frame(params["axis"])
        aligned = np.count_nonzero(params["axis"]) == 1
        # Cap centres, side points at mid-height and rim points.
        local = np.array([[0, 0, half], [0, 0, -half], [r, 0, 0], [-r, 0, 0], [0, r, 0],
                          [0, -r, 0], [r, 0, half], [0, -r, -half], [-r, 0, -half]], float)
        frame = np.stack([e1, e2, e3])
        exact_points = c + local @ frame
        # For an axis along a coordinate axis the frame is made of 0 and +-1:
        # these points are on the boundary in floating point too.
        exact = ((exact_points - c) @ frame.T == local).all(axis=1) & aligned
        rng = np.random.default_rng(42)
        angle = rng.uniform(0, 2 * np.pi, 40)
        height = rng.uniform(-half, half, 40)
        side = np.column_stack([r * np.cos(angle), r * np.sin(angle), height])
        rho = r * np.sqrt(rng.uniform(0, 1, 40))
        caps = np.column_stack([rho * np.cos(angle), rho * np.sin(angle),
                                np.where(angle < np.pi, half, -half)])
        surface = np.vstack([local, side, caps])
        # Pushed a relative 1e-12 in or out along the surface's normal.
        normal = np.zeros_like(surface)
        on_cap = np.abs(np.abs(surface[:, 2]) - half) < 1e-15 * half
        on_side = ~on_cap
        normal[on_cap, 2] = np.sign(surface[on_cap, 2]) * half
        normal[on_side, :2] = surface[on_side, :2]
        # Rim points are on both: push them along both normals.
        rim = on_cap & (np.hypot(surface[:, 0], surface[:, 1]) > 0.999 * r)
        normal[rim, :2] = surface[rim, :2]
        push = 1e-12 * normal
        points = np.vstack([exact_points, c + surface[len(local):] @ frame,
                            c + (surface - push) @ frame, c + (surface + push) @ frame])
        labels = np.concatenate([np.where(exact, MUST_CONTAIN, EITHER),
                                 np.full(len(surface) - len(local), EITHER),
                                 np.full(len(surface), MUST_CONTAIN),
                                 np.full(len(surface), MUST_NOT_CONTAIN)])
        return points, labels

    @staticmethod
    def distance_cases(params):
        c, r, half = np.array(params["center"], float), params["radius"], 0.5 * params["length"]
        e1, e2, e3 = _frame(params["axis"])
        points = np.array([
            c + (half + 0.3) * e3,  # on the axis, beyond the upper end cap
            c - (half + 0.2) * e3,  # on the axis, beyond the lower end cap
            c + (r + 0.2) * e1,  # straight out of the side at mid-height
            c + (half + 0.3) * e3 + (r + 0.4) * e2,  # beyond the rim: 3-4-5
            c,  # the centre: the nearer of the side and the caps
            c + 0.5 * half * e3 + 0.25 * r * e1,
        ])
        expected = np.array([0.3, 0.2, 0.2, 0.5, -min(r, half),
                             -min(0.75 * r, 0.5 * half)])
        return points, expected

    @staticmethod
    def reference_distance(params, points):
        # In a frame whose third vector is the axis the cylinder is the
        # rectangle rho <= r, |z| <= L/2 of the (rho, |z|) half-plane.
        c, r, half = np.array(params["center"], float), params["radius"], 0.5 * params["length"]
        local = (points - c) @ np.stack(_frame(params["axis"])).T
        dr = np.hypot(local[:, 0], local[:, 1]) - r
        dz = np.abs(local[:, 2]) - half
        outside = np.hypot(np.maximum(dr, 0), np.maximum(dz, 0))
        return np.where(outside > 0, outside, np.maximum(dr, dz))


@pytest.mark.parametrize("origin", ["centre", [0.0123, -0.0456, 0.0789]],
                         ids=["particle-at-centre", "generic-origin"])
def test_filtering_path_matches_interval_path(origin):
    # The user's ball has no intervals, so fill filters candidates; the Sphere
    # takes the interval path. Both must make the same lattice points, and the
    # lattice points counted by hand (fcc: (a/2) (i, j, k) with i + j + k even).
    center, radius, spacing = np.array([0.03, -0.02, 0.05]), 0.47, 0.1
    net = ase_sph.net("fcc", spacing=spacing)
    user, sphere = UserBall(center, radius), Sphere(center, radius)
    assert not isinstance(user, RowDomain) and isinstance(sphere, RowDomain)
    origin = center if isinstance(origin, str) else np.asarray(origin)
    filtered = ase_sph.fill(user, net, density=1.0, origin=origin)
    by_rows = ase_sph.fill(sphere, net, density=1.0, origin=origin)
    if origin is center:
        # The Sphere's own default puts a particle at its centre: the same origin.
        default = ase_sph.fill(sphere, net, density=1.0)
        np.testing.assert_array_equal(default.positions, by_rows.positions)

    half = float(np.asarray(net.cell[:])[0, 0]) / 2
    reach = int(math.ceil((radius + np.abs(center - origin).max()) / half)) + 1
    ijk = np.stack(np.meshgrid(*[np.arange(-reach, reach + 1)] * 3, indexing="ij"),
                   -1).reshape(-1, 3)
    ijk = ijk[ijk.sum(axis=1) % 2 == 0]
    hand = origin + half * ijk
    hand = hand[np.linalg.norm(hand - center, axis=1) <= radius]

    def lattice_sorted(positions, *columns):
        keys = np.round((np.asarray(positions) - origin) / half).astype(np.int64)
        order = np.lexsort(keys.T[::-1])
        return keys[order], [np.asarray(c)[order] for c in (positions, *columns)]

    hand_keys, _ = lattice_sorted(hand)
    f_keys, (f_pos, f_cell, f_site) = lattice_sorted(
        filtered.positions, filtered.columns["cell_index"], filtered.columns["site"])
    r_keys, (r_pos, r_cell, r_site) = lattice_sorted(
        by_rows.positions, by_rows.columns["cell_index"], by_rows.columns["site"])
    assert len(hand) > 500
    np.testing.assert_array_equal(f_keys, hand_keys)
    np.testing.assert_array_equal(r_keys, hand_keys)
    np.testing.assert_allclose(f_pos, r_pos, rtol=0, atol=1e-12 * spacing)
    np.testing.assert_array_equal(f_cell, r_cell)
    np.testing.assert_array_equal(f_site, r_site)


@pytest.mark.parametrize("domain", [
    Box([0.25, -0.5, 1.0], [1.5, 0.25, 3.0]),
    Sphere([0.5, -1.0, 2.0], 1.5),
    Cylinder([0.1, 0.2, 0.3], [1.0, 2.0, -0.5], 0.4, 1.3),
    Rectangle([0.25, -0.5], [1.5, 0.25]),
    Disc([0.5, -1.0], 1.5),
], ids=repr)
def test_shipped_shapes_say_they_are_convex_and_grow_around_their_offset(domain):
    # Combinations ask ``convex``, walls ask ``grown``: never the class.
    assert is_convex(domain)
    assert isinstance(domain, GrowableDomain)
    thickness = 0.125
    grown = domain.grown(thickness)
    points = _around_bounds(domain, np.random.default_rng(3), 20_000)
    if domain.dim == 2:
        points[:, 2] = 0.0
    inner = np.asarray(domain.signed_distance(points))
    outer = np.asarray(grown.signed_distance(points))
    size = _size(domain)
    # Square-edged where the shape has edges, so the grown shape holds the offset
    # (and is the offset where the shape has none).
    assert (outer <= inner - thickness + 1e-12 * size).all()
    assert (outer >= inner - thickness - 1e-12 * size).any()
    lo, hi = (np.asarray(v) for v in domain.bounds)
    assert (np.asarray(grown.lo) <= lo).all() and (np.asarray(grown.hi) >= hi).all()
    assert grown.shell_volume is not None and grown.shell_volume > 0.0
    with pytest.raises(ase_sph.InputError, match="not sides of"):
        domain.grown(thickness, ("+w",))
    with pytest.raises(ase_sph.InputError, match="thickness"):
        domain.grown(-1.0)


def test_a_polygon_says_whether_it_is_convex():
    assert is_convex(Polygon([[0, 0], [1, 0], [1, 1], [0, 1]]))
    assert not is_convex(Polygon([[0, 0], [1, 0], [1, 1], [0.5, 0.2], [0, 1]]))
    # A domain that does not say is not taken to be convex.
    assert not is_convex(UserBall([0, 0, 0], 1.0))
