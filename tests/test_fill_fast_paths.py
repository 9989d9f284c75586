"""The fast row fill of Sphere and Cylinder: counted exactly first, then written in place.

Checked against two independent references:

- brute force: every lattice point of a generous integer range, kept where
  the domain's signed distance is within the boundary rule (``tol * spacing``);
- the candidate-by-candidate row path (``_RowPath.tested_pieces``, the rule
  on every candidate), bit for bit and in order.

The cases put lattice points exactly on the surface and rows that touch it
in one point (tangent rows), on nets turned by ``ase_sph.orient`` and by
arbitrary rotations, at generic origins.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brute import kept_lattice_points, lattice_candidates, rotated_net

import ase_sph
from ase_sph import Cylinder, Sphere, fill, orient
from ase_sph.generate import points
from ase_sph.generate.paths import row_path, rows, writer
from ase_sph.generate.plan import count, iter_chunks, plan_fill
from ase_sph.generate.collect import collect
from ase_sph.generate.origin import default_origin
from ase_sph.generate.points import LatticePoints
from ase_sph.sph.membership import fill_membership
from ase_sph.lattice.shells import DEFAULT_TOL


def _turned(name: str, angle: float, axis) -> object:
    atoms = ase_sph.net(name, spacing=1.0).copy()
    atoms.rotate(angle, axis, rotate_cell=True)
    return atoms


NETS = {
    "fcc": lambda: ase_sph.net("fcc", spacing=1.0),
    "cubic": lambda: ase_sph.net("cubic", spacing=1.0),
    "hcp": lambda: ase_sph.net("hcp", spacing=1.0),
    "fcc-111": lambda: orient(ase_sph.net("fcc", spacing=1.0), z=(1, 1, 1)),
    "bcc-110": lambda: orient(ase_sph.net("bcc", spacing=1.0), z=(1, 1, 0)),
    "fcc-turned": lambda: _turned("fcc", 23.0, (1, 2, 3)),
    "hcp-turned": lambda: _turned("hcp", 71.0, (-2, 1, 0.5)),
}
ORIGINS = {"default": None, "generic": [0.0123, -0.0456, 0.0789], "far": [40.31, -17.9, 8.05]}


def _domains(origin):
    """Shapes about the origin's neighbourhood (the lattice follows the origin)."""
    c = np.zeros(3) if origin is None else np.asarray(origin)
    return {
        "sphere": Sphere(c + [0.03, -0.02, 0.05], 4.3),
        "sphere-small": Sphere(c + [0.4, 0.1, -0.3], 1.2),
        "cylinder-z": Cylinder(c + [0.0, 0.1, 0.0], [0, 0, 1], 2.6, 7.0),
        "cylinder-x": Cylinder(c + [0.2, 0.0, 0.1], [1, 0, 0], 3.1, 5.0),
        "cylinder-tilted": Cylinder(c + [0.3, 0.1, -0.2], [1, 2, 2], 2.2, 6.0),
    }


def brute_force(domain, atoms, origin, tol=DEFAULT_TOL):
    """Keys (n0, n1, n2, site) and positions of every lattice point the rule keeps (spacing 1)."""
    return kept_lattice_points(domain, atoms, origin, tol * 1.0)


def _keys(ps) -> np.ndarray:
    return np.column_stack([np.asarray(ps.columns["cell_index"], dtype=np.int64),
                            np.asarray(ps.columns["site"], dtype=np.int64)])


def _assert_matches_brute_force(ps, domain, atoms, origin):
    keys, points = brute_force(domain, atoms, origin)
    ours = _keys(ps)
    assert len(ours) == len(keys)
    order_ours, order_brute = np.lexsort(ours.T[::-1]), np.lexsort(keys.T[::-1])
    assert np.array_equal(ours[order_ours], keys[order_brute])
    scale = 1.0 + float(np.abs(points).max())
    assert np.allclose(np.asarray(ps.positions)[order_ours], points[order_brute],
                       rtol=0, atol=1e-12 * scale)


def _slow_path(plan) -> LatticePoints:
    """The row path candidate by candidate: the rule on every candidate."""
    return LatticePoints.join(list(plan.path.tested_pieces()))


def _assert_same_bits(ps, points: LatticePoints):
    assert np.asarray(ps.positions).tobytes() == points.positions.tobytes()
    assert np.asarray(ps.columns["cell_index"]).tobytes() == points.cell_index.tobytes()
    assert np.asarray(ps.columns["site"]).tobytes() == points.site.tobytes()


@pytest.mark.parametrize("origin", list(ORIGINS))
@pytest.mark.parametrize("net_name", list(NETS))
@pytest.mark.parametrize("domain_name", list(_domains(None)))
def test_fast_fill_is_brute_force_and_the_row_path(domain_name, net_name, origin):
    atoms = NETS[net_name]()
    domain = _domains(ORIGINS[origin])[domain_name]
    plan = plan_fill(domain, atoms, origin=ORIGINS[origin])
    assert isinstance(plan.path, row_path.RowPath)
    assert plan.path.runs() is not None  # the fast path is taken
    ps = fill(domain, atoms, density=1.0, origin=ORIGINS[origin])
    _assert_same_bits(ps, _slow_path(plan))
    _assert_matches_brute_force(ps, domain, atoms, plan.setup.origin)
    assert count(domain, atoms, origin=ORIGINS[origin]) == len(ps)


def _boundary_cases():
    """Spheres and cylinders through lattice points, with rows tangent to them."""
    sc = ase_sph.net("cubic", spacing=1.0)
    fcc = ase_sph.net("fcc", spacing=1.0)
    a = float(fcc.cell.lengths()[0])
    return {
        # Radius 3: rows (3, 0, z) and (0, 3, z) touch the sphere at one lattice point.
        "sc-sphere-tangent-rows": (Sphere([0, 0, 0], 3.0), sc, [0.0, 0.0, 0.0]),
        # Radius sqrt(5): many lattice points on the surface, tangent rows (2, 1, z).
        "sc-sphere-sqrt5": (Sphere([0, 0, 0], math.sqrt(5.0)), sc, [0.0, 0.0, 0.0]),
        # An fcc shell radius: every point of the shell on the surface.
        "fcc-sphere-shell": (Sphere([0, 0, 0], 2.0), fcc, [0.0, 0.0, 0.0]),
        "fcc-sphere-shell-far": (Sphere([12 * a, -7 * a, 3 * a], 2.0), fcc,
                                 [12 * a, -7 * a, 3 * a]),
        # Cylinder along the rows: whole rows on the curved surface, ends on lattice planes.
        "sc-cylinder-z-on-rows": (Cylinder([0, 0, 0], [0, 0, 1], math.sqrt(8.0), 6.0), sc,
                                  [0.0, 0.0, 0.0]),
        # Cylinder across the rows: rows (x, 2, z) tangent to the curved surface.
        "sc-cylinder-x-tangent": (Cylinder([0, 0, 0], [1, 0, 0], 2.0, 4.0), sc,
                                  [0.0, 0.0, 0.0]),
        # Ends through lattice planes of a turned net.
        # Ends on (111) lattice planes of a turned net (two layers either side).
        "fcc-111-cylinder": (Cylinder([0, 0, 0], [0, 0, 1], 2.5, 4 * math.sqrt(2.0 / 3.0)),
                             orient(fcc, z=(1, 1, 1)), [0.0, 0.0, 0.0]),
    }


@pytest.mark.parametrize("case", list(_boundary_cases()))
def test_points_on_the_surface_and_tangent_rows(case):
    domain, atoms, origin = _boundary_cases()[case]
    plan = plan_fill(domain, atoms, origin=origin)
    assert plan.path.runs() is not None
    ps = fill(domain, atoms, density=1.0, origin=origin)
    _assert_same_bits(ps, _slow_path(plan))
    _assert_matches_brute_force(ps, domain, atoms, np.asarray(origin, dtype=float))
    # The surface points are there: the closed domain keeps them.
    distance = domain.signed_distance(np.asarray(ps.positions))
    assert (np.abs(distance) < 1e-9).sum() > 0


def test_tangent_row_keeps_its_single_point():
    sc = ase_sph.net("cubic", spacing=1.0)
    ps = fill(Sphere([0, 0, 0], 3.0), sc, density=1.0, origin=[0, 0, 0])
    keys = _keys(ps)
    on_row = keys[(keys[:, 0] == 3) & (keys[:, 1] == 0)]
    assert on_row[:, 2].tolist() == [0]


@pytest.mark.parametrize("size", [1, 997, 10**6])
def test_chunks_agree_with_the_fast_fill(size):
    atoms = NETS["fcc-turned"]()
    domain = Cylinder([0.3, 0.1, -0.2], [1, 2, 2], 3.2, 8.0)
    ps = fill(domain, atoms, density=1.0)
    chunks = list(iter_chunks(domain, atoms, chunk_particles=size))
    joined = LatticePoints(*(np.concatenate([getattr(c, name) for c in chunks])
                             for name in ("positions", "cell_index", "site")))
    _assert_same_bits(ps, joined)
    plan = plan_fill(domain, atoms)
    for k in {0, plan.n_chunks(size) // 2, plan.n_chunks(size) - 1}:
        chunk = plan.chunk(k, size)
        assert np.asarray(ps.positions)[chunk.start:chunk.stop].tobytes() == \
            chunk.positions.tobytes()


def test_membership_order_keys_follow_the_fast_fill():
    atoms = NETS["hcp-turned"]()
    domain = Sphere([0.1, 0.2, 0.3], 5.0)
    ps = fill(domain, atoms, density=1.0)
    membership = fill_membership(plan_fill(domain, atoms))
    held, keys = membership.held_keys(np.asarray(ps.columns["cell_index"]),
                                      np.asarray(ps.columns["site"]))
    assert held and keys is not None and bool((np.diff(keys) > 0).all())


def test_limit_is_checked_on_the_exact_count_before_allocating():
    atoms = ase_sph.net("fcc", spacing=1.0)
    domain = Sphere([0, 0, 0], 6.0)
    n = count(domain, atoms)
    plan = plan_fill(domain, atoms)
    assert len(collect(plan.path, max_particles=n).site) == n
    with pytest.raises(ase_sph.MemoryLimitError, match=f"{n} particles"):
        collect(plan.path, max_particles=n - 1)


def test_writer_handles_empty_and_single_point_rows():
    atoms = ase_sph.net("cubic", spacing=1.0)
    # A sphere smaller than a cell around one lattice point: one particle.
    ps = fill(Sphere([0, 0, 0], 0.3), atoms, density=1.0, origin=[0, 0, 0])
    assert len(ps) == 1 and np.asarray(ps.positions).tolist() == [[0.0, 0.0, 0.0]]


def test_rows_the_windows_do_not_settle_are_tested_whole(monkeypatch):
    # With no safe margin at all the windows settle nothing: every row is tested whole.
    atoms = NETS["fcc-turned"]()
    domain = Sphere([0.03, -0.02, 0.05], 4.3)
    ps = fill(domain, atoms, density=1.0)
    monkeypatch.setattr(row_path, "rounding_margin", lambda *args: 1e300)
    again = fill(domain, atoms, density=1.0)
    _assert_same_bits(again, LatticePoints(np.asarray(ps.positions),
                                           np.asarray(ps.columns["cell_index"]),
                                           np.asarray(ps.columns["site"])))


def _every_candidate_tested(path) -> row_path.StretchRanges:
    """The ranges of every stretch of ``path`` with each of its candidates tested by the rule."""
    k = path.rows.lengths.size
    full = row_path.StretchRanges(np.ones(k, np.int64), np.zeros(k, np.int64),
                                np.zeros(k, np.int64), np.ones(k, bool))
    path._full(path.rows, np.arange(k), *full)
    return full


@pytest.mark.parametrize("net_name", ["fcc-turned", "hcp", "bcc-110"])
@pytest.mark.parametrize("domain_name", list(_domains(None)))
def test_window_ranges_equal_every_candidate_tested(domain_name, net_name):
    """The ends found from two candidates each are those of the rule on the whole row."""
    atoms = NETS[net_name]()
    path = plan_fill(_domains(None)[domain_name], atoms).path
    ranges = path.inside_ranges()
    full = _every_candidate_tested(path)
    for ours, theirs in zip(ranges, full):
        assert np.array_equal(ours, theirs)


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_chunks_are_made_from_counted_runs_with_the_tested_bits(shape):
    # pieces() writes counted runs group by group; tested_pieces() tests every candidate.
    atoms = rotated_net("fcc")
    domain = (Sphere([0.3, -0.2, 0.1], 9.5) if shape == "sphere"
              else Cylinder([0.0, 0.0, 0.0], [1.0, 2.0, 2.0], 4.0, 15.0))
    plan = plan_fill(domain, atoms)
    fast = LatticePoints.join(list(plan.path.pieces()))
    tested = LatticePoints.join(list(plan.path.tested_pieces()))
    assert len(fast.site) == len(tested.site) > 1000
    for name in ("positions", "cell_index", "site"):
        assert getattr(fast, name).tobytes() == getattr(tested, name).tobytes()


def test_the_runs_span_only_the_rows_that_hold_points():
    # Rows the padded chord meets but that keep no point must not widen the table of n2.
    atoms = ase_sph.net("fcc", spacing=1.0)
    domain = Cylinder([0.0, 0.0, 4.0e4], [1.0, 2.0, 2.0], 3.0, 12.0)
    plan = plan_fill(domain, atoms)
    runs = plan.path.kept_runs(plan.path.runs())
    assert (runs.counts == 0).any() and runs.total > 100
    ps = fill(domain, atoms, density=1.0)
    n2 = ps.columns["cell_index"][:, 2]
    assert runs.span == (int(n2.min()), int(n2.max()) + 1)


@pytest.mark.parametrize("net_name", ["fcc", "fcc-turned", "hcp-turned"])
@pytest.mark.parametrize("beyond", [0.5, 0.999, 1.001, 1.5, 1.999, 2.001, 3.0])
@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_points_within_twice_the_rule_of_the_surface_are_decided_by_the_rule(
        shape, beyond, net_name):
    # A radius puts every point of one shell at `beyond` times the rule's reach
    # outside: inside the chord grown by twice the reach when beyond < 2, where the
    # window's one candidate at each end must decide it (kept only for beyond <= 1).
    atoms = NETS[net_name]()
    plan_origin = default_origin(Sphere([0, 0, 0], 1.0), atoms)
    keys, points = lattice_candidates(Sphere(plan_origin, 6.0), atoms, plan_origin)
    distance = np.linalg.norm(points - plan_origin, axis=1)
    shell = np.sort(distance[(distance > 3.5) & (distance < 5.0)])[0]
    radius = shell - beyond * DEFAULT_TOL
    domain = (Sphere(plan_origin, radius) if shape == "sphere"
              else Cylinder(plan_origin, [0.3, -0.2, 1.0], radius, 2.0 * radius))
    ps = fill(domain, atoms, density=1.0, origin=plan_origin)
    _assert_matches_brute_force(ps, domain, atoms, plan_origin)
    assert _slow_path(plan_fill(domain, atoms, origin=plan_origin)).site.tobytes() == \
        np.asarray(ps.columns["site"]).tobytes()


def _surface_samples(shape, count=20000, seed=3):
    """Points on the shape's boundary (a box's corners, a ball's sphere, a cylinder's rims)."""
    rng = np.random.default_rng(seed)
    if isinstance(shape, ase_sph.Box):
        corners = np.array(np.meshgrid([0, 1], [0, 1], [0, 1])).reshape(3, -1).T
        return shape.lo + corners * (shape.hi - shape.lo)
    if isinstance(shape, Sphere):
        u = rng.standard_normal((count, 3))
        return shape.center + shape.radius * u / np.linalg.norm(u, axis=1)[:, None]
    e1 = np.cross(shape.axis, np.eye(3)[int(np.argmin(np.abs(shape.axis)))])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(shape.axis, e1)
    angle = rng.uniform(0, 2 * np.pi, count)
    rim = shape.radius * (np.cos(angle)[:, None] * e1 + np.sin(angle)[:, None] * e2)
    ends = np.where(rng.random(count) < 0.5, -0.5, 0.5)[:, None] * shape.length * shape.axis
    return shape.center + rim + ends


@pytest.mark.parametrize("shape", [
    ase_sph.Box([-1.0, 0.5, 2.0], [3.0, 1.5, 2.5]),
    Sphere([0.3, -0.2, 1.0], 2.5),
    Cylinder([0.1, 0.2, 0.3], [1, 2, 2], 1.5, 4.0),
    Cylinder([0.0, 0.0, 0.0], [0, 0, 1], 2.0, 1.0),
])
def test_support_is_the_largest_projection_of_the_boundary(shape):
    samples = _surface_samples(shape)
    rng = np.random.default_rng(8)
    for u in rng.standard_normal((40, 3)):
        u /= np.linalg.norm(u)
        sampled = float((samples @ u).max())
        support = shape.support(u)
        # Sampled rims fall short of the support by at most the samples' spacing.
        assert sampled <= support + 1e-12
        assert support - sampled <= 1e-3 * (1.0 + abs(support))


@pytest.mark.parametrize("net_name", ["fcc", "fcc-turned", "hcp-turned", "bcc-110"])
@pytest.mark.parametrize("domain_name", ["sphere", "cylinder-tilted", "cylinder-x"])
def test_pruned_rows_are_every_row_that_meets_the_shape(domain_name, net_name):
    """The n1 ranges from the shape's support keep every row whose chord is not empty."""
    atoms = NETS[net_name]()
    domain = _domains(None)[domain_name]
    setup = plan_fill(domain, atoms).setup
    cell = np.asarray(atoms.cell[:])
    fractions = atoms.get_scaled_positions(wrap=False)
    start, stop = points.index_ranges(cell, setup.origin, *domain.bounds)
    n0 = np.arange(start[0], stop[0] + 1)
    n1 = np.arange(start[1], stop[1] + 1)
    pad = 2.0 * setup.eps
    bases = rows.row_bases(cell, fractions, setup.origin, n0, n1)
    # The box's rows, bit for bit ((n0 c0 + n1 c1) + f_b @ cell) + origin, by broadcasting.
    sites = fractions @ cell
    expected = ((n0[:, None, None, None] * cell[0] + n1[None, :, None, None] * cell[1])
                + sites[None, None, :, :]) + setup.origin
    assert bases.tobytes() == expected.reshape(-1, 3).tobytes()
    row, _, _ = domain.intervals(bases, cell[2], pad)
    keys = rows.row_keys(n0, n1, len(fractions), row)
    lo, hi = rows.n1_ranges(cell, fractions, setup.origin, domain, n0, n1, pad)
    at = keys[:, 0] - n0[0]
    assert ((keys[:, 1] >= lo[at]) & (keys[:, 1] <= hi[at])).all()
    # The ranges prune: they hold fewer rows than the bounding box.
    assert np.maximum(hi - lo + 1, 0).sum() < n1.size * n0.size
    # And the ragged rows are the box's rows, bit for bit.
    width = np.maximum(hi - lo + 1, 0)
    chunks = rows.RowBlocks(cell, fractions, setup.origin, n0, n1, (lo, width))
    ragged_all = rows.ragged_rows(cell, fractions, setup.origin, n0, lo, width)[0]
    # Made block by block, the ragged rows are those made at once, bit for bit.
    made = [(block, offset) for block, offset in chunks]
    assert [offset for _, offset in made] == list(range(0, chunks.rows, rows._STRETCH_ROWS))
    ragged = np.concatenate([block for block, _ in made])
    assert chunks.rows == len(ragged_all) and ragged.tobytes() == ragged_all.tobytes()
    ragged_keys = rows.RowKeys(chunks.keys, np.arange(chunks.rows))
    ragged_keys = np.asarray(ragged_keys)  # made when read
    index = ((ragged_keys[:, 0] - n0[0]) * n1.size + (ragged_keys[:, 1] - n1[0])) * len(
        fractions) + ragged_keys[:, 2]
    assert ragged.tobytes() == bases[index].tobytes()
    # Rows of the box, numbered as _row_bases numbers them and made in its chunks.
    box = rows.RowBlocks(cell, fractions, setup.origin, n0, n1)
    again = np.concatenate([chunk for chunk, _ in box])
    assert again.tobytes() == bases.tobytes()
    some = np.arange(0, len(bases), 7)
    assert np.array_equal(box.keys(some), rows.row_keys(n0, n1, len(fractions), some))


@pytest.mark.parametrize("shape", [
    ase_sph.Box([-3.1, -2.2, -4.0], [2.9, 3.3, 1.7]),
    Sphere([0.3, -0.2, 0.1], 4.1),
    Cylinder([0.1, 0.2, 0.3], [1, 2, 2], 2.5, 7.0),
])
@pytest.mark.parametrize("pad", [0.0, -0.3, 0.7])
def test_chords_of_several_pads_are_each_pads_chord(shape, pad):
    # _chords shares the terms of its pads: each chord is still chord()'s, bit for bit.
    rng = np.random.default_rng(5)
    points = rng.uniform(-6.0, 6.0, (4000, 3))
    direction = np.array([0.3, -1.1, 0.8])
    chords = shape._chords(points, direction, (pad, 2.0 * pad + 0.1, pad))
    for got, p in zip(chords, (pad, 2.0 * pad + 0.1, pad)):
        t_lo, t_hi = shape.chord(points, direction, p)
        assert got[0].tobytes() == t_lo.tobytes() and got[1].tobytes() == t_hi.tobytes()
    # A chord is where no face pair (nor a side) is passed by more than the pad: its
    # points lie within sqrt(parts) times a positive pad of the shape (a box's corners,
    # a cylinder's rims), within a negative one, and the points beyond it do not.
    parts = {ase_sph.Box: 3, Cylinder: 2, Sphere: 1}[type(shape)]
    reach = pad * math.sqrt(parts) if pad > 0 else pad
    t_lo, t_hi = shape.chord(points, direction, pad)
    met = np.flatnonzero(t_lo <= t_hi)[:300]
    assert met.size > 50
    for fraction in (0.0, 0.3, 1.0):
        t = t_lo[met] + fraction * (t_hi[met] - t_lo[met])
        distance = shape.signed_distance(points[met] + t[:, None] * direction)
        assert (distance <= reach + 1e-9).all()
    outside = shape.signed_distance(points[met] + (t_hi[met] + 1e-3)[:, None] * direction)
    assert (outside > pad).all()


def test_most_rows_of_a_convex_fill_are_settled_untested():
    # The cores from the chord at the inner pad settle nearly every row: few are tested.
    atoms = NETS["fcc-turned"]()
    for domain in _domains(None).values():
        path = plan_fill(domain, atoms).path
        settled = path._settled(path.rows)
        assert settled.mean() > 0.8, domain
        # And what they settle is what the rule keeps (their cores are the kept runs).
        ranges = path.inside_ranges()
        full = _every_candidate_tested(path)
        assert np.array_equal(ranges.first_in[settled], full.first_in[settled])
        assert np.array_equal(ranges.last_in[settled], full.last_in[settled])


@pytest.mark.parametrize("net_name", ["fcc-turned", "hcp-turned"])
@pytest.mark.parametrize("faces, beyond", [
    (1, 0.55), (1, 0.9), (1, 1.1),
    (2, 0.55), (2, 0.69), (2, 0.73), (3, 0.55), (3, 0.56), (3, 0.6), (3, 0.7),
])
def test_points_beyond_a_corner_are_kept_by_their_distance(net_name, faces, beyond):
    # A lattice point just beyond one, two or three faces of a box, by `beyond` times
    # the rule's reach each: its distance is sqrt(faces) * beyond reaches, kept when at
    # most one. Such a point lies within each face's share of a chord at a pad near the
    # reach: the cores must be cut at a pad that allows for the corner.
    atoms = NETS[net_name]()
    origin = default_origin(Sphere([0, 0, 0], 1.0), atoms)
    keys, points = lattice_candidates(Sphere(origin, 3.0), atoms, origin)
    p = points[np.argmin(np.linalg.norm(points - origin, axis=1))]
    reach = DEFAULT_TOL * 1.0
    hi = p - beyond * reach * np.array([1.0, 1.0, 1.0])
    hi[faces:] = p[faces:] + 1.3  # the other coordinates well inside
    domain = ase_sph.Box(hi - 5.0, hi)
    ps = fill(domain, atoms, density=1.0, origin=origin)
    held = (np.abs(np.asarray(ps.positions) - p).max(axis=1) < 1e-9).any()
    assert held == (math.sqrt(faces) * beyond <= 1.0)
    _assert_matches_brute_force(ps, domain, atoms, origin)


def test_row_keys_are_made_only_when_read(monkeypatch):
    # Selecting rows selects keys without making them; reading makes the selected ones.
    atoms = NETS["fcc-turned"]()
    domain = _domains(None)["cylinder-tilted"]
    plan = plan_fill(domain, atoms)
    keys = plan.path.rows.keys
    assert isinstance(keys, rows.RowKeys)
    every = np.asarray(keys)
    assert every.shape == keys.shape and every.dtype == np.int64
    mask = np.arange(len(keys)) % 3 == 1
    picks = np.array([0, 5, 7, len(keys) - 1])
    for selection in (slice(3, 40), mask, picks):
        assert np.array_equal(np.asarray(keys[selection]), every[selection])
    assert np.array_equal(np.asarray(keys[mask][1:9]), every[mask][1:9])
    # A fill whose keys are not read makes none; reading them makes them.
    made = []
    real = rows.RaggedKeys.__call__
    monkeypatch.setattr(rows.RaggedKeys, "__call__",
                        lambda self, rows: made.append(rows.size) or real(self, rows))
    ps = fill(domain, atoms, density=1.0)
    assert made == []
    cell_index = np.asarray(ps.columns["cell_index"])
    assert made and cell_index.shape == (len(ps), 3)
    _assert_matches_brute_force(ps, domain, atoms, plan.setup.origin)


@pytest.mark.parametrize("net_name", ["fcc", "cubic", "hcp"])
@pytest.mark.parametrize("domain_name", ["sphere", "cylinder-tilted"])
def test_rows_along_an_axis_are_written_with_the_general_bits(domain_name, net_name,
                                                               monkeypatch):
    # A named net's rows run along z: only z gets its steps. The general writer
    # (every coordinate from the table) gives the same bits.
    atoms = NETS[net_name]()
    domain = _domains(ORIGINS["generic"])[domain_name]
    path = plan_fill(domain, atoms, origin=ORIGINS["generic"]).path
    assert writer.axis_of_rows(path.cell, path.rows.bases) == 2
    ps = fill(domain, atoms, density=1.0, origin=ORIGINS["generic"])
    monkeypatch.setattr(writer, "axis_of_rows", lambda cell, bases: None)
    general = fill(domain, atoms, density=1.0, origin=ORIGINS["generic"])
    assert np.asarray(ps.positions).tobytes() == np.asarray(general.positions).tobytes()


def test_a_base_of_negative_zero_gets_the_formula_bits():
    # -0.0 + 0.0 is +0.0: a row whose base has a -0.0 across the rows must not be
    # written as its base alone. Rows along z with bases at x = -0.0 and y = +-0.0.
    cell = np.diag([1.0, 1.0, 0.5])
    bases = np.array([[-0.0, 0.0, 0.25], [-0.0, -0.0, -0.25], [1.5, -0.0, 0.0]])
    runs = writer.Runs(bases, np.zeros((3, 3), dtype=np.int64),
                           np.array([-3, 0, 2]), np.array([4, 3, 5]))
    assert writer.axis_of_rows(cell, bases) is None
    assert writer.axis_of_rows(cell, np.abs(bases)) == 2
    out = np.empty((runs.total, 3))
    writer.write_positions(cell, runs, out, task=None)
    steps = np.concatenate([np.arange(f, f + c) for f, c in zip(runs.first, runs.counts)])
    expected = rows.row_points_at(cell, bases, steps, runs.counts).T
    assert out.tobytes() == expected.tobytes()
    # x of the first two rows: -0.0 where n2 < 0 (n2 * 0.0 is -0.0), +0.0 elsewhere.
    assert (out[:, 0] == 0.0).sum() == 7 and np.signbit(out[:7, 0]).tolist() == [
        True, True, True, False, False, False, False]
