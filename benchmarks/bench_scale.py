"""Scale: lattice-aware statistics against the k-d tree, and fills into Zarr stores on Dask.

Run: python benchmarks/bench_scale.py [--store 1e7 1e8] [--dir DIR] [--workers 2]

Printed side by side, in one run, for fcc particles in a sphere:

1. at 1e6 particles: neighbour counts (lattice-aware, ``cKDTree.query_ball_point``
   with and without building the tree, and ase_sph's tree path) and summation
   density and consistency (lattice-aware against the tree path, which is what
   ase_sph did before);
2. ``fill_to_store`` of each ``--store`` size on a LocalCluster of
   ``--workers`` processes: wall time, time per particle, the ratio to writing
   the same in-memory arrays with zarr directly (same chunks, same codecs), and
   the peak resident memory of this process and of all its workers;
3. an estimate for 1e9 particles on N workers, from the measured time of one
   chunk (made and written) and the measured count and plan of the 1e9 fill.

Not part of the test suite: it prints, it does not pass or fail. Stores are
written under ``--dir`` (a scratch folder by default) and removed.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import tempfile
import threading
import time

import numpy as np
import psutil
from scipy.spatial import cKDTree

import ase_sph
from ase_sph.domains import Sphere
from ase_sph.generate.plan import plan_fill
from ase_sph.sph.neighbours import neighbour_counts
from ase_sph.sph.sums import consistency, summation_density
from timing import best_of

FCC = ase_sph.net("fcc", spacing=1.0)


def sphere_of(n: float) -> Sphere:
    """A sphere holding about ``n`` fcc particles of spacing 1."""
    radius = (n * FCC.get_volume() / len(FCC) / (4.0 / 3.0 * math.pi)) ** (1.0 / 3.0)
    return Sphere([0.1, 0.2, 0.3], radius)


class PeakRSS:
    """Samples the resident memory of this process and of all its children (bytes)."""

    def __init__(self, period=0.05):
        self.period, self.own, self.total = period, 0, 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        me = psutil.Process()
        while not self._stop.is_set():
            try:
                own = me.memory_info().rss
                children = sum(c.memory_info().rss for c in me.children(recursive=True))
            except psutil.Error:
                continue
            self.own, self.total = max(self.own, own), max(self.total, own + children)
            time.sleep(self.period)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def statistics_at_1e6():
    ps = ase_sph.fill(sphere_of(1e6), FCC, density=1.0)
    n = len(ps)
    radius = float(ps.support_radius()[0]) + 1e-6 * ps.spacing
    print(f"\n1. statistics of {n} fcc particles in a sphere (cubic spline, 2h = 2 h0)")
    rows = []
    t_lattice, lat = best_of(lambda: neighbour_counts(ps, method="lattice"))
    t_build, tree = best_of(lambda: cKDTree(ps.positions), repeat=1)
    t_query, ref = best_of(lambda: tree.query_ball_point(ps.positions, radius, return_length=True,
                                                      workers=-1), repeat=1)
    t_tree, old = best_of(lambda: neighbour_counts(ps, method="tree"), repeat=1)
    assert np.array_equal(lat, np.asarray(ref) - 1) and np.array_equal(lat, old)
    rows += [("counts: lattice-aware", t_lattice),
             ("counts: cKDTree.query_ball_point (tree built)", t_query),
             ("counts: cKDTree build + query_ball_point", t_build + t_query),
             ("counts: tree path (method='tree')", t_tree)]
    t_rho, rho = best_of(lambda: summation_density(ps, method="lattice"))
    t_rho_tree, rho_tree = best_of(lambda: summation_density(ps, method="tree"), repeat=1)
    error = float(np.abs(rho - rho_tree).max() / np.abs(rho_tree).max())
    rows += [("summation density: lattice-aware", t_rho),
             ("summation density: tree path (before)", t_rho_tree)]
    t_con, _ = best_of(lambda: consistency(ps, method="lattice"), repeat=1)
    t_con_tree, _ = best_of(lambda: consistency(ps, method="tree"), repeat=1)
    rows += [("consistency: lattice-aware", t_con), ("consistency: tree path (before)", t_con_tree)]
    for label, seconds in rows:
        print(f"  {label:<48s} {seconds:8.3f} s   {seconds / n * 1e9:8.1f} ns/particle")
    print(f"  counts equal; summation density differs by {error:.1e} (relative)")
    print(f"  speed-ups: counts {t_query / t_lattice:.1f}x vs query_ball_point, "
          f"{(t_build + t_query) / t_lattice:.1f}x vs build + query, "
          f"{t_tree / t_lattice:.1f}x vs the tree path; summation density "
          f"{t_rho_tree / t_rho:.1f}x; consistency {t_con_tree / t_con:.1f}x")


def zarr_direct(ps, path, chunk):
    """The same arrays written with zarr alone, from memory (the baseline)."""
    import zarr

    root = zarr.open_group(path, mode="w", zarr_format=3)
    for name, array in (("positions", ps.positions), ("cell_index", ps.columns["cell_index"]),
                        ("site", ps.columns["site"])):
        target = root.create_array(name, shape=array.shape, dtype=array.dtype,
                                   chunks=(chunk, *array.shape[1:]))
        target[...] = np.asarray(array)
    for name in ("masses", "h", "rho", "volume"):
        root.create_array(name, shape=(len(ps),), dtype="float64", chunks=(chunk,),
                          fill_value=float(np.asarray(ps.columns[name])[0]))


def disk_usage(path):
    return sum(f.stat().st_size for f in __import__("pathlib").Path(path).rglob("*") if f.is_file())


def stores(sizes, folder, workers, chunk):
    import distributed

    from ase_sph.store import fill_to_store

    print(f"\n2. fill_to_store on a LocalCluster of {workers} worker processes, "
          f"chunks of {chunk} particles")
    per_chunk = None
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        # Warm the workers up (imports, first store): not part of any timing.
        fill_to_store(sphere_of(1e4), FCC, os.path.join(folder, "warm.zarr"), density=1.0,
                      client=client)
        shutil.rmtree(os.path.join(folder, "warm.zarr"))
        for size in sizes:
            domain = sphere_of(size)
            t0 = time.perf_counter()
            plan_fill(domain, FCC).total
            t_plan = time.perf_counter() - t0
            target = os.path.join(folder, f"sphere-{size:.0e}.zarr")
            with PeakRSS() as memory:
                start = time.perf_counter()
                stored = fill_to_store(domain, FCC, target, density=1.0, client=client,
                                       chunk_particles=chunk, force=True)
                wall = time.perf_counter() - start
            n = len(stored)
            on_disk = disk_usage(target)
            del stored
            shutil.rmtree(target)
            # The baseline: the in-memory fill's arrays written with zarr directly.
            direct = os.path.join(folder, "direct.zarr")
            t0 = time.perf_counter()
            ps = ase_sph.fill(domain, FCC, density=1.0, max_particles=10**9)
            t_fill = time.perf_counter() - t0
            t0 = time.perf_counter()
            zarr_direct(ps, direct, chunk)
            t_direct = time.perf_counter() - t0
            del ps
            shutil.rmtree(direct)
            print(f"  n = {n:.3e}: wall {wall:7.2f} s ({wall / n * 1e9:6.1f} ns/particle), "
                  f"{on_disk / 2**30:.2f} GiB on disk; zarr directly from memory {t_direct:6.2f} s "
                  f"(ratio {wall / t_direct:.2f}), + in-memory fill {t_fill:6.2f} s "
                  f"(ratio {wall / (t_direct + t_fill):.2f}); peak RSS this process "
                  f"{memory.own / 2**20:.0f} MiB, with workers {memory.total / 2**20:.0f} MiB; "
                  f"of the wall, plan and exact count {t_plan:.2f} s")
            chunks = -(-n // chunk)
            measured = (wall - t_plan) * workers / chunks
        per_chunk = chunk_time(chunk, folder)
    return per_chunk, measured


def chunk_time(chunk, folder):
    """Seconds to make and write one chunk, in this process (a worker's share)."""
    import zarr

    from ase_sph.store import _write_chunk

    plan = plan_fill(sphere_of(1e8), FCC)
    path = os.path.join(folder, "one-chunk.zarr")
    root = zarr.open_group(path, mode="w", zarr_format=3)
    root.create_array("positions", shape=(plan.total, 3), dtype="float64", chunks=(chunk, 3))
    root.create_array("cell_index", shape=(plan.total, 3), dtype="int32", chunks=(chunk, 3))
    root.create_array("site", shape=(plan.total,), dtype="int8", chunks=(chunk,))
    tasks = list(plan.tasks(chunk))
    sample = [tasks[k] for k in np.linspace(0, len(tasks) - 1, 8).astype(int)]
    start = time.perf_counter()
    for task in sample:
        _write_chunk(path, task)
    seconds = (time.perf_counter() - start) / len(sample)
    shutil.rmtree(path)
    return seconds


def estimate_1e9(per_chunk, measured, chunk):
    print("\n3. 1e9 particles (fcc, sphere): measured plan and count, estimated writing")
    start = time.perf_counter()
    plan = plan_fill(sphere_of(1e9), FCC)
    t_plan = time.perf_counter() - start
    start = time.perf_counter()
    n = plan.total
    t_count = time.perf_counter() - start
    start = time.perf_counter()
    tasks = sum(1 for _ in plan.tasks(chunk))
    t_tasks = time.perf_counter() - start
    print(f"  plan {t_plan:.2f} s, exact count {n} in {t_count:.2f} s, {tasks} chunk tasks "
          f"made in {t_tasks:.2f} s (measured)")
    print(f"  one chunk of {chunk} made and written: {per_chunk:.3f} s "
          f"({per_chunk / chunk * 1e9:.1f} ns/particle, measured)")
    print(f"  one chunk per worker in the largest store run, all overheads in: {measured:.3f} s")
    for workers in (2, 8, 32, 128):
        fixed = t_plan + t_count + t_tasks
        low = fixed + per_chunk * math.ceil(tasks / workers)
        high = fixed + measured * math.ceil(tasks / workers)
        print(f"  on {workers:4d} workers: about {low:7.1f} s (chunk time alone) to {high:7.1f} s "
              f"(as the store runs went), if the file system keeps up")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--store", type=float, nargs="*", default=[1e7, 1e8])
    parser.add_argument("--dir", default=None)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--chunk", type=int, default=1_000_000)
    args = parser.parse_args()
    print(f"machine: {os.cpu_count()} cores, "
          f"{psutil.virtual_memory().total / 2**30:.0f} GiB; numpy {np.__version__}")
    statistics_at_1e6()
    folder = tempfile.mkdtemp(prefix="bench_scale_", dir=args.dir)
    try:
        per_chunk, measured = stores(args.store, folder, args.workers, args.chunk)
        estimate_1e9(per_chunk, measured, args.chunk)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
