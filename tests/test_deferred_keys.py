"""A fill's lattice keys are made from its rows on first read, and are the keys of its points.

The keys a deferred column makes are checked against keys found
independently: a brute-force enumeration of the lattice around the domain
(``tests/brute.py``), matched to the particles by position. The deferral
itself is checked through the column map behind ``ps.columns``.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest
from ase.spacegroup import crystal

import ase_sph
from ase_sph import Box, Cylinder, Sphere, fill
from ase_sph.particles.deferred import ColumnMap, DeferredColumn
from ase_sph.errors import ColumnError
from brute import kept_lattice_points, rotated_net

DOMAINS = {
    "box": Box([0.1, -1.0, 0.3], [4.3, 2.9, 5.2]),
    "sphere": Sphere([0.2, 0.1, -0.3], 3.7),
    "cylinder": Cylinder([0.0, 0.3, 0.0], [1.0, 2.0, 2.0], 2.1, 6.5),
}
NETS = {"fcc": lambda: ase_sph.net("fcc", spacing=1.0),
        "hcp": lambda: ase_sph.net("hcp", spacing=1.0),
        "turned fcc": lambda: rotated_net("fcc")}


def _deferred(ps, name):
    return ps._column_map.is_deferred(name)


@pytest.mark.parametrize("net_name", NETS)
@pytest.mark.parametrize("domain_name", DOMAINS)
def test_the_keys_made_on_first_read_are_the_lattice_keys_of_the_points(domain_name, net_name):
    domain, atoms = DOMAINS[domain_name], NETS[net_name]()
    ps = fill(domain, atoms, density=1.0)
    keys, points = kept_lattice_points(domain, atoms, ps.provenance.single.origin,
                                       1e-6 * ps.spacing)
    assert len(points) == len(ps)
    # Each particle's lattice point, by position: the keys must name it.
    order = np.lexsort(points.T[::-1])
    found = np.lexsort(ps.positions.T[::-1])
    np.testing.assert_allclose(ps.positions[found], points[order], rtol=0, atol=1e-9)
    cell_index = ps.columns["cell_index"]
    site = ps.columns["site"]
    assert np.array_equal(cell_index[found], keys[order, :3])
    assert np.array_equal(site[found], keys[order, 3])


@pytest.mark.parametrize("domain_name", DOMAINS)
def test_a_fill_makes_its_keys_only_when_read(domain_name):
    ps = fill(DOMAINS[domain_name], ase_sph.net("fcc", spacing=0.5), density=1.0)
    assert _deferred(ps, "cell_index") and _deferred(ps, "site")
    first = ps.columns["site"]
    assert not _deferred(ps, "site")
    # Made once, kept, read-only, with the dtypes of the schema.
    assert ps.columns["site"] is first and not first.flags.writeable
    assert ps.columns["cell_index"].dtype == np.int32 and first.dtype == np.int8
    assert ps.columns["cell_index"].shape == (len(ps), 3)


def test_keys_read_from_two_threads_are_made_once():
    ps = fill(DOMAINS["sphere"], ase_sph.net("fcc", spacing=0.3), density=1.0)
    seen = []
    threads = [threading.Thread(target=lambda: seen.append(ps.columns["cell_index"]))
               for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(seen) == 4 and all(array is seen[0] for array in seen)


def test_dropping_one_key_leaves_the_other_deferred():
    ps = fill(DOMAINS["cylinder"], ase_sph.net("fcc", spacing=0.5), density=1.0)
    without = ps.without_columns("cell_index")
    assert "cell_index" not in without.columns
    assert _deferred(without, "site")
    assert np.array_equal(without.columns["site"], ps.columns["site"])


def test_a_selection_and_a_file_read_the_keys(tmp_path):
    ps = fill(DOMAINS["sphere"], ase_sph.net("bcc", spacing=0.5), density=1.0)
    part = ps[ps.positions[:, 0] > 0.0]
    assert np.array_equal(part.columns["cell_index"],
                          ps.columns["cell_index"][ps.positions[:, 0] > 0.0])
    fresh = fill(DOMAINS["sphere"], ase_sph.net("bcc", spacing=0.5), density=1.0)
    fresh.write(tmp_path / "set.csv")
    back = ase_sph.ParticleSet.read(tmp_path / "set.csv")
    assert np.array_equal(back.columns["cell_index"], ps.columns["cell_index"])
    assert np.array_equal(back.columns["site"], ps.columns["site"])


def test_the_species_of_a_structure_follow_its_deferred_sites():
    structure = crystal(["Sr", "Ti", "O"], basis=[(0, 0, 0), (0.5, 0.5, 0.5), (0, 0.5, 0.5)],
                        spacegroup=221, cellpar=[3.905] * 3 + [90] * 3)
    ps = fill(Sphere([0, 0, 0], 4.0), ase_sph.net(structure, spacing=1.0), density=1.0)
    assert _deferred(ps, "numbers")
    assert np.array_equal(ps.columns["numbers"], structure.numbers[ps.columns["site"]])


def test_a_deferred_column_that_makes_the_wrong_shape_is_refused():
    column = DeferredColumn(np.dtype(np.int8), (4,), lambda: np.zeros(5, np.int8))
    with pytest.raises(AssertionError, match=r"int8\(5,\)"):
        ColumnMap({"site": column})["site"]


def test_a_deferred_column_that_does_not_fit_the_set_is_refused_by_name():
    positions = np.zeros((3, 3))
    columns = {"positions": positions, "masses": np.ones(3), "h": np.ones(3), "rho": np.ones(3),
               "site": DeferredColumn(np.dtype(np.int8), (4,), lambda: np.zeros(4, np.int8))}
    with pytest.raises(ColumnError, match="'site'"):
        ase_sph.ParticleSet._adopt(columns)


def test_a_users_set_takes_a_deferred_column_as_an_array():
    column = DeferredColumn(np.dtype(np.int8), (3,), lambda: np.array([0, 1, 2], np.int8))
    ps = ase_sph.ParticleSet({"positions": np.zeros((3, 3)) + np.arange(3)[:, None],
                              "masses": np.ones(3), "h": np.ones(3), "rho": np.ones(3),
                              "site": column})
    assert ps.columns["site"].tolist() == [0, 1, 2]
    assert not ps._column_map.is_deferred("site")


def test_asking_for_names_makes_no_keys():
    ps = fill(DOMAINS["sphere"], ase_sph.net("fcc", spacing=0.5), density=1.0)
    assert "cell_index" in ps.columns and "site" in ps.columns and "tracer" not in ps.columns
    assert list(reversed(ps.columns))[-1] == "positions"
    text = repr(ps.columns)
    assert "made when first read" in text and "'cell_index'" in text
    slim = ps.without_columns("cell_index", "site")
    assert "site" not in slim.columns
    assert _deferred(ps, "cell_index") and _deferred(ps, "site")


def test_the_columns_copy_and_join_as_a_dict_does():
    ps = fill(DOMAINS["box"], ase_sph.net("fcc", spacing=0.5), density=1.0)
    copied = ps.columns.copy()
    assert isinstance(copied, dict) and list(copied) == list(ps.columns)
    assert np.array_equal(copied["cell_index"], ps.columns["cell_index"])
    joined = ps.columns | {"extra": 1}
    assert joined["extra"] == 1 and np.array_equal(joined["site"], ps.columns["site"])
    assert ({"positions": 0} | ps.columns)["positions"] is ps.columns["positions"]
    assert repr(ps.columns).startswith("mappingproxy({'positions': array(")


def test_keys_made_with_the_positions_are_not_called_deferred():
    # A combination is filled candidate by candidate: its keys exist from the start.
    domain = Box([-3.0, -3.0, -3.0], [3.0, 3.0, 3.0]) - Sphere([0.0, 0.0, 0.0], 2.0)
    ps = fill(domain, ase_sph.net("fcc", spacing=0.5), density=1.0)
    assert not _deferred(ps, "cell_index") and not _deferred(ps, "site")
    assert not ps.columns["cell_index"].flags.writeable


def test_a_fill_lets_its_rows_go_once_its_keys_are_made():
    import gc
    import tracemalloc

    tracemalloc.start()
    try:
        ps = fill(Sphere([0.0, 0.0, 0.0], 40.0), ase_sph.net("fcc", spacing=1.0), density=1.0)
        ps.columns["cell_index"]
        gc.collect()
        held = tracemalloc.get_traced_memory()[0]
    finally:
        tracemalloc.stop()
    # The columns take 37 bytes a particle; the rows took about one more.
    assert held / len(ps) < 37.5
