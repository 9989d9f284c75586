import math

import numpy as np
import pytest
from ase import Atoms
from ase.build import bulk

import ase_sph
from ase_sph import (
    InputError,
    NetError,
    bcc_net,
    cubic_net,
    fcc_net,
    hcp_net,
    nearest_neighbour_distance,
    net,
    volume_per_particle,
)
from ase_sph.lattice.nets import net_name, validate_net

SPACINGS = [1.0, 2.5e-3, 17.0]


@pytest.mark.parametrize("name", ["fcc", "hcp", "cubic", "bcc", "hexagonal-compact", "sc"])
@pytest.mark.parametrize("spacing", SPACINGS)
def test_spacing_is_the_nearest_neighbour_distance(name, spacing):
    atoms = net(name, spacing=spacing)
    assert nearest_neighbour_distance(atoms) == pytest.approx(spacing, rel=1e-12)
    assert atoms.pbc.all()


@pytest.mark.parametrize("spacing", SPACINGS)
def test_close_packed_volume_is_h0_cubed_over_sqrt2(spacing):
    # Both close packings have density pi/(3 sqrt 2) for spheres of diameter
    # h0, i.e. one particle per h0^3/sqrt(2).
    expected = spacing**3 / math.sqrt(2.0)
    assert volume_per_particle(fcc_net(h0=spacing)) == pytest.approx(expected, rel=1e-12)
    assert volume_per_particle(hcp_net(h0=spacing)) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("spacing", SPACINGS)
def test_cubic_and_bcc_volumes(spacing):
    assert volume_per_particle(cubic_net(c=spacing)) == pytest.approx(spacing**3, rel=1e-12)
    a = 2.0 * spacing / math.sqrt(3.0)
    assert volume_per_particle(bcc_net(h0=spacing)) == pytest.approx(a**3 / 2, rel=1e-12)


def test_cells_as_the_issue_asks():
    fcc = fcc_net(h0=1.0)
    assert len(fcc) == 4
    np.testing.assert_allclose(fcc.cell.lengths(), [math.sqrt(2.0)] * 3)
    np.testing.assert_allclose(fcc.cell.angles(), [90.0] * 3)
    hcp = hcp_net(h0=1.0)
    np.testing.assert_allclose(hcp.cell.angles(), [90.0] * 3)  # orthorhombic
    np.testing.assert_allclose(hcp.cell.lengths(), [1.0, math.sqrt(3.0), math.sqrt(8 / 3)])
    assert len(cubic_net(c=1.0)) == 1
    assert len(bcc_net(h0=1.0)) == 2


def test_aliases_build_the_same_net():
    np.testing.assert_allclose(net("hexagonal-compact", spacing=2).cell[:], fcc_net(h0=2).cell[:])
    np.testing.assert_allclose(net("sc", spacing=2).cell[:], cubic_net(c=2).cell[:])
    assert net_name(net("sc", spacing=1)) == "cubic"


@pytest.mark.parametrize(
    "atoms, expected, name",
    [
        (bulk("Si", "diamond", a=5.43), 5.43 * math.sqrt(3) / 4, "custom"),
        # Its points form a cubic net, its two species do not.
        (bulk("NaCl", "rocksalt", a=4.0), 2.0, "custom"),
        (bulk("Cu", "fcc", a=3.6), 3.6 / math.sqrt(2), "fcc"),
        (bulk("Cu", "fcc", a=3.6, cubic=True).repeat((2, 1, 3)), 3.6 / math.sqrt(2), "fcc"),
        (bulk("Fe", "bcc", a=2.87, cubic=True), 2.87 * math.sqrt(3) / 2, "bcc"),
        (bulk("Po", "sc", a=3.3), 3.3, "cubic"),
        # Mg: c/a = 1.623, not the ideal sqrt(8/3) of the hcp net.
        (bulk("Mg", "hcp", a=3.21, c=5.21), math.sqrt(3.21**2 / 3 + 5.21**2 / 4), "custom"),
    ],
)
def test_user_atoms_are_nets(atoms, expected, name):
    assert nearest_neighbour_distance(atoms) == pytest.approx(expected, rel=1e-12)
    assert volume_per_particle(atoms) == pytest.approx(atoms.get_volume() / len(atoms))
    # Named by the geometry: ASE's own fcc cell is fcc, and gets fcc's h = h0.
    assert net_name(atoms) == name


def test_unknown_name_lists_the_known_names():
    with pytest.raises(ValueError, match=r"unknown net 'diamond'.*'fcc'.*'hcp'.*'cubic'.*'bcc'"):
        net("diamond", spacing=1.0)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), True, "1.0", None])
@pytest.mark.parametrize(
    "build, keyword",
    [
        (lambda v: fcc_net(h0=v), "h0"),
        (lambda v: hcp_net(h0=v), "h0"),
        (lambda v: cubic_net(c=v), "c"),
        (lambda v: bcc_net(h0=v), "h0"),
        (lambda v: net("fcc", spacing=v), "spacing"),
    ],
)
def test_bad_spacing_is_named(build, keyword, bad):
    with pytest.raises(InputError, match=rf"^{keyword} must be a positive finite number"):
        build(bad)


def test_spacing_is_keyword_only():
    with pytest.raises(TypeError):
        fcc_net(1.0)  # type: ignore[misc]


@pytest.mark.parametrize(
    "atoms, message",
    [
        ("fcc", "must be an ase.Atoms"),
        (Atoms(), "at least one particle"),
        (Atoms("X", cell=[1, 1, 1], pbc=[True, False, True]), "periodic in all three"),
            (Atoms("X2", positions=[[0, 0, 0], [0.5, 0.5, 0.25]], cell=[1, 1, 1],
                   pbc=[True, True, False]), "one plane"),
            (Atoms("X", cell=[[1, 0, 0.5], [0, 1, 0], [0, 0, 1]], pbc=[True, True, False]),
             "x-y plane"),
        (Atoms("X", pbc=True), "non-zero volume"),
        (Atoms("X2", positions=[[0, 0, 0], [0, 0, 0]], cell=[1, 1, 1], pbc=True), "coincides"),
    ],
)
def test_invalid_nets_are_refused(atoms, message):
    with pytest.raises(NetError, match=message):
        validate_net(atoms)
        nearest_neighbour_distance(atoms)


def test_public_api_is_exported():
    for name in ase_sph.__all__:
        assert hasattr(ase_sph, name), name


def test_a_net_value_follows_every_change_of_its_atoms():
    # Net.from_atoms keeps values by geometry: a changed cell, site or label is a new value.
    from ase_sph.particles.provenance import Net

    atoms = ase_sph.net("fcc", spacing=1.0)
    assert Net.from_atoms(atoms).name == "fcc"
    assert Net.from_atoms(atoms) is Net.from_atoms(atoms.copy())
    shaken = atoms.copy()
    shaken.positions[1] += [1e-3, 0.0, 0.0]
    assert Net.from_atoms(shaken).name == "custom"
    stretched = atoms.copy()
    stretched.set_cell(stretched.cell[:] * 1.5, scale_atoms=True)
    assert Net.from_atoms(stretched).spacing == pytest.approx(1.5, rel=1e-12)
    noted = atoms.copy()
    noted.info[ase_sph.lattice.nets.NOTE_KEY] = "a note"
    assert Net.from_atoms(noted).note == "a note" and Net.from_atoms(atoms).note == ""
