"""A fill in chunks: the in-memory fill bit for bit, and its exact count without the points."""

import hashlib
import math

import numpy as np
import pytest
from ase.build import bulk
from hypothesis import assume, given
from hypothesis import strategies as st

import ase_sph
from ase_sph import InputError, fill
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph.generate.plan import count, iter_chunks, plan_fill
from brute import UserBall, named_nets, rotated_net


class UserRowBall(UserBall):
    """A user's RowDomain without a signed distance (rows tested whole)."""

    def intervals(self, origins, direction, pad=0.0):
        return Sphere(self.c, self.r).intervals(origins, direction, pad)


NETS = {**named_nets(), "diamond": lambda: bulk("Si", "diamond", a=2.3)}
DOMAINS = {
    "box": lambda: Box([0.1, -0.3, 0.2], [5.1, 3.0, 4.3]),
    "box-far": lambda: Box([100.1, -200.3, 50.2], [104.1, -196.0, 55.3]),
    "sphere": lambda: Sphere([0.03, -0.02, 0.05], 3.9),
    "cylinder-z": lambda: Cylinder([0.0, 0.0, 0.0], [0, 0, 1], 2.6, 6.0),
    "cylinder-tilted": lambda: Cylinder([0.3, 0.1, -0.2], [1, 2, 2], 2.2, 6.0),
    "user-ball": lambda: UserBall([0.03, -0.02, 0.05], 2.8),
    "user-row-ball": lambda: UserRowBall([0.03, -0.02, 0.05], 2.8),
}
ORIGINS = {"default": None, "generic": [0.0123, -0.0456, 0.0789]}


def _periodic_cases():
    a = math.sqrt(2)
    hcp = ase_sph.net("hcp", spacing=1.0)
    c = hcp.cell.lengths()
    return {
        "periodic-fcc": (Box([0, 0, 0], [3 * a, 2 * a, 2 * a]), ase_sph.net("fcc", spacing=1.0)),
        "periodic-fcc-far": (Box([5.0, -7.0, 11.0], [5 + 2 * a, -7 + 3 * a, 11 + 2 * a]),
                             ase_sph.net("fcc", spacing=1.0)),
        "periodic-hcp": (Box([0, 0, 0], [2 * c[0], c[1], 2 * c[2]]), hcp),
        # A primitive (oblique) cell in a cubic box: the row path with the cut.
        "periodic-diamond": (Box([0.1, 0.2, 0.3], [4.7, 2.5, 2.6]), bulk("Si", "diamond", a=2.3)),
        "periodic-cubic": (Box([0.5, 0.5, 0.5], [4.5, 3.5, 5.5]), ase_sph.net("cubic", spacing=1.0)),
    }


def _joined(chunks):
    return (np.concatenate([c.positions for c in chunks]),
            np.concatenate([c.cell_index for c in chunks]),
            np.concatenate([c.site for c in chunks]))


def _assert_same_points(ps, positions, cell_index, site):
    # Bit for bit: the same bytes, so the same values, dtypes and order.
    assert np.asarray(ps.positions).tobytes() == positions.tobytes()
    assert np.asarray(ps.columns["cell_index"]).tobytes() == cell_index.tobytes()
    assert np.asarray(ps.columns["site"]).tobytes() == site.tobytes()
    assert positions.dtype == np.float64 and cell_index.dtype == np.int32 and site.dtype == np.int8


@pytest.mark.parametrize("origin", list(ORIGINS), ids=list(ORIGINS))
@pytest.mark.parametrize("net_name", list(NETS))
@pytest.mark.parametrize("domain_name", list(DOMAINS))
def test_chunked_fill_equals_in_memory_fill(domain_name, net_name, origin):
    domain, atoms = DOMAINS[domain_name](), NETS[net_name]()
    ps = fill(domain, atoms, density=1.0, origin=ORIGINS[origin])
    for size in (7, 1000, 10**6):
        chunks = list(iter_chunks(domain, atoms, origin=ORIGINS[origin], chunk_particles=size))
        assert [c.start for c in chunks] == list(range(0, len(ps), size))
        assert all(len(c) == size for c in chunks[:-1]) and 0 < len(chunks[-1]) <= size
        _assert_same_points(ps, *_joined(chunks))
    assert count(domain, atoms, origin=ORIGINS[origin]) == len(ps)


@pytest.mark.parametrize("case", list(_periodic_cases()))
def test_chunked_periodic_fill_equals_in_memory_fill(case):
    box, atoms = _periodic_cases()[case]
    ps = fill(box, atoms, density=1.0, periodic=True)
    chunks = list(iter_chunks(box, atoms, periodic=True, chunk_particles=5))
    _assert_same_points(ps, *_joined(chunks))
    assert count(box, atoms, periodic=True) == len(ps)
    # With particles on the faces, the upper ones are the lower ones' images:
    # the finite fill has more.
    corner = np.asarray(box.lo)
    assert count(box, atoms, origin=corner) > count(box, atoms, origin=corner, periodic=True)
    assert count(box, atoms, origin=corner, periodic=True) == len(
        fill(box, atoms, density=1.0, origin=corner, periodic=True))


@pytest.mark.parametrize("domain_name", ["sphere", "box", "cylinder-tilted", "user-ball"])
@pytest.mark.parametrize("net_name", ["fcc", "hcp", "rotated-fcc"])
def test_each_chunk_made_alone_is_the_same_chunk(domain_name, net_name):
    # What a worker does: chunk k from the segments it spans, and nothing else.
    domain, atoms = DOMAINS[domain_name](), NETS[net_name]()
    ps = fill(domain, atoms, density=1.0)
    plan = plan_fill(domain, atoms)
    for size in (13, 250):
        tasks = list(plan.tasks(size))
        assert len(tasks) == plan.n_chunks(size) == -(-len(ps) // size)
        made = [task.run() for task in tasks]
        _assert_same_points(ps, *_joined(made))
        k = len(tasks) // 2
        alone = plan.chunk(k, size)
        assert alone.start == k * size
        assert alone.positions.tobytes() == made[k].positions.tobytes()


# Digests of (cell_index, site) of fills as they were before chunking existed:
# the count, the membership and the order of the points must never change.
GOLDEN = {
    ("sphere", "fcc", "default", 4.7): (627, "8f95acb97290c873"),
    ("sphere", "hcp", "generic", 4.7): (610, "eafd16f72c32b95e"),
    ("cylinder-tilted", "bcc", "default", None): (233, "b5c7b67939b837a1"),
    ("box", "rotated-fcc", "generic", None): (184, "45c9fc1b8961ecaa"),
    ("box", "cubic", "generic", None): (150, "b4f5732f411e3372"),
    ("user-ball", "fcc", "generic", 3.3): (208, "f9bfb055752792d2"),
    ("cylinder-z", "diamond", "default", None): (147, "ac609a9e517eb858"),
}


def _golden_domain(name, radius):
    if name == "sphere":
        return Sphere([0.03, -0.02, 0.05], radius)
    if name == "user-ball":
        return UserBall([0.03, -0.02, 0.05], radius)
    if name == "box":
        return Box([0.1, -0.3, 0.2], [6.1, 4.0, 5.3])
    if name == "cylinder-z":
        return Cylinder([0.0, 0.0, 0.0], [0, 0, 1], 3.1, 7.0)
    return Cylinder([0.3, 0.1, -0.2], [1, 2, 2], 2.6, 8.0)


@pytest.mark.parametrize("case", list(GOLDEN), ids=["/".join(map(str, c[:3])) for c in GOLDEN])
def test_fill_keys_are_those_of_before(case):
    domain_name, net_name, origin, radius = case
    ps = fill(_golden_domain(domain_name, radius), NETS[net_name](), density=1.0,
              origin=ORIGINS[origin])
    n, digest = GOLDEN[case]
    keys = np.asarray(ps.columns["cell_index"]).tobytes() + np.asarray(ps.columns["site"]).tobytes()
    assert (len(ps), hashlib.sha256(keys).hexdigest()[:16]) == (n, digest)


@pytest.mark.parametrize("case", ["hcp", "diamond"])
def test_periodic_keys_are_those_of_before(case):
    if case == "hcp":
        atoms = ase_sph.net("hcp", spacing=1.0)
        c = atoms.cell.lengths()
        box, golden = Box([0, 0, 0], [2 * c[0], 2 * c[1], 2 * c[2]]), (32, "ccb80d5a1c780915")
    else:
        atoms = bulk("Si", "diamond", a=2.3)
        box, golden = Box([0.1, 0.2, 0.3], [4.7, 2.5, 2.6]), (16, "1a124df58b4fbe57")
    ps = fill(box, atoms, density=1.0, periodic=True)
    keys = np.asarray(ps.columns["cell_index"]).tobytes() + np.asarray(ps.columns["site"]).tobytes()
    assert (len(ps), hashlib.sha256(keys).hexdigest()[:16]) == golden


# --- count equals len(fill), whatever the domain, net and origin -------------------

NAMES = st.sampled_from(["fcc", "hcp", "cubic", "bcc", "rotated-fcc"])


@st.composite
def requests(draw):
    spacing = draw(st.floats(1e-3, 1e3))
    name = draw(NAMES)
    atoms = rotated_net("fcc") if name == "rotated-fcc" else ase_sph.net(name, spacing=1.0)
    atoms.set_cell(atoms.cell[:] * spacing, scale_atoms=True)
    kind = draw(st.sampled_from(["box", "sphere", "cylinder", "user"]))
    centre = np.array(draw(st.lists(st.floats(-10, 10), min_size=3, max_size=3))) * spacing
    if kind == "box":
        sides = np.array(draw(st.lists(st.floats(1.5, 7), min_size=3, max_size=3))) * spacing
        domain = Box(centre, centre + sides)
    elif kind == "sphere":
        domain = Sphere(centre, draw(st.floats(1.0, 5)) * spacing)
    elif kind == "user":
        domain = UserBall(centre, draw(st.floats(1.0, 4)) * spacing)
    else:
        axis = draw(st.lists(st.floats(-1, 1), min_size=3, max_size=3))
        assume(np.linalg.norm(axis) > 0.1)
        domain = Cylinder(centre, axis, draw(st.floats(1.0, 4)) * spacing,
                          draw(st.floats(1.5, 7)) * spacing)
    origin = None
    if draw(st.booleans()):
        shift = np.array(draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3))) * spacing
        origin = np.asarray(domain.bounds[0]) + shift
    return domain, atoms, origin


@given(request=requests(), size=st.integers(1, 400))
def test_count_equals_len_fill(request, size):
    domain, atoms, origin = request
    try:
        ps = fill(domain, atoms, density=1.0, origin=origin)
    except ase_sph.EmptyDomainError:
        assert count(domain, atoms, origin=origin) == 0
        return
    assert count(domain, atoms, origin=origin) == len(ps)
    _assert_same_points(ps, *_joined(list(iter_chunks(domain, atoms, origin=origin,
                                                      chunk_particles=size))))


@given(name=st.sampled_from(["fcc", "hcp", "cubic", "bcc"]),
       multiples=st.lists(st.integers(1, 3), min_size=3, max_size=3),
       corner=st.lists(st.floats(-50, 50), min_size=3, max_size=3),
       spacing=st.floats(1e-3, 1e3))
def test_count_of_periodic_boxes(name, multiples, corner, spacing):
    atoms = ase_sph.net(name, spacing=spacing)
    lengths = atoms.cell.lengths()
    lo = np.array(corner) * spacing
    box = Box(lo, lo + np.array(multiples) * lengths)
    ps = fill(box, atoms, density=1.0, periodic=True)
    assert count(box, atoms, periodic=True) == len(ps)
    assert len(ps) == len(atoms) * int(np.prod(multiples))


def test_count_does_not_make_the_points():
    # A sphere of about 4e8 fcc particles: 15 GB of positions, counted in a moment.
    atoms = ase_sph.net("fcc", spacing=1.0)
    radius = (4e8 * atoms.get_volume() / 4 / (4 / 3 * math.pi)) ** (1 / 3)
    n = count(Sphere([0.1, 0.2, 0.3], radius), atoms)
    assert abs(n - 4e8) < 4e8 * 1e-3


def test_bad_requests():
    atoms = ase_sph.net("fcc", spacing=1.0)
    with pytest.raises(InputError, match="chunk_particles"):
        next(iter_chunks(Sphere([0, 0, 0], 3.0), atoms, chunk_particles=0))
    with pytest.raises(InputError, match="tol"):
        count(Sphere([0, 0, 0], 3.0), atoms, tol=0.5)
    with pytest.raises(InputError, match="periodic=True needs an axis-aligned box"):
        count(Sphere([0, 0, 0], 3.0), atoms, periodic=True)
    plan = plan_fill(Sphere([0, 0, 0], 3.0), atoms)
    with pytest.raises(InputError, match="outside this fill"):
        plan.task(plan.n_chunks(10), 10)
