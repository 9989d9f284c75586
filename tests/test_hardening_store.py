"""Issue 24, hardening of the Zarr store: every loss or edit of a store is refused by name.

Each test reproduces a case of the audit: a store that lost chunk files,
one grown by an edit, one without an attribute, one with a corrupt chunk,
lying metadata, two sources of a uniform value that disagree, a chunk size
far above the count. The stores are tiny and written by a thread-based
cluster, so that the file runs in seconds.
"""

import json
import os

import numpy as np
import pytest

from conftest import optional

import ase_sph
from ase_sph import FormatError, InputError, MemoryLimitError, fill
from ase_sph.domains import Box, Sphere

distributed = optional("distributed")
zarr = optional("zarr")

from ase_sph.store import fill_to_store, open_store  # noqa: E402

CHUNK = 100


@pytest.fixture(scope="module")
def client():
    # Threads, not processes: a cluster in a second, and nothing to pickle between them.
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as running:
        yield running


def _domain():
    return Sphere([0.1, 0.2, 0.3], 4.0)


def _net():
    return ase_sph.net("fcc", spacing=1.0)


def _store(client, path, **options):
    return fill_to_store(_domain(), _net(), path, density=7.0, client=client,
                         chunk_particles=options.pop("chunk_particles", CHUNK), **options)


def _edit_array_json(path, column, **changes):
    meta = path / column / "zarr.json"
    data = json.loads(meta.read_text())
    data.update(changes)
    meta.write_text(json.dumps(data))


def test_intact_store_reads_bit_for_bit(client, tmp_path):
    stored = _store(client, tmp_path / "s.zarr")
    expected = fill(_domain(), _net(), density=7.0)
    assert len(stored) == len(expected) > 3 * CHUNK
    again = open_store(tmp_path / "s.zarr").compute()
    for name in expected.columns:
        a, b = np.asarray(again.columns[name]), np.asarray(expected.columns[name])
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    # Chunk by chunk too, and an unaligned slice of a column.
    joined = np.concatenate([block["positions"] for _, block in stored.blocks(("positions",))])
    assert joined.tobytes() == expected.positions.tobytes()
    part = stored.positions[CHUNK - 7 : 2 * CHUNK + 3].compute(scheduler="synchronous")
    assert part.tobytes() == expected.positions[CHUNK - 7 : 2 * CHUNK + 3].tobytes()


def test_an_all_zero_chunk_is_stored_not_taken_for_lost(client, tmp_path):
    # One site: every chunk of `site` is all zeros, which zarr skips unless told.
    cubic = ase_sph.net("cubic", spacing=1.0)
    stored = fill_to_store(_domain(), cubic, tmp_path / "z.zarr", density=7.0, client=client,
                           chunk_particles=CHUNK)
    site = zarr.open_array(str(tmp_path / "z.zarr" / "site"), mode="r")
    assert site.nchunks_initialized == site.nchunks > 1
    assert not np.asarray(stored.columns["site"]).any()
    expected = fill(_domain(), cubic, density=7.0)
    assert stored.compute().positions.tobytes() == expected.positions.tobytes()


def test_a_lost_chunk_file_is_refused_on_open_by_name(client, tmp_path):
    _store(client, tmp_path / "s.zarr")
    (tmp_path / "s.zarr" / "positions" / "c" / "1" / "0").unlink()
    with pytest.raises(FormatError, match=r"s\.zarr.*chunk 1 of column 'positions' "
                                          r"\(particles 100 to 199\) is missing"):
        open_store(tmp_path / "s.zarr")


def test_a_chunk_lost_after_open_is_an_error_not_zeros(client, tmp_path):
    stored = _store(client, tmp_path / "s.zarr")
    (tmp_path / "s.zarr" / "cell_index" / "c" / "2" / "0").unlink()
    with pytest.raises(FormatError, match=r"chunk 2 of column 'cell_index'.*not the one written"):
        stored.compute()
    with pytest.raises(FormatError, match=r"chunk 2 of column 'cell_index'"):
        list(stored.blocks(("cell_index",)))


@pytest.mark.parametrize("extra", [5, CHUNK + 5])
def test_a_store_grown_by_an_edit_is_refused(client, tmp_path, extra):
    # sph_count and every array's shape grown together: particles at the origin.
    stored = _store(client, tmp_path / "g.zarr")
    n = len(stored)
    root = zarr.open_group(str(tmp_path / "g.zarr"), mode="r+")
    for name in stored.columns:
        array = root[name]
        array.resize((n + extra, *array.shape[1:]))
    root.attrs["sph_count"] = n + extra
    # Within the last chunk the record's count differs; past it, its number of chunks.
    with pytest.raises(FormatError, match=r"g\.zarr.*(written with \d+ particles, but "
                                          r"sph_count|chunk_record has shape \(\d+, 4\), expected)"):
        open_store(tmp_path / "g.zarr")


def test_a_store_without_sph_columns_is_refused_by_name(client, tmp_path):
    _store(client, tmp_path / "s.zarr")
    root = zarr.open_group(str(tmp_path / "s.zarr"), mode="r+")
    del root.attrs["sph_columns"]
    with pytest.raises(FormatError, match=r"s\.zarr.*no sph_columns attribute"):
        open_store(tmp_path / "s.zarr")


def test_a_corrupt_chunk_is_refused_naming_the_store_and_chunk(client, tmp_path):
    stored = _store(client, tmp_path / "c.zarr")
    chunk_file = tmp_path / "c.zarr" / "positions" / "c" / "1" / "0"
    chunk_file.write_bytes(b"\x00garbage" * 8)
    with pytest.raises(FormatError, match=r"c\.zarr.*chunk 1 of column 'positions'.*cannot be read"):
        stored.compute()


def test_the_cli_answers_a_broken_store_with_one_line_and_exit_2(client, tmp_path, capsys):
    from ase_sph.cli import main

    _store(client, tmp_path / "c.zarr")
    (tmp_path / "c.zarr" / "positions" / "c" / "1" / "0").unlink()
    assert main(["info", str(tmp_path / "c.zarr")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "chunk 1 of column 'positions'" in err


def test_cli_info_of_a_store_opens_it_as_a_store(client, tmp_path, capsys):
    from ase_sph.cli import main

    stored = _store(client, tmp_path / "i.zarr")
    assert main(["info", str(tmp_path / "i.zarr")]) == 0
    out = capsys.readouterr().out
    assert str(len(stored)) in out and "fcc" in out and "bundletrajectory" not in out


def test_uniform_values_disagreeing_are_refused(client, tmp_path):
    stored = _store(client, tmp_path / "u.zarr")
    h = stored.uniform_value("h")
    # The fill value edited: the column would read another h than sph_uniform says.
    _edit_array_json(tmp_path / "u.zarr", "h", fill_value=2.0 * h)
    with pytest.raises(FormatError, match=r"u\.zarr.*column 'h': its fill value .* sph_uniform"):
        open_store(tmp_path / "u.zarr")
    _edit_array_json(tmp_path / "u.zarr", "h", fill_value=h)
    open_store(tmp_path / "u.zarr")
    # The attribute edited instead.
    root = zarr.open_group(str(tmp_path / "u.zarr"), mode="r+")
    values = json.loads(root.attrs["sph_uniform"])
    values["h"] = 3.0 * h
    root.attrs["sph_uniform"] = json.dumps(values)
    with pytest.raises(FormatError, match=r"column 'h': its fill value"):
        open_store(tmp_path / "u.zarr")


@pytest.mark.parametrize("key, value, message", [
    ("sph_format", 99, r"sph_format is 99, an unknown metadata version"),
    ("sph_store", "ase_sph-zarr-99", r"'ase_sph-zarr-99', an unknown layout"),
])
def test_lying_versions_are_refused_by_name(client, tmp_path, key, value, message):
    _store(client, tmp_path / "v.zarr")
    zarr.open_group(str(tmp_path / "v.zarr"), mode="r+").attrs[key] = value
    with pytest.raises(FormatError, match=message):
        open_store(tmp_path / "v.zarr")


def test_chunk_particles_is_clamped_to_the_count(client, tmp_path):
    # 10**12 particles a chunk made a worker allocate a zarr chunk of 21.8 TiB.
    stored = _store(client, tmp_path / "k.zarr", chunk_particles=10**12)
    assert stored.chunk_particles == len(stored)
    assert stored.columns["positions"].chunks[0] == (len(stored),)
    expected = fill(_domain(), _net(), density=7.0)
    assert stored.compute().positions.tobytes() == expected.positions.tobytes()


def test_a_chunk_larger_than_memory_is_refused_before_writing(client, tmp_path, monkeypatch):
    from ase_sph.generate import budget

    # 10 MiB: room for the plan of a ball of 1.3e6 particles, not for a chunk of 1e6 (37 MB).
    monkeypatch.setattr(budget, "_physical_memory", lambda: 10 * 2**20)
    with pytest.raises(MemoryLimitError, match=r"chunk_particles=1000000 makes chunks of 1000000 "
                                               r"particles \(0\.0345 GiB each\)"):
        fill_to_store(Sphere([0.1, 0.2, 0.3], 60.0), _net(), tmp_path / "m.zarr", density=7.0,
                      client=client, chunk_particles=10**6)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(InputError, match="chunk_particles"):
        _store(client, tmp_path / "m.zarr", chunk_particles=0)


def test_a_chunk_plan_larger_than_memory_is_refused_before_it_is_made(monkeypatch):
    # The plan of a row path holds every lattice row: 0.9 GB for a ball of 5.9e9
    # particles, a MemoryError at 1.6e11. Here a ball of 5.9e6 and 10 MB of memory.
    from ase_sph.generate import budget
    from ase_sph.generate.plan import plan_fill

    ball = Sphere([0.1, 0.2, 0.3], 100.0)
    made = []
    monkeypatch.setattr("ase_sph.generate.plan.make_path",
                        lambda *a, **k: made.append(1) or pytest.fail("the plan was made"))
    monkeypatch.setattr(budget, "_physical_memory", lambda: 10 * 2**20)
    with pytest.raises(MemoryLimitError, match=r"about 5\.92e\+06 particles\) would make a chunk "
                                               r"plan of up to .* lattice rows"):
        plan_fill(ball, _net())
    assert made == []
    # A box of an aligned cell holds no row table: planned whatever its size.
    monkeypatch.undo()
    monkeypatch.setattr(budget, "_physical_memory", lambda: 10 * 2**20)
    plan = plan_fill(Box([0, 0, 0], [300.0, 300.0, 300.0]), ase_sph.net("cubic", spacing=1.0))
    assert plan.total == 300**3  # one point per unit cell, the default origin at its centre


# --- replacing with force: only what ase_sph wrote, nothing left beside it ----------------


def test_force_over_a_regular_file_leaves_nothing_beside_the_store(client, tmp_path):
    """A store forced over a file left '.NAME.XXXX.old' (rmtree fails quietly on a file)."""
    target = tmp_path / "out.zarr"
    target.write_text("an older export")
    _store(client, target, force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.zarr"]
    assert open_store(target).n == fill(_domain(), _net(), density=7.0).n


def test_force_replaces_an_older_store_of_ase_sph_and_leaves_nothing(client, tmp_path):
    target = tmp_path / "out.zarr"
    _store(client, target)
    _store(client, target, force=True, chunk_particles=2 * CHUNK)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.zarr"]
    assert open_store(target).chunk_particles == 2 * CHUNK


@pytest.mark.parametrize("attributes", [{}, {"sph_store": 7}, {"other": "ase_sph-zarr-2"}])
def test_force_keeps_a_folder_whose_zarr_json_is_not_ase_sph_s(client, tmp_path, attributes):
    """Any folder with a zarr.json counted as a store and was replaced, whatever it held."""
    target = tmp_path / "out.zarr"
    target.mkdir()
    (target / "zarr.json").write_text(json.dumps({"zarr_format": 3, "node_type": "group",
                                                  "attributes": attributes}))
    (target / "precious.txt").write_text("not a particle")
    with pytest.raises(ase_sph.FileExistsInputError, match="not a store of ase_sph's"):
        _store(client, target, force=True)
    assert (target / "precious.txt").read_text() == "not a particle"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.zarr"]


def test_force_keeps_a_fifo_in_the_store_s_place(client, tmp_path):
    target = tmp_path / "out.zarr"
    os.mkfifo(target)
    with pytest.raises(ase_sph.FileExistsInputError, match="FIFO"):
        _store(client, target, force=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.zarr"]
