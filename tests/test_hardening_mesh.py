"""Issue 24, second hardening round: mesh domains that were silently wrong.

Each test reproduces a case of the audit and checks it against a value
derived without the mesh code: the volume of a union of boxes by
arithmetic, lattice points kept by an analytic test of the boxes, the fill
of the same cube built without the fault.

- a surface that crosses itself, or shells nested alike (cause 1): the
  volume is that of the region of winding number >= 1/2, exactly;
- a face turned against its neighbours (cause 7): the orientation is
  repaired, and the fill is the good cube's;
- NaN or infinite vertices, in an array or a file: refused, naming how many;
- a unit cube at extreme scales: kept whole (the merge tolerance is relative).
"""

from __future__ import annotations

import numpy as np
import pytest

from conftest import optional

trimesh = optional("trimesh")
optional("igl")

import ase_sph  # noqa: E402
from ase_sph.cli import main  # noqa: E402
from ase_sph.domains import Mesh  # noqa: E402
from ase_sph.errors import DomainError, InputError  # noqa: E402

# The grid is not the subject here (see conftest.small_mesh_grid).
pytestmark = pytest.mark.usefixtures("small_mesh_grid")


def _box(lo, hi, inward=False):
    """Vertices and faces of the box [lo, hi], faces outward (or inward)."""
    box = trimesh.creation.box(bounds=[lo, hi])
    faces = np.asarray(box.faces)
    return np.asarray(box.vertices, dtype=float), faces[:, ::-1] if inward else faces


def _joined(*parts):
    """One mesh of several (vertices, faces): the faces renumbered, nothing merged."""
    offsets = np.cumsum([0] + [len(v) for v, _ in parts])
    return (np.vstack([v for v, _ in parts]),
            np.vstack([f + o for (_, f), o in zip(parts, offsets)]))


def _keys(ps):
    k = np.column_stack([np.asarray(ps.columns["cell_index"], dtype=np.int64),
                         np.asarray(ps.columns["site"], dtype=np.int64)])
    return k[np.lexsort(k.T[::-1])]


def _cli_one_line(capsys, argv):
    """Run the command line; its exit code and its stderr's lines."""
    code = main(argv)
    return code, capsys.readouterr().err.strip().splitlines()


# --- NaN and infinite vertices -----------------------------------------------------------


def test_non_finite_vertices_of_an_array_are_refused_counted():
    v, f = _box([0, 0, 0], [1, 1, 1])
    v[[1, 4, 6], [0, 2, 1]] = [np.nan, np.inf, -np.inf]
    with pytest.raises(DomainError, match="3 of 8 vertices are NaN or infinite"):
        Mesh(v, f)


def _cube_file_with_bad_vertices(path):
    """A unit cube's 12 triangles, unshared vertices, two triangles with a NaN or inf vertex."""
    v, f = _box([0, 0, 0], [1, 1, 1])
    soup = v[f].reshape(-1, 3)
    soup[0, 0] = np.nan  # triangle 0
    soup[7, 1] = np.inf  # triangle 2
    with np.errstate(invalid="ignore"):  # trimesh's normals of the bad triangles
        trimesh.Trimesh(soup, np.arange(len(soup)).reshape(-1, 3), process=False).export(path)


@pytest.mark.parametrize("ext", ["stl", "obj", "ply"])
def test_non_finite_vertices_of_a_file_are_refused_not_dropped(tmp_path, ext):
    """trimesh's processing dropped the two triangles without a word; a cube missing two
    triangles has holes the winding number then bridged."""
    path = tmp_path / f"bad.{ext}"
    _cube_file_with_bad_vertices(path)
    with pytest.raises(InputError, match="2 of its 12 triangles have NaN or infinite"):
        Mesh.from_file(path)


def test_cli_refuses_a_mesh_file_with_non_finite_vertices(tmp_path, capsys):
    path = tmp_path / "bad.stl"
    _cube_file_with_bad_vertices(path)
    code, lines = _cli_one_line(capsys, ["fill", "--spacing", "0.25", "--density", "1",
                                         "--mesh", str(path), "-o", str(tmp_path / "x.csv")])
    assert code == 2 and len(lines) == 1 and "NaN or infinite" in lines[0]
    assert not (tmp_path / "x.csv").exists()


# --- extreme scales --------------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1e-12, 1e-9, 1e-6, 1e6, 1e12])
def test_a_scaled_cube_loads_and_fills_as_the_unit_cube(scale, recwarn):
    """trimesh's merge and degeneracy tolerance was 1e-8 absolute: below it every face went
    ('needs at least 4 non-degenerate faces, got 0'); far above it the rounding overflowed."""
    v, f = _box([0, 0, 0], [1, 1, 1])
    unit = Mesh(v, f)
    scaled = Mesh(v * scale, f)
    # At 1e12 the merge's rounding to 1e-8 overflowed int64 (a RuntimeWarning).
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
    assert len(scaled.faces) == 12 and scaled.watertight
    assert np.array_equal(np.unique(scaled.vertices, axis=0), np.unique(v * scale, axis=0))
    assert scaled.volume == pytest.approx(scale**3, rel=1e-12)
    origin = [0.0625, 0.0625, 0.0625]
    one = ase_sph.fill(unit, ase_sph.net("fcc", spacing=0.125), density=1.0, origin=origin)
    many = ase_sph.fill(scaled, ase_sph.net("fcc", spacing=0.125 * scale), density=1.0,
                        origin=[scale * x for x in origin])
    assert np.array_equal(_keys(one), _keys(many))


# --- cause 7: a face turned against its neighbours --------------------------------------------


@pytest.mark.parametrize("turned", [[3], [0, 7], list(range(1, 12, 2))])
def test_faces_turned_against_their_neighbours_are_repaired(turned):
    """A unit cube with one turned triangle filled 1,279 of 1,372 particles, and its volume
    was a Monte Carlo 0.935: only its notes said why. Turned back, it fills as the good cube."""
    v, f = _box([0, 0, 0], [1, 1, 1])
    bad = f.copy()
    bad[turned] = bad[turned, ::-1]
    good_mesh, mended = Mesh(v, f), Mesh(v, bad)
    assert mended.watertight and mended.volume_rel_error == 0.0
    assert mended.volume == pytest.approx(1.0, rel=1e-14)
    assert any(f"{len(turned)} faces turned" in note for note in mended.notes)
    net = ase_sph.net("fcc", spacing=0.125)
    good = ase_sph.fill(good_mesh, net, density=1.0)
    fixed = ase_sph.fill(mended, net, density=1.0)
    assert np.array_equal(_keys(good), _keys(fixed))


def test_a_cavity_facing_inward_stays_a_cavity():
    """The repair turns each patch to agree with most of its area: a shell given facing
    inward (a cavity) is not turned outward, whatever one of its faces says."""
    outer = _box([0, 0, 0], [1, 1, 1])
    v, f = _box([0.25, 0.25, 0.25], [0.75, 0.75, 0.75], inward=True)
    f = f.copy()
    f[5] = f[5, ::-1]
    mesh = Mesh(*_joined(outer, (v, f)))
    assert mesh.volume == pytest.approx(1.0 - 0.125, rel=1e-14)
    assert mesh.volume_rel_error == 0.0


def _moebius(n=24, width=0.3):
    """A Moebius strip of n quads (2n triangles): edge-manifold, one-sided."""
    phi = 2 * np.pi * np.arange(n) / n
    centre = np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n)])
    across = np.column_stack([np.cos(phi / 2) * np.cos(phi), np.cos(phi / 2) * np.sin(phi),
                              np.sin(phi / 2)])
    v = np.vstack([centre - width * across, centre + width * across])  # a_i = i, b_i = n + i
    i = np.arange(n)
    a, b = i, n + i
    a1, b1 = (i + 1) % n, n + (i + 1) % n
    # The last quad joins the strip to its start with the half-twist: a meets b.
    a1[-1], b1[-1] = n, 0
    faces = np.vstack([np.column_stack([a, b, a1]), np.column_stack([b, b1, a1])])
    return v, faces


def test_a_one_sided_surface_is_refused_naming_faces():
    v, f = _moebius()
    with pytest.raises(DomainError, match=r"cannot be oriented consistently.*at faces \["):
        Mesh(v, f)


# --- cause 1: a surface that crosses itself, shells nested alike ---------------------------


def _in_boxes(points, boxes, margin):
    """Points at least ``margin`` inside one of the boxes (lo, hi), and those at least
    ``margin`` outside all of them: the two sets the union test must get right."""
    inside = np.zeros(len(points), dtype=bool)
    near = np.zeros(len(points), dtype=bool)
    for lo, hi in boxes:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        inside |= ((points > lo + margin) & (points < hi - margin)).all(axis=1)
        near |= ((points > lo - margin) & (points < hi + margin)).all(axis=1)
    return inside, ~near


TWO_BOXES = [([0, 0, 0], [1, 1, 1]), ([0.5, 0, 0], [1.5, 1, 1])]


def test_two_overlapping_cubes_have_the_volume_of_their_union():
    """Two overlapping unit cubes as one mesh reported 2.0 with volume_rel_error 0; the region
    of winding number >= 1/2 is [0, 1.5] x [0, 1] x [0, 1], 1.5 (masses were 33 % high)."""
    mesh = Mesh(*_joined(*(_box(lo, hi) for lo, hi in TWO_BOXES)))
    assert mesh.volume == pytest.approx(1.5, rel=1e-14)
    assert mesh.volume_rel_error == 0.0 and mesh.watertight
    assert any("crosses itself" in note for note in mesh.notes)
    # A cubic net of spacing 0.1 with its points at 0.05 + 0.1 k: 15 x 10 x 10 in the union.
    ps = ase_sph.fill(mesh, ase_sph.net("cubic", spacing=0.1), density=2.0,
                      origin=[0.05, 0.05, 0.05])
    k = np.rint((np.asarray(ps.positions) - 0.05) / 0.1).astype(int)
    expected = np.stack(np.meshgrid(np.arange(15), np.arange(10), np.arange(10),
                                    indexing="ij"), axis=-1).reshape(-1, 3)
    assert np.array_equal(np.unique(k, axis=0), expected) and len(ps) == 1500
    assert ps.consistent_mass * len(ps) == pytest.approx(2.0 * 1.5, rel=1e-14)
    assert float(np.sum(ps.masses)) == pytest.approx(2.0 * 1.5, rel=1e-12)


def test_points_near_a_face_inside_the_other_cube_are_inside():
    """Near a face that lies inside the other cube the pseudonormal's sign said 'outside'."""
    mesh = Mesh(*_joined(*(_box(lo, hi) for lo, hi in TWO_BOXES)))
    rng = np.random.default_rng(7)
    points = rng.uniform([-0.1, -0.1, -0.1], [1.6, 1.1, 1.1], size=(20_000, 3))
    # Crowd the faces that the other cube holds: x = 0.5 and x = 1.
    points[:5000, 0] = rng.choice([0.5, 1.0], 5000) + rng.uniform(-0.02, 0.02, 5000)
    inside, outside = _in_boxes(points, TWO_BOXES, 1e-9)
    got = mesh.contains(points)
    assert got[inside].all() and not got[outside].any()
    d = mesh.signed_distance(points)
    assert (d[inside] < 0).all() and (d[outside] > 0).all()


def test_turned_overlapping_boxes_have_the_volume_of_their_union():
    """A unit square and the same square turned 45 degrees about its centre overlap in a
    regular octagon of area 2 (sqrt 2 - 1): as prisms of height 1 the union is 4 - 2 sqrt 2."""
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = a.copy()
    b.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 4, [0, 0, 1]))
    mesh = Mesh(*_joined((a.vertices, a.faces), (b.vertices, b.faces)))
    assert mesh.volume == pytest.approx(4.0 - 2.0 * np.sqrt(2.0), rel=1e-12)
    assert mesh.volume_rel_error == 0.0


def test_nested_outward_shells_have_the_volume_of_the_outer():
    """A unit cube holding a cube of side 1/2, both facing outward, reported 1.125: inside the
    inner the winding number is 2, and the region of winding number >= 1/2 is the outer cube."""
    outer = _box([0, 0, 0], [1, 1, 1])
    mesh = Mesh(*_joined(outer, _box([0.25, 0.25, 0.25], [0.75, 0.75, 0.75])))
    assert mesh.volume == pytest.approx(1.0, rel=1e-14)
    assert mesh.volume_rel_error == 0.0
    assert any("nest" in note for note in mesh.notes)
    net = ase_sph.net("fcc", spacing=0.125)
    origin = [0.03, 0.05, 0.07]
    alone = ase_sph.fill(Mesh(*outer), net, density=1.0, origin=origin)
    nested = ase_sph.fill(mesh, net, density=1.0, origin=origin)
    assert np.array_equal(_keys(alone), _keys(nested))
    assert nested.consistent_mass == alone.consistent_mass


@pytest.mark.parametrize("name", ["cavity", "two apart", "icosphere"])
def test_simple_meshes_keep_their_exact_volume_and_faces(name):
    """Where the winding number is 0 or 1 everywhere the divergence theorem's volume is the
    region's: kept, with error 0, the faces as given."""
    if name == "cavity":
        v, f = _joined(_box([0, 0, 0], [1, 1, 1]),
                       _box([0.25, 0.25, 0.25], [0.75, 0.75, 0.75], inward=True))
        expected = 1.0 - 0.125
    elif name == "two apart":
        v, f = _joined(_box([0, 0, 0], [1, 1, 1]), _box([2, 0, 0], [2.5, 0.5, 0.5]))
        expected = 1.125
    else:
        sphere = trimesh.creation.icosphere(subdivisions=3)
        v, f = np.asarray(sphere.vertices), np.asarray(sphere.faces)
        # The volume of the icosphere's triangles, by the tetrahedra from its centre.
        expected = float(np.abs(np.einsum("ij,ij->i", v[f[:, 0]],
                                          np.cross(v[f[:, 1]], v[f[:, 2]]))).sum() / 6.0)
    mesh = Mesh(v, f)
    assert mesh.volume == pytest.approx(expected, rel=1e-13)
    assert mesh.volume_rel_error == 0.0 and mesh.notes == ()
    assert len(mesh.faces) == len(f)


# --- the command line ------------------------------------------------------------------------


def test_cli_fills_overlapping_cubes_with_the_union_s_mass(tmp_path, capsys):
    path = tmp_path / "two.stl"
    trimesh.Trimesh(*_joined(*(_box(lo, hi) for lo, hi in TWO_BOXES)), process=False).export(path)
    code = main(["fill", "--spacing", "0.1", "--density", "2", "--mesh", str(path),
                 "-o", str(tmp_path / "x.csv")])
    out = capsys.readouterr().out
    assert code == 0
    # The mass is density times the union's volume, 2 * 1.5.
    total = [line for line in out.splitlines() if line.startswith("mass used")]
    assert total and total[0].split("total")[1].split() == ["3"]


def test_cli_refuses_a_one_sided_mesh_in_one_line(tmp_path, capsys):
    path = tmp_path / "moebius.obj"
    trimesh.Trimesh(*_moebius(), process=False).export(path)
    code, lines = _cli_one_line(capsys, ["fill", "--spacing", "0.1", "--density", "1",
                                         "--mesh", str(path), "-o", str(tmp_path / "x.csv")])
    assert code == 2 and len(lines) == 1 and "cannot be oriented consistently" in lines[0]
    assert not (tmp_path / "x.csv").exists()
