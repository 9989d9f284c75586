"""Fill and neighbour-count timings, with ratios against same-run baselines.

Run: python benchmarks/bench_fill.py [--scale 1.0] [--repeat 3] [--no-mesh]

Fills: an axis-aligned Box of about 1e7 fcc particles, a Sphere and a
tilted Cylinder of about 5e6, a Mesh (trimesh's icosphere, subdivisions 4:
5120 faces) of about 1e7, and a Rectangle and a Disc of about 1e6 on the
two-dimensional hexagonal net, each with its peak traced memory
(tracemalloc) and the memory of all its columns (``BYTES_PER_PARTICLE`` a
particle: positions, cell_index, site). A fill makes its lattice keys
(cell_index, site) when they are first read: each fill is timed as it
returns, and again with its keys read.

Baselines measured in the same run:
- the numpy floor: allocating and writing an (n, 3) float64 array;
- the floor of every column a fill writes: (n, 3) float64 positions,
  (n, 3) int32 cell_index and (n,) int8 site;
- ``trimesh.Trimesh.contains`` on the mesh fill's own points (on at most
  1e6 of them, scaled to n);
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
from ase_sph.domains import Box, Cylinder, Mesh, Sphere
from ase_sph.generate.budget import BYTES_PER_PARTICLE
from ase_sph.sph.neighbours import neighbour_counts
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


def interleaved(functions, repeat):
    """Best wall time of each function, run in turns (so that a busy machine slows all alike)."""
    best = [math.inf] * len(functions)
    for _ in range(repeat):
        for k, function in enumerate(functions):
            start = time.perf_counter()
            result = function()
            best[k] = min(best[k], time.perf_counter() - start)
            del result
    return best


def peak_of(function):
    """Peak traced memory of one run, and its result."""
    tracemalloc.start()
    result = function()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak, result


def floor_functions(n):
    """The numpy floor, and the floor of every column a fill writes, for n particles."""
    return (lambda: np.full((n, 3), 0.5),
            lambda: (np.full((n, 3), 0.5), np.full((n, 3), 1, np.int32), np.full(n, 1, np.int8)))


def floors(n, repeat):
    """Same-run floors for n particles: positions alone, and every column a fill writes."""
    t_floor, t_all = interleaved(floor_functions(n), repeat)
    report("numpy floor: np.full((n, 3))", t_floor, 0, n)
    report("floor of every column (37 B a particle)", t_all, 0, n, t_floor, "floor")
    return t_floor


def shape_fill(label, domain, atoms, repeat, **kwargs):
    """A fill's time and peak memory against its floors, all timed in turns; its particles."""
    def make():
        return fill(domain, atoms, density=7850.0, **kwargs)

    def make_and_read_keys():
        # A fill defers cell_index and site to their first read: read them.
        ps = make()
        ps.columns["cell_index"], ps.columns["site"]
        return ps

    peak, ps = peak_of(make)
    peak_keys, _ = peak_of(make_and_read_keys)
    n = len(ps)
    t_fill, t_keys, t_floor, t_all = interleaved((make, make_and_read_keys, *floor_functions(n)),
                                                 repeat)
    print(f"{label}: {n} particles, all columns {n * BYTES_PER_PARTICLE / 2**20:.1f} MiB")
    report("numpy floor: np.full((n, 3))", t_floor, 0, n)
    report("floor of every column (37 B a particle)", t_all, 0, n, t_floor, "floor")
    report(f"ase_sph.fill({label})", t_fill, peak, n, t_floor, "floor")
    report("  the same, then its keys read", t_keys, peak_keys, n, t_floor, "floor")
    print(f"{'':44s} peak / all columns: {peak / (n * BYTES_PER_PARTICLE):.2f} "
          f"(keys read: {peak_keys / (n * BYTES_PER_PARTICLE):.2f})")
    return t_fill, ps


def mesh_fill(args):
    """The Mesh fill (trimesh's icosphere) against the floor and trimesh.contains."""
    try:
        import trimesh
    except ImportError:
        print("mesh: trimesh not installed, skipped")
        return
    sphere = trimesh.creation.icosphere(subdivisions=4)
    mesh = Mesh(sphere.vertices, sphere.faces)
    mesh._grid  # built once, on first use: not part of the fill's time
    v_p = mesh.volume / (1e7 * args.scale)
    atoms = net("fcc", spacing=(v_p * math.sqrt(2.0)) ** (1.0 / 3.0))
    seconds, ps = shape_fill(f"Mesh, {len(mesh.faces)} faces", mesh, atoms, args.repeat,
                             max_particles=10**9)
    points = np.asarray(ps.positions)
    n = len(points)
    count = min(n, 10**6)
    pick = np.random.default_rng(0).choice(n, size=count, replace=False)
    start = time.perf_counter()
    sphere.contains(points[pick])
    scaled = (time.perf_counter() - start) * n / count
    report(f"trimesh.contains ({count} points, scaled)", scaled, 0, n, seconds, "fill(Mesh)")


def plane_fills(args):
    """Two-dimensional fills of about 1e6 hexagonal particles: a Rectangle and a Disc."""
    from ase_sph.domains import Disc, Rectangle

    hexagonal = net("hexagonal", spacing=1.0)
    area = 1e6 * args.scale * math.sqrt(3.0) / 2.0
    side = math.sqrt(area)
    shape_fill("Rectangle (2D)", Rectangle([0, 0], [side, side]), hexagonal, args.repeat)
    shape_fill("Disc (2D)", Disc([0, 0], math.sqrt(area / math.pi)), hexagonal, args.repeat)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0, help="multiply every particle count")
    parser.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    parser.add_argument("--no-mesh", action="store_true", help="skip the mesh fill")
    parser.add_argument("--fills-only", action="store_true",
                        help="skip Atoms.repeat and the neighbour counts")
    args = parser.parse_args()

    h0 = 1.0
    atoms = net("fcc", spacing=h0)
    a = atoms.cell.lengths()[0]

    # Box of about 1e7 fcc particles (4 per cubic cell).
    cells = round((1e7 * args.scale / 4) ** (1 / 3))
    box = Box([0, 0, 0], [cells * a] * 3)
    t_fill, ps = shape_fill("Box", box, atoms, args.repeat)
    n = len(ps)
    del ps
    print(f"box: {n} fcc particles ({cells}^3 cells)")
    if not args.fills_only:
        t_floor = interleaved(floor_functions(n)[:1], args.repeat)[0]
        t_repeat, m_repeat, _ = measure("ase repeat", lambda: atoms.repeat((cells,) * 3),
                                        repeat=1)
        report("ase.Atoms.repeat", t_repeat, m_repeat, n, t_floor, "floor")
        print(f"{'':44s} fill is {t_repeat / t_fill:.1f}x faster than Atoms.repeat")

    # Sphere and a tilted Cylinder of about 5e6 particles.
    radius = (5e6 * args.scale * atoms.get_volume() / 4 * 3 / (4 * math.pi)) ** (1 / 3)
    shape_fill("Sphere", Sphere([0, 0, 0], radius), atoms, args.repeat)
    c_radius = (5e6 * args.scale * atoms.get_volume() / 4 / (4 * math.pi)) ** (1 / 3)
    shape_fill("Cylinder", Cylinder([0, 0, 0], [1, 2, 2], c_radius, 4 * c_radius), atoms,
               args.repeat)
    if not args.no_mesh:
        mesh_fill(args)
    plane_fills(args)
    if args.fills_only:
        return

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
