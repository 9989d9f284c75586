"""Fill and neighbour-count timings, with ratios against same-run baselines.

Run: python benchmarks/bench_fill.py [--scale 1.0]

Baselines measured in the same run:
- the numpy floor: allocating and writing an (n, 3) float64 array;
- ``ase.Atoms.repeat`` of the fcc cell for the same box;
- ``scipy.spatial.cKDTree(...).query_ball_point(..., return_length=True,
  workers=-1)`` for the neighbour counts.
Not part of the test suite: it prints, it does not pass or fail.
"""

from __future__ import annotations

import argparse
import math
import time
import tracemalloc

import numpy as np
from scipy.spatial import cKDTree

from ase_sph import net
from ase_sph.domains import Box, Sphere
from ase_sph.neighbours import neighbour_counts
from ase_sph import fill


def measure(label, function, repeat=3):
    """Best wall time of ``repeat`` runs and the peak traced memory of one."""
    best = math.inf
    result = None
    for _ in range(repeat):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
        del result
    tracemalloc.start()
    result = function()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return best, peak, result


def report(label, seconds, peak, n, baseline=None, baseline_label=""):
    line = f"{label:<44s} {seconds:8.3f} s  {n / seconds / 1e6:8.2f} M/s  peak {peak / 2**20:8.1f} MiB"
    if baseline is not None:
        line += f"  {seconds / baseline:6.2f}x {baseline_label}"
    print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every particle count")
    args = parser.parse_args()

    h0 = 1.0
    atoms = net("fcc", spacing=h0)
    a = atoms.cell.lengths()[0]

    # Box of about 1e7 fcc particles (4 per cubic cell).
    cells = round((1e7 * args.scale / 4) ** (1 / 3))
    box = Box([0, 0, 0], [cells * a] * 3)
    t_fill, m_fill, ps = measure("fill box", lambda: fill(box, atoms, density=7850.0))
    n = len(ps)
    del ps
    t_floor, m_floor, _ = measure("numpy floor", lambda: np.full((n, 3), 0.5))
    t_repeat, m_repeat, _ = measure("ase repeat", lambda: atoms.repeat((cells,) * 3), repeat=1)
    print(f"box: {n} fcc particles ({cells}^3 cells)")
    report("numpy floor: np.full((n, 3))", t_floor, m_floor, n)
    report("ase.Atoms.repeat", t_repeat, m_repeat, n, t_floor, "floor")
    report("ase_sph.fill(Box)", t_fill, m_fill, n, t_floor, "floor")
    print(f"{'':44s} fill is {t_repeat / t_fill:.1f}x faster than Atoms.repeat")

    # Sphere of about 5e6 particles.
    radius = (5e6 * args.scale * atoms.get_volume() / 4 * 3 / (4 * math.pi)) ** (1 / 3)
    sphere = Sphere([0, 0, 0], radius)
    t_sphere, m_sphere, ps = measure("fill sphere", lambda: fill(sphere, atoms, density=7850.0))
    n_sphere = len(ps)
    del ps
    t_floor_s, m_floor_s, _ = measure("numpy floor", lambda: np.full((n_sphere, 3), 0.5))
    print(f"sphere: {n_sphere} fcc particles, radius {radius:.1f} h0")
    report("numpy floor: np.full((n, 3))", t_floor_s, m_floor_s, n_sphere)
    report("ase_sph.fill(Sphere)", t_sphere, m_sphere, n_sphere, t_floor_s, "floor")

    # Neighbour counts for about 1e6 particles, radius 2h = 2 h0.
    cells = round((1e6 * args.scale / 4) ** (1 / 3))
    ps = fill(Box([0, 0, 0], [cells * a] * 3), atoms, density=7850.0)
    positions = np.asarray(ps.positions)
    radius = 2.0 * h0 * (1 + 1e-6)

    def scipy_counts():
        return cKDTree(positions).query_ball_point(positions, radius, return_length=True, workers=-1)

    t_tree, m_tree, reference = measure("cKDTree", scipy_counts)
    t_ours, m_ours, counts = measure("neighbour_counts", lambda: neighbour_counts(ps))
    assert (counts == reference - 1).all()
    print(f"neighbour counts: {len(ps)} particles within 2h")
    report("scipy cKDTree query_ball_point", t_tree, m_tree, len(ps))
    report("ase_sph.neighbour_counts", t_ours, m_ours, len(ps), t_tree, "cKDTree")


if __name__ == "__main__":
    main()
