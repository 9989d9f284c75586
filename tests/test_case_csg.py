"""CSG domains, meshes and turned nets in case files, and the example that uses them."""

import itertools
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from ase_sph import fill, net
from ase_sph.case import CaseError, load_case
from ase_sph.cli import main
from ase_sph.domains import Box, Cylinder, Difference, Sphere, Union, describe, from_spec
from ase_sph.generate.origin import default_origin
from ase_sph.lattice.orientation import orient
from ase_sph.particles import ParticleSet

# Meshes here are not about the grid (see conftest.small_mesh_grid).
pytestmark = pytest.mark.usefixtures("small_mesh_grid")

ROOT = Path(__file__).parent.parent
EXAMPLE = ROOT / "examples" / "plate.toml"
DATA = Path(__file__).parent / "data"

# The example's figures, written out again here (lengths in m).
SPACING, DENSITY = 0.001, 7850.0
PLATE_HI = np.array([0.03, 0.02, 0.01])
BORES = [(np.array([0.007, 0.01]), 0.004), (np.array([0.023, 0.01]), 0.004)]
BOSS_AXIS, BOSS_R, BOSS_Z = np.array([0.015, 0.01]), 0.005, (0.01, 0.02)


def plate_volume() -> float:
    """The example's exact volume: the plate less two bores through it, and the boss."""
    bores = sum(math.pi * r**2 * PLATE_HI[2] for _, r in BORES)
    return float(np.prod(PLATE_HI)) - bores + math.pi * BOSS_R**2 * (BOSS_Z[1] - BOSS_Z[0])


def plate_by_hand():
    plate = Box([0, 0, 0], PLATE_HI)
    bores = [Cylinder([*c, 0.005], [0, 0, 1], r, 0.01) for c, r in BORES]
    boss = Cylinder([*BOSS_AXIS, 0.015], [0, 0, 1], BOSS_R, 0.01)
    return Union(Difference(plate, *bores), boss)


def in_plate(points: np.ndarray, pad: float) -> np.ndarray:
    """Membership in the example's domain, grown (pad > 0) or shrunk (pad < 0) by |pad|."""
    x, z = points[:, :2], points[:, 2]
    plate = np.all((points >= -pad) & (points <= PLATE_HI + pad), axis=1)
    for centre, radius in BORES:
        # A bore takes the points strictly inside it; a pad grows the difference.
        inside = (np.linalg.norm(x - centre, axis=1) < radius - pad) & (z > pad) & (z < 0.01 - pad)
        plate &= ~inside
    boss = (np.linalg.norm(x - BOSS_AXIS, axis=1) <= BOSS_R + pad) & \
        (z >= BOSS_Z[0] - pad) & (z <= BOSS_Z[1] + pad)
    return plate | boss


def turned_fcc_points(anchor: np.ndarray, reach: int) -> np.ndarray:
    """fcc lattice points through ``anchor``, [111] along z and [1-10] along x.

    Built from the Miller directions alone (a cubic cell's directions are its
    Cartesian ones), not from ase_sph.lattice.orientation.
    """
    z = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    x = np.array([1.0, -1.0, 0.0]) / math.sqrt(2.0)
    rotation = np.stack([x, np.cross(z, x), z])
    a = math.sqrt(2.0) * SPACING
    basis = a * np.array([[0, 0, 0], [0, 0.5, 0.5], [0.5, 0, 0.5], [0.5, 0.5, 0]])
    cells = a * np.array(list(itertools.product(range(-reach, reach + 1), repeat=3)), dtype=float)
    points = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    return anchor + points @ rotation.T


def test_the_example_runs_and_its_count_is_the_lattice_points_inside(tmp_path, capsys):
    target = tmp_path / "plate.extxyz"
    assert main(["case", str(EXAMPLE), "-o", str(target), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)["summary"]
    ps = ParticleSet.read(target)
    assert summary["n"] == len(ps) > 5000
    # Every lattice point of the turned net inside the domain, and no other:
    # counted by brute force through one particle of the set.
    reach = math.ceil(np.linalg.norm(PLATE_HI + [0, 0, 0.01]) / (math.sqrt(2) * SPACING)) + 1
    points = turned_fcc_points(ps.positions[0], reach)
    eps = 1e-9 * SPACING
    surely_in = points[in_plate(points, -eps)]
    maybe_in = points[in_plate(points, +eps)]
    assert len(surely_in) <= len(ps) <= len(maybe_in)
    assert in_plate(ps.positions, eps).all()
    # The set is exactly the lattice points (no particle off the lattice).
    from scipy.spatial import cKDTree

    assert cKDTree(maybe_in).query(ps.positions)[0].max() < eps
    assert cKDTree(ps.positions).query(surely_in)[0].max() < eps


def test_the_example_conserves_the_exact_mass(tmp_path):
    ps = load_case(EXAMPLE).fill()
    volume = plate_volume()
    assert math.isclose(ps.domain_volume, volume, rel_tol=1e-12)
    # n m = rho V with V exact: the consistent mass.
    assert math.isclose(len(ps) * float(ps.masses[0]), DENSITY * volume, rel_tol=1e-12)
    assert math.isclose(ps.total_mass, DENSITY * volume, rel_tol=1e-12)
    assert np.all(ps.masses == ps.masses[0])


def test_the_example_equals_the_same_fill_through_the_python_api():
    case = load_case(EXAMPLE)
    by_case = case.fill()
    turned = orient(net("fcc", spacing=SPACING), z=(1, 1, 1), x=(1, -1, 0))
    by_hand = fill(plate_by_hand(), turned, density=DENSITY, h_factor=1.0)
    assert len(by_case) == len(by_hand)
    np.testing.assert_allclose(np.sort(by_case.positions, axis=0),
                               np.sort(by_hand.positions, axis=0), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(by_case.masses, by_hand.masses)
    # The net is turned: its [111] direction lies along z.
    cell = case.net().cell[:]
    np.testing.assert_allclose(cell.sum(axis=0) / np.linalg.norm(cell.sum(axis=0)), [0, 0, 1],
                               atol=1e-12)
    np.testing.assert_allclose((cell[0] - cell[1]) / np.linalg.norm(cell[0] - cell[1]), [1, 0, 0],
                               atol=1e-12)


def test_the_case_domain_describes_itself_as_the_spec_machinery_reads_it():
    domain = load_case(EXAMPLE).domain()
    again = from_spec(describe(domain))
    turned = orient(net("fcc", spacing=SPACING), z=(1, 1, 1))
    assert len(fill(domain, turned, density=1.0)) == len(fill(again, turned, density=1.0))
    assert describe(again) == describe(domain)


def write(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


HEAD = '[net]\nlattice = "fcc"\nspacing = 0.001\n{net}\n[material]\ndensity = 1000\n'


def test_named_fields_and_flat_lists_are_the_same_domains(tmp_path):
    forms = {
        "box = [0, 0, 0, 0.006, 0.005, 0.004]": "box = { lo = [0, 0, 0], hi = [0.006, 0.005, 0.004] }",
        "sphere = [0, 0, 0, 0.004]": "sphere = { center = [0, 0, 0], radius = 0.004 }",
        "cylinder = [0, 0, 0, 1, 1, 0, 0.002, 0.008]":
            "cylinder = { center = [0, 0, 0], axis = [1, 1, 0], radius = 0.002, length = 0.008 }",
    }
    for flat, table in forms.items():
        a = load_case(write(tmp_path, HEAD.format(net="") + f"[domain]\n{flat}\n")).fill()
        b = load_case(write(tmp_path, HEAD.format(net="") + f"[domain]\n{table}\n")).fill()
        assert len(a) == len(b) > 0
        np.testing.assert_array_equal(a.positions, b.positions)


def test_nested_combinations_in_every_kind(tmp_path):
    text = HEAD.format(net="") + """
[domain.intersection]
domains = [
  { union = { domains = [
    { box = { lo = [0, 0, 0], hi = [0.01, 0.01, 0.01] } },
    { sphere = { center = [0.01, 0.01, 0.01], radius = 0.004 } },
  ] } },
  { difference = { domains = [
    { box = { lo = [-0.01, -0.01, -0.01], hi = [0.02, 0.02, 0.02] } },
    { cylinder = { center = [0.005, 0.005, 0.005], axis = [0, 0, 1], radius = 0.002, length = 0.03 } },
  ] } },
]
"""
    ps = load_case(write(tmp_path, text)).fill()
    a, b = Box([0, 0, 0], [0.01] * 3), Sphere([0.01] * 3, 0.004)
    c = Difference(Box([-0.01] * 3, [0.02] * 3), Cylinder([0.005] * 3, [0, 0, 1], 0.002, 0.03))
    from ase_sph.domains import Intersection

    by_hand = fill(Intersection(Union(a, b), c), net("fcc", spacing=0.001), density=1000.0)
    assert len(ps) == len(by_hand) > 0
    np.testing.assert_array_equal(ps.positions, by_hand.positions)
    # No point in the bore, some in the sphere beyond the box.
    r = np.linalg.norm(ps.positions[:, :2] - 0.005, axis=1)
    assert (r >= 0.002 - 1e-12).all() and (ps.positions > 0.0105).all(axis=1).any()


def test_a_mesh_path_is_relative_to_the_case_file_and_scaled(tmp_path, monkeypatch):
    from conftest import optional

    optional("trimesh")
    from ase_sph.domains import Mesh

    (tmp_path / "parts").mkdir()
    shutil.copy(DATA / "angle_block.STL", tmp_path / "parts" / "block.stl")
    # A ball beside the block (file units: about 1.3 x 1 x 1.35, x within +-0.67).
    ball = Sphere([0.0012, 0.0005, -0.0007], 0.0003)
    path = write(tmp_path, HEAD.format(net="").replace("0.001", "0.0001") +
                 '[domain.union]\ndomains = [\n'
                 '  { mesh = { path = "parts/block.stl", unit_scale = 0.001 } },\n'
                 '  { sphere = { center = [0.0012, 0.0005, -0.0007], radius = 0.0003 } },\n]\n')
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    ps = load_case(path).fill()
    mesh = Mesh.from_file(tmp_path / "parts" / "block.stl", unit_scale=0.001)
    by_hand = fill(Union(mesh, ball), net("fcc", spacing=0.0001), density=1000.0)
    assert len(ps) == len(by_hand) > 1000
    np.testing.assert_array_equal(ps.positions, by_hand.positions)
    # In metres: the file's 1.1455 volume units are mm^3, the ball beside it adds its own.
    assert math.isclose(ps.domain_volume, 1.1455e-9 + 4 / 3 * math.pi * 0.0003**3, rel_tol=1e-4)
    assert math.isclose(ps.total_mass, 1000.0 * ps.domain_volume, rel_tol=1e-12)


def test_bodies_take_combinations_and_the_turned_net(tmp_path):
    text = """
[net]
lattice = "fcc"
spacing = 0.001
orient = { z = [1, 1, 1] }

[bodies.fluid]
difference = { domains = [{ box = [0, 0, 0, 0.012, 0.01, 0.008] }, { sphere = { center = [0.006, 0.005, 0.004], radius = 0.002 } }] }
density = 1000

[bodies.wall]
walls = { box = { lo = [0, 0, 0], hi = [0.012, 0.01, 0.012] } }
open_sides = ["+z"]
density = 1000
"""
    ps = load_case(write(tmp_path, text)).fill()
    turned = orient(net("fcc", spacing=0.001), z=(1, 1, 1))
    tank = Box([0, 0, 0], [0.012, 0.01, 0.012])
    water = Difference(Box([0, 0, 0], [0.012, 0.01, 0.008]), Sphere([0.006, 0.005, 0.004], 0.002))
    by_hand = fill(water, turned, density=1000.0, origin=default_origin(tank, turned))
    fluid = ps.positions[ps.columns["type"] == 0]
    assert len(fluid) == len(by_hand) > 0
    np.testing.assert_allclose(np.sort(fluid, axis=0), np.sort(by_hand.positions, axis=0),
                               rtol=0, atol=1e-15)


BAD = [
    # (the [net] lines, the [domain] table, what the message must say)
    ("", "[domain.difference]\ndomains = [{ box = { lo = [0, 0, 0], hi = [1, 1, 1] } }, "
         "{ sphere = { centre = [0, 0, 0], radius = 1 } }]",
     r"unknown keys in \[domain\] difference.domains\[1\].sphere: \['centre'\]"),
    ("", "[domain.difference]\ndomains = [{ box = { lo = [0, 0, 0], hi = [1, 1, 1] } }, "
         "{ sphere = { center = [0, 0, 0], radius = -1 } }]",
     r"\[domain\] difference.domains\[1\].sphere: radius must be a positive .*-1"),
    ("", "[domain.union]\ndomains = [{ box = { lo = [0, 0, 0], hi = [1, 1, 1] } }, "
         "{ union = { domains = [{ box = { lo = [0, 0], hi = [1, 1, 1] } }] } }]",
     r"\[domain\] union.domains\[1\].union.domains\[0\].box: box lo must be 3 numbers, got \[0, 0\]"),
    ("", "[domain.difference]\ndomains = [{ box = { lo = [0, 0, 0], hi = [1, 1, 1] } }]",
     r"\[domain\] difference: a difference needs at least 2 domains"),
    ("", "[domain.union]\ndomains = [{ ball = { center = [0, 0, 0], radius = 1 } }]",
     r"\[domain\] union.domains\[0\] must be a table of one domain kind .*'ball'"),
    ("", "[domain.union]\ndomains = [{ box = [0, 0, 0, 1, 1, 1], sphere = [0, 0, 0, 1] }]",
     r"\[domain\] union.domains\[0\] must be a table of one domain kind"),
    ("", "[domain.union]\ndomains = { box = [0, 0, 0, 1, 1, 1] }",
     r"\[domain\] union.domains must be a list of domains"),
    ("", "[domain.union]\nparts = []", r"unknown keys in \[domain\] union: \['parts'\]"),
    ("", "[domain.intersection]\ndomains = [{ box = [0, 0, 0, 1, 1, 1] }, { box = [2, 2, 2, 3, 3, 3] }]",
     r"\[domain\] intersection: .* is empty"),
    ("", '[domain]\nmesh = { path = "none.stl" }', r"\[domain\] mesh: cannot read mesh file .*none.stl"),
    ("", '[domain]\nmesh = { path = "x.stl", unit_scale = 0 }',
     r"\[domain\] mesh.unit_scale must be a positive number, got 0"),
    ("", '[domain]\nmesh = { unit_scale = 1 }', r"\[domain\] mesh needs \['path'\]"),
    ("", "[domain]\ncylinder = [0, 0, 0, 1]",
     r"\[domain\] cylinder must be a list of 8 numbers or a table of center, axis, radius, length"),
    ("", "[domain]\nbox = [0, 0, 0, 1, 1, 1]\nunion = { domains = [{ sphere = [0, 0, 0, 1] }] }",
     r"\[domain\] needs exactly one of box, sphere, cylinder, rectangle, disc, polygon, mesh, union"),
    ("orient = { z = [1, 1, 1], x = [1, 0, 0] }", "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]",
     r"\[net\] orient: x=\[1.0, 0.0, 0.0\] must be perpendicular to z"),
    ("orient = { z = [0, 0, 0] }", "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]",
     r"\[net\] orient: z must be three finite numbers .* not all zero"),
    ("orient = { x = [1, 0, 0] }", "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]",
     r"\[net\] orient needs \['z'\]"),
    ("orient = { z = [1, 1, 1], y = [1, 0, 0] }", "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]",
     r"unknown keys in \[net\] orient: \['y'\]"),
    ("rotation = [[1, 0, 0], [0, 1, 0], [0, 0, -1]]", "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]",
     r"\[net\] rotation: rotation must be proper"),
    ("rotation = [[1, 0, 0], [0, 1, 0]]", "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]",
     r"\[net\] rotation must be a 3 x 3 matrix"),
    ("rotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\norient = { z = [1, 1, 1] }",
     "[domain]\nbox = [0, 0, 0, 0.01, 0.01, 0.01]", r"\[net\] takes orient .* or rotation .*, not both"),
]


@pytest.mark.parametrize("net_lines, domain, message", BAD, ids=[f"bad{k}" for k in range(len(BAD))])
def test_bad_domains_and_orientations_name_the_key(tmp_path, net_lines, domain, message):
    if "cannot read mesh file" in message:
        from conftest import optional

        optional("trimesh")  # a mesh file is read by trimesh
    path = write(tmp_path, HEAD.format(net=net_lines) + domain + "\n")
    with pytest.raises(CaseError, match=message) as info:
        load_case(path)
    assert isinstance(info.value, ValueError)
    assert str(path) in str(info.value)


def test_an_orientation_on_a_body_is_sent_to_the_net(tmp_path):
    text = ('[net]\nlattice = "fcc"\nspacing = 0.001\n[bodies.fluid]\n'
            'box = [0, 0, 0, 0.01, 0.01, 0.01]\ndensity = 1000\norient = { z = [1, 1, 1] }\n')
    with pytest.raises(CaseError, match=r"\[bodies.fluid\] orient belongs in \[net\]"):
        load_case(write(tmp_path, text))


@pytest.mark.parametrize("command", ["case", "fill"])
def test_cli_one_line_and_exit_2_for_a_bad_nested_domain(tmp_path, capsys, command):
    path = write(tmp_path, HEAD.format(net="") + BAD[2][1] + "\n")
    argv = ["case", str(path)] if command == "case" else ["fill", "--case", str(path)]
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1
    assert err.startswith("ase-sph: error: ") and "union.domains[1].union.domains[0].box" in err


def test_cli_fill_case_makes_the_csg_example(tmp_path, capsys):
    target = tmp_path / "plate.csv"
    assert main(["fill", "--case", str(EXAMPLE), "-o", str(target), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["summary"]["n"] == len(load_case(EXAMPLE).fill())
    assert math.isclose(out["summary"]["domain_volume"], plate_volume(), rel_tol=1e-12)


def test_cli_orient_x_turns_the_net_as_the_python_api(capsys):
    argv = ["fill", "--lattice", "fcc", "--spacing", "0.001", "--box", "0", "0", "0", "0.006",
            "0.005", "0.004", "--density", "1000", "--orient", "1", "1", "1", "--json"]
    counts = {}
    for x in (None, ("1", "-1", "0"), ("-1", "1", "0"), ("1", "1", "-2")):
        assert main(argv + ([] if x is None else ["--orient-x", *x])) == 0
        counts[x] = json.loads(capsys.readouterr().out)["summary"]["n"]
    box = Box([0, 0, 0], [0.006, 0.005, 0.004])
    for x, n in counts.items():
        turned = orient(net("fcc", spacing=0.001), z=(1, 1, 1),
                        x=None if x is None else tuple(int(v) for v in x))
        assert n == len(fill(box, turned, density=1000.0))
    assert main(argv[:-5] + ["--orient-x", "1", "-1", "0"]) == 2
    assert "--orient-x goes with --orient" in capsys.readouterr().err
    assert main(argv + ["--orient-x", "1", "0", "0"]) == 2
    assert "must be perpendicular" in capsys.readouterr().err
