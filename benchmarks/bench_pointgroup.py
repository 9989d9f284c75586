"""Point-group timings for a ball of fcc particles, with same-run baselines.

Run: python benchmarks/bench_pointgroup.py [--n 1e6] [--tree]

Timed:
- ``point_group`` of an fcc ball on a site (m-3m: all 48 operations kept);
- the same ball a quarter spacing off its site (4mm: 40 operations lost,
  every particle fails under them), and with half of it typed 1 (the type
  column checked on every match);
- with ``--tree``, ``point_group`` forced onto one cKDTree query per
  operation (the fallback for sets the grid does not suit).

Baseline measured in the same run: one ``scipy.spatial.cKDTree`` build of
the positions and one query of all of them (``distance_upper_bound`` of the
tolerance, ``workers=-1``), the cost of testing a single operation with a
tree. Not part of the test suite: it prints, it does not pass or fail.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.spatial import cKDTree

from ase_sph import fill, net
from ase_sph.sph import pointgroup
from ase_sph.domains import Sphere
from timing import best_of


def line(label, seconds, n, baseline=None, note=""):
    text = f"{label:<46s} {seconds:8.3f} s  {n / seconds / 1e6:7.2f} M particles/s"
    if baseline is not None:
        text += f"  {seconds / baseline:6.2f}x baseline"
    print(text + (f"  {note}" if note else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=float, default=1e6, help="particles in the ball")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each timing (best kept)")
    parser.add_argument("--tree", action="store_true",
                        help="also time the cKDTree-only path (about 48 baselines)")
    args = parser.parse_args()

    atoms = net("fcc", spacing=1.0)
    radius = (args.n * atoms.get_volume() / len(atoms) / (4.0 / 3.0 * math.pi)) ** (1.0 / 3.0)
    ball = Sphere([0.0, 0.0, 0.0], radius)
    ps = fill(ball, atoms, density=1.0)
    n = len(ps)
    print(f"fcc ball of radius {radius:.4g} spacings: {n} particles, 48 candidate operations")

    positions = np.asarray(ps.positions)
    eps = pointgroup.DEFAULT_TOL * ps.spacing

    def baseline():
        tree = cKDTree(positions)
        return tree.query(positions, distance_upper_bound=eps, workers=-1)

    base, _ = best_of(baseline, args.repeat)
    line("baseline: one cKDTree build + one query", base, n)

    seconds, report = best_of(lambda: pointgroup.point_group(ps), args.repeat)
    line("point_group, ball on a site", seconds, n, base, f"{report.symbol} ({report.order})")

    off = fill(ball, atoms, density=1.0, origin=[0.25, 0.0, 0.0])
    seconds, report = best_of(lambda: pointgroup.point_group(off), args.repeat)
    line("point_group, a quarter spacing off the site", seconds, len(off), base,
         f"{report.symbol} ({report.order})")

    typed = ps.with_columns(type=(positions[:, 0] > 0).astype(np.int32))
    seconds, report = best_of(lambda: pointgroup.point_group(typed), args.repeat)
    line("point_group, half the ball typed 1", seconds, n, base,
         f"{report.symbol} ({report.order})")

    if args.tree:
        grid_matcher = pointgroup._matcher
        pointgroup._matcher = lambda points, eps, spacing: pointgroup._TreeMatcher(points, eps)
        try:
            seconds, report = best_of(lambda: pointgroup.point_group(ps), 1)
        finally:
            pointgroup._matcher = grid_matcher
        line("point_group, cKDTree only, ball on a site", seconds, n, base,
             f"{report.symbol} ({report.order})")


if __name__ == "__main__":
    main()
