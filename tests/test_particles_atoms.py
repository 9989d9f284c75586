import json
import math

import ase.io
import numpy as np
import pytest
from ase import Atoms
from ase.build import bulk

from ase_sph import InputError, net
from ase_sph.domains import Box, Sphere
import ase_sph
from ase_sph import ParticleSet, fill, particles_from_atoms


@pytest.fixture
def block():
    # Millimetre spacing in SI: the case that breaks 8-decimal registry.
    return fill(Sphere([0, 0, 0], 0.004), net("fcc", spacing=1e-3), density=7850.0)


def _same(a: ParticleSet, b: ParticleSet):
    assert list(a.columns) == list(b.columns)
    for name, column in a.columns.items():
        assert column.dtype == b.columns[name].dtype, name
        np.testing.assert_array_equal(column, b.columns[name], err_msg=name)
    for name in ("lattice", "spacing", "domain_volume", "nominal_mass",
                 "consistent_mass", "mass_rule"):
        assert getattr(a, name) == getattr(b, name), name
    assert repr(a.domain) == repr(b.domain)
    net_a, net_b = a.provenance.single.net, b.provenance.single.net
    np.testing.assert_array_equal(net_a.cell, net_b.cell)
    np.testing.assert_array_equal(net_a.basis, net_b.basis)


def test_to_atoms_and_back_is_exact(block):
    atoms = block.to_atoms()
    assert len(atoms) == len(block)
    np.testing.assert_array_equal(atoms.get_masses(), block.masses)
    np.testing.assert_array_equal(atoms.arrays["sph_h"], block.h)
    assert '"name":"fcc"' in atoms.info["sph_provenance"]
    _same(ParticleSet.from_atoms(atoms), block)


def test_full_precision_extxyz_round_trip_is_exact(block, tmp_path):
    path = tmp_path / "block.extxyz"
    ase_sph.write(path, block)
    _same(ParticleSet.from_atoms(ase.io.read(path)), block)


def test_ase_extxyz_round_trip(block, tmp_path):
    # ASE's writer keeps 8 decimal places of positions; masses and the SPH
    # arrays come back exactly because the uniform values travel in info
    # and every entry equals them as ASE printed them.
    path = tmp_path / "ase.extxyz"
    ase.io.write(path, block.to_atoms(), format="extxyz")
    back = ase_sph.read(path)
    np.testing.assert_allclose(back.positions, block.positions, rtol=0, atol=5.1e-9)
    for name in ("masses", "h", "density", "volumes"):
        np.testing.assert_array_equal(getattr(back, name), getattr(block, name))
    assert back.summary() == block.summary()


def test_periodic_set_keeps_its_cell(tmp_path):
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [2 * a] * 3), net("fcc", spacing=1.0), density=1.0, periodic=True)
    path = tmp_path / "periodic.extxyz"
    ase_sph.write(path, ps)
    back = ParticleSet.from_atoms(ase.io.read(path))
    assert back.periodic
    np.testing.assert_array_equal(back.cell, ps.cell)


def test_from_atoms_names_missing_arrays():
    with pytest.raises(InputError, match=r"missing arrays \['sph_h', 'sph_rho'\]"):
        ParticleSet.from_atoms(bulk("Cu"))
    with pytest.raises(InputError, match="needs an ase.Atoms"):
        ParticleSet.from_atoms("block.extxyz")


def test_adapter_periodic_atoms_take_the_cell_volume():
    atoms = bulk("Cu", "fcc", a=3.6, cubic=True).repeat((2, 2, 2))
    ps = particles_from_atoms(atoms, density=8960.0)
    v_p = 3.6**3 / 4
    assert ps.nominal_mass == pytest.approx(8960.0 * v_p)
    assert ps.consistent_mass == pytest.approx(ps.nominal_mass)
    assert ps.periodic and ps.lattice == "fcc"  # named by its geometry
    assert ps.h[0] == pytest.approx(3.6 / 2**0.5)  # fcc's h = h0, as net("fcc") gets
    assert ps.summary().net_neighbours_inclusive == neighbours_within(atoms, 2 * ps.h[0])


def neighbours_within(atoms, radius):
    # Independent count: distances in a 5x5x5 supercell from a central atom.
    big = atoms.repeat((5, 5, 5))
    centre = atoms.positions[0] + 2 * atoms.cell.sum(axis=0)
    d = np.linalg.norm(big.positions - centre, axis=1)
    return int(((d > 1e-9) & (d <= radius * (1 + 1e-9))).sum())


def test_adapter_named_net_keeps_its_default_h():
    ps = particles_from_atoms(net("cubic", spacing=2.0), density=1.0)
    assert ps.lattice == "cubic" and ps.h[0] == pytest.approx(3.0)


def test_adapter_cluster_needs_a_volume():
    cluster = Atoms("X3", positions=[[0, 0, 0], [1, 0, 0], [0, 2, 0]])
    with pytest.raises(InputError, match=r"finite cluster .* pass volume="):
        particles_from_atoms(cluster, density=1.0)
    ps = particles_from_atoms(cluster, density=2.0, volume=6.0)
    assert ps.masses[0] == pytest.approx(4.0)
    assert ps.nominal_mass is None and ps.spacing == pytest.approx(1.0)
    assert ps.h[0] == pytest.approx(1.2)
    with pytest.raises(InputError, match="pass h="):
        particles_from_atoms(Atoms("X"), density=1.0, volume=1.0)
    assert particles_from_atoms(Atoms("X"), density=1.0, volume=1.0, h=0.5).h[0] == 0.5


@pytest.mark.parametrize("kwargs, message", [
    ({"density": 0.0}, "density"),
    ({"density": 1.0, "volume": -1.0}, "volume"),
    ({"density": 1.0, "h": float("nan")}, "h must"),
])
def test_adapter_bad_input(kwargs, message):
    with pytest.raises(InputError, match=message):
        particles_from_atoms(bulk("Cu", cubic=True), **kwargs)


def test_summary_text_and_dict(block):
    summary = block.summary()
    assert summary.n == len(block)
    assert summary.net_neighbours_inclusive == 54 and summary.net_neighbours_strict == 42
    assert summary.relative_mass_difference == pytest.approx(
        block.consistent_mass / block.nominal_mass - 1
    )
    text = str(summary)
    assert "54 within 2h" in text and "42 strictly inside" in text
    assert json.loads(json.dumps(summary.as_dict()))["n"] == len(block)
