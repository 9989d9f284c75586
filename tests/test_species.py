"""Species: a net that is a real structure gives its particles the species of their sites.

The structure here is the cubic perovskite SrTiO3 (space group 221: Sr at
1a, Ti at 1b, O at 3c), whose nearest neighbours are Ti-O at a / 2.
Expected counts come from the box volume over the cell volume times the
structure's own stoichiometry; expected species of each particle from its
position in the lattice, not from the fill's ``site`` column.
"""

from collections import Counter

import numpy as np
import pytest
from ase import Atoms
from ase.spacegroup import crystal

import ase_sph
from ase_sph import Box, ColumnError, ParticleSet, Sphere, concat, fill
from ase_sph.io import registry
from conftest import optional

SPACING = 1e-3  # Ti-O distance, a / 2
A = 2 * SPACING
NEEDS = {"sph-vtu": "meshio", "sph-h5part": "h5py", "swift-ic": "h5py", "phantom": "sarracen",
         "pysph-hdf5": "h5py"}
SHAPE = (4, 3, 5)  # the box in cells


def _srtio3(a=3.905):
    return crystal(["Sr", "Ti", "O"], basis=[(0, 0, 0), (0.5, 0.5, 0.5), (0, 0.5, 0.5)],
                   spacegroup=221, cellpar=[a, a, a, 90, 90, 90])


@pytest.fixture(scope="module")
def structure():
    return _srtio3()


@pytest.fixture(scope="module")
def ps(structure):
    box = Box([0, 0, 0], [SHAPE[0] * A, SHAPE[1] * A, SHAPE[2] * A])
    return fill(box, ase_sph.net(structure, spacing=SPACING), density=5117.0)


def _expected_counts(structure, box_volume, cell_volume):
    """Counts of each species in a box the cell tiles: cells times the formula."""
    cells = box_volume / cell_volume
    assert cells == pytest.approx(round(cells), rel=1e-12)
    return {symbol: round(cells) * k for symbol, k in Counter(structure.get_chemical_symbols()).items()}


def _species_by_position(ps, structure, cell):
    """The symbol of each particle from where it sits in the lattice (origin from provenance)."""
    origin = ps.provenance.single.origin
    fractions = np.linalg.solve(np.asarray(cell).T, (ps.positions - origin).T).T % 1.0
    sites = structure.get_scaled_positions() % 1.0
    # Distance to each site's fractional position, through the periodic wrap.
    difference = np.abs(fractions[:, None, :] - sites[None, :, :])
    difference = np.minimum(difference, 1.0 - difference).max(axis=2)
    nearest = difference.argmin(axis=1)
    assert (difference[np.arange(len(ps)), nearest] < 1e-9).all()
    return np.array(structure.get_chemical_symbols())[nearest]


def _counts(symbols):
    return dict(Counter(symbols))


def test_the_structure_is_srtio3(structure):
    assert structure.get_chemical_formula(mode="metal") == "SrTiO3"
    assert ase_sph.nearest_neighbour_distance(structure) == pytest.approx(3.905 / 2)


def test_fill_keeps_the_count_of_each_species(ps, structure):
    box_volume = np.prod(SHAPE) * A**3
    expected = _expected_counts(structure, box_volume, A**3)
    assert expected == {"Sr": 60, "Ti": 60, "O": 180}
    assert len(ps) == 300
    assert ps.columns["numbers"].dtype == np.int8
    symbols = np.array(ps.to_atoms().get_chemical_symbols())
    assert _counts(symbols) == expected


def test_every_particle_has_the_species_of_its_lattice_site(ps, structure):
    symbols = ps.to_atoms().get_chemical_symbols()
    assert symbols == _species_by_position(ps, structure, np.eye(3) * A).tolist()


def test_a_sphere_keeps_species_site_by_site(structure):
    sphere = fill(Sphere([0, 0, 0], 3.2 * A), ase_sph.net(structure, spacing=SPACING),
                  density=1.0)
    symbols = sphere.to_atoms().get_chemical_symbols()
    assert symbols == _species_by_position(sphere, structure, np.eye(3) * A).tolist()
    counts = _counts(symbols)
    assert set(counts) == {"Sr", "Ti", "O"} and sum(counts.values()) == len(sphere)


def test_the_numbers_are_atomic_numbers(ps):
    atoms = ps.to_atoms()
    np.testing.assert_array_equal(atoms.numbers, ps.columns["numbers"])
    assert sorted(set(atoms.numbers.tolist())) == [8, 22, 38]  # O, Ti, Sr


def test_a_named_net_has_no_species(structure):
    plain = fill(Box([0, 0, 0], [4e-3] * 3), ase_sph.net("fcc", spacing=1e-3), density=1.0)
    assert "numbers" not in plain.columns
    assert set(plain.to_atoms().get_chemical_symbols()) == {"X"}
    assert "numbers" not in ParticleSet.from_atoms(plain.to_atoms()).columns


def test_a_one_species_net_stores_one_value():
    from ase.build import bulk

    copper = fill(Box([0, 0, 0], [4e-3] * 3),
                  ase_sph.net(bulk("Cu", "fcc", a=3.6, cubic=True), spacing=1e-3), density=8960.0)
    numbers = copper.columns["numbers"]
    assert numbers.strides == (0,) and int(numbers[0]) == 29
    assert set(copper.to_atoms().get_chemical_symbols()) == {"Cu"}


def test_selection_keeps_species(ps, structure):
    symbols = np.array(ps.to_atoms().get_chemical_symbols())
    lower = ps.positions[:, 2] < 2.5 * A  # the lower half in z: 2.5 of 5 cells
    part = ps[lower]
    assert part.to_atoms().get_chemical_symbols() == symbols[lower].tolist()
    # Cells at z < 2.5a: the particles of cells 0, 1 and the lower part of cell 2.
    assert _counts(part.to_atoms().get_chemical_symbols()) == _counts(symbols[lower])
    np.testing.assert_array_equal(ps[[0, 5, 7]].columns["numbers"], ps.columns["numbers"][[0, 5, 7]])


def test_concat_keeps_species_and_gives_a_named_net_x(ps):
    wall = fill(Box([0, 0, -2e-3], [8e-3, 6e-3, 0]), ase_sph.net("cubic", spacing=1e-3),
                density=1.0).with_columns(type=1)
    joined = concat(ps, wall)
    symbols = joined.to_atoms().get_chemical_symbols()
    assert symbols[: len(ps)] == ps.to_atoms().get_chemical_symbols()
    assert set(symbols[len(ps):]) == {"X"}
    assert _counts(symbols) == {"Sr": 60, "Ti": 60, "O": 180, "X": len(wall)}


def test_atoms_round_trip(ps):
    back = ParticleSet.from_atoms(ps.to_atoms())
    np.testing.assert_array_equal(back.columns["numbers"], ps.columns["numbers"])
    assert back.columns["numbers"].dtype == np.int8
    assert list(back.columns) == list(ps.columns)
    assert "sph_numbers" not in ps.to_atoms().arrays


def test_from_atoms_reads_the_species_of_any_atoms():
    positions = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=float)
    atoms = Atoms("OH2", positions=positions)
    atoms.set_array("sph_h", np.full(3, 1.2))
    atoms.set_array("sph_rho", np.full(3, 1000.0))
    ps = ParticleSet.from_atoms(atoms)
    np.testing.assert_array_equal(ps.columns["numbers"], [8, 1, 1])


def test_particles_from_atoms_keeps_species(structure):
    ps = ase_sph.particles_from_atoms(structure.repeat(2), density=5117.0)
    assert _counts(ps.to_atoms().get_chemical_symbols()) == {"Sr": 8, "Ti": 8, "O": 24}


@pytest.mark.parametrize("bad", [-1, 119, 127])
def test_a_bad_atomic_number_is_refused_naming_it(ps, bad):
    numbers = np.array(ps.columns["numbers"])
    numbers[4] = bad
    with pytest.raises(ColumnError, match=f"got {bad}"):
        ps.with_columns(numbers=numbers)


def test_an_atomic_number_beyond_int8_is_refused(ps):
    with pytest.raises(ColumnError, match="numbers"):
        ps.with_columns(numbers=np.full(len(ps), 300))


def _target(tmp_path, name):
    if name in NEEDS:
        optional(NEEDS[name])
    return tmp_path / f"set.{registry.FORMATS[name].extensions[0]}"


@pytest.mark.parametrize("name", registry.format_names())
def test_every_format_keeps_species(ps, tmp_path, name):
    target = _target(tmp_path, name)
    registry.write(target, ps, format=name)
    back = registry.read(target, format=name)
    assert "numbers" in back.columns, name
    np.testing.assert_array_equal(back.columns["numbers"], ps.columns["numbers"])
    assert back.columns["numbers"].dtype == np.int8
    assert _counts(back.to_atoms().get_chemical_symbols()) == {"Sr": 60, "Ti": 60, "O": 180}


def test_ase_reads_the_species_of_an_extxyz_file(ps, tmp_path):
    import ase.io

    target = tmp_path / "set.extxyz"
    ps.write(target)
    atoms = ase.io.read(target)
    assert atoms.get_chemical_symbols() == ps.to_atoms().get_chemical_symbols()
    # The species column is the first field of every row.
    rows = target.read_text().splitlines()[2:]
    assert [row.split(" ", 1)[0] for row in rows] == atoms.get_chemical_symbols()


def test_lammps_names_the_species_of_each_atom_type(ps, tmp_path):
    target = tmp_path / "set.data"
    ps.write(target)
    text = target.read_text()
    masses = text.split("\nMasses\n\n", 1)[1].split("\n\n", 1)[0].splitlines()
    assert sorted(line.split("# ")[1] for line in masses) == ["O", "Sr", "Ti"]


def test_walls_cut_from_a_structure_keep_its_species(structure):
    atoms = ase_sph.net(structure, spacing=SPACING)
    tank = Box([0, 0, 0], [SHAPE[0] * A, SHAPE[1] * A, SHAPE[2] * A])
    wall = ase_sph.walls(tank, atoms, density=5117.0, open_sides=("+z",))
    # Each wall particle's species, from where it sits in the lattice, is its site's.
    from ase.data import chemical_symbols

    expected = _species_by_position(wall, structure, atoms.cell[:])
    assert [chemical_symbols[z] for z in wall.columns["numbers"]] == expected.tolist()
    fluid = fill(tank, atoms, density=5117.0)
    case = ase_sph.bodies(fluid=fluid, wall=wall)
    assert set(np.unique(case.columns["numbers"]).tolist()) == set(structure.numbers.tolist())


def test_walls_of_a_named_net_have_no_species():
    wall = ase_sph.walls(Box([0, 0, 0], [4.0, 4.0, 4.0]), ase_sph.net("fcc", spacing=1.0),
                         density=1.0, open_sides=("+z",))
    assert "numbers" not in wall.columns
