import math
import re

import numpy as np
import pytest
from ase.build import bulk

from ase_sph import InputError, fill, net, particles_from_atoms
from ase_sph.domains import Box, Sphere
from ase_sph.kernels import get_kernel, kernel_names
from ase_sph.sph.sums import consistency, scan_h, summation_density


def _brute_lattice_moments(atoms, kernel, h, site=0):
    """Moments at one site from a plain sum over an ASE supercell."""
    kern = get_kernel(kernel)
    radius = kern.support * h
    reps = [2 * math.ceil(radius * r) + 3 for r in np.linalg.norm(np.linalg.inv(atoms.cell[:]), axis=0)]
    big = atoms.repeat(reps)
    centre = atoms.positions[site] + np.array([r // 2 for r in reps]) @ atoms.cell[:]
    dx = big.positions - centre
    r = np.linalg.norm(dx, axis=1)
    v = atoms.get_volume() / len(atoms)
    w = kern.W(r, h)
    m0 = v * w.sum()  # includes the r = 0 self term
    m1 = v * (w[:, None] * dx).sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = np.where(r > 0, -kern.dW_dr(r, h) / r, 0.0)
    b = v * np.einsum("k,ka,kb->ab", g, dx, dx)
    return m0, m1, b


@pytest.mark.parametrize("kernel", kernel_names())
@pytest.mark.parametrize("atoms", [net("fcc", spacing=1.0), net("hcp", spacing=1.0),
                                   net("cubic", spacing=1.0), bulk("Si", "diamond", a=2.0)],
                         ids=["fcc", "hcp", "cubic", "diamond"])
def test_lattice_sums_match_a_supercell(kernel, atoms):
    h = 1.27
    report = consistency(atoms, kernel=kernel, h=h)
    for site in range(len(atoms)):
        m0, m1, b = _brute_lattice_moments(atoms, kernel, h, site)
        assert report.zeroth[site] == pytest.approx(m0, rel=1e-12)
        np.testing.assert_allclose(report.first[site], m1, atol=1e-12)
        np.testing.assert_allclose(report.gradient[site], b, rtol=1e-12, atol=1e-12)


def test_gradient_matrix_tends_to_the_identity_for_large_h():
    # Both integrals are exact in the continuum limit: M0 -> 1, B -> I.
    report = consistency(net("fcc", spacing=1.0), kernel="wendland_c4", h=4.0)
    assert abs(report.zeroth[0] - 1) < 1e-4
    np.testing.assert_allclose(report.gradient[0], np.eye(3), atol=1e-4)
    assert report.first_error.max() < 1e-12


def test_default_h_of_a_net():
    assert consistency(net("fcc", spacing=2.0)).h == 2.0
    assert consistency(net("cubic", spacing=2.0)).h == 3.0
    assert consistency(bulk("Si", "diamond", a=4.0)).h == pytest.approx(1.2 * math.sqrt(3))


@pytest.mark.parametrize("name", ["fcc", "cubic", "bcc"])
def test_interior_of_a_filled_set_reaches_the_lattice_values(name):
    atoms = net(name, spacing=1.0)
    ps = fill(Sphere([0, 0, 0], 6.0), atoms, density=1.0, mass="nominal")
    report = consistency(ps)
    lattice = consistency(atoms)
    support = 2 * ps.h[0]
    deep = np.linalg.norm(ps.positions, axis=1) < 6.0 - support * 1.01
    assert deep.sum() > 20
    np.testing.assert_allclose(report.zeroth[deep], lattice.zeroth[0], rtol=1e-12)
    np.testing.assert_allclose(report.gradient[deep], np.broadcast_to(lattice.gradient[0], (deep.sum(), 3, 3)), atol=1e-12)
    # Frontier particles fall short.
    assert report.zeroth[~deep].min() < 0.75 * lattice.zeroth[0]


def test_face_particle_lacks_exactly_one_neighbour():
    # Cubic net c = 1, M4 with h = 0.6: support 1.2 reaches the 6 nearest
    # neighbours only. A particle in the middle of a face has 5 of them.
    kern = get_kernel("cubic_spline")
    h = 0.6
    ps = fill(Box([0, 0, 0], [5, 5, 5]), net("cubic", spacing=1.0), density=1.0, mass="nominal", h=h)
    report = consistency(ps)
    w0, w1 = kern.W(0.0, h), kern.W(1.0, h)
    missing = ((ps.positions < 1) | (ps.positions > 4)).sum(axis=1)
    np.testing.assert_allclose(report.zeroth, w0 + (6 - missing) * w1, rtol=1e-13)
    # A face particle's first moment points inwards, one neighbour's worth.
    face = np.flatnonzero((missing == 1) & (ps.positions[:, 0] < 1))[0]
    np.testing.assert_allclose(report.first[face], [w1, 0, 0], atol=1e-13)


@pytest.mark.parametrize("kernel", ["cubic_spline", "lucy", "quintic_spline"])
def test_summation_density_of_a_periodic_set_is_the_lattice_value(kernel):
    atoms = net("fcc", spacing=1.0)
    a = math.sqrt(2)
    ps = fill(Box([0, 0, 0], [3 * a] * 3), atoms, density=7850.0, periodic=True)
    rho = summation_density(ps, kernel=kernel)
    expected = 7850.0 * consistency(atoms, kernel=kernel).zeroth[0]
    np.testing.assert_allclose(rho, expected, rtol=1e-12)
    # Without images the same set is a finite cube: particles near faces fall short.
    finite = summation_density(ps, kernel=kernel, periodic=False)
    assert finite.min() < 0.6 * expected
    assert (finite <= expected * (1 + 1e-12)).all()


def test_periodic_unit_cell_smaller_than_the_support():
    # One fcc cube holds 4 particles; the support 2h = 2 h0 > a / 2 reaches
    # many images of each, the particle's own included.
    atoms = net("fcc", spacing=1.0)
    ps = particles_from_atoms(atoms, density=2.0)
    rho = summation_density(ps)
    np.testing.assert_allclose(rho, 2.0 * consistency(atoms).zeroth[0], rtol=1e-12)


def test_summation_density_of_a_finite_set_by_brute_force():
    ps = fill(Sphere([0, 0, 0], 3.0), net("hcp", spacing=1.0), density=3.0)
    kern = get_kernel("wendland_c2")
    d = np.linalg.norm(ps.positions[:, None, :] - ps.positions[None, :, :], axis=-1)
    expected = (ps.masses[None, :] * kern.W(d, ps.h[0])).sum(axis=1)
    np.testing.assert_allclose(summation_density(ps, kernel="wendland_c2"), expected, rtol=1e-12)


def test_scan_h_counts_and_errors():
    scan = scan_h(net("fcc", spacing=1.0), kernel="cubic_spline", h_over_spacing=[1.0, 1.5])
    assert scan.inclusive.tolist() == [54, 176]
    assert scan.strict.tolist() == [42, 140]
    assert scan.zeroth[0] == pytest.approx(consistency(net("fcc", spacing=1.0)).zeroth[0])
    assert "| h / spacing |" in scan.to_markdown()
    assert scan.as_dict()["inclusive"] == [54, 176]


@pytest.mark.parametrize("bad", [[], [0.0], [float("nan")], [-1.0]])
def test_scan_h_bad_ratios(bad):
    with pytest.raises(InputError, match="h_over_spacing"):
        scan_h(net("fcc", spacing=1.0), h_over_spacing=bad)


def test_bad_arguments():
    ps = fill(Sphere([0, 0, 0], 2.0), net("fcc", spacing=1.0), density=1.0)
    with pytest.raises(InputError, match="periodic=True needs a periodic set"):
        summation_density(ps, periodic=True)
    with pytest.raises(InputError, match="unknown kernel"):
        summation_density(ps, kernel="gauss")
    with pytest.raises(InputError, match="h must be"):
        consistency(ps, h=-1.0)
    with pytest.raises(InputError, match="ParticleSet or a periodic"):
        consistency("fcc")


def _cells(line):
    """The cells of a markdown table row: split at every ``|`` not escaped as ``\\|``."""
    assert line.startswith("| ") and line.endswith(" |"), line
    return [cell.strip().replace("\\|", "|") for cell in re.split(r"(?<!\\)\|", line[1:-1])]


def test_scan_h_markdown_table_keeps_its_columns():
    scan = scan_h(net("fcc", spacing=1.0), kernel="cubic_spline", h_over_spacing=[1.0, 1.5])
    lines = scan.to_markdown().splitlines()
    header = _cells(lines[0])
    # Seven quantities; two of them are written with |...| (absolute values).
    assert header[5] == "max |sum V dx W| / h" and header[6] == "max |B - I|"
    assert len(header) == 7
    assert lines[1] == "|" + "---|" * 7
    assert len(lines) == 2 + 2
    for line in lines[2:]:
        assert len(_cells(line)) == len(header)
    assert [_cells(line)[2] for line in lines[2:]] == ["54", "176"]


def test_scan_h_markdown_table_parses_as_gfm():
    from conftest import optional

    markdown_it = optional("markdown_it")
    scan = scan_h(net("fcc", spacing=1.0), kernel="cubic_spline", h_over_spacing=[1.0, 1.5, 2.0])
    tokens = markdown_it.MarkdownIt("commonmark").enable("table").parse(scan.to_markdown())
    rows, cells = [], None
    for token in tokens:
        if token.type == "tr_open":
            cells = []
        elif token.type == "inline" and cells is not None:
            cells.append(token.content)
        elif token.type == "tr_close":
            rows.append(cells)
            cells = None
    assert len(rows) == 1 + 3
    assert all(len(row) == 7 for row in rows)
    assert rows[0][5] == "max |sum V dx W| / h" and rows[0][6] == "max |B - I|"
