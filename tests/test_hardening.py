"""Edges found by trying main as a demanding user would (issue on hardening).

Each test names the cause it reproduces; each failed on main before its fix.
"""

import math
import warnings

import numpy as np
import pytest
from ase import Atoms
from ase.build import bulk

import ase_sph
from ase_sph import (
    Box,
    Cylinder,
    DomainError,
    InputError,
    MemoryLimitError,
    Sphere,
    SymmetryError,
    fill,
    get_kernel,
    net,
    neighbour_counts,
    neighbour_shells,
    particles_from_atoms,
)


# 1. The real count is bounded before allocating.
def test_thin_box_is_refused_from_its_real_count():
    with pytest.raises(MemoryLimitError, match=r"would make 9001525 particles .*max_particles=1000"):
        fill(Box([0, 0, 0], [0.03, 0.03, 1e-12]), net("fcc", spacing=1e-5), density=1.0,
             origin=[0, 0, 0], max_particles=1000)


def test_row_fills_count_exactly_before_refusing():
    sphere = Sphere([0, 0, 0], 5.0)
    n = len(fill(sphere, net("fcc", spacing=1.0), density=1.0))
    # The candidates over-count by the slack: a limit of exactly n still passes.
    assert len(fill(sphere, net("fcc", spacing=1.0), density=1.0, max_particles=n)) == n
    with pytest.raises(MemoryLimitError, match=f"would make {n} particles"):
        fill(sphere, net("fcc", spacing=1.0), density=1.0, max_particles=n - 1)


def test_custom_domain_is_refused_while_it_grows():
    class Ball:
        volume = 4 / 3 * math.pi
        bounds = (np.full(3, -1.0), np.full(3, 1.0))

        def contains(self, points):
            return np.einsum("ij,ij->i", points, points) <= 1.0

    with pytest.raises(MemoryLimitError, match="max_particles=100"):
        fill(Ball(), net("cubic", spacing=0.05), density=1.0, max_particles=100)


# 2. Memory in proportion to the particles made, not to the bounding box.
def test_thin_oblique_cylinder_takes_memory_in_proportion_to_its_particles():
    import tracemalloc

    cylinder = Cylinder([0, 0, 0], [1, 1, 1], 0.002, 1.0)
    tracemalloc.start()
    ps = fill(cylinder, net("fcc", spacing=0.002), density=1.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    # The bounding box holds about 4e7 lattice points (1.4 GB of candidates).
    box_points = np.prod(cylinder.bounds[1] - cylinder.bounds[0]) / ase_sph.volume_per_particle(
        net("fcc", spacing=0.002))
    assert box_points > 5e7 / 2
    assert peak < 64 * 2**20, f"{peak / 2**20:.0f} MiB for {len(ps)} particles"


# 3. The shell grid is refused before allocating, with the estimate.
def test_shell_grid_is_refused_with_its_estimate():
    with pytest.raises(MemoryLimitError, match=r"lattice sum to r = 0.4 .* needs about"):
        neighbour_shells(net("fcc", spacing=0.001), r_max=0.4)


def test_summary_of_a_huge_h_says_what_it_did_not_count():
    ps = fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.5), density=1.0, h=1e70)
    summary = ps.summary()
    assert summary.net_neighbours_inclusive is None
    assert "not counted" in str(summary)


# 4. Overflow is an error naming the input, not a traceback.
@pytest.mark.parametrize("make, match", [
    (lambda: Sphere([0, 0, 0], 1e200), "radius=1e\\+200 has no finite"),
    (lambda: Cylinder([0, 0, 0], [0, 0, 1], 1e200, 1.0), "no finite"),
    (lambda: fill(Box([0, 0, 0], [1e100] * 3), net("cubic", spacing=1.0), density=1.0),
     "about 1e\\+300 particles"),
    (lambda: fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.1), density=1.0,
                  max_particles=2_000_000_000_000_000), None),
])
def test_overflow_is_named(make, match):
    if match is None:
        assert len(make()) == 1000  # a huge limit is only a limit
        return
    with pytest.raises((DomainError, MemoryLimitError), match=match):
        make()


def test_more_than_the_machine_holds_is_refused():
    box = Box([0, 0, 0], [10, 10, 10])
    with pytest.raises(MemoryLimitError, match="machine's memory"):
        fill(box, net("cubic", spacing=0.002), density=1.0, max_particles=2**62)


# 5. Non-finite results are refused, naming the input.
@pytest.mark.parametrize("make, match", [
    (lambda: net("fcc", spacing=1e308), "spacing 1e\\+308"),
    (lambda: net("fcc", spacing=5e-324), "spacing 5e-324"),
    (lambda: ase_sph.fcc_net(h0=1e308), "spacing 1e\\+308"),
    (lambda: fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.5), density=5e-324),
     "density=5e-324"),
    (lambda: fill(Box([0, 0, 0], [4, 4, 4]), net("cubic", spacing=2.0), density=1e308),
     "density=1e\\+308"),
])
def test_non_finite_results_are_refused(make, match):
    with pytest.raises(InputError, match=match):
        make()


# 6. Coordinates too large for the spacing.
def test_far_coordinates_warn_then_refuse():
    box = lambda offset: Box([offset] * 3, [offset + 0.01] * 3)  # noqa: E731
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fill(box(1.0), net("cubic", spacing=1e-3), density=1.0)
    with pytest.warns(UserWarning, match="significant digits"):
        fill(box(1e6), net("cubic", spacing=1e-3), density=1.0)
    with pytest.raises(InputError, match="particles would coincide"):
        fill(box(1e13), net("cubic", spacing=1e-3), density=1.0)


# 7. Counts do not depend on where the domain sits.
@pytest.mark.parametrize("shape", ["cylinder", "sphere"])
def test_counts_do_not_depend_on_the_offset(shape):
    counts = []
    for offset in (0.0, 1.0, 1234.5):
        domain = (Cylinder([offset] * 3, [0, 0, 1], 0.005, 0.01) if shape == "cylinder"
                  else Sphere([offset] * 3, 0.01))
        counts.append(len(fill(domain, net("cubic", spacing=0.001), density=1.0)))
    # Independently: lattice points of the cubic net within the closed shape.
    n = np.arange(-11, 12)
    i, j, k = np.meshgrid(n, n, n, indexing="ij")
    if shape == "cylinder":
        expected = np.count_nonzero((i**2 + j**2 <= 25) & (np.abs(k) <= 5))
    else:
        expected = np.count_nonzero(i**2 + j**2 + k**2 <= 100)
    assert counts == [expected] * 3


# 8. A primitive cell at the default origin puts no point on a face.
def test_primitive_fcc_fills_a_box_like_the_conventional_cell():
    primitive = bulk("X", "fcc", a=math.sqrt(2.0))
    for lo in (0.0, 0.37, 1000.0):
        box = Box([lo] * 3, [lo + 10 * math.sqrt(2.0)] * 3)
        a = fill(box, primitive, density=1.0)
        b = fill(box, net("fcc", spacing=1.0), density=1.0)
        # 10 conventional cells a side, 4 particles each, none on a face.
        assert len(a) == len(b) == 4000
        assert np.abs(box.signed_distance(a.positions)).min() > 0.1


# 9. The commensurability tolerance is relative.
def test_periodic_box_far_from_the_origin():
    a = math.sqrt(2.0) * 1e-3
    rng = np.random.default_rng(9)
    for offset in rng.uniform(1e6 - 1, 1e6 + 1, size=20):
        lo = np.full(3, offset)
        with pytest.warns(UserWarning, match="significant digits"):
            ps = fill(Box(lo, lo + 5 * a), net("fcc", spacing=1e-3), density=1.0, periodic=True)
        assert len(ps) == 4 * 125
    with pytest.raises(InputError, match="cells off a whole number"):
        fill(Box([0, 0, 0], [5.5 * a] * 3), net("fcc", spacing=1e-3), density=1.0, periodic=True)


# 10. A huge axis is normalised safely; a zero axis is named as given.
def test_cylinder_axis_is_normalised_safely():
    cylinder = Cylinder([0, 0, 0], [1e308] * 3, 1.0, 2.0)
    np.testing.assert_allclose(cylinder.axis, np.full(3, 1 / math.sqrt(3)))
    tiny = Cylinder([0, 0, 0], [0, 0, 1e-320], 1.0, 2.0)
    np.testing.assert_array_equal(tiny.axis, [0, 0, 1])
    with pytest.raises(DomainError, match=r"got \(0, 0, 0\)"):
        Cylinder([0, 0, 0], (0, 0, 0), 1.0, 1.0)


# 11. What a user's domain returns is checked, naming the method.
class _Shape:
    volume = 1.0
    bounds = (np.zeros(3), np.ones(3))

    def __init__(self, contains=None, intervals=None, bounds="default"):
        self._contains = contains
        if bounds != "default":
            self.bounds = bounds
        if intervals is not None:
            self.intervals = intervals

    def contains(self, points):
        return self._contains(points)


@pytest.mark.parametrize("shape, match", [
    (_Shape(lambda p: np.ones((len(p), 1), bool)), r"contains\(\) returned shape \(\d+, 1\)"),
    (_Shape(lambda p: True), r"contains\(\) returned the scalar True"),
    (_Shape(lambda p: None), r"contains\(\) returned the scalar None"),
    (_Shape(lambda p: np.full(len(p), np.nan)), r"contains\(\) returned shape .* dtype float64"),
    (_Shape(lambda p: np.ones(len(p), bool), bounds=None), "bounds must be two corners"),
    (_Shape(lambda p: np.ones(len(p), bool), bounds=(np.zeros(3), np.ones(3), 1)),
     "bounds must be two corners"),
    (_Shape(lambda p: np.ones(len(p), bool), bounds=(np.zeros(3), [1, 1])), "bounds hi"),
])
def test_bad_domain_methods_are_named(shape, match):
    with pytest.raises(DomainError, match=match):
        fill(shape, net("cubic", spacing=0.1), density=1.0)


def test_lying_intervals_are_caught():
    cube = Box([0, 0, 0], [1, 1, 1])

    def zeros(origins, direction, pad=0.0):
        # Every row claims the stretch t in [0, 0] only.
        return np.arange(len(origins)), np.zeros(len(origins)), np.zeros(len(origins))

    lying = _Shape(lambda p: cube.contains(p), intervals=zeros)
    with pytest.raises(DomainError, match=r"intervals\(\) misses points"):
        fill(lying, net("cubic", spacing=0.1), density=1.0)

    def none(origins, direction, pad=0.0):
        return None

    with pytest.raises(DomainError, match=r"intervals\(\) returned None"):
        fill(_Shape(lambda p: cube.contains(p), intervals=none), net("cubic", spacing=0.1),
             density=1.0)


# 12. Adapter, kernels and flags.
@pytest.mark.parametrize("atoms, kwargs, match", [
    (Atoms("X2", positions=[[0, 0, 0], [0, 0, 0]]), {"volume": 1.0}, "atoms [01] and [01] coincide"),
    (Atoms("X2", positions=[[0, 0, np.nan], [0, 0, 0]]), {"volume": 1.0}, "atom 0 has a non-finite"),
    (Atoms("X2", positions=[[0, 0, 0], [0, 0, 1]], cell=[2, 2, 2], pbc=[1, 0, 1]), {"volume": 1.0},
     r"pbc=\[True, False, True\]"),
    (Atoms("X2", positions=[[0, 0, 0], [0, 0, 1]], cell=[2, 2, 2], pbc=[1, 1, 0]), {"volume": 1.0},
     "must lie in the plane z = 0"),
])
def test_adapter_refuses_what_it_cannot_make(atoms, kwargs, match):
    with pytest.raises(InputError, match=match):
        particles_from_atoms(atoms, density=1.0, **kwargs)


@pytest.mark.parametrize("call, match", [
    (lambda k: k.W(1.0, 0.0), "h must be positive"),
    (lambda k: k.W(1.0, -1.0), "h must be positive"),
    (lambda k: k.W(-0.5, 1.0), "non-negative"),
    (lambda k: k.w(-0.1), "non-negative"),
    (lambda k: k.dW_dr(np.nan, 1.0), "non-negative"),
])
def test_kernels_refuse_bad_h_and_q(call, match):
    for name in ase_sph.kernel_names():
        with pytest.raises(InputError, match=match):
            call(get_kernel(name))


def test_flags_and_origins_are_not_coerced():
    ps = fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.5), density=1.0)
    with pytest.raises(InputError, match="inclusive must be True or False, got 'no'"):
        neighbour_counts(ps, inclusive="no")
    with pytest.raises(InputError, match="origin must be three finite numbers"):
        fill(Box([0, 0, 0], [1, 1, 1]), net("cubic", spacing=0.5), density=1.0,
             origin=[True, False, True])


def test_symbol_that_is_no_space_group_is_named():
    with pytest.raises(SymmetryError, match="'Xyz' is not an international space-group symbol"):
        ase_sph.check_symmetry(net("fcc", spacing=1.0), "Xyz")
    assert ase_sph.check_symmetry(net("hcp", spacing=1.0), "P 63/m m c").number == 194
