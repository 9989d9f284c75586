"""Write and read about 1e6 particles in every format, against ase.io extxyz.

Run: python benchmarks/bench_io.py [--scale 1.0] [--dir DIR]

The baseline, measured in the same run, is ``ase.io.write(path,
ps.to_atoms(), format="extxyz")`` and ``ase.io.read`` of that file.
Formats whose optional dependency is missing are reported as skipped.
Not part of the test suite.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import tempfile
import time

import ase.io

from ase_sph import Box, fill, net
from ase_sph.io import FORMATS
from ase_sph.particles import ParticleSet

NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py"}


def timed(function):
    start = time.perf_counter()
    result = function()
    return time.perf_counter() - start, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scale", type=float, default=1.0)
    parser.add_argument("--dir", default=None, help="where to write (default: a temporary folder)")
    args = parser.parse_args()
    atoms = net("fcc", spacing=1e-3)
    a = atoms.cell.lengths()[0]
    cells = round((1e6 * args.scale / 4) ** (1 / 3))
    ps = fill(Box([0, 0, 0], [cells * a] * 3), atoms, density=7850.0)
    if args.dir is None:
        with tempfile.TemporaryDirectory(prefix="ase_sph_bench_io_") as folder:
            run(ps, folder)
    else:
        run(ps, args.dir)


def run(ps: ParticleSet, folder: str) -> None:
    print(f"{len(ps)} particles, files in {folder}")

    base = os.path.join(folder, "ase.extxyz")
    t_w0, _ = timed(lambda: ase.io.write(base, ps.to_atoms(), format="extxyz"))
    t_r0, _ = timed(lambda: ase.io.read(base, format="extxyz"))
    size0 = os.path.getsize(base)
    print(f"{'ase.io extxyz (baseline)':<26s} write {t_w0:7.2f} s  read {t_r0:7.2f} s  "
          f"{size0 / 2**20:8.1f} MiB")
    for name, fmt in FORMATS.items():
        if name in NEEDS and importlib.util.find_spec(NEEDS[name]) is None:
            print(f"{name:<26s} skipped: {NEEDS[name]} not installed")
            continue
        path = os.path.join(folder, f"set.{fmt.extensions[0]}")
        t_w, written = timed(lambda: ps.write(path, force=True))
        t_r, back = timed(lambda: ParticleSet.read(path))
        assert back.n == ps.n
        size = sum(os.path.getsize(p) for p in written)
        print(f"{name:<26s} write {t_w:7.2f} s  read {t_r:7.2f} s  {size / 2**20:8.1f} MiB  "
              f"({t_w / t_w0:5.2f}x / {t_r / t_r0:5.2f}x / {size / size0:4.2f}x the baseline)")


if __name__ == "__main__":
    main()
