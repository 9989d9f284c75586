"""Nets whose particles do not all see the same shells, and renderings."""

import json

import numpy as np
import pytest
from ase.build import bulk

from ase_sph import ShellError, cubic_net, fcc_net, neighbour_shells


def _distorted_fcc():
    atoms = bulk("Cu", "fcc", a=3.6, cubic=True)
    atoms.positions[0] += [0.05, 0.0, 0.0]
    return atoms


def test_distorted_cell_reports_environments_instead_of_averaging():
    table = neighbour_shells(_distorted_fcc(), n_shells=4)
    assert not table.uniform
    assert sorted(i for env in table.environments for i in env) == [0, 1, 2, 3]
    with pytest.raises(ShellError, match="different environments"):
        table.count_at
    with pytest.raises(ShellError, match="environment"):
        table.count_within_radius(table.r_max)
    # Each environment still counts its own neighbours; the mean is explicit.
    for env in range(len(table.environments)):
        assert table.count_within_radius(table.r_max, environment=env) >= 1
    weights = np.array([len(e) for e in table.environments])
    np.testing.assert_allclose(table.mean_count_at, weights @ table.counts / weights.sum())
    assert "sites 0" in table.to_text()


def test_equivalent_sites_of_a_two_species_cell_share_one_environment():
    # Na and Cl sit on equivalent sites of the same simple-cubic geometry.
    table = neighbour_shells(bulk("NaCl", "rocksalt", a=4.0, cubic=True), n_shells=3)
    assert table.uniform
    assert table.count_at.tolist() == [6, 12, 8]


def test_arrays_are_read_only():
    table = neighbour_shells(fcc_net(h0=1.0))
    with pytest.raises(ValueError):
        table.distances[0] = 5.0
    with pytest.raises(ValueError):
        table.counts[0, 0] = 5


def test_renderings_follow_the_source_layout():
    table = neighbour_shells(cubic_net(c=1.0), r_max=3.0)
    text = table.to_text()
    assert text.splitlines()[0].split("  ")[0] == "distance d"
    assert "particles within distance d" in text
    assert "2 sqrt(2) c" in text
    markdown = table.to_markdown()
    assert markdown.startswith("| distance d |")
    assert "| 3 c | 3 | 30 | 122 |" in markdown
    assert repr(table).startswith("ShellTable(lattice='cubic'")


def test_as_dict_is_json_ready():
    table = neighbour_shells(fcc_net(h0=1.0), n_shells=5)
    data = json.loads(json.dumps(table.as_dict()))
    assert data["count_within"] == [[12, 18, 42, 54, 78]]
    assert data["labels"][1] == "sqrt(2) h0"
