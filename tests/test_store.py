"""Zarr stores written chunk by chunk on a Dask cluster: equal to the in-memory fill, all or nothing."""

import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import optional

import ase_sph
from ase_sph import FileExistsInputError, FormatError, InputError, fill, net
from ase_sph.domains import Box, Cylinder, Sphere
from ase_sph.generate.plan import FillPlan
from ase_sph.sph.neighbours import neighbour_counts, neighbour_statistics
from ase_sph.sph.sums import consistency, summation_density

distributed = optional("distributed")
optional("zarr")
optional("h5py")

from ase_sph.store import STORE_FORMAT, fill_to_store, open_store, write_h5part  # noqa: E402


@pytest.fixture(scope="module",
                params=["threads", pytest.param("processes", marks=pytest.mark.slow)])
def client(request):
    # One cluster for the module: starting one costs seconds. Workers in this
    # process by default; in processes of their own (tasks pickled to them,
    # as fill_to_store's own cluster has them) under slow.
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                  processes=request.param == "processes",
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as running:
        yield running


def _assert_equal_sets(a, b):
    assert list(a.columns) == list(b.columns)
    for name in a.columns:
        x, y = np.asarray(a.columns[name]), np.asarray(b.columns[name])
        assert x.dtype == y.dtype and x.tobytes() == y.tobytes(), name
    assert a.provenance.as_dict() == b.provenance.as_dict()
    assert (a.cell is None) == (b.cell is None)
    if a.cell is not None:
        np.testing.assert_array_equal(a.cell, b.cell)
    assert a.metadata().keys() == b.metadata().keys()


CASES = {
    "sphere-fcc": (lambda: Sphere([0.1, 0.2, 0.3], 8.0), "fcc", {}),
    "cylinder-hcp": (lambda: Cylinder([0, 0, 0], [1, 2, 2], 4.0, 9.0), "hcp",
                     {"origin": [0.01, 0.02, 0.03]}),
    "box-bcc-nominal": (lambda: Box([0, 0, 0], [9.0, 7.0, 8.0]), "bcc", {"mass": "nominal"}),
}


@pytest.mark.parametrize("case", list(CASES))
def test_store_reads_back_equal(client, tmp_path, case):
    make, name, options = CASES[case]
    domain, atoms = make(), ase_sph.net(name, spacing=1.0)
    stored = fill_to_store(domain, atoms, tmp_path / "set.zarr", density=7.0, client=client,
                           chunk_particles=200, **options)
    ps = fill(domain, atoms, density=7.0, **options)
    assert len(stored) == len(ps) > 3 * 200
    assert stored.columns["positions"].chunks[0][0] == 200
    again = open_store(tmp_path / "set.zarr")
    for source in (stored, again):
        _assert_equal_sets(source.compute(), ps)
    if options.get("mass") != "nominal":
        # The consistent mass took the exact count, found before any particle was made.
        assert math.isclose(float(stored.columns["masses"][0].compute()) * len(ps),
                            7.0 * domain.volume, rel_tol=1e-12)
    # Nothing but the store beside it: the temporary was renamed.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["set.zarr"]


@pytest.mark.parametrize("structure", ["rocksalt", "copper"])
def test_a_store_keeps_the_species_of_a_structure_net(client, tmp_path, structure):
    # Two species are written chunk by chunk from the sites; one is a fill value.
    from ase.build import bulk

    atoms = (bulk("NaCl", "rocksalt", a=5.64) if structure == "rocksalt"
             else bulk("Cu", "fcc", a=3.6, cubic=True))
    atoms = ase_sph.net(atoms, spacing=1.0)
    domain = Sphere([0.1, 0.2, 0.3], 6.0)
    stored = fill_to_store(domain, atoms, tmp_path / "set.zarr", density=7.0, client=client,
                           chunk_particles=250)
    ps = fill(domain, atoms, density=7.0)
    back = stored.compute()
    _assert_equal_sets(back, ps)
    expected = atoms.numbers[np.asarray(ps.columns["site"])]
    assert np.array_equal(back.columns["numbers"], expected)
    assert len(set(expected.tolist())) == (2 if structure == "rocksalt" else 1)


def test_periodic_store_and_its_statistics(client, tmp_path):
    a = math.sqrt(2)
    box, atoms = Box([0, 0, 0], [4 * a, 3 * a, 3 * a]), ase_sph.net("fcc", spacing=1.0)
    stored = fill_to_store(box, atoms, tmp_path / "p.zarr", density=2.0, periodic=True,
                           client=client, chunk_particles=100)
    ps = fill(box, atoms, density=2.0, periodic=True)
    _assert_equal_sets(stored.compute(), ps)
    np.testing.assert_array_equal(neighbour_counts(stored).compute(), neighbour_counts(ps, method="tree"))
    np.testing.assert_allclose(summation_density(stored).compute(),
                               summation_density(ps, method="tree"), rtol=1e-12)


def test_statistics_on_a_stored_set_chunk_by_chunk(client, tmp_path):
    domain, atoms = Sphere([0.1, 0.2, 0.3], 6.5), ase_sph.net("fcc", spacing=1.0)
    stored = fill_to_store(domain, atoms, tmp_path / "s.zarr", density=3.0, client=client,
                           chunk_particles=500)
    ps = fill(domain, atoms, density=3.0)
    counts = neighbour_counts(stored)
    assert counts.chunks[0] == stored.columns["site"].chunks[0]
    np.testing.assert_array_equal(counts.compute(), neighbour_counts(ps, method="tree"))
    stats, tree = neighbour_statistics(stored), neighbour_statistics(ps, method="tree")
    assert stats.expected == tree.expected
    np.testing.assert_array_equal(stats.values, tree.values)
    np.testing.assert_array_equal(stats.frequencies, tree.frequencies)
    rho = summation_density(stored, kernel="wendland_c4").compute()
    np.testing.assert_allclose(rho, summation_density(ps, kernel="wendland_c4", method="tree"),
                               rtol=1e-12)
    a, b = consistency(ps, method="tree"), consistency(stored)
    np.testing.assert_allclose(b.zeroth.compute(), a.zeroth, rtol=1e-12)
    np.testing.assert_allclose(b.gradient.compute(), a.gradient, rtol=0,
                               atol=1e-12 * float(np.abs(a.gradient).max()))


def test_h5part_streamed_from_a_store(client, tmp_path):
    domain, atoms = Cylinder([0, 0, 0], [0, 0, 1], 4.0, 6.0), ase_sph.net("hcp", spacing=1.0)
    stored = fill_to_store(domain, atoms, tmp_path / "c.zarr", density=5.0, client=client,
                           chunk_particles=300)
    write_h5part(stored, tmp_path / "c.h5part")
    ps = fill(domain, atoms, density=5.0)
    ps.write(tmp_path / "memory.h5part")
    streamed, memory = ase_sph.read(tmp_path / "c.h5part"), ase_sph.read(tmp_path / "memory.h5part")
    _assert_equal_sets(streamed, memory)
    _assert_equal_sets(streamed, ps)
    with pytest.raises(FileExistsInputError):
        write_h5part(stored, tmp_path / "c.h5part")


def test_existing_target_needs_force(client, tmp_path):
    domain, atoms = Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0)
    fill_to_store(domain, atoms, tmp_path / "t.zarr", density=1.0, client=client)
    with pytest.raises(FileExistsInputError, match="force=True"):
        fill_to_store(domain, atoms, tmp_path / "t.zarr", density=1.0, client=client)
    bigger = fill_to_store(Sphere([0, 0, 0], 4.0), atoms, tmp_path / "t.zarr", density=1.0,
                           client=client, force=True)
    assert len(open_store(tmp_path / "t.zarr")) == len(bigger) == len(
        fill(Sphere([0, 0, 0], 4.0), atoms, density=1.0))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.zarr"]


def test_a_failing_chunk_leaves_nothing(client, tmp_path, monkeypatch):
    # A worker fails midway (chunk 3 of 8 disagrees with its plan): no store, no temporary.
    original = FillPlan.tasks

    def broken(self, chunk_particles):
        for k, task in enumerate(original(self, chunk_particles)):
            yield task if k != 3 else type(task)(task.path, task.skip + 10**6, task.size, task.start)

    monkeypatch.setattr(FillPlan, "tasks", broken)
    with pytest.raises(RuntimeError, match="its plan counted"):
        fill_to_store(Sphere([0, 0, 0], 5.0), ase_sph.net("fcc", spacing=1.0),
                      tmp_path / "x.zarr", density=1.0, client=client, chunk_particles=100)
    assert list(tmp_path.iterdir()) == []


def test_a_failure_before_the_marker_leaves_nothing(client, tmp_path, monkeypatch):
    import ase_sph.store as store

    def fail(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(store, "_publish", fail)
    with pytest.raises(OSError, match="disk full"):
        fill_to_store(Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0),
                      tmp_path / "y.zarr", density=1.0, client=client)
    assert list(tmp_path.iterdir()) == []


_KILLED = textwrap.dedent("""
    import sys
    import ase_sph
    from ase_sph.domains import Sphere
    from ase_sph.store import fill_to_store
    if __name__ == "__main__":
        fill_to_store(Sphere([0, 0, 0], 60.0), ase_sph.net("fcc", spacing=1.0), sys.argv[1],
                      density=1.0, chunk_particles=20_000)
""")


def _writer_in_the_middle(tmp_path, target):
    """A process writing a store to ``target``, once its first chunk is on disk.

    Its own session, so that the cluster's worker processes die with it.
    """
    script = tmp_path / "write.py"
    script.write_text(_KILLED)
    process = subprocess.Popen([sys.executable, str(script), str(target)],
                               start_new_session=True, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and process.poll() is None:
        if [p for p in tmp_path.glob(f".{target.name}.*.tmp") if (p / "positions" / "c").exists()]:
            break
        time.sleep(0.05)
    return process


@pytest.mark.slow  # a writer process and its own cluster of two worker processes
def test_a_killed_write_leaves_no_store_open_store_accepts(tmp_path):
    target = tmp_path / "k.zarr"
    process = _writer_in_the_middle(tmp_path, target)
    try:
        assert process.poll() is None, "the write ended before it could be killed"
        os.killpg(process.pid, signal.SIGKILL)
    finally:
        process.wait(timeout=60)
    assert not target.exists()
    leftovers = list(tmp_path.glob(".k.zarr.*"))
    assert leftovers, "the write was killed before it wrote anything"
    for path in [target, *leftovers]:
        with pytest.raises(FormatError):
            open_store(path)


@pytest.mark.slow  # a writer process and its own cluster of two worker processes
def test_a_terminated_write_removes_its_temporary(tmp_path):
    target = tmp_path / "t.zarr"
    process = _writer_in_the_middle(tmp_path, target)
    try:
        assert process.poll() is None, "the write ended before it could be stopped"
        # SIGTERM to the writer alone: it cleans up, closes its cluster, and dies of the signal.
        process.send_signal(signal.SIGTERM)
        assert process.wait(timeout=120) == -signal.SIGTERM
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=60)
    assert not target.exists()
    assert list(tmp_path.glob(".t.zarr.*")) == []


def test_open_store_refuses_what_is_not_a_complete_store(tmp_path):
    import zarr

    with pytest.raises(FormatError, match="no such directory"):
        open_store(tmp_path / "missing.zarr")
    (tmp_path / "plain").mkdir()
    with pytest.raises(FormatError, match="not a complete ase_sph store"):
        open_store(tmp_path / "plain")
    root = zarr.open_group(str(tmp_path / "other.zarr"), mode="w", zarr_format=3)
    root.attrs["sph_store"] = STORE_FORMAT
    with pytest.raises(FormatError, match="completion marker"):
        open_store(tmp_path / "other.zarr")


def test_bad_requests(tmp_path):
    with pytest.raises(InputError, match="chunk_particles"):
        fill_to_store(Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0), tmp_path / "b.zarr",
                      density=1.0, chunk_particles=0)
    with pytest.raises(InputError, match="density"):
        fill_to_store(Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0), tmp_path / "b.zarr",
                      density=-1.0)
    with pytest.raises(InputError, match="client must be"):
        fill_to_store(Sphere([0, 0, 0], 3.0), ase_sph.net("fcc", spacing=1.0), tmp_path / "b.zarr",
                      density=1.0, client=42)
    assert list(tmp_path.iterdir()) == []


def test_cli_fill_writes_a_store(client, tmp_path, capsys):
    from ase_sph.cli import main
    from ase_sph.store import open_store

    target = tmp_path / "ball.zarr"
    argv = ["fill", "--spacing", "0.001", "--sphere", "0", "0", "0", "0.005", "--density", "1000",
            "--store", str(target), "--chunk-particles", "200", "--scheduler", client.scheduler.address]
    assert main(argv) == 0
    stored = open_store(target)
    expected = fill(Sphere([0, 0, 0], 0.005), net("fcc", spacing=0.001), density=1000.0)
    assert len(stored) == len(expected)
    np.testing.assert_array_equal(stored.compute().positions, expected.positions)
    assert main(argv[:-6] + ["--store", str(target), "-o", "x.extxyz"]) == 2
    assert "drop --case and -o" in capsys.readouterr().err


def test_stored_set_has_every_column_accessor_of_a_set(client, tmp_path):
    # Code written for a ParticleSet reads a StoredSet too: same names, dask arrays.
    import dask.array as da

    domain, atoms = Box([0, 0, 0], [7.0, 6.0, 5.0]), ase_sph.net("fcc", spacing=1.0)
    stored = fill_to_store(domain, atoms, tmp_path / "acc.zarr", density=3.0, client=client,
                           chunk_particles=150)
    ps = fill(domain, atoms, density=3.0)
    for name in ("positions", "masses", "h", "density", "volumes"):
        value = getattr(stored, name)
        assert isinstance(value, da.Array), name
        x, y = np.asarray(value.compute()), np.asarray(getattr(ps, name))
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), name
    assert stored.pbc == ps.pbc and stored.periodic == ps.periodic and stored.dim == ps.dim
    assert list(stored.columns) == list(ps.columns)
    assert stored.n == len(ps) and stored.lattice == ps.lattice and stored.spacing == ps.spacing
