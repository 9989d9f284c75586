"""Peak memory of fills against the particles they make, thin and oblique domains included.

Run: python benchmarks/bench_memory.py

Each fill runs in a fresh interpreter and reports its peak resident set size
(``ru_maxrss``); the baseline, measured in the same run, is an interpreter
that imports ase_sph and fills a one-cell box. Bytes per particle are
``(peak - baseline) / n``; a fill's own arrays take 37 bytes a particle
(positions 24, cell index 12, site 1), and 24 until its lattice keys are
first read (a row or aligned-box fill makes them then; this script does not
read them). Not part of the test suite: it prints, it does not pass or fail.
"""

from __future__ import annotations

import json
import subprocess
import sys

CASES = {
    "baseline (one cell)": "Box([0, 0, 0], [0.0015, 0.0015, 0.0015])",
    "cube, 1e6": "Box([0, 0, 0], [0.07, 0.07, 0.07])",
    "ball, 1e6": "Sphere([0, 0, 0], 0.0435)",
    "thin slab 1e-12 thick": "Box([0, 0, 0], [1.0, 1.0, 1e-12])",
    "thin oblique cylinder": "Cylinder([0, 0, 0], [1, 1, 1], 0.003, 1.5)",
    "thin cylinder along z": "Cylinder([0, 0, 0], [0, 0, 1], 0.003, 1.5)",
    "user shape (filtered), 2e5": "UserBall()",
}

CHILD = """
import json, resource, sys, time
import numpy as np
from ase_sph import Box, Cylinder, Sphere, fill, net

class UserBall:
    # Only contains, volume and bounds: the filtering path.
    volume = 4 / 3 * np.pi * 0.025**3
    bounds = (np.full(3, -0.025), np.full(3, 0.025))
    def contains(self, points):
        return np.einsum("ij,ij->i", points, points) <= 0.025**2

start = time.perf_counter()
ps = fill({domain}, net("fcc", spacing=0.001), density=1.0, origin=[0, 0, 0])
seconds = time.perf_counter() - start
print(json.dumps({{"n": len(ps), "seconds": seconds,
                   "peak": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024}}))
"""


def run(domain: str) -> dict:
    result = subprocess.run([sys.executable, "-c", CHILD.format(domain=domain)],
                            capture_output=True, text=True, check=True)
    return json.loads(result.stdout.strip().splitlines()[-1])


def main() -> None:
    baseline = run(CASES["baseline (one cell)"])["peak"]
    print(f"baseline peak RSS {baseline / 2**20:.1f} MiB (interpreter, numpy, ASE, ase_sph)")
    print(f"{'case':30s} {'particles':>10s} {'time':>8s} {'peak':>10s} {'bytes/particle':>15s}")
    for label, domain in CASES.items():
        if label.startswith("baseline"):
            continue
        found = run(domain)
        extra = found["peak"] - baseline
        per = extra / found["n"] if found["n"] else float("nan")
        print(f"{label:30s} {found['n']:10d} {found['seconds']:7.2f}s "
              f"{found['peak'] / 2**20:8.1f}Mi {per:15.1f}")


if __name__ == "__main__":
    main()
