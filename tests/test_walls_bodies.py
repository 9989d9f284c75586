"""Walls, bodies and initial fields: a whole SPH case on one lattice."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

import ase_sph
from ase_sph import Box, Cylinder, InputError, Sphere, fill, net, neighbour_counts, neighbour_shells
from ase_sph.generate.bodies import bodies, hydrostatic, with_fields
from ase_sph.generate.origin import default_origin
from ase_sph.generate.walls import walls

SPACING = 0.002


def _expected(atoms, h):
    # The infinite net's count within the cubic spline's support 2h.
    return neighbour_shells(atoms, r_max=2 * h).count_within_radius(2 * h)


def _tank_case(name="fcc"):
    atoms = net(name, spacing=SPACING)
    tank = Box([0, 0, 0], [0.03, 0.02, 0.03])
    water = Box([0, 0, 0], [0.03, 0.02, 0.016])  # fills the tank up to z = 0.016
    fluid = fill(water, atoms, density=1000.0, origin=default_origin(tank, atoms))
    wall = walls(tank, atoms, density=1000.0, open_sides=("+z",))
    return atoms, tank, water, fluid, wall, bodies(fluid=fluid, wall=wall)


@pytest.mark.parametrize("name", ["fcc", "cubic", "bcc", "hcp"])
def test_fluid_next_to_a_wall_sees_the_infinite_net(name):
    atoms, tank, water, fluid, wall, case = _tank_case(name)
    h = float(fluid.h[0])
    support = 2 * h
    counts = neighbour_counts(case)
    is_fluid = case.columns["type"] == 0
    positions = case.positions[is_fluid]
    near_wall = cKDTree(wall.positions).query(positions)[0] < support
    below_surface = positions[:, 2] < water.hi[2] - support * (1 + 1e-6)
    chosen = near_wall & below_surface
    assert chosen.sum() > 100
    assert (counts[is_fluid][chosen] == _expected(atoms, h)).all()
    # Without walls the same particles miss neighbours: the walls matter.
    alone = neighbour_counts(fluid)
    assert (alone[chosen] < _expected(atoms, h)).any()


def test_walls_interlock_with_the_fluid():
    atoms, tank, water, fluid, wall, case = _tank_case()
    # No wall particle inside the fluid's domain, nor the tank's.
    assert (water.signed_distance(wall.positions) > 0).all()
    assert (tank.signed_distance(wall.positions) > 0).all()
    # The closest fluid-wall pair is exactly the net's spacing: no gap, no overlap.
    closest = cKDTree(wall.positions).query(fluid.positions)[0].min()
    assert math.isclose(closest, SPACING, rel_tol=1e-9)
    # The open side has no wall: nothing above the tank's top.
    assert wall.positions[:, 2].max() <= tank.hi[2]
    # Normals are unit vectors pointing back into the tank.
    normals = wall.columns["normal"]
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0)
    step = tank.signed_distance(wall.positions + 1e-4 * normals)
    assert (step < tank.signed_distance(wall.positions)).all()


def test_each_body_keeps_its_mass():
    atoms, tank, water, fluid, wall, case = _tank_case()
    table = {row["name"]: row for row in case.body_table()}
    assert table["fluid"]["count"] == len(fluid) and table["wall"]["count"] == len(wall)
    # Consistent fluid: n m = rho V; nominal wall: m = rho V_p.
    assert math.isclose(table["fluid"]["total_mass"], 1000.0 * water.volume, rel_tol=1e-12)
    assert math.isclose(float(wall.masses[0]),
                        1000.0 * ase_sph.volume_per_particle(atoms), rel_tol=1e-12)
    consistent = walls(tank, atoms, density=2000.0, open_sides=("+z",), mass="consistent")
    thickness = 2 * float(fluid.h[0])
    outer = Box(tank.lo - [thickness, thickness, thickness], tank.hi + [thickness, thickness, 0])
    assert math.isclose(consistent.total_mass, 2000.0 * (outer.volume - tank.volume),
                        rel_tol=1e-12)
    assert "wall, 1" in str(case.summary()) and "fluid, 0" in str(case.summary())


def test_a_pipe_has_walls_but_open_ends():
    atoms = net("fcc", spacing=SPACING)
    pipe = Cylinder([0, 0, 0], [0, 0, 1], 0.008, 0.03)
    fluid = fill(pipe, atoms, density=1000.0)
    wall = walls(pipe, atoms, density=1000.0, open_sides=("-axis", "+axis"))
    case = bodies(fluid=fluid, wall=wall)
    assert (pipe.signed_distance(wall.positions) > 0).all()
    assert np.abs(wall.positions[:, 2]).max() <= 0.015
    h = float(fluid.h[0])
    counts = neighbour_counts(case)[case.columns["type"] == 0]
    radial = np.hypot(fluid.positions[:, 0], fluid.positions[:, 1])
    chosen = (radial > 0.008 - 2 * h) & (np.abs(fluid.positions[:, 2]) < 0.015 - 2 * h * 1.000001)
    assert chosen.sum() > 100
    assert (counts[chosen] == _expected(atoms, h)).all()
    assert math.isclose(cKDTree(wall.positions).query(fluid.positions)[0].min(), SPACING,
                        rel_tol=1e-9)


def test_a_sphere_shell_wall_has_its_exact_volume():
    atoms = net("cubic", spacing=SPACING)
    ball = Sphere([0, 0, 0], 0.01)
    wall = walls(ball, atoms, density=1.0, thickness=0.004, mass="consistent")
    volume = 4 / 3 * math.pi * (0.014**3 - 0.01**3)
    assert math.isclose(wall.total_mass, volume, rel_tol=1e-12)
    assert (ball.signed_distance(wall.positions) > 0).all()
    assert (ball.signed_distance(wall.positions) <= 0.004 * (1 + 1e-6)).all()


class _GrownBall:
    """A user's ball that says how it grows (GrowableDomain): walls take its word."""

    def __init__(self, center, radius):
        self.ball = Sphere(center, radius)
        self.calls = []

    volume = property(lambda self: self.ball.volume)
    bounds = property(lambda self: self.ball.bounds)
    wall_sides = ("-q", "+q")

    def contains(self, points):
        return self.ball.contains(points)

    def signed_distance(self, points):
        return self.ball.signed_distance(points)

    def grown(self, thickness, open_sides=()):
        self.calls.append((thickness, open_sides))
        return self.ball.grown(thickness)


def test_a_domain_that_says_how_it_grows_gets_the_walls_of_its_grown_self():
    atoms = net("cubic", spacing=SPACING)
    user, ball = _GrownBall([0, 0, 0], 0.01), Sphere([0, 0, 0], 0.01)
    wall = walls(user, atoms, density=1.0, thickness=0.004, mass="consistent",
                 open_sides=("+q",), origin=default_origin(ball, atoms))
    expected = walls(ball, atoms, density=1.0, thickness=0.004, mass="consistent")
    assert user.calls == [(0.004, ("+q",))]
    np.testing.assert_array_equal(wall.positions, expected.positions)
    np.testing.assert_array_equal(wall.columns["masses"], expected.columns["masses"])
    with pytest.raises(InputError, match=r"not sides of _GrownBall \(one of -q, \+q\)"):
        walls(user, atoms, density=1.0, open_sides=("+z",))


@pytest.mark.parametrize("kwargs, match", [
    ({"open_sides": ("+w",)}, "not sides of Box"),
    ({"thickness": 0.001, "n_layers": 2}, "not both"),
    ({"mass": "given"}, "mass must be"),
    ({"n_layers": 0}, "n_layers"),
    # Refused as a parameter, not as a budget a small wall would exceed.
    ({"max_particles": 0}, "max_particles must be a whole number"),
    ({"max_particles": -1}, "max_particles must be a whole number"),
    ({"max_particles": 1.5}, "max_particles must be a whole number"),
    ({"max_particles": 1e9}, "max_particles must be a whole number"),
    ({"max_particles": True}, "max_particles must be a whole number"),
])
def test_bad_wall_parameters_are_named(kwargs, match):
    with pytest.raises(InputError, match=match):
        walls(Box([0, 0, 0], [0.01, 0.01, 0.01]), net("fcc", spacing=SPACING), density=1.0,
              **kwargs)


def test_walls_far_from_the_origin_warn_as_a_fill_does():
    far = Box([1e6, 0, 0], [1e6 + 0.01, 0.01, 0.01])
    with pytest.warns(UserWarning, match="significant digits") as record:
        wall = walls(far, net("cubic", spacing=SPACING), density=1.0, n_layers=1)
    assert len(wall) > 0
    # The warning names the line that called walls(), not the package's insides.
    assert record[0].filename == __file__


def test_n_layers_sets_the_thickness():
    box = Box([0, 0, 0], [0.02, 0.02, 0.02])
    wall = walls(box, net("cubic", spacing=SPACING), density=1.0, n_layers=3)
    # Cubic layers half a spacing outside each face: 3 layers beyond the bottom face.
    below = np.unique(np.round(wall.positions[:, 2][wall.positions[:, 2] < 0] / SPACING, 6))
    np.testing.assert_allclose(below, [-2.5, -1.5, -0.5])


def test_initial_fields_and_hydrostatic_density():
    atoms, tank, water, fluid, wall, case = _tank_case()
    moving = with_fields(case, velocity=lambda p: np.column_stack([p[:, 2], 0 * p[:, 2], 0 * p[:, 2]]),
                         internal_energy=2.5, body="fluid")
    is_fluid = moving.columns["type"] == 0
    np.testing.assert_array_equal(moving.columns["velocity"][is_fluid, 0], moving.positions[is_fluid, 2])
    np.testing.assert_array_equal(moving.columns["velocity"][~is_fluid], 0.0)
    np.testing.assert_array_equal(moving.columns["internal_energy"][is_fluid], 2.5)
    still = hydrostatic(case, c0=20.0, surface=0.016)
    z = still.positions[is_fluid, 2]
    b = 1000.0 * 20.0**2 / 7.0
    expected = 1000.0 * (1 + 1000.0 * 9.81 * (0.016 - z) / b) ** (1 / 7)
    np.testing.assert_allclose(still.density[is_fluid], expected, rtol=1e-14)
    np.testing.assert_array_equal(still.density[~is_fluid], 1000.0)
    np.testing.assert_array_equal(still.masses, case.masses)
    with pytest.raises(InputError, match="no body named 'water'"):
        hydrostatic(case, c0=20.0, surface=0.016, body="water")


def test_lammps_sees_one_atom_type_per_body(tmp_path):
    from conftest import optional

    optional("lammps")
    from ase_sph.io.lammps import run_lammps

    *_, case = _tank_case()
    # A data file has no room for normals: LAMMPS's boundary conditions find their own.
    case = case.without_columns("normal")
    target = tmp_path / "dambreak.lmp"
    case.write(target)
    result = run_lammps(target)
    assert result.n == len(case)
    counts = np.bincount(result.types)[1:]
    np.testing.assert_array_equal(counts, [row["count"] for row in case.body_table()])
    back = ase_sph.read(target)
    np.testing.assert_array_equal(back.columns["type"], case.columns["type"])
    assert [b.name for b in back.provenance.bodies] == ["fluid", "wall"]


@pytest.mark.parametrize("name", ["extxyz", "sph-csv", "sph-h5part", "sph-vtu"])
def test_every_format_carries_types_and_names(tmp_path, name):
    from conftest import optional

    if name in ("sph-h5part", "sph-vtu"):
        optional({"sph-h5part": "h5py", "sph-vtu": "meshio"}[name])
    *_, case = _tank_case()
    extension = {"extxyz": "extxyz", "sph-csv": "csv", "sph-h5part": "h5part", "sph-vtu": "vtu"}
    target = tmp_path / f"case.{extension[name]}"
    case.write(target)
    back = ase_sph.read(target)
    np.testing.assert_array_equal(back.columns["type"], case.columns["type"])
    np.testing.assert_array_equal(back.columns["normal"], case.columns["normal"])
    assert [(b.name, b.type) for b in back.provenance.bodies] == [("fluid", 0), ("wall", 1)]


EXAMPLES = __import__("pathlib").Path(__file__).parent.parent / "examples"


@pytest.mark.parametrize("name", ["dambreak", "pipe"])
def test_example_cases_make_interlocked_bodies(name):
    from ase_sph.case import load_case

    ps = load_case(EXAMPLES / f"{name}.toml").fill()
    table = ps.body_table()
    assert [row["name"] for row in table] == ["fluid", "wall"]
    fluid = ps.positions[ps.columns["type"] == 0]
    wall = ps.positions[ps.columns["type"] == 1]
    assert math.isclose(cKDTree(wall).query(fluid)[0].min(), ps.spacing, rel_tol=1e-9)
    assert table[0]["mass_rule"] == "consistent" and table[1]["mass_rule"] == "nominal"


def test_cli_case_writes_one_type_per_body(tmp_path, capsys):
    from ase_sph.cli import main

    target = tmp_path / "dambreak.lmp"
    code = main(["case", str(EXAMPLES / "dambreak.toml"), "-o", str(target),
                 "--drop", "normal", "pressure"])
    out = capsys.readouterr().out
    assert code == 0 and "fluid, 0" in out and "wall, 1" in out
    assert "2 atom types" in target.read_text()
    # Without --drop the columns a data file cannot hold are named, and nothing is written.
    again = tmp_path / "again.lmp"
    assert main(["case", str(EXAMPLES / "dambreak.toml"), "-o", str(again)]) == 2
    assert "cannot hold the columns ['pressure', 'normal']" in capsys.readouterr().err
    assert not again.exists()


@pytest.mark.parametrize("body, match", [
    ('[bodies.fluid]\ndensity = 1000\n', "exactly one of box, sphere, cylinder, walls"),
    ('[bodies.fluid]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]\n', r"needs \['density'\]"),
    ('[bodies.fluid]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]\ndensity = 1\nopen_sides = ["+z"]\n',
     "go with walls only"),
    ('[bodies.wall]\nwalls = { box = [0, 0, 0, 0.01, 0.01, 0.01] }\ndensity = 1\nopen_sides = ["up"]\n',
     r"\[bodies.wall\]: open_sides \['up'\]"),
    ('[bodies.fluid]\nbox = [0, 0, 0, 0.01, 0.01, -0.01]\ndensity = 1\n', r"\[bodies.fluid\] box"),
    ('[bodies.fluid]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]\ndensity = 1\nhydrostatic = { c0 = 1 }\n',
     r"hydrostatic needs \['surface'\]"),
])
def test_bad_bodies_are_named(tmp_path, body, match):
    from ase_sph.case import load_case
    from ase_sph.errors import CaseError

    path = tmp_path / "case.toml"
    path.write_text('[net]\nlattice = "fcc"\nspacing = 0.002\n' + body)
    with pytest.raises(CaseError, match=match):
        load_case(path).fill()
