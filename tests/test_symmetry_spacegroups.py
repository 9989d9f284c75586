import numpy as np
import pytest
from ase.build import bulk

from ase_sph import InputError, SymmetryError, check_symmetry, net, symmetry

EXPECTED = [
    ("fcc", 225, "Fm-3m", "cubic", 192),
    ("hcp", 194, "P6_3/mmc", "hexagonal", 16),
    ("cubic", 221, "Pm-3m", "cubic", 48),
    ("bcc", 229, "Im-3m", "cubic", 96),
]


@pytest.mark.parametrize("name, number, symbol, system, n_ops", EXPECTED)
@pytest.mark.parametrize("spacing", [1.0, 1e-3, 250.0])
def test_space_groups_of_the_nets(name, number, symbol, system, n_ops, spacing):
    report = symmetry(net(name, spacing=spacing))
    assert (report.number, report.international, report.crystal_system) == (number, symbol, system)
    # Operations of the cell as given: point-group order times lattice
    # centrings in it (4 for the conventional fcc cube, 2 for bcc and for
    # the orthorhombic hcp cell, which is a C-centred setting).
    assert report.n_operations == n_ops
    assert check_symmetry(net(name, spacing=spacing), number) == report
    assert check_symmetry(net(name, spacing=spacing), symbol).number == number


def test_symbol_match_ignores_spaces_and_underscores():
    check_symmetry(net("hcp", spacing=1.0), "P 63/m m c")


@pytest.mark.parametrize("name, number", [row[:2] for row in EXPECTED])
def test_perturbed_net_is_caught(name, number):
    atoms = net(name, spacing=1.0).repeat((2, 2, 2))
    rng = np.random.default_rng(7)
    atoms.positions += rng.normal(scale=1e-3, size=atoms.positions.shape)
    with pytest.raises(SymmetryError, match=rf"expected space group {number}, found"):
        check_symmetry(atoms, number)


def test_perturbation_below_symprec_passes():
    atoms = net("fcc", spacing=1.0)
    atoms.positions[0] += 1e-7
    assert check_symmetry(atoms, 225).number == 225


def test_wrong_expectation_says_both():
    with pytest.raises(SymmetryError, match=r"expected space group 'Pm-3m', found Fm-3m \(No. 225\)"):
        check_symmetry(net("fcc", spacing=1.0), "Pm-3m")


@pytest.mark.parametrize("expected", [0, 231, True, "", None, 2.5])
def test_bad_expectation_is_refused(expected):
    with pytest.raises(SymmetryError, match="expected"):
        check_symmetry(net("fcc", spacing=1.0), expected)


def test_two_species_cell_is_analysed_with_species():
    assert symmetry(bulk("NaCl", "rocksalt", a=4.0)).number == 225
    assert symmetry(bulk("CsCl", "cesiumchloride", a=4.0)).number == 221


def test_spglib_failure_becomes_symmetry_error():
    # A tolerance of twice the spacing leaves spglib no consistent cell.
    with pytest.raises(SymmetryError, match="spglib failed: .+"):
        symmetry(net("fcc", spacing=1.0), symprec=2.0)


@pytest.mark.parametrize("symprec", [0.0, -1e-5, float("nan")])
def test_bad_symprec_is_named(symprec):
    with pytest.raises(InputError, match="symprec"):
        symmetry(net("fcc", spacing=1.0), symprec=symprec)


def test_report_is_frozen_and_serialisable():
    report = symmetry(net("fcc", spacing=1.0))
    with pytest.raises(AttributeError):
        report.number = 1  # type: ignore[misc]
    assert report.as_dict()["hall_number"] == report.hall_number
    assert "Fm-3m (No. 225)" in str(report)
