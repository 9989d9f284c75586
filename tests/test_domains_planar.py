"""Two-dimensional domains (Rectangle, Disc, Polygon, their CSG): the planar contract, fills.

:class:`PlanarDomainContract` is :class:`DomainContract` for regions of the
plane z = 0: points are sampled in the plane around the bounds, off-plane
points must not be contained, the area is checked by Monte Carlo in the
plane and rows run along the two-dimensional nets' in-plane vectors. Each
subclass supplies the data of an independent check (boundary points placed
by hand, distances by hand, a reference signed distance written without the
library's formulas: clipping, complex arithmetic and the winding number).
"""

import json
import math

import numpy as np
import pytest

import ase_sph
from ase_sph.domains import (
    AxisBoxDomain,
    Box,
    CentredDomain,
    Difference,
    Disc,
    DescribedDomain,
    DistanceDomain,
    Domain,
    Intersection,
    Polygon,
    Rectangle,
    RowDomain,
    Sphere,
    Union,
    from_flat,
    from_spec,
)
from ase_sph.errors import DomainError, InputError
from test_domains_contract import (EITHER, MUST_CONTAIN, MUST_NOT_CONTAIN, combination_boundary,
                                   combined_distance)

SQRT3 = math.sqrt(3.0)


def _size(domain) -> float:
    lo, hi = domain.bounds
    return float(np.max(np.asarray(hi) - np.asarray(lo)))


def _in_plane(xy):
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.column_stack([xy, np.zeros(len(xy))])


def _plane_around(domain, rng, n, factor=1.5):
    """n uniform points of the plane z = 0 in a rectangle ``factor`` times the bounds."""
    lo, hi = (np.asarray(a, dtype=float)[:2] for a in domain.bounds)
    mid, half = 0.5 * (lo + hi), 0.5 * factor * (hi - lo)
    return _in_plane(rng.uniform(mid - half, mid + half, size=(n, 2)))


def _unit_2d(rng, n):
    angle = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([np.cos(angle), np.sin(angle)])


# --- independent references ---------------------------------------------------------


def rectangle_reference(lo, hi, xy):
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    outside = np.linalg.norm(xy - np.clip(xy, lo, hi), axis=1)
    depth = np.minimum(xy - lo, hi - xy).min(axis=1)
    return np.where(outside > 0, outside, -depth)


def disc_reference(center, radius, xy):
    return np.linalg.norm(xy - np.asarray(center, float), axis=1) - radius


def winding_number(vertices, xy):
    """Winding number of the polygon about each point, by summing the angles it turns."""
    v = np.asarray(vertices, float)
    z = xy[:, 0] + 1j * xy[:, 1]
    corners = v[:, 0] + 1j * v[:, 1]
    total = np.zeros(len(z))
    with np.errstate(divide="ignore", invalid="ignore"):
        for a, b in zip(corners, np.roll(corners, -1)):
            total += np.angle((b - z) / (a - z))
    # A point on a vertex has no winding number: it is on the boundary (0 here).
    return np.round(np.nan_to_num(total) / (2 * np.pi)).astype(int)


def polygon_reference(vertices, xy):
    """Distance to the nearest edge in complex arithmetic, signed by the winding number."""
    v = np.asarray(vertices, float)
    z = xy[:, 0] + 1j * xy[:, 1]
    corners = v[:, 0] + 1j * v[:, 1]
    best = np.full(len(z), np.inf)
    for a, b in zip(corners, np.roll(corners, -1)):
        w = (z - a) / (b - a)  # the edge becomes [0, 1] of the real axis
        foot = np.where(w.real < 0, 0.0, np.where(w.real > 1, 1.0, w.real))
        best = np.minimum(best, np.abs(w - foot) * abs(b - a))
    return np.where(winding_number(v, xy) != 0, -best, best)


def part_reference(part, xy):
    kind, values = part
    if kind == "rectangle":
        return rectangle_reference(*values, xy)
    if kind == "disc":
        return disc_reference(*values, xy)
    return polygon_reference(values, xy)


def build_part(part):
    kind, values = part
    if kind == "rectangle":
        return Rectangle(*values)
    if kind == "disc":
        return Disc(*values)
    return Polygon(values)


def part_boundary(part, rng, n=240):
    """Points on a part's boundary line (xy) with outward unit normals."""
    kind, values = part
    if kind == "disc":
        c, r = np.asarray(values[0], float), float(values[1])
        u = _unit_2d(rng, n)
        return c + r * u, u
    if kind == "rectangle":
        lo, hi = (np.asarray(v, float) for v in values)
        vertices = np.array([lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]])
    else:
        vertices = np.asarray(values, float)
    signed_area = 0.5 * np.sum(vertices[:, 0] * np.roll(vertices[:, 1], -1)
                               - np.roll(vertices[:, 0], -1) * vertices[:, 1])
    points, normals = [], []
    per_edge = max(4, n // len(vertices))
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0)):
        s = rng.uniform(0.1, 0.9, per_edge)
        e = b - a
        outward = np.array([e[1], -e[0]]) / np.linalg.norm(e) * np.sign(signed_area)
        points.append(a + s[:, None] * e)
        normals.append(np.tile(outward, (per_edge, 1)))
    return np.vstack(points), np.vstack(normals)


# --- the contract ----------------------------------------------------------------------


class PlanarDomainContract:
    """Subclasses set ``cases`` and define ``build(params)``, ``boundary(params)`` ->
    (points (n, 3), labels), ``distance_cases(params)`` -> (points, expected) and
    ``reference_distance(params, xy)`` (in-plane, (n, 2) points); ``axis_box``
    and ``centred`` say which optional capabilities the shape must have."""

    cases: dict = {}
    axis_box = False
    centred = False
    # intervals(pad) are those of the region grown by pad (a difference
    # grows its minuend only: rows near a hole's rim need not be held).
    pad_grows = True
    # A row through the plane gets an interval exactly where its crossing is
    # contained (a difference may keep the crossing of its minuend inside a
    # hole: combine_intervals keeps a point interval that a point interval
    # of a subtrahend covers; contains has the last word).
    exact_crossings = True

    def pytest_generate_tests(self, metafunc):
        if "params" in metafunc.fixturenames:
            metafunc.parametrize("params", list(metafunc.cls.cases.values()),
                                 ids=list(metafunc.cls.cases))

    @pytest.fixture
    def domain(self, params):
        return self.build(params)

    # 1. bounds and the plane
    def test_bounds_are_in_the_plane(self, domain):
        lo, hi = (np.asarray(a) for a in domain.bounds)
        assert lo.shape == hi.shape == (3,) and lo[2] == 0.0 and hi[2] == 0.0
        assert (hi[:2] > lo[:2]).all()

    def test_contains_stays_inside_bounds(self, domain):
        points = _plane_around(domain, np.random.default_rng(1), 200_000)
        inside = np.asarray(domain.contains(points))
        assert inside.shape == (len(points),) and inside.dtype == np.bool_
        assert 0 < inside.sum() < len(points)
        lo, hi = domain.bounds
        slack = 1e-12 * _size(domain)
        hits = points[inside]
        assert (hits >= np.asarray(lo) - slack).all() and (hits <= np.asarray(hi) + slack).all()

    def test_off_plane_points_are_not_contained(self, domain):
        points = _plane_around(domain, np.random.default_rng(11), 20_000)
        inside = np.asarray(domain.contains(points))
        assert inside.sum() > 100
        size = _size(domain)
        for dz in (1e-9 * size, -1e-9 * size, 0.5 * size, -3.0 * size):
            lifted = points + [0.0, 0.0, dz]
            assert not np.asarray(domain.contains(lifted)).any(), f"dz={dz!r}"
        # Rounding-sized offsets stay in the plane.
        nudged = points + [0.0, 0.0, 1e-15 * size]
        np.testing.assert_array_equal(domain.contains(nudged), inside)

    # 2. area
    def test_area_against_monte_carlo(self, domain):
        n = 400_000
        lo, hi = (np.asarray(a, dtype=float)[:2] for a in domain.bounds)
        points = _in_plane(np.random.default_rng(2).uniform(lo, hi, size=(n, 2)))
        fraction = float(np.mean(domain.contains(points)))
        area = float(np.prod(hi - lo))
        estimate = area * fraction
        standard_error = area * math.sqrt(fraction * (1.0 - fraction) / n)
        bound = 4.0 * standard_error + 1e-12 * area
        bound += 4.0 * domain.volume * float(getattr(domain, "volume_rel_error", 0.0))
        assert abs(estimate - domain.volume) <= bound, (
            f"area {domain.volume!r}, Monte Carlo {estimate!r} +- {standard_error!r}"
        )

    # 3. intervals
    def _in_plane_directions(self, domain, rng):
        size = _size(domain)
        hexagonal = ase_sph.net("hexagonal", spacing=0.12 * size)
        square = ase_sph.net("square", spacing=0.13 * size)
        directions = [np.asarray(hexagonal.cell[:])[k] for k in range(2)]
        directions.append(np.asarray(hexagonal.positions[1]))  # a nearest-neighbour vector
        directions += [np.asarray(square.cell[:])[k] for k in range(2)]
        directions += [0.1 * size * np.append(u, 0.0) for u in _unit_2d(rng, 3)]
        return hexagonal, directions

    def _origins(self, domain, net, direction, rng):
        """Random in-plane origins, the hexagonal net's row bases, the same
        rows one net spacing off the plane, and in-plane rows that miss."""
        lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
        random = _plane_around(domain, rng, 150)
        cell = np.asarray(net.cell[:])
        counts = np.ceil((hi[:2] - lo[:2]) / np.diag(cell)[:2]).astype(int) + 1
        n0, n1 = np.meshgrid(np.arange(-1, counts[0]), np.arange(-1, counts[1]), indexing="ij")
        lattice = (lo + (n0.reshape(-1, 1) * cell[0] + n1.reshape(-1, 1) * cell[1])[:, None, :]
                   + np.asarray(net.positions)[None, :, :]).reshape(-1, 3)
        mid, reach = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        unit = direction / np.linalg.norm(direction)
        normal = np.array([-unit[1], unit[0], 0.0])
        side = np.where(rng.uniform(size=40) < 0.5, -1.0, 1.0)[:, None]
        misses = mid + 1.1 * reach * side * normal + rng.uniform(-3, 3, (40, 1)) * reach * unit
        off = np.vstack([lattice + cell[2], lattice - cell[2]])
        on = np.vstack([random, lattice])
        return np.vstack([on, off, misses]), len(on), len(on) + len(off)

    def test_intervals_cover_contains_along_rows(self, domain, params):
        rng = np.random.default_rng(3)
        net, directions = self._in_plane_directions(domain, rng)
        lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
        mid, reach = 0.5 * (lo + hi), 0.5 * float(np.linalg.norm(hi - lo))
        far = 1e-9 * _size(domain)
        for direction in directions:
            origins, first_off, first_miss = self._origins(domain, net, direction, rng)
            m = len(origins)
            row, t_lo, t_hi = (np.asarray(a) for a in domain.intervals(origins, direction))
            assert row.dtype == np.int64 and row.shape == t_lo.shape == t_hi.shape
            assert ((row >= 0) & (row < m)).all()
            d2 = float(direction @ direction)
            centre_t = (mid - origins) @ direction / d2
            span = reach / math.sqrt(d2)
            t0 = np.floor(centre_t - span) - 1.0
            steps = int(math.ceil(2 * span)) + 3
            t = t0[:, None] + np.arange(16 * steps + 1) / 16.0
            points = origins[:, None, :] + t[:, :, None] * direction
            inside = np.asarray(domain.contains(points.reshape(-1, 3))).reshape(t.shape)
            assert inside[:first_off].any(), "the rows never meet the domain: the test is void"
            assert not inside[first_off:first_miss].any()

            covered = np.zeros(t.shape, dtype=bool)
            np.logical_or.at(covered, row,
                             (t[row] >= t_lo[:, None] - 1) & (t[row] <= t_hi[:, None] + 1))
            bad = np.argwhere(inside & ~covered)
            assert bad.size == 0, (
                f"direction {direction.tolist()}: point at t={t[tuple(bad[0])]!r} of row "
                f"{origins[bad[0][0]].tolist()} is contained but no interval covers it"
            )
            margin = 1e-9 * (1.0 + np.abs(t[row]))
            deep = (t[row] > t_lo[:, None] + margin) & (t[row] < t_hi[:, None] - margin)
            # The reference's distance is needed only where a deep point is not contained.
            wrong = deep & ~inside[row]
            suspect = np.nonzero(wrong)
            if suspect[0].size:
                wrong[suspect] = np.abs(self.reference_distance(
                    params, points[row[suspect[0]], suspect[1], :2])) > far
            bad = np.argwhere(wrong)
            assert bad.size == 0, (
                f"direction {direction.tolist()}: interval [{t_lo[bad[0][0]]!r}, "
                f"{t_hi[bad[0][0]]!r}] of row {origins[row[bad[0][0]]].tolist()} holds "
                f"t={t[row[bad[0][0]], bad[0][1]]!r}, which is not contained"
            )
            # Rows off the plane and rows that pass outside: no interval.
            assert not (row >= first_off).any(), (
                f"direction {direction.tolist()}: rows off the plane or outside got intervals "
                f"{list(zip(origins[row[row >= first_off]][:3].tolist(), t_lo[row >= first_off]))}"
            )

    def test_intervals_of_rows_through_the_plane(self, domain, params):
        # A row with a z component meets the plane once: one interval of one
        # point there when that point is in the region.
        rng = np.random.default_rng(9)
        size = _size(domain)
        lo, hi = (np.asarray(a, dtype=float) for a in domain.bounds)
        mid, half = 0.5 * (lo + hi), 0.75 * (hi - lo)
        half[2] = size
        origins = rng.uniform(mid - half, mid + half, size=(4000, 3))
        net = ase_sph.net("hexagonal", spacing=0.1 * size)
        oblique = rng.normal(size=3)
        far = 1e-9 * size
        for direction in (np.asarray(net.cell[:])[2], 0.1 * size * oblique / np.linalg.norm(oblique)):
            row, t_lo, t_hi = (np.asarray(a) for a in domain.intervals(origins, direction))
            assert row.dtype == np.int64 and np.unique(row).size == row.size
            np.testing.assert_array_equal(t_lo, t_hi)
            foot = origins - (origins[:, 2] / direction[2])[:, None] * direction
            foot[:, 2] = 0.0
            expected = np.asarray(domain.contains(foot))
            got = np.zeros(len(origins), dtype=bool)
            got[row] = True
            clear = np.abs(self.reference_distance(params, foot[:, :2])) > far
            assert expected.sum() > 100
            assert got[expected & clear].all(), "a row whose crossing is contained got no interval"
            if self.exact_crossings:
                np.testing.assert_array_equal(got[clear], expected[clear])
            at = origins[row] + t_lo[:, None] * direction
            assert np.abs(at[:, 2]).max() <= 1e-12 * size

    def test_pad_grows_the_intervals(self, domain, params):
        # Rows grazing the region from outside, within pad: an interval; the
        # intervals of the grown region hold the region's own.
        rng = np.random.default_rng(10)
        size = _size(domain)
        pad = 0.01 * size
        for u in _unit_2d(rng, 4):
            direction = 0.1 * size * np.append(u, 0.0)
            origins = _plane_around(domain, rng, 3000)
            row0, lo0, hi0 = domain.intervals(origins, direction)
            row1, lo1, hi1 = domain.intervals(origins, direction, pad)
            for r, a, b in zip(row0, lo0, hi0):
                mine = row1 == r
                assert ((lo1[mine] <= a) & (hi1[mine] >= b)).any()
            if not self.pad_grows:
                continue
            distance = self.reference_distance(params, origins[:, :2])
            grazing = np.flatnonzero((distance > 0.1 * pad) & (distance < 0.9 * pad))
            assert grazing.size > 0
            # The origin itself (t = 0) is within pad of the region.
            held = np.zeros(len(origins), dtype=bool)
            held[row1[(lo1 <= 1e-9) & (hi1 >= -1e-9)]] = True
            assert held[grazing].all()

    # 4. memory layout
    def test_membership_independent_of_memory_layout(self, domain, params):
        boundary, _ = self.boundary(params)
        random = _plane_around(domain, np.random.default_rng(4), 2000, factor=1.1)
        points = np.ascontiguousarray(np.vstack([boundary, random]))
        n = len(points)
        expected = np.asarray(domain.contains(points))
        distance = np.asarray(domain.signed_distance(points))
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
            got_distance = np.asarray(domain.signed_distance(view))
            if name == "reversed":
                got, got_distance = got[::-1], got_distance[::-1]
            mismatch = np.flatnonzero(got != expected)
            assert mismatch.size == 0, (
                f"{name}: contains differs at {points[mismatch[:3]].tolist()}")
            np.testing.assert_array_equal(got_distance, distance)

    def test_closed_on_boundary_points(self, domain, params):
        points, labels = self.boundary(params)
        assert (labels == MUST_CONTAIN).sum() > 0 and (labels == MUST_NOT_CONTAIN).sum() > 0
        inside = np.asarray(domain.contains(points))
        for label, want in ((MUST_CONTAIN, True), (MUST_NOT_CONTAIN, False)):
            bad = np.flatnonzero((labels == label) & (inside != want))
            assert bad.size == 0, f"contains({points[bad[:3]].tolist()}) should be {want}"

    # 5. signed distance
    def test_signed_distance_agrees_with_contains(self, domain):
        points = _plane_around(domain, np.random.default_rng(5), 100_000)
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
        points = _plane_around(domain, np.random.default_rng(6), 20_000)
        reference = self.reference_distance(params, points[:, :2])
        np.testing.assert_allclose(domain.signed_distance(points), reference,
                                   rtol=0, atol=1e-12 * _size(domain))

    def test_signed_distance_is_that_of_the_projection(self, domain):
        rng = np.random.default_rng(12)
        points = _plane_around(domain, rng, 5000)
        lifted = points + np.column_stack([np.zeros((5000, 2)),
                                           rng.uniform(-2, 2, 5000) * _size(domain)])
        np.testing.assert_array_equal(domain.signed_distance(lifted),
                                      domain.signed_distance(points))

    # 6. spec
    def test_spec_round_trip(self, domain):
        spec = json.loads(json.dumps(domain.spec()))
        again = from_spec(spec)
        assert type(again) is type(domain)
        assert again.volume == domain.volume
        assert repr(again) == repr(domain)
        for a, b in zip(again.bounds, domain.bounds):
            np.testing.assert_array_equal(a, b)
        points = _plane_around(domain, np.random.default_rng(7), 50_000, factor=1.2)
        np.testing.assert_array_equal(again.contains(points), domain.contains(points))

    # 7. protocols
    def test_protocols(self, domain):
        assert domain.dim == 2
        assert isinstance(domain, Domain)
        assert isinstance(domain, RowDomain)
        assert isinstance(domain, DistanceDomain)
        assert isinstance(domain, DescribedDomain)

    def test_axis_box_capability_only_when_exact(self, domain):
        assert isinstance(domain, AxisBoxDomain) == self.axis_box
        if self.axis_box:
            lo, hi = (np.asarray(a) for a in domain.axis_box())
            assert lo[2] == hi[2] == 0.0
            points = _plane_around(domain, np.random.default_rng(8), 50_000)
            np.testing.assert_array_equal(domain.contains(points),
                                          ((points >= lo) & (points <= hi)).all(axis=1))

    def test_centre_capability(self, domain):
        assert isinstance(domain, CentredDomain) == self.centred
        if self.centred:
            centre = np.asarray(domain.center, dtype=float)
            assert centre.shape == (3,) and centre[2] == 0.0
            assert domain.contains(centre[None, :])[0]
            lo, hi = domain.bounds
            np.testing.assert_allclose(centre, 0.5 * (np.asarray(lo) + np.asarray(hi)),
                                       rtol=0, atol=1e-12 * _size(domain))


# --- the shapes ----------------------------------------------------------------------


class TestRectangleContract(PlanarDomainContract):
    cases = {
        "unequal-sides": dict(lo=[0.25, -0.5], hi=[1.5, 0.25]),
        "thin-strip": dict(lo=[-2.0, 3.0], hi=[-1.375, 3.125]),
        "decimal": dict(lo=[0.1, 0.2], hi=[0.7, 1.9]),
    }
    axis_box = True

    @staticmethod
    def build(params):
        return Rectangle(params["lo"], params["hi"])

    @staticmethod
    def boundary(params):
        lo, hi = np.array(params["lo"], float), np.array(params["hi"], float)
        rng = np.random.default_rng(40)
        corners = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        on_edges, off_edges = [], []
        for k in range(2):
            for face, outward in ((lo[k], -np.inf), (hi[k], np.inf)):
                p = rng.uniform(lo, hi, size=(20, 2))
                p[:, k] = face
                on_edges.append(p)
                q = p.copy()
                q[:, k] = np.nextafter(face, outward)
                off_edges.append(q)
        beyond = np.nextafter(corners, np.where(corners == lo, -np.inf, np.inf))
        xy = np.vstack([corners, *on_edges, beyond, *off_edges])
        labels = np.full(len(xy), MUST_NOT_CONTAIN)
        labels[: 4 + 80] = MUST_CONTAIN
        return _in_plane(xy), labels

    @staticmethod
    def distance_cases(params):
        lo, hi = np.array(params["lo"], float), np.array(params["hi"], float)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        points, expected = [mid], [-half.min()]
        for k in range(2):
            beyond, below = mid.copy(), mid.copy()
            beyond[k] = hi[k] + 0.25
            below[k] = lo[k] - 0.125
            points += [beyond, below]
            expected += [0.25, 0.125]
        points.append(hi + [0.3, 0.4])  # beyond a corner: 3-4-5
        expected.append(0.5)
        points.append(lo - [0.5, 1.2])  # 5-12-13
        expected.append(1.3)
        return _in_plane(points), np.array(expected)

    @staticmethod
    def reference_distance(params, xy):
        return rectangle_reference(params["lo"], params["hi"], xy)


class TestDiscContract(PlanarDomainContract):
    cases = {
        "off-origin": dict(center=[0.5, -1.0], radius=1.5),
        "small-far": dict(center=[-3.25, 7.0], radius=0.375),
        "decimal": dict(center=[0.1, 0.2], radius=0.77),
    }
    centred = True

    @staticmethod
    def build(params):
        return Disc(params["center"], params["radius"])

    @staticmethod
    def boundary(params):
        c, r = np.array(params["center"], float), float(params["radius"])
        axes = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        on_axes = c + r * axes
        exact = ((on_axes - c) == r * axes).all(axis=1)
        units = _unit_2d(np.random.default_rng(41), 50)
        xy = np.vstack([on_axes, c + r * units, c + r * (1 - 1e-12) * np.vstack([axes, units]),
                        c + r * (1 + 1e-12) * np.vstack([axes, units])])
        labels = np.concatenate([np.where(exact, MUST_CONTAIN, EITHER), np.full(50, EITHER),
                                 np.full(54, MUST_CONTAIN), np.full(54, MUST_NOT_CONTAIN)])
        return _in_plane(xy), labels

    @staticmethod
    def distance_cases(params):
        c, r = np.array(params["center"], float), float(params["radius"])
        u = np.array([3.0, -4.0]) / 5.0
        xy = np.array([c, c + 2 * r * u, c + 0.5 * r * u, c + [0.0, 3 * r]])
        return _in_plane(xy), np.array([-r, r, -0.5 * r, 2 * r])

    @staticmethod
    def reference_distance(params, xy):
        return disc_reference(params["center"], params["radius"], xy)


def _star(n, outer, inner, center=(0.0, 0.0), turn=0.1):
    angle = turn + np.pi * np.arange(2 * n) / n
    radius = np.where(np.arange(2 * n) % 2 == 0, outer, inner)
    return np.column_stack([center[0] + radius * np.cos(angle),
                            center[1] + radius * np.sin(angle)]).tolist()


# Dyadic vertices: edges along the axes hold exact boundary points.
L_SHAPE = [[0.0, 0.0], [2.0, 0.0], [2.0, 0.75], [0.75, 0.75], [0.75, 2.0], [0.0, 2.0]]
TRIANGLE = [[0.0, 0.0], [1.5, 0.25], [0.5, 1.25]]
HEXAGON = [[math.cos(a) + 0.3, math.sin(a) - 0.2] for a in np.pi / 3 * np.arange(6)]
SQUARE_CW = [[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]  # clockwise
COMB = [[0.0, 0.0], [3.0, 0.0], [3.0, 2.0], [2.5, 2.0], [2.5, 0.5], [1.75, 0.5], [1.75, 2.0],
        [1.25, 2.0], [1.25, 0.5], [0.5, 0.5], [0.5, 2.0], [0.0, 2.0]]


class TestPolygonContract(PlanarDomainContract):
    cases = {
        # (0.5, -0.5) is nearest the edge (0, 0)-(1.5, 0.25) inside its span:
        # |cross(e, p)| / |e|; (-0.3, -0.4) is nearest the vertex (0, 0).
        "triangle": dict(vertices=TRIANGLE, hand=(
            [[0.5, -0.5], [-0.3, -0.4]], [0.875 / math.sqrt(2.3125), 0.5])),
        "hexagon": dict(vertices=HEXAGON, hand=(
            [[0.3, -0.2], [0.3 + 2.0, -0.2]], [-math.sqrt(3) / 2, 1.0])),
        "square-clockwise": dict(vertices=SQUARE_CW, hand=(
            [[0.5, 0.5], [0.25, 0.5], [1.5, 0.5], [1.3, 1.4]], [-0.5, -0.25, 0.5, 0.5])),
        # In the notch of the L: the arms' inner edges, 0.75 and 0.25 away.
        "l-shape": dict(vertices=L_SHAPE, hand=(
            [[1.5, 1.5], [1.0, 1.0], [0.25, 0.25], [1.75, 0.5], [1.05, 1.15]],
            [0.75, 0.25, -0.25, -0.25, 0.3])),
        # The centre of a star of radii 1 and 0.4 is nearest its inner vertices
        # (the foot on the edges' lines falls beyond them: 0.4 cos 36 > 0.16).
        "star": dict(vertices=_star(5, 1.0, 0.4, (0.25, -0.5)), hand=(
            [[0.25, -0.5], [0.25 + 2.0 * math.cos(0.1), -0.5 + 2.0 * math.sin(0.1)]],
            [-0.4, 1.0])),
        # In the middle tooth, in the left tooth, at the mouth of the right notch.
        "comb": dict(vertices=COMB, hand=(
            [[1.5, 1.5], [0.25, 1.0], [2.0, 2.0]], [-0.25, -0.25, 0.25])),
    }

    @staticmethod
    def build(params):
        return Polygon(params["vertices"])

    @staticmethod
    def boundary(params):
        v = np.asarray(params["vertices"], float)
        rng = np.random.default_rng(42)
        size = float(np.max(v.max(axis=0) - v.min(axis=0)))
        points, normals = part_boundary(("polygon", params["vertices"]), rng, n=120)
        e = np.roll(v, -1, axis=0) - v
        aligned = np.repeat((e == 0).any(axis=1), len(points) // len(v))
        exact_on, exact_off = [], []
        for (a, b) in zip(v, np.roll(v, -1, axis=0)):
            if a[0] == b[0] or a[1] == b[1]:
                k = 0 if a[0] == b[0] else 1  # the fixed coordinate
                p = np.tile(a, (20, 1))
                other = 1 - k
                p[:, other] = rng.uniform(min(a[other], b[other]), max(a[other], b[other]), 20)
                exact_on.append(p)
        # Vertices are exactly on the boundary; for axis-aligned edges the
        # next double outward is outside.
        on = np.vstack([v, *exact_on]) if exact_on else v
        off = []
        for p, nrm in zip(points[aligned], normals[aligned]):
            q = p.copy()
            k = int(np.argmax(np.abs(nrm)))
            q[k] = np.nextafter(p[k], np.inf * nrm[k])
            off.append(q)
        off_exact = np.array(off).reshape(-1, 2)
        push = 1e-12 * size * normals
        xy = np.vstack([on, points, points - push, points + push, off_exact])
        labels = np.concatenate([
            np.full(len(on), MUST_CONTAIN),
            np.where(aligned, MUST_CONTAIN, EITHER),
            np.full(len(points), MUST_CONTAIN), np.full(len(points), MUST_NOT_CONTAIN),
            np.full(len(off_exact), MUST_NOT_CONTAIN)])
        return _in_plane(xy), labels

    @staticmethod
    def distance_cases(params):
        return _in_plane(params["hand"][0]), np.array(params["hand"][1], float)

    @staticmethod
    def reference_distance(params, xy):
        return polygon_reference(params["vertices"], xy)


# --- CSG of planar domains -----------------------------------------------------------

PLANAR_OPERATIONS = {"union": Union, "intersection": Intersection, "difference": Difference}

RECT = ("rectangle", ([0.0, 0.0], [1.0, 1.0]))
CAP = ("disc", ([1.0, 0.5], 0.4))
HOLE = ("disc", ([0.5, 0.5], 0.25))
FAR = ("disc", ([3.0, 0.5], 0.5))
STRIP = ("rectangle", ([0.5, 0.25], [2.0, 0.75]))
NOTCH = ("polygon", [[0.75, -0.5], [1.5, 0.5], [0.75, 1.5], [0.25, 0.5]])
L_PART = ("polygon", L_SHAPE)


class PlanarCSGContract(PlanarDomainContract):
    op = ""

    @classmethod
    def build(cls, params):
        return PLANAR_OPERATIONS[cls.op](*(build_part(p) for p in params["parts"]))

    @classmethod
    def reference_distance(cls, params, xy):
        return combined_distance(cls.op, [part_reference(p, xy) for p in params["parts"]])

    @classmethod
    def boundary(cls, params):
        parts = params["parts"]
        size = max(_size(build_part(p)) for p in parts)
        xy, labels = combination_boundary(cls.op, parts, part_boundary, part_reference, size,
                                          np.random.default_rng(43))
        return _in_plane(xy), labels

    @classmethod
    def distance_cases(cls, params):
        return _in_plane(params["hand"][0]), np.array(params["hand"][1], float)

    def test_combination_is_two_dimensional(self, domain, params):
        assert domain.dim == 2
        assert len(domain.parts) == len(params["parts"])


class TestPlanarUnionContract(PlanarCSGContract):
    op = "union"
    cases = {
        "rectangle-and-disc": dict(parts=[RECT, CAP], hand=(
            [[-0.25, 0.5], [1.6, 0.5], [0.5, 0.5]], [0.25, 0.2, -0.5])),
        "disjoint": dict(parts=[RECT, FAR], hand=(
            [[-0.5, 0.5], [3.0, 0.5], [1.5, 0.5]], [0.5, -0.5, 0.5])),
        "three-parts": dict(parts=[RECT, CAP, STRIP], hand=(
            [[-0.25, 0.5], [2.25, 0.5]], [0.25, 0.25])),
        "l-and-notch": dict(parts=[L_PART, NOTCH], hand=([[-0.5, 1.0]], [0.5])),
    }


class TestPlanarIntersectionContract(PlanarCSGContract):
    op = "intersection"
    cases = {
        "rectangle-and-disc": dict(parts=[RECT, CAP], hand=(
            [[0.9, 0.5], [0.5, 0.5]], [-0.1, 0.1])),
        "rectangle-and-strip": dict(parts=[RECT, STRIP], hand=(
            [[0.75, 0.5], [0.75, 1.0]], [-0.25, 0.25])),
        "l-and-rectangle": dict(parts=[L_PART, ("rectangle", ([0.25, 0.25], [1.5, 1.5]))],
                                hand=([[0.5, 0.5], [1.25, 1.25]], [-0.25, 0.5])),
    }


class TestPlanarDifferenceContract(PlanarCSGContract):
    op = "difference"
    pad_grows = False
    exact_crossings = False
    cases = {
        "rectangle-minus-cap": dict(parts=[RECT, CAP], hand=(
            [[0.5, 0.5], [1.2, 0.5], [0.25, 0.5]], [-0.1, 0.2, -0.25])),
        "rectangle-minus-hole": dict(parts=[RECT, HOLE], hand=(
            [[0.5, 0.5], [0.5, 0.85], [0.5, 1.25]], [0.25, -0.1, 0.25])),
        "rectangle-minus-two": dict(parts=[RECT, HOLE, STRIP], hand=(
            [[0.5, 0.5], [0.25, 0.9]], [0.25, -0.1])),
        "l-minus-disc": dict(parts=[L_PART, ("disc", ([0.375, 0.375], 0.25))], hand=(
            [[0.375, 0.375], [1.5, 0.375]], [0.25, -0.375])),
    }


# --- CSG volumes (areas) ----------------------------------------------------------------


def _lens_area(r1, r2, d):
    """Area of the intersection of two discs (closed form)."""
    a1 = r1 * r1 * math.acos((d * d + r1 * r1 - r2 * r2) / (2 * d * r1))
    a2 = r2 * r2 * math.acos((d * d + r2 * r2 - r1 * r1) / (2 * d * r2))
    return a1 + a2 - 0.5 * math.sqrt((-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2))


def test_planar_exact_areas_where_they_follow():
    rect, far, hole = Rectangle([0, 0], [1, 1]), Disc([3, 0.5], 0.5), Disc([0.5, 0.5], 0.25)
    disjoint = rect | far
    assert disjoint.volume == 1.0 + math.pi * 0.25 and disjoint.volume_rel_error == 0
    minus = rect - hole
    assert minus.volume == 1.0 - math.pi * 0.0625 and minus.volume_rel_error == 0
    inner = rect & hole
    assert inner.volume == math.pi * 0.0625 and inner.volume_rel_error == 0
    # A convex polygon holding a disc: the disc's area is removed exactly.
    diamond = Polygon([[0.5, -0.5], [1.5, 0.5], [0.5, 1.5], [-0.5, 0.5]])
    assert (diamond - hole).volume == 2.0 - math.pi * 0.0625
    # Overlapping rectangles: inclusion and exclusion, by hand 1 + 0.75 - 0.25.
    strip = Rectangle([0.5, 0.25], [2.0, 0.75])
    both = rect | strip
    assert both.volume == pytest.approx(1.5, rel=1e-15) and both.volume_rel_error == 0
    assert (rect & strip).volume == pytest.approx(0.25, rel=1e-15)
    assert (rect - strip).volume == pytest.approx(0.75, rel=1e-15)
    # A disjoint union of polygons.
    far_triangle = Polygon([[5, 5], [6, 5], [5, 6]])
    assert (Polygon(L_SHAPE) | far_triangle).volume == 4 - 1.25 ** 2 + 0.5


@pytest.mark.parametrize("r1, r2, d", [(1.0, 1.0, 1.0), (0.5, 0.8, 0.9), (1.0, 0.3, 0.85)])
def test_overlapping_discs_against_the_lens(r1, r2, d):
    a, b = Disc([0.1, -0.2], r1), Disc([0.1 + d * 0.6, -0.2 + d * 0.8], r2)
    lens = _lens_area(r1, r2, d)
    for combination, exact in ((a | b, math.pi * (r1 * r1 + r2 * r2) - lens), (a & b, lens),
                               (a - b, math.pi * r1 * r1 - lens)):
        error = combination.volume_rel_error * combination.volume
        assert 0 < error < 0.01 * exact
        assert abs(combination.volume - exact) <= 4 * error, (
            f"{combination!r}: {combination.volume!r} vs {exact!r} +- {error!r}")


def test_non_convex_polygon_is_not_taken_for_convex():
    # The hole's bounding square lies in the L's bounding box but reaches the
    # notch: the exact rule must not remove the disc's whole area.
    ell, disc = Polygon(L_SHAPE), Disc([0.9, 0.9], 0.3)
    part_in_notch = ell & disc
    points = _in_plane(np.random.default_rng(13).uniform(0.6, 1.2, size=(400_000, 2)))
    estimate = 0.36 * float(np.mean(ell.contains(points) & disc.contains(points)))
    assert abs(part_in_notch.volume - estimate) < 0.01 * estimate
    assert part_in_notch.volume < 0.9 * disc.volume


def test_csg_refuses_mixing_dimensions():
    for make in (lambda: Rectangle([0, 0], [1, 1]) | Box([0, 0, 0], [1, 1, 1]),
                 lambda: Sphere([0, 0, 0], 1.0) - Disc([0, 0], 0.5),
                 lambda: Intersection(Disc([0, 0], 1.0), Sphere([0, 0, 0], 1.0))):
        with pytest.raises(DomainError, match="cannot mix two- and three-dimensional"):
            make()


def test_planar_csg_spec_round_trip():
    combination = (Rectangle([0, 0], [1, 1]) - Disc([0.5, 0.5], 0.25)) | Polygon(TRIANGLE)
    again = from_spec(json.loads(json.dumps(combination.spec())))
    assert again.dim == 2 and repr(again) == repr(combination)


# --- bad input ----------------------------------------------------------------------------


@pytest.mark.parametrize("make, match", [
    (lambda: Rectangle([0, 0], [1]), r"hi must be two finite numbers.*\[1\]"),
    (lambda: Rectangle([0, 0, 0], [1, 1]), r"lo must be two finite numbers"),
    (lambda: Rectangle([True, 0], [1, 1]), r"lo must be two finite numbers \(x, y\), got \[True, 0\]"),
    (lambda: Rectangle([0, float("nan")], [1, 1]), r"lo must be two finite numbers.*nan"),
    (lambda: Rectangle([0, 0], [1, 0]), r"hi > lo.*hi=\[1.0, 0.0\]"),
    (lambda: Disc([0, 0, 0], 1.0), r"center must be two finite numbers"),
    (lambda: Disc([0, 0], True), r"radius must be a positive finite number, got True"),
    (lambda: Disc([0, 0], -1.0), r"radius must be a positive finite number, got -1.0"),
    (lambda: Disc([0, np.inf], 1.0), r"center must be two finite numbers"),
    (lambda: Polygon([[0, 0], [1, 0]]), r"at least 3 vertices, got 2"),
    (lambda: Polygon([[0, 0, 0], [1, 0, 0], [0, 1, 0]]), r"\(k, 2\) array"),
    (lambda: Polygon([[0, 0], [1, False], [0, 1]]), r"\(k, 2\) array"),
    (lambda: Polygon([[0, 0], [1, 0], [1, float("nan")]]), r"\(k, 2\) array"),
    (lambda: Polygon([[0, 0], [1, 0], [1, 0], [0, 1]]), r"vertices 1 and 2 are the same point"),
    (lambda: Polygon([[0, 0], [1, 0], [0, 1], [0, 0]]), r"vertices 3 and 0 are the same point"),
    (lambda: Polygon([[0, 0], [1, 1], [2, 2]]), r"non-zero area"),
    (lambda: Polygon([[0, 0], [2, 2], [2, 0], [0, 1]]), r"edges 0 .* and 2 .* intersect"),
    # A vertex touching an edge: edges 0 and 2 meet at (1, 0).
    (lambda: Polygon([[0, 0], [2, 0], [2, 2], [1, 0], [0, 2]]),
     r"edges 0 \(\[0.0, 0.0\] to \[2.0, 0.0\]\) and 2 \(\[2.0, 2.0\] to \[1.0, 0.0\]\) intersect"),
    (lambda: Polygon([[0, 0], [2, 0], [1, 0], [1, 1]]), r"edges 0 .* and 1 .* overlap"),
])
def test_bad_input_is_refused_by_name(make, match):
    with pytest.raises(DomainError, match=match):
        make()


def test_flat_forms():
    assert repr(from_flat("rectangle", [0, 0, 2, 1])) == "Rectangle(lo=[0.0, 0.0], hi=[2.0, 1.0])"
    assert repr(from_flat("disc", [0.5, -1, 2])) == "Disc(center=[0.5, -1.0], radius=2.0)"
    with pytest.raises(DomainError, match="rectangle takes 4 numbers, got 3"):
        from_flat("rectangle", [0, 0, 1])
    with pytest.raises(DomainError, match="polygon vertices must be a list"):
        from_flat("polygon", [])
    with pytest.raises(DomainError, match="polygon vertex 1 must be 2 numbers"):
        from_spec({"kind": "polygon", "vertices": [[0, 0], [1, 0, 3], [0, 1]]})
    with pytest.raises(DomainError, match="disc radius must be a number"):
        from_spec({"kind": "disc", "center": [0, 0], "radius": "1"})


def test_planar_names_are_exported():
    for name in ("Rectangle", "Disc", "Polygon"):
        assert name in ase_sph.__all__ and getattr(ase_sph, name).dim == 2


# --- fills -----------------------------------------------------------------------------

def _hexagonal_points(origin, h0, lo, hi):
    """Every point origin + i a1 + j a2 of the hexagonal lattice (primitive vectors
    a1 = (h0, 0), a2 = (h0/2, sqrt(3) h0/2)) in the rectangle [lo, hi], and (i, j)."""
    a1, a2 = np.array([h0, 0.0]), np.array([0.5 * h0, 0.5 * SQRT3 * h0])
    reach = float(np.abs(np.concatenate([lo - origin[:2], hi - origin[:2]])).max())
    n = math.ceil(2 * reach / (0.5 * h0)) + 2  # |i a1 + j a2| >= |j| sqrt(3)/2 h0 and more
    i, j = (a.reshape(-1) for a in np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1),
                                               indexing="ij"))
    xy = origin[:2] + i[:, None] * a1 + j[:, None] * a2
    keep = ((xy >= lo) & (xy <= hi)).all(axis=1)
    return xy[keep], np.column_stack([i, j])[keep]


def _lattice_keys(xy, origin, h0):
    """(i, j) of points of the hexagonal lattice, found by solving with the primitive vectors."""
    basis = np.array([[h0, 0.0], [0.5 * h0, 0.5 * SQRT3 * h0]])
    ij = np.linalg.solve(basis.T, (xy - origin[:2]).T).T
    keys = np.round(ij).astype(np.int64)
    assert np.abs(ij - keys).max() < 1e-9
    return keys[np.lexsort(keys.T[::-1])]


@pytest.mark.parametrize("nx, ny, corner", [(10, 6, [0.0, 0.0]), (7, 3, [-1.234, 0.5678])])
def test_hexagonal_fill_of_whole_periods(nx, ny, corner):
    h0, rho = 0.1, 1000.0
    lo = np.array(corner)
    hi = lo + [nx * h0, ny * SQRT3 * h0]
    rectangle = Rectangle(lo, hi)
    particles = ase_sph.fill(rectangle, ase_sph.net("hexagonal", spacing=h0), density=rho)
    area = (hi[0] - lo[0]) * (hi[1] - lo[1])
    assert len(particles) == 2 * nx * ny  # area / (sqrt(3)/2 h0^2), the cell holding 2
    assert round(area / (SQRT3 / 2 * h0 * h0)) == len(particles)
    assert np.all(particles.positions[:, 2] == 0.0)
    assert float(np.sum(particles.masses)) == pytest.approx(rho * area, rel=1e-12)
    assert rectangle.contains(particles.positions).all()
    # Nearest neighbours at h0, as a hexagonal net has.
    xy = particles.positions[:, :2]
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(len(xy)) * 1e9
    np.testing.assert_allclose(gaps.min(axis=1), h0, rtol=1e-9)
    assert ase_sph.count(rectangle, ase_sph.net("hexagonal", spacing=h0)) == len(particles)


def test_square_fill_of_a_rectangle():
    c = 0.05
    rectangle = Rectangle([0.3, -0.2], [0.3 + 12 * c, -0.2 + 5 * c])
    particles = ase_sph.fill(rectangle, ase_sph.net("square", spacing=c), density=2.0)
    assert len(particles) == 60
    assert np.all(particles.positions[:, 2] == 0.0)
    assert float(np.sum(particles.masses)) == pytest.approx(2.0 * 12 * 5 * c * c, rel=1e-12)


def test_periodic_fill_of_a_commensurate_rectangle():
    h0 = 0.2
    rectangle = Rectangle([0.0, 0.0], [8 * h0, 4 * SQRT3 * h0])
    net = ase_sph.net("hexagonal", spacing=h0)
    particles = ase_sph.fill(rectangle, net, density=1.0, periodic=True)
    assert particles.periodic and len(particles) == 64
    assert np.all(particles.positions[:, 2] == 0.0)
    hi = np.asarray(rectangle.bounds[1])
    assert (particles.positions[:, :2] < hi[:2]).all()
    with pytest.raises(InputError, match="whole lattice vectors"):
        ase_sph.fill(Rectangle([0.0, 0.0], [8.5 * h0, 4 * SQRT3 * h0]), net, density=1.0,
                     periodic=True)


def test_fill_refuses_a_net_of_the_other_dimension():
    with pytest.raises(DomainError, match="3-dimensional fcc net cannot fill the 2-dimensional"):
        ase_sph.fill(Rectangle([0, 0], [1, 1]), ase_sph.net("fcc", spacing=0.1), density=1.0)
    with pytest.raises(DomainError, match="2-dimensional hexagonal net cannot fill the "
                                          "3-dimensional domain Box"):
        ase_sph.fill(Box([0, 0, 0], [1, 1, 1]), ase_sph.net("hexagonal", spacing=0.1),
                     density=1.0)
    with pytest.raises(DomainError, match="2-dimensional square net cannot fill the 3-dim"):
        ase_sph.fill(Sphere([0, 0, 0], 1.0), ase_sph.net("square", spacing=0.1), density=1.0)


def _brute_fill_check(domain, inside_by_hand, distance_by_hand, h0):
    origin = np.array([0.0123, -0.0456, 0.0])
    lo, hi = (np.asarray(a)[:2] for a in domain.bounds)
    xy, _ = _hexagonal_points(origin, h0, lo - h0, hi + h0)
    # Lattice points at the boundary would hang on the fill's boundary rule (1e-6 h0).
    assert np.abs(distance_by_hand(xy)).min() > 1e-4 * h0
    expected = xy[inside_by_hand(xy)]
    assert len(expected) > 100
    particles = ase_sph.fill(domain, ase_sph.net("hexagonal", spacing=h0), density=1.0,
                             origin=origin)
    assert np.all(particles.positions[:, 2] == 0.0)
    np.testing.assert_array_equal(_lattice_keys(particles.positions[:, :2], origin, h0),
                                  _lattice_keys(expected, origin, h0))


def test_disc_fill_equals_brute_force():
    center, radius, h0 = np.array([0.03, -0.02]), 0.47, 0.05
    _brute_fill_check(Disc(center, radius),
                      lambda xy: np.hypot(*(xy - center).T) <= radius,
                      lambda xy: np.hypot(*(xy - center).T) - radius, h0)


@pytest.mark.parametrize("vertices", [L_SHAPE, _star(5, 1.0, 0.4, (0.25, -0.5)), COMB],
                         ids=["l-shape", "star", "comb"])
def test_polygon_fill_equals_brute_force(vertices):
    def distance(xy):
        return polygon_reference(vertices, xy)

    _brute_fill_check(Polygon(vertices), lambda xy: winding_number(vertices, xy) != 0, distance,
                      0.05)


def test_planar_csg_fill_equals_brute_force():
    rect, hole = Rectangle([0.0, 0.0], [1.0, 1.0]), Disc([0.5, 0.5], 0.3)
    _brute_fill_check(
        rect - hole,
        lambda xy: ((xy >= 0) & (xy <= 1)).all(axis=1) & (np.hypot(*(xy - 0.5).T) >= 0.3),
        lambda xy: np.minimum(np.abs(rectangle_reference([0, 0], [1, 1], xy)),
                              np.abs(np.hypot(*(xy - 0.5).T) - 0.3)), 0.05)
