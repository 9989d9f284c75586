"""The fill's fast paths follow capabilities, not classes.

A user's shape that offers every method and attribute a shipped shape
offers (here by delegating them, not by subclassing) must get the same
points, bit for bit, at the same speed, and the lattice-aware statistics.
"""

import time

import numpy as np
import pytest

from ase_sph import Box, Cylinder, Sphere, fill, net
from ase_sph.domains.protocol import ChordDomain, CoredRowDomain, ExactDistanceDomain
from ase_sph.generate.bounds import is_exact_convex
from ase_sph.generate.paths import RowPath
from ase_sph.generate.plan import plan_fill
from ase_sph.sph.neighbours import neighbour_counts


class Delegating:
    """A user's shape: every attribute is the wrapped shape's, the class is its own.

    From Python 3.12 on, a protocol's isinstance looks attributes up
    statically (``inspect.getattr_static``), never through ``__getattr__``:
    a delegating class names what it offers, here by taking every public
    attribute of the shape as its own when it is made.
    """

    def __init__(self, shape: object):
        self._shape = shape
        for name in dir(shape):
            if not name.startswith("_"):
                self.__dict__[name] = getattr(shape, name)

    def __getattr__(self, name: str):
        return getattr(self._shape, name)

    def __repr__(self) -> str:
        return f"Delegating({self._shape!r})"


SHAPES = {
    "sphere": Sphere([0.1, -0.2, 0.05], 6.3),
    "cylinder": Cylinder([0.0, 0.1, -0.1], [1.0, 2.0, 2.0], 4.1, 9.0),
    "box": Box([-3.1, -2.2, -4.0], [3.3, 2.9, 4.4]),
}


def _keys(ps) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return (np.asarray(ps.positions), np.asarray(ps.columns["cell_index"]),
            np.asarray(ps.columns["site"]))


def test_shipped_shapes_offer_the_capabilities():
    for shape in SHAPES.values():
        assert isinstance(shape, ChordDomain)
        assert isinstance(shape, ExactDistanceDomain)
        assert not isinstance(shape, CoredRowDomain)
        assert is_exact_convex(shape)
        assert is_exact_convex(Delegating(shape))
        assert type(Delegating(shape)) is not type(shape)


@pytest.mark.parametrize("name", sorted(SHAPES))
def test_a_delegating_shape_fills_the_same_points_bit_for_bit(name):
    atoms = net("fcc", spacing=1.0)
    shape = SHAPES[name]
    expected = _keys(fill(shape, atoms, density=1.0))
    got = _keys(fill(Delegating(shape), atoms, density=1.0))
    for a, b in zip(expected, got):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
    # Positions bit for bit: equal as raw bytes, signed zeros too.
    assert expected[0].tobytes() == got[0].tobytes()


def test_a_delegating_sphere_takes_the_fast_rows():
    atoms = net("fcc", spacing=1.0)
    plan = plan_fill(Delegating(SHAPES["sphere"]), atoms)
    assert isinstance(plan.path, RowPath)
    assert plan.path.outer_out  # the chords settle the rows' ends untested
    assert plan.path.runs() is not None


def _best_of_3(domain, atoms) -> float:
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        fill(domain, atoms, density=1.0)
        best = min(best, time.perf_counter() - start)
    return best


def test_a_delegating_sphere_fills_about_as_fast_as_the_sphere():
    # About 1e6 points: long enough to time, a second or two in all.
    atoms = net("fcc", spacing=1.0)
    sphere = Sphere([0.1, -0.2, 0.05], 55.0)
    shipped = _best_of_3(sphere, atoms)
    delegating = _best_of_3(Delegating(sphere), atoms)
    assert delegating / shipped < 1.5, (delegating, shipped)


@pytest.mark.parametrize("name", ["sphere", "cylinder"])
def test_a_delegating_shape_gets_the_lattice_statistics(name):
    atoms = net("fcc", spacing=1.0)
    ps = fill(Delegating(SHAPES[name]), atoms, density=1.0)
    lattice = neighbour_counts(ps, method="lattice")
    np.testing.assert_array_equal(lattice, neighbour_counts(ps, method="tree"))
    shipped = fill(SHAPES[name], atoms, density=1.0)
    np.testing.assert_array_equal(lattice, neighbour_counts(shipped, method="lattice"))


def test_capabilities_are_seen_without_getattr_as_python_3_12_looks():
    """From Python 3.12 on, isinstance against a protocol looks attributes up with
    inspect.getattr_static and never calls __getattr__: combinations offered their
    capabilities through __getattr__ only, so on 3.12 a Union was no RowDomain (32
    tests failed there). Checked here the way 3.12 checks, on any Python."""
    import inspect

    from ase_sph import Union
    from ase_sph.domains import RowDomain

    hole = Sphere([0.0, 0.0, 0.0], 1.0)
    nested = (SHAPES["box"] - hole) | Union(SHAPES["cylinder"], SHAPES["sphere"])
    for domain in (nested, nested.parts[0], Delegating(SHAPES["sphere"])):
        for name in ("intervals", "signed_distance", "spec", "contains", "bounds", "volume"):
            inspect.getattr_static(domain, name)  # raises AttributeError where unseen
    assert isinstance(nested, RowDomain)
    # A part without a capability still withholds it from the combination.
    with_user = Union(SHAPES["box"], _Contains(hole))
    with pytest.raises(AttributeError):
        inspect.getattr_static(with_user, "intervals")
    assert not isinstance(with_user, RowDomain)


class _Contains:
    """A user's domain with the four required members only."""

    def __init__(self, shape):
        self.dim, self.volume, self.bounds = 3, shape.volume, shape.bounds
        self.contains = shape.contains
