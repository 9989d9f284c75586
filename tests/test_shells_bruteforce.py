"""Shell tables against brute force over a supercell built by ASE."""

import numpy as np
import pytest
from ase.build import bulk, make_supercell

from ase_sph import fcc_net, hcp_net, cubic_net, bcc_net, neighbour_shells
from brute import brute_force_shells


def _rotated_fcc():
    atoms = fcc_net(h0=1.3)
    atoms.rotate(37.0, (1, 2, 3), rotate_cell=True)
    return atoms


NETS = {
    "fcc": lambda: fcc_net(h0=1.0),
    "hcp": lambda: hcp_net(h0=0.7),
    "cubic": lambda: cubic_net(c=2.0),
    "bcc": lambda: bcc_net(h0=1.0),
    "diamond": lambda: bulk("Si", "diamond", a=5.43),
    "rocksalt": lambda: bulk("NaCl", "rocksalt", a=4.0, cubic=True),
    "rotated-fcc": _rotated_fcc,
    "fcc-primitive": lambda: bulk("Cu", "fcc", a=3.6),
    "fcc-sheared-supercell": lambda: make_supercell(
        bulk("Cu", "fcc", a=3.6), [[1, 1, 0], [0, 1, 0], [0, 1, 2]]
    ),
}


@pytest.mark.parametrize("name", NETS)
@pytest.mark.parametrize("reach", [2.0, 3.1])
def test_shells_match_brute_force(name, reach):
    atoms = NETS[name]()
    table = neighbour_shells(atoms, n_shells=1)
    radius = reach * table.nn_distance
    table = neighbour_shells(atoms, r_max=radius)
    reference = brute_force_shells(atoms, radius)
    for env_index, sites in enumerate(table.environments):
        for site in sites:
            ref = reference[site]
            counts = table.counts[env_index]
            present = counts > 0
            np.testing.assert_allclose(
                table.distances[present], [d for d, _ in ref], rtol=1e-6
            )
            assert counts[present].tolist() == [c for _, c in ref]


@pytest.mark.parametrize(
    "first, second",
    [
        ("fcc", "fcc-primitive"),
        ("fcc", "rotated-fcc"),
        ("fcc", "fcc-sheared-supercell"),
    ],
)
def test_two_constructions_of_fcc_agree(first, second):
    # Different cells of the same lattice: same shells in units of h0.
    a = neighbour_shells(NETS[first](), n_shells=12)
    b = neighbour_shells(NETS[second](), n_shells=12)
    np.testing.assert_allclose(a.ratios, b.ratios, rtol=1e-9)
    assert a.count_at.tolist() == b.count_at.tolist()


def test_hcp_and_fcc_share_the_first_two_shells_only():
    fcc = neighbour_shells(fcc_net(h0=1.0), n_shells=3)
    hcp = neighbour_shells(hcp_net(h0=1.0), n_shells=3)
    assert fcc.count_at[:2].tolist() == hcp.count_at[:2].tolist() == [12, 6]
    # The third shell tells ABAB from ABC: the two atoms straight above and
    # below at c = sqrt(8/3) h0 exist only in hcp.
    assert hcp.ratios[2] == pytest.approx(np.sqrt(8 / 3))
    assert hcp.count_at[2] == 2
    assert fcc.ratios[2] == pytest.approx(np.sqrt(3))
