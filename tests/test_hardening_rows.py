"""Issue 24, the row path's rows: bounded before they are made, refused while they are made.

A disc thinner than the spacing whose plane holds a lattice plane, its rows
cut across (one point each), made every row of the fill before anything
was counted: 3.1e6 rows and 0.45 GB to refuse max_particles=5000 at radius
1000, a MemoryError at radius 1e5.
"""

from __future__ import annotations

import time
import tracemalloc

import numpy as np
import pytest

from ase_sph import Cylinder, MemoryLimitError, fill, net
from ase_sph.generate import budget
from ase_sph.generate.collect import lattice_points
from ase_sph.generate.plan import plan_fill


def _disc(radius: float) -> Cylinder:
    # Axis along the cubic net's third vector, its rows: the plane z = 0 is a
    # lattice plane (the default origin), inside a disc 1e-3 thick.
    return Cylinder([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], radius, 1e-3)


def _cubic():
    return net("cubic", spacing=1.0)


def test_the_disc_holds_a_lattice_plane_its_rows_across_it():
    # The audit's shape, small: one point a row, all in the plane z = 0.
    ps = fill(_disc(30.0), _cubic(), density=1.0)
    positions = np.asarray(ps.positions)
    assert (positions[:, 2] == 0.0).all()
    assert abs(len(ps) - np.pi * 30.0**2) < 2 * np.pi * 30.0
    rows = plan_fill(_disc(30.0), _cubic()).path.rows
    assert rows.lengths.size == len(ps)  # a row a point


def test_a_disc_across_its_rows_is_refused_after_a_block_not_all_its_rows():
    # Radius 1000: 3.1e6 rows of one point each, the volume's estimate 3142 < 5000.
    disc = _disc(1000.0)
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(MemoryLimitError,
                           match=r"would make at least \d+ particles .*max_particles=5000"):
            fill(disc, _cubic(), density=1.0, max_particles=5000)
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    # Making every row first took 0.55-1.2 s and 445 MiB; a block of rows, 0.03 s and 3 MiB.
    assert elapsed < 2.0
    assert peak < 32 * 2**20


def test_a_fill_refused_at_its_last_block_names_its_exact_count():
    # Radius 100: 31417 rows, two blocks. The cores of the first do not reach the
    # budget; the rows all made, the refusal names the exact count.
    disc = _disc(100.0)
    n = plan_fill(disc, _cubic()).total
    assert 16384 < n < 2 * 16384
    whole = fill(disc, _cubic(), density=1.0)
    budgeted = fill(disc, _cubic(), density=1.0, max_particles=n)
    for name in ("positions", "cell_index", "site"):
        assert np.asarray(budgeted.columns[name]).tobytes() == np.asarray(
            whole.columns[name]).tobytes()
    with pytest.raises(MemoryLimitError, match=f"would make {n} particles"):
        fill(disc, _cubic(), density=1.0, max_particles=n - 1)
    # Below the first block's cores, refused there: at least that many.
    with pytest.raises(MemoryLimitError, match=r"would make at least \d+ particles"):
        fill(disc, _cubic(), density=1.0, max_particles=5000)


def test_rows_beyond_memory_are_refused_before_any_is_made(monkeypatch):
    # Radius 1e5: 3.2e10 rows from the n1 ranges (5 TB of plan). The path a wall
    # takes (lattice_points, no chunk plan before it) allocated 237 GiB of row
    # keys at once: a MemoryError. Refused from the count of rows, with no budget.
    monkeypatch.setattr(budget, "_physical_memory", lambda: 16 * 2**30)
    disc = _disc(1e5)
    lo, hi = disc.bounds
    start = time.perf_counter()
    with pytest.raises(MemoryLimitError, match=r"3\.\d+e\+10 lattice rows"):
        lattice_points(_cubic(), disc, np.zeros(3), lo, hi, eps=1e-6)
    assert time.perf_counter() - start < 2.0


def test_a_fill_of_a_huge_disc_is_refused_at_once(monkeypatch):
    # fill() refuses from the volume, or from the chunk plan's bounding box: never
    # a MemoryError, whatever the length.
    monkeypatch.setattr(budget, "_physical_memory", lambda: 16 * 2**30)
    for length, match in ((1e-3, "about 3.14e\\+07 particles"), (1e-9, "lattice rows")):
        disc = Cylinder([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 1e5, length)
        start = time.perf_counter()
        with pytest.raises(MemoryLimitError, match=match):
            fill(disc, _cubic(), density=1.0, max_particles=5000)
        assert time.perf_counter() - start < 2.0
