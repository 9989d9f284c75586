"""Mesh and CSG fills: timings against same-run baselines, and misclassification counts.

Run: python benchmarks/bench_geometry.py [--particles 1e7] [--subdivisions 4]

Domain: trimesh's icosphere (subdivisions 4: 5120 faces) of radius 1; the
net fcc at the spacing that puts about ``--particles`` particles in it.

Baselines measured in the same run:
- the numpy floor: allocating and writing an (n, 3) float64 array;
- ``trimesh.Trimesh.contains`` on the same lattice points (Embree rays where
  embreex is installed), on at most ``--contains-points`` of them, scaled;
- the analytic ``Sphere`` fill of the same net (the row path with exact chords).

Also: the rows' intervals with trimesh's Embree intersector and with its
pure-numpy one, and how many lattice points ``Mesh.contains`` and trimesh
classify differently (and how many of those lie farther than 1e-9 from the
surface). Not part of the test suite: it prints, it does not pass or fail.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

import ase_sph
from ase_sph.domains import Box, Mesh, Sphere, difference
from ase_sph.lattice.basis import basis_fractions
from timing import best_of


def line(label: str, seconds: float, n: int, floor: float | None = None, extra: str = "") -> None:
    text = f"{label:<52s} {seconds:9.3f} s {n / seconds / 1e6:9.2f} M/s"
    if floor is not None:
        text += f"  {seconds / floor:9.1f}x floor"
    print(text + ("  " + extra if extra else ""))


def main() -> None:
    import trimesh

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=float, default=1e7)
    parser.add_argument("--subdivisions", type=int, default=4)
    parser.add_argument("--contains-points", type=float, default=1e6)
    args = parser.parse_args()

    sphere = trimesh.creation.icosphere(subdivisions=args.subdivisions)
    start = time.perf_counter()
    mesh = Mesh(sphere.vertices, sphere.faces)
    built = time.perf_counter() - start
    start = time.perf_counter()
    mesh._grid  # the classification grid is built on first use
    gridded = time.perf_counter() - start
    v_p = mesh.volume / args.particles
    net = ase_sph.net("fcc", spacing=(v_p * math.sqrt(2.0)) ** (1.0 / 3.0))
    print(f"mesh: icosphere, {len(mesh.faces)} faces; construction {built:.3f} s, "
          f"grid {gridded:.3f} s ({mesh._grid.code.size} voxels)")
    try:
        import embreex  # noqa: F401
        print("ray intersector: Embree (embreex)")
    except ImportError:
        print("ray intersector: trimesh's numpy ray_triangle (no embreex)")

    seconds, ps = best_of(lambda: ase_sph.fill(mesh, net, density=1.0, max_particles=10**9),
                          repeat=1)
    n = len(ps.positions)
    floor, _ = best_of(lambda: np.full((n, 3), 1.0), repeat=3)
    print(f"particles: {n} (asked {args.particles:.3g})")
    line("numpy floor np.full((n, 3))", floor, n, floor)
    line("fill(Mesh)", seconds, n, floor)
    analytic, sphere_ps = best_of(lambda: ase_sph.fill(Sphere([0, 0, 0], 1.0), net,
                                                       density=1.0, max_particles=10**9),
                                  repeat=1)
    line("fill(Sphere), analytic", analytic, len(sphere_ps.positions), floor)

    # trimesh.contains on the same lattice points (a subset, scaled).
    points = np.asarray(ps.positions)
    count = int(min(n, args.contains_points))
    pick = np.random.default_rng(0).choice(n, size=count, replace=False)
    contains_time, theirs = best_of(lambda: sphere.contains(points[pick]), repeat=1)
    scaled = contains_time * n / count
    line(f"trimesh.contains ({count} points, scaled to n)", scaled, n, floor,
         f"fill is {scaled / seconds:.1f}x faster")
    ours_time, ours = best_of(lambda: mesh.contains(points[pick]), repeat=1)
    line(f"Mesh.contains ({count} points, scaled to n)", ours_time * n / count, n, floor)
    sd_time, _ = best_of(lambda: mesh.signed_distance(points[pick]), repeat=1)
    line(f"Mesh.signed_distance ({count} points, scaled)", sd_time * n / count, n, floor)

    # Misclassification: lattice points of the bounding box, ours against trimesh.
    lo, hi = mesh.bounds
    box_ps = ase_sph.fill(Box(lo, hi), net, density=1.0, max_particles=10**9)
    box_points = np.asarray(box_ps.positions)
    sample = box_points[np.random.default_rng(1).choice(len(box_points),
                                                        size=min(len(box_points), count),
                                                        replace=False)]
    differ = np.flatnonzero(mesh.contains(sample) != sphere.contains(sample))
    import igl

    distance = np.abs(igl.signed_distance(sample[differ], np.asarray(sphere.vertices),
                                          np.asarray(sphere.faces, dtype=np.int64))[0]) \
        if differ.size else np.empty(0)
    print(f"misclassified against trimesh.contains: {differ.size} of {len(sample)} lattice "
          f"points of the bounding box; {(distance > 1e-9).sum()} of them farther than 1e-9 "
          "from the surface")

    # Intervals: Embree against trimesh's numpy intersector, on the fill's rows.
    cell = np.asarray(net.cell[:])
    fractions = basis_fractions(net)
    reach = int(math.ceil(1.0 / cell[0, 0])) + 2
    n0, n1 = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij")
    bases = ((n0.reshape(-1, 1) * cell[0] + n1.reshape(-1, 1) * cell[1])[:, None, :]
             + (fractions @ cell)[None]).reshape(-1, 3) - reach * cell[2]
    embree_time, _ = best_of(lambda: mesh.intervals(bases, cell[2]), repeat=1)
    line(f"Mesh.intervals, {len(bases)} rows, default intersector", embree_time, len(bases))
    numpy_mesh = Mesh(sphere.vertices, sphere.faces)
    from trimesh.ray.ray_triangle import RayMeshIntersector

    numpy_mesh.__dict__["_rays"] = RayMeshIntersector(trimesh.Trimesh(
        numpy_mesh.vertices, numpy_mesh.faces, process=False))
    numpy_mesh.__dict__["_grid"] = mesh._grid
    numpy_time, _ = best_of(lambda: numpy_mesh.intervals(bases, cell[2]), repeat=1)
    line(f"Mesh.intervals, {len(bases)} rows, numpy ray_triangle", numpy_time, len(bases),
         extra=f"{numpy_time / embree_time:.1f}x the default")

    # CSG: a sphere less a box, by rows.
    cut = difference(Sphere([0, 0, 0], 1.0), Box([0.0, -2.0, -2.0], [2.0, 2.0, 2.0]))
    csg_time, csg_ps = best_of(lambda: ase_sph.fill(cut, net, density=1.0, max_particles=10**9),
                               repeat=1)
    line("fill(Sphere - Box), CSG rows", csg_time, len(csg_ps.positions))


if __name__ == "__main__":
    main()
