"""Two-dimensional nets and sets, checked against constructions of their own.

The references here do not use the library's cells: the triangular lattice is
built from its primitive vectors (1, 0) and (1/2, sqrt(3)/2), the square one
from integer pairs, and the shells, counts, areas and symmetry are found from
those by brute force or by formula.
"""

import math

import numpy as np
import pytest
import spglib
from scipy.spatial import cKDTree

from conftest import optional
import ase_sph
from ase_sph.lattice import nets
from ase_sph import Box, DomainError, InputError, NetError, fill, net
from ase_sph.particles import ParticleSet, concat

H0 = 2e-3  # nearest-neighbour distance, m
RHO = 1000.0  # kg/m^3

PRIMITIVE = {
    "hexagonal": np.array([[1.0, 0.0], [0.5, math.sqrt(3.0) / 2.0]]),
    "square": np.eye(2),
}


def primitive_points(name, reach, spacing=1.0):
    """Lattice points of the primitive 2D lattice within ``reach`` of the origin, (k, 2)."""
    n = int(math.ceil(2 * reach / spacing)) + 2
    i, j = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), indexing="ij")
    points = (np.column_stack([i.ravel(), j.ravel()]) @ PRIMITIVE[name]) * spacing
    return points[np.linalg.norm(points, axis=1) <= reach]


def brute_shells(name, count):
    points = primitive_points(name, 6.0)
    r = np.linalg.norm(points, axis=1)
    r = np.round(r[r > 1e-9], 9)
    distances, counts = np.unique(r, return_counts=True)
    return distances[:count], counts[:count]


class UserDisc:
    """A disc of the plane z = 0 that offers only what the Domain protocol asks."""

    dim = 2

    def __init__(self, center, radius):
        self.c = np.array([center[0], center[1], 0.0])
        self.r = radius

    @property
    def volume(self):
        return math.pi * self.r**2

    @property
    def bounds(self):
        return self.c - [self.r, self.r, 0.0], self.c + [self.r, self.r, 0.0]

    @property
    def center(self):
        return self.c

    def contains(self, points):
        points = np.asarray(points)
        flat = np.abs(points[:, 2]) <= 1e-12
        return flat & (((points[:, :2] - self.c[:2]) ** 2).sum(axis=1) <= self.r**2)


# --- nets -----------------------------------------------------------------------


@pytest.mark.parametrize("name", ["hexagonal", "square"])
def test_net_is_flat_and_periodic_in_its_plane(name):
    atoms = net(name, spacing=H0)
    assert atoms.pbc.tolist() == [True, True, False]
    assert np.all(atoms.positions[:, 2] == 0.0)
    assert nets.net_name(atoms) == name
    assert nets.nearest_neighbour_distance(atoms) == pytest.approx(H0, rel=1e-12)
    # Area per particle from the primitive cell, by formula.
    area = abs(np.linalg.det(PRIMITIVE[name])) * H0**2
    assert nets.volume_per_particle(atoms) == pytest.approx(area, rel=1e-12)


@pytest.mark.parametrize("name", ["hexagonal", "square"])
def test_shells_against_brute_force(name):
    distances, counts = brute_shells(name, 10)
    table = ase_sph.neighbour_shells(net(name, spacing=H0), n_shells=10)
    np.testing.assert_allclose(table.distances / H0, distances, rtol=1e-9)
    np.testing.assert_array_equal(table.counts[0], counts)


def test_first_shells_by_hand():
    # The triangular lattice: 6 at 1, sqrt(3), 2, then 12 at sqrt(7);
    # the square one: 4 at 1, sqrt(2), 2, then 8 at sqrt(5).
    hexagonal = ase_sph.neighbour_shells(net("hexagonal", spacing=H0), n_shells=4)
    square = ase_sph.neighbour_shells(net("square", spacing=H0), n_shells=4)
    assert hexagonal.counts[0].tolist() == [6, 6, 6, 12]
    assert square.counts[0].tolist() == [4, 4, 4, 8]


@pytest.mark.filterwarnings("ignore::DeprecationWarning")  # spglib's, on its direct call
@pytest.mark.parametrize("name, number, symbol", [("hexagonal", 80, "p6/mmm"),
                                                  ("square", 61, "p4/mmm")])
def test_layer_group_against_spglib_on_the_primitive_cell(name, number, symbol):
    cell = np.zeros((3, 3))
    cell[:2, :2] = PRIMITIVE[name]
    cell[2, 2] = 7.0
    direct = spglib.get_symmetry_layerdataset((cell, [[0.0, 0.0, 0.0]], [1]), aperiodic_dir=2)
    report = ase_sph.symmetry(net(name, spacing=H0))
    assert report.group == "layer"
    assert (report.number, report.international) == (direct.number, direct.international)
    assert (report.number, report.international) == (number, symbol)
    assert ase_sph.check_symmetry(net(name, spacing=H0), number).number == number
    with pytest.raises(ase_sph.SymmetryError, match="layer group"):
        ase_sph.check_symmetry(net(name, spacing=H0), 1)


def test_three_dimensional_nets_keep_space_groups():
    assert ase_sph.symmetry(net("fcc", spacing=H0)).group == "space"


@pytest.mark.parametrize("atoms, message", [
    (ase_sph.net("square", spacing=1.0)[[0, 0]], "coincides"),
])
def test_bad_planes_are_refused(atoms, message):
    with pytest.raises(NetError, match=message):
        ase_sph.neighbour_shells(atoms)


# --- fills ------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["hexagonal", "square"])
def test_disc_fill_against_the_primitive_lattice(name):
    radius = 10.3 * H0
    ps = fill(UserDisc((0.0, 0.0), radius), net(name, spacing=H0), density=RHO)
    # Both nets put a particle at the centre; count the primitive points.
    expected = primitive_points(name, radius, H0)
    assert len(ps) == len(expected)
    assert ps.dim == 2
    assert np.all(ps.positions[:, 2] == 0.0)
    found = cKDTree(ps.positions[:, :2]).query(expected)[0]
    assert found.max() < 1e-9 * H0
    # Mass per unit thickness: the set holds rho times the disc's area.
    assert ps.total_mass == pytest.approx(RHO * math.pi * radius**2, rel=1e-12)
    assert ps.volumes.sum() == pytest.approx(math.pi * radius**2, rel=1e-12)


def test_dimensions_must_agree():
    with pytest.raises(DomainError, match="2-dimensional hexagonal net cannot fill"):
        fill(Box([0, 0, 0], [1e-2, 1e-2, 1e-2]), net("hexagonal", spacing=H0), density=RHO)
    with pytest.raises(DomainError, match="3-dimensional fcc net cannot fill"):
        fill(UserDisc((0, 0), 1e-2), net("fcc", spacing=H0), density=RHO)


def test_a_two_dimensional_set_stays_in_its_plane():
    positions = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 1e-3]])
    columns = {"positions": positions, "masses": [1.0, 1.0], "h": [1.0, 1.0],
               "rho": [1.0, 1.0]}
    with pytest.raises(InputError, match="plane z = 0"):
        ParticleSet(columns, dim=2)
    with pytest.raises(InputError, match="dim must be 2 or 3"):
        ParticleSet(columns, dim=4)
    flat = ParticleSet({**columns, "positions": positions * [1, 1, 0]}, dim=2)
    assert flat.dim == 2 and flat[:1].dim == 2 and flat.with_columns(h=[2.0, 2.0]).dim == 2
    solid = ParticleSet(columns)
    with pytest.raises(InputError, match="different dimensions"):
        concat(flat, solid)


def test_summation_density_uses_the_plane_normalisation():
    # Interior particles of a hexagonal disc: sum_j m W_ij with the 2D kernel
    # equals a brute-force sum over the primitive lattice with the 2D
    # cubic-spline normalisation 10 / (7 pi h^2), written here by hand.
    ps = fill(UserDisc((0.0, 0.0), 12.3 * H0), net("hexagonal", spacing=H0), density=RHO)
    rho = ase_sph.summation_density(ps)
    mass, h = float(ps.masses[0]), float(ps.h[0])
    q = np.linalg.norm(primitive_points("hexagonal", 2 * h, H0), axis=1) / h
    w = np.where(q < 1, 1 - 1.5 * q**2 + 0.75 * q**3, np.where(q < 2, 0.25 * (2 - q) ** 3, 0))
    expected = mass * 10.0 / (7.0 * math.pi * h**2) * w.sum()
    centre = int(np.argmin(np.linalg.norm(ps.positions, axis=1)))
    assert rho[centre] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("name", ["hexagonal", "square"])
def test_neighbour_counts_inside_agree_with_the_shells(name):
    atoms = net(name, spacing=H0)
    ps = fill(UserDisc((0.0, 0.0), 15.3 * H0), atoms, density=RHO)
    counts = ase_sph.neighbour_counts(ps)
    table = ase_sph.neighbour_shells(atoms, r_max=2 * float(ps.h[0]))
    deep = np.linalg.norm(ps.positions, axis=1) < 15.3 * H0 - 2 * float(ps.h[0]) - H0
    assert deep.sum() > 100
    assert set(counts[deep].tolist()) == {int(table.count_within[-1])}


def test_infinite_net_consistency_in_the_plane():
    report = ase_sph.consistency(net("hexagonal", spacing=H0))
    assert report.dim == 2
    np.testing.assert_allclose(report.ideal_gradient, np.diag([1.0, 1.0, 0.0]))
    # The 2D normalisation: the zeroth moment near 1 (about 0.4 % at h = h0).
    assert np.abs(report.zeroth - 1).max() < 0.01
    assert report.gradient_error.max() < 0.01


# --- symmetry of filled sets --------------------------------------------------


@pytest.mark.parametrize("name, order, symbol, plane", [("hexagonal", 24, "6/mmm", "6mm"),
                                                        ("square", 16, "4/mmm", "4mm")])
def test_point_group_of_a_disc(name, order, symbol, plane):
    ps = fill(UserDisc((0.1, 0.2), 10.3 * H0), net(name, spacing=H0), density=RHO)
    report = ase_sph.point_group(ps)
    assert (report.symbol, report.order, report.plane_symbol) == (symbol, order, plane)
    # Brute force: the rotations about z by 2 pi / n and the mirrors x -> -x
    # (with z -> -z, the plane's own mirror) that map the set onto itself.
    n_fold = 6 if name == "hexagonal" else 4
    centred = ps.positions - [0.1, 0.2, 0.0]
    tree = cKDTree(centred)
    kept = 0
    for k in range(n_fold):
        c, s = math.cos(2 * math.pi * k / n_fold), math.sin(2 * math.pi * k / n_fold)
        rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        for extra in (np.eye(3), np.diag([-1, 1, 1]), np.diag([1, 1, -1]), np.diag([-1, 1, -1])):
            moved = centred @ (extra @ rotation).T
            kept += bool((tree.query(moved)[0] < 1e-9 * H0).all())
    assert kept == order


def test_point_group_of_an_off_centre_disc_is_smaller():
    ps = fill(UserDisc((0.0, 0.0), 10.3 * H0), net("hexagonal", spacing=H0), density=RHO,
              origin=[0.3 * H0, 0.1 * H0, 0.0])
    report = ase_sph.point_group(ps, center=[0.0, 0.0, 0.0])
    assert report.plane_symbol == "1" and report.order == 2  # identity and the plane's mirror


# --- files ---------------------------------------------------------------------------


def _disc_set():
    return fill(UserDisc((0.0, 0.0), 6.3 * H0), net("hexagonal", spacing=H0), density=RHO)


@pytest.mark.parametrize("suffix", [".extxyz", ".h5part", ".vtu", ".csv"])
def test_files_keep_the_dimension(tmp_path, suffix):
    if suffix in (".h5part", ".vtu"):
        optional({".h5part": "h5py", ".vtu": "meshio"}[suffix])
    ps = _disc_set()
    target = tmp_path / f"disc{suffix}"
    ase_sph.write(target, ps)
    back = ase_sph.read(target)
    assert back.dim == 2 and len(back) == len(ps)
    np.testing.assert_array_equal(back.positions, ps.positions)


def test_lammps_gets_dimension_two_and_sums_the_same_density(tmp_path):
    ps = _disc_set()
    target = tmp_path / "disc.lmp"
    ase_sph.write(target, ps)
    from ase_sph.io.lammps import input_path, run_lammps

    script = input_path(target).read_text().splitlines()
    assert "dimension       2" in script
    assert any(line.split()[:1] == ["boundary"] and line.split()[3] == "p" for line in script)
    optional("lammps")
    result = run_lammps(target)
    ours = ase_sph.summation_density(ps, kernel="lammps_quadric")
    # LAMMPS's own 2D normalisation of its kernel: an independent check.
    np.testing.assert_allclose(result.rho, ours, rtol=1e-12)


def test_swift_header_says_two_dimensions(tmp_path):
    h5py = optional("h5py")
    ps = _disc_set()
    target = tmp_path / "disc.hdf5"
    ase_sph.write(target, ps, format="swift-ic")
    with h5py.File(target, "r") as handle:
        assert handle["Header"].attrs["Dimension"].tolist() == [2]


# --- periodic planes, walls, the command line --------------------------------------------

SQRT3 = math.sqrt(3.0)


def _periodic_plane():
    rectangle = ase_sph.Rectangle([0.0, 0.0], [8 * H0, 5 * SQRT3 * H0])
    return fill(rectangle, net("hexagonal", spacing=H0), density=RHO, periodic=True)


def test_a_periodic_plane_gives_every_particle_the_infinite_count():
    ps = _periodic_plane()
    assert len(ps) == 2 * 8 * 5  # two sites per h0 x sqrt(3) h0 cell
    assert ps.pbc == (True, True, False)
    infinite = ase_sph.neighbour_shells(net("hexagonal", spacing=H0), r_max=2 * H0)
    for method in ("lattice", "tree"):
        counts = ase_sph.neighbour_counts(ps, method=method)
        assert set(counts.tolist()) == {int(infinite.count_within[-1])}
    # Every particle sees the same periodic neighbourhood: one density.
    rho = ase_sph.summation_density(ps)
    assert np.ptp(rho) <= 1e-12 * rho.max()


def test_a_periodic_plane_round_trips_with_its_pbc(tmp_path):
    ps = _periodic_plane()
    ase_sph.write(tmp_path / "plane.extxyz", ps)
    assert 'pbc="T T F"' in (tmp_path / "plane.extxyz").read_text().splitlines()[1]
    back = ase_sph.read(tmp_path / "plane.extxyz")
    assert back.pbc == (True, True, False) and back.dim == 2
    assert ps.to_atoms().pbc.tolist() == [True, True, False]


def test_lammps_sums_a_periodic_plane_the_same(tmp_path):
    optional("lammps")
    from ase_sph.io.lammps import run_lammps

    ps = _periodic_plane()
    ase_sph.write(tmp_path / "plane.lmp", ps)
    result = run_lammps(tmp_path / "plane.lmp")
    ours = ase_sph.summation_density(ps, kernel="lammps_quadric")
    np.testing.assert_allclose(result.rho, ours, rtol=1e-12)


@pytest.mark.parametrize("name", ["hexagonal", "square"])
def test_a_periodic_plane_reads_back_from_its_lammps_file(tmp_path, name):
    # The z range of a 2D LAMMPS box is the slab LAMMPS asks for, not the cell's third vector.
    side = 6.0 if name == "square" else 4.0
    height = side * (math.sqrt(3.0) if name == "hexagonal" else 1.0)
    ps = fill(ase_sph.Rectangle([0.0, 0.0], [side, height]), net(name, spacing=1.0),
              density=1000.0, periodic=True)
    ase_sph.write(tmp_path / "plane.data", ps)
    back = ase_sph.read(tmp_path / "plane.data")
    assert back.dim == 2 and back.pbc == (True, True, False) and len(back) == len(ps)
    np.testing.assert_array_equal(back.cell, ps.cell)
    np.testing.assert_allclose(np.sort(back.positions, axis=0), np.sort(ps.positions, axis=0),
                               rtol=0, atol=1e-12)
    # A box edited off its cell in the plane is still refused.
    text = (tmp_path / "plane.data").read_text().splitlines()
    at = next(k for k, line in enumerate(text) if line.endswith("xlo xhi"))
    text[at] = f"0 {side + 1.0} xlo xhi"
    (tmp_path / "plane.data").write_text("\n".join(text) + "\n")
    with pytest.raises(ase_sph.FormatError, match="cell"):
        ase_sph.read(tmp_path / "plane.data")


@pytest.mark.parametrize("name", ["hexagonal", "square"])
def test_walls_of_a_planar_tank_complete_every_neighbourhood(name):
    atoms = net(name, spacing=H0)
    tank = ase_sph.Rectangle([0.0, 0.0], [0.04, 0.04])
    fluid = fill(tank, atoms, density=RHO)
    wall = ase_sph.walls(tank, atoms, density=RHO, open_sides=("+y",))
    assert wall.dim == 2 and np.all(wall.positions[:, 2] == 0.0)
    case = ase_sph.bodies(fluid=fluid, wall=wall)
    counts = ase_sph.neighbour_counts(case)
    support = 2 * float(fluid.h[0])
    infinite = ase_sph.neighbour_shells(atoms, r_max=support)
    below_top = case.positions[:, 1] < fluid.positions[:, 1].max() - support - H0
    held = (case.columns["type"] == 0) & below_top
    assert held.sum() > 50
    assert set(counts[held].tolist()) == {int(infinite.count_within[-1])}
    with pytest.raises(InputError, match="not sides of Rectangle"):
        ase_sph.walls(tank, atoms, density=RHO, open_sides=("+z",))


def test_walls_of_a_disc_share_the_annulus_exactly():
    radius = 5e-3
    wall = ase_sph.walls(ase_sph.Disc([0.0, 0.0], radius), net("hexagonal", spacing=H0),
                         density=RHO, mass="consistent", n_layers=2)
    body = wall.provenance.single
    outer = math.sqrt(body.domain_volume / math.pi + radius**2)
    assert outer > radius
    assert wall.total_mass == pytest.approx(RHO * math.pi * (outer**2 - radius**2), rel=1e-12)
    assert np.linalg.norm(wall.positions[:, :2], axis=1).min() > radius


def test_command_line_fills_a_rectangle_and_refuses_a_box(tmp_path, capsys):
    from ase_sph.cli import main

    target = tmp_path / "plane.extxyz"
    code = main(["fill", "--lattice", "hexagonal", "--spacing", "0.001", "--rectangle", "0", "0",
                 "0.008", "0.006928203230275509", "--density", "1000", "-o", str(target)])
    out = capsys.readouterr().out
    assert code == 0 and "area" in out and "per unit thickness" in out
    assert len(ase_sph.read(target)) == 2 * 8 * 4
    code = main(["fill", "--lattice", "hexagonal", "--spacing", "0.001", "--box", "0", "0", "0",
                 "0.01", "0.01", "0.01", "--density", "1000"])
    err = capsys.readouterr().err
    assert code == 2 and "cannot fill the 3-dimensional domain" in err and err.count("\n") == 1


def test_case_file_with_a_planar_difference(tmp_path):
    case = tmp_path / "plate.toml"
    case.write_text(
        '[net]\nlattice = "hexagonal"\nspacing = 0.001\n'
        "[domain]\ndifference = { domains = [ { rectangle = [0, 0, 0.04, 0.02] }, "
        "{ disc = { center = [0.02, 0.01], radius = 0.005 } } ] }\n"
        "[material]\ndensity = 1000\n"
    )
    from ase_sph.case import load_case

    ps = load_case(case).fill()
    area = 0.04 * 0.02 - math.pi * 0.005**2
    assert ps.dim == 2 and ps.provenance.single.domain_volume == pytest.approx(area, rel=1e-12)
    assert ps.total_mass == pytest.approx(RHO * area, rel=1e-12)
    # No particle in the hole, by a formula of our own.
    assert (np.linalg.norm(ps.positions[:, :2] - [0.02, 0.01], axis=1) >= 0.005 - 1e-9).all()


def test_orientation_of_a_plane_stays_in_the_plane():
    hexagonal = net("hexagonal", spacing=H0)
    with pytest.raises(InputError, match="stays in its plane"):
        ase_sph.orient(hexagonal, z=(1, 1, 1))
    quarter = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    turned = ase_sph.orient(hexagonal, rotation=quarter)  # rows of the net along y
    assert turned.pbc.tolist() == [True, True, False]
    np.testing.assert_array_equal(ase_sph.neighbour_shells(turned, n_shells=4).counts,
                                  ase_sph.neighbour_shells(hexagonal, n_shells=4).counts)
    ps = fill(UserDisc((0.0, 0.0), 8.3 * H0), turned, density=RHO)
    assert len(ps) == len(primitive_points("hexagonal", 8.3 * H0, H0))
    with pytest.raises(InputError, match="three-dimensional nets"):
        ase_sph.periodic_box(hexagonal, lo=[0, 0, 0], size=[0.01, 0.01, 0.01])


def test_bad_dimensions_in_files_and_values_are_refused(tmp_path):
    from ase_sph import FormatError
    from ase_sph.particles.provenance import Net

    ps = _disc_set()
    metadata = {**ps.metadata(), "sph_dim": 4}
    with pytest.raises(FormatError, match="sph_dim must be 2 or 3, got 4"):
        ParticleSet.from_metadata(dict(ps.columns), metadata, path="disc.extxyz")
    with pytest.raises(NetError, match="dim must be 2 or 3, got 5"):
        Net(name="custom", cell=np.eye(3), basis=[[0.0, 0.0, 0.0]], spacing=1.0, dim=5)
    # A set whose bodies' nets are 2D cannot be declared 3D.
    with pytest.raises(InputError, match="disagrees with the set's nets"):
        ParticleSet(dict(ps.columns), provenance=ps.provenance, dim=3)
