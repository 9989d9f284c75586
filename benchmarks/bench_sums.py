"""Summation density and consistency timings against a plain cKDTree query.

Run: python benchmarks/bench_sums.py [--scale 1.0]

The baseline, measured in the same run, is the neighbour search alone:
``cKDTree(positions).query_pairs(2h, output_type="ndarray")``, and
``query_ball_point(..., return_length=True, workers=-1)`` for reference.
Not part of the test suite.
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy.spatial import cKDTree

from ase_sph import Box, fill, net
from ase_sph.sph.sums import consistency, summation_density
from timing import best_of


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0)
    args = parser.parse_args()
    atoms = net("fcc", spacing=1.0)
    a = atoms.cell.lengths()[0]
    cells = round((1e6 * args.scale / 4) ** (1 / 3))
    ps = fill(Box([0, 0, 0], [cells * a] * 3), atoms, density=7850.0)
    positions = np.asarray(ps.positions)
    radius = 2.0 * float(ps.h[0])
    n = len(ps)
    print(f"{n} fcc particles, support 2h = {radius:g}")

    t_pairs, _ = best_of(lambda: cKDTree(positions).query_pairs(radius, output_type="ndarray"))
    t_ball, _ = best_of(lambda: cKDTree(positions).query_ball_point(
        positions, radius, return_length=True, workers=-1))
    t_rho, _ = best_of(lambda: summation_density(ps))
    t_cons, _ = best_of(lambda: consistency(ps), repeat=1)
    rows = [
        ("cKDTree.query_pairs (baseline)", t_pairs, None),
        ("cKDTree.query_ball_point(return_length)", t_ball, t_pairs),
        ("summation_density (cubic spline)", t_rho, t_pairs),
        ("consistency (M0, M1, B)", t_cons, t_pairs),
    ]
    for label, seconds, base in rows:
        ratio = "" if base is None else f"{seconds / base:6.2f}x query_pairs"
        print(f"{label:<42s} {seconds:7.3f} s  {n / seconds / 1e6:6.2f} M/s  {ratio}")


if __name__ == "__main__":
    main()
