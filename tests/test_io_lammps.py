import math

import numpy as np
import pytest

from conftest import optional
from ase_sph import Box, InputError, Sphere, fill, net
from ase_sph.io import registry
from ase_sph.io.lammps import MAX_TYPES, input_path, run_lammps
from ase_sph.particles import ParticleSet
from ase_sph.sums import summation_density


def test_data_file_layout(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "block.lmp"
    ps.write(target)
    text = target.read_text().splitlines()
    assert "27 atoms" in text and "1 atom types" in text
    atoms_at = text.index("Atoms # sph")
    first = text[atoms_at + 2].split()
    assert first[:5] == ["1", "1", "2", "0", "1"]  # id type rho esph cv
    np.testing.assert_allclose([float(x) for x in first[5:]], ps.positions[0])
    script = input_path(target).read_text()
    assert "pair_style      sph/rhosum 1" in script
    # The cut-off is LAMMPS's h, the support radius 2h = 2 * 1.5 c.
    assert "pair_coeff      1 1 3\n" in script
    assert "boundary        f f f" in script


def test_one_type_per_mass_and_h(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    masses = np.where(ps.positions[:, 0] < 1.5, 1.0, 3.0)
    h = np.where(ps.positions[:, 2] < 1.5, 1.5, 1.6)
    mixed = ParticleSet({"positions": ps.positions, "masses": masses, "h": h,
                         "rho": np.full(len(ps), 2.0)})
    target = tmp_path / "mixed.lmp"
    mixed.write(target)
    assert "4 atom types" in target.read_text()
    script = input_path(target).read_text()
    assert script.count("pair_coeff") == 10
    back = ParticleSet.read(target)
    np.testing.assert_array_equal(back.masses, masses)
    np.testing.assert_array_equal(back.h, h)


def test_too_many_types_is_refused(tmp_path):
    n = MAX_TYPES + 1
    ps = ParticleSet({"positions": np.arange(3 * n, dtype=float).reshape(n, 3),
                      "masses": np.arange(1, n + 1, dtype=float), "h": np.ones(n),
                      "rho": np.ones(n)})
    with pytest.raises(InputError, match=f"{n} distinct \\(type, mass, h\\) triples"):
        ps.write(tmp_path / "x.lmp")


def test_non_orthogonal_periodic_cell_is_refused(tmp_path):
    from ase.build import bulk

    from ase_sph import particles_from_atoms

    ps = particles_from_atoms(bulk("Cu", "fcc", a=3.6), density=1.0)
    with pytest.raises(InputError, match="orthogonal, axis-aligned cells only"):
        ps.write(tmp_path / "x.lmp")


def test_data_file_must_not_end_in_in(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    with pytest.raises(InputError, match="must not end in .in"):
        registry.write(tmp_path / "x.in", ps, format="lammps-sph")


def test_missing_input_script_is_named(tmp_path):
    ps = fill(Box([0, 0, 0], [3, 3, 3]), net("cubic", spacing=1.0), density=2.0)
    target = tmp_path / "x.lmp"
    ps.write(target)
    input_path(target).unlink()
    with pytest.raises(InputError, match="input script .*x.in.* is missing"):
        ParticleSet.read(target)


@pytest.mark.parametrize("periodic", [False, True])
def test_lammps_reads_it_and_sums_the_same_density(tmp_path, periodic):
    optional("lammps")
    atoms = net("fcc", spacing=1e-3)
    if periodic:
        a = math.sqrt(2) * 1e-3
        ps = fill(Box([0, 0, 0], [4 * a, 3 * a, 3 * a]), atoms, density=7850.0, periodic=True)
    else:
        ps = fill(Sphere([0, 0, 0], 0.0045), atoms, density=7850.0)
    target = tmp_path / "set.lmp"
    ps.write(target)
    result = run_lammps(target)
    assert result.n == len(ps)
    assert result.total_mass == pytest.approx(ps.total_mass, rel=1e-13)
    np.testing.assert_array_equal(result.ids, np.arange(1, len(ps) + 1))
    ours = summation_density(ps, kernel="lammps_quadric")
    np.testing.assert_allclose(result.rho, ours, rtol=1e-12)
    # LAMMPS's sph/rhosum does not sum Lucy's kernel: the two differ.
    lucy = summation_density(ps, kernel="lucy")
    assert np.abs(result.rho / lucy - 1).max() > 3e-4
