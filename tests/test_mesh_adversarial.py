"""Adversarial meshes: far from the origin, crossing themselves, lattices just outside faces.

From an audit of the exact-sign row crossings (each case built to break
them), checked against brute force (every lattice point of a generous
range, kept where the mesh's signed distance is within the rule) or
against the fill's own candidate-by-candidate path:

- a capsule moved 1e5 and 1e6 from the origin keeps its volume and its
  faces' orientation, and fills as brute force does;
- two overlapping boxes in one mesh (edge-manifold, so "watertight"): the
  winding number 2 of the overlap leaves its rows to the samples, and the
  fill keeps only points the rule keeps;
- lattice planes k * eps outside a cube's faces, edges and corners;
- a hollow sphere, two spheres and an annulus at 1e-6 and 1e3, on turned
  and (111)-oriented nets.
"""
from __future__ import annotations

import numpy as np
import pytest

from conftest import optional

trimesh = optional("trimesh")
optional("igl")

import ase_sph  # noqa: E402
from brute import kept_lattice_points, rotated_net  # noqa: E402
from ase_sph.domains import Mesh  # noqa: E402
from ase_sph.generate.plan import plan_fill  # noqa: E402
from ase_sph.generate.points import LatticePoints  # noqa: E402

pytestmark = pytest.mark.usefixtures("small_mesh_grid")


def _keys(ps):
    k = np.column_stack([np.asarray(ps.columns["cell_index"], dtype=np.int64),
                         np.asarray(ps.columns["site"], dtype=np.int64)])
    return k[np.lexsort(k.T[::-1])]


def _brute(mesh, atoms, origin):
    plan = plan_fill(mesh, atoms, origin=origin)
    k = kept_lattice_points(mesh, atoms, plan.setup.origin, plan.setup.eps)[0]
    return plan, k[np.lexsort(k.T[::-1])]


# --- far from the coordinate origin ---------------------------------------------------------

@pytest.mark.parametrize("shift", [1e5, 1e6])
def test_volume_and_orientation_far_from_the_origin(shift):
    """Summed about (0, 0, 0), the triple products cancel to noise at 1e6 (and may turn the
    faces inside out); they are summed about the mesh's centre."""
    tm = trimesh.creation.capsule(height=1.0, radius=0.5)
    m = Mesh(np.asarray(tm.vertices) + [shift, shift, -shift], tm.faces)
    assert m.volume == pytest.approx(tm.volume, rel=1e-9)
    assert np.array_equal(m.faces, np.asarray(tm.faces))  # not turned


def test_fill_far_from_the_origin_is_brute_force():
    tm = trimesh.creation.capsule(height=1.0, radius=0.5)
    m = Mesh(np.asarray(tm.vertices) + [1e6, 1e6, -1e6], tm.faces)
    atoms = ase_sph.net("cubic", spacing=2.0 / 12)
    origin = m.bounds[0].tolist()
    plan, ref = _brute(m, atoms, origin)
    assert np.array_equal(_keys(ase_sph.fill(m, atoms, density=1.0, origin=origin)), ref)


# --- a surface that crosses itself -----------------------------------------------------------

def _overlapping_boxes():
    box = trimesh.creation.box
    return trimesh.util.concatenate([box(extents=(1, 1, 1)),
                                     box(extents=(1, 1, 1)).apply_translation([0.5, 0.25, 0.125])])


@pytest.mark.parametrize("net", ["fcc", "cubic"])
def test_self_intersecting_mesh_fill_is_its_row_path(net):
    """Two overlapping boxes in one mesh: the crossings give winding number 2 in the
    overlap, where the pseudonormals of signed_distance may say 'outside'; such rows are
    sampled, so that the fill is its candidate-by-candidate path."""
    tm = _overlapping_boxes()
    m = Mesh(tm.vertices, tm.faces)
    atoms = ase_sph.net(net, spacing=0.125)
    origin = [0.5, 0.5, 0.5]
    plan = plan_fill(m, atoms, origin=origin)
    ps = ase_sph.fill(m, atoms, density=1.0, origin=origin)
    tested = LatticePoints.join(list(plan.path.tested_pieces()))
    assert len(ps) == len(tested.site)
    assert (m.signed_distance(np.asarray(ps.positions)) <= plan.setup.eps).all()


# --- lattices on and just outside the boundary, meshes tiny and huge ------------------------

@pytest.fixture(scope="module")
def cube():
    """The cube of side 2 about the origin: a Mesh is frozen, one serves every test."""
    b = trimesh.creation.box(extents=(2, 2, 2))
    return Mesh(b.vertices, b.faces)


@pytest.mark.parametrize("k", [0.0, 0.5, 0.999, 1.0, 1.001, 2.0, 2.001])
@pytest.mark.parametrize("net", ["cubic", "fcc"])
def test_box_with_lattice_just_outside_its_faces(cube, k, net):
    """Lattice planes k * eps outside the faces, edges and corners of a cube (eps = the rule)."""
    m = cube
    sp = 0.25
    origin = (np.array([-1.0, -1.0, -1.0]) - k * 1e-6 * sp).tolist()
    atoms = ase_sph.net(net, spacing=sp)
    plan, ref = _brute(m, atoms, origin)
    assert np.array_equal(_keys(ase_sph.fill(m, atoms, density=1.0, origin=origin)), ref)


@pytest.mark.parametrize("scale", [1e-6, 1e3])
@pytest.mark.parametrize("name", ["hollow", "two", "annulus"])
def test_scaled_meshes_are_brute_force(scale, name):
    if name == "hollow":
        outer = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
        inner = trimesh.creation.icosphere(subdivisions=3, radius=0.6)
        inner.invert()
        tm = trimesh.util.concatenate([outer, inner])
    elif name == "two":
        s = trimesh.creation.icosphere(subdivisions=2)
        tm = trimesh.util.concatenate([s, s.copy().apply_translation([2.5, 0.3, 0.1])])
    else:
        tm = trimesh.creation.annulus(r_min=0.4, r_max=1.0, height=0.6)
    m = Mesh(np.asarray(tm.vertices) * scale, tm.faces)
    size = float(np.max(m.bounds[1] - m.bounds[0]))
    for atoms in (rotated_net("fcc", size / 12),
                  ase_sph.orient(ase_sph.net("fcc", spacing=size / 12), z=(1, 1, 1))):
        plan, ref = _brute(m, atoms, None)
        assert np.array_equal(_keys(ase_sph.fill(m, atoms, density=1.0)), ref)
