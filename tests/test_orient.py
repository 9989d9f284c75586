"""orient() and periodic_box(): turned nets keep their crystal; boxes tile them exactly."""

import numpy as np
import pytest

import ase_sph
from ase_sph.domains import Box
from ase_sph.errors import InputError
from ase_sph.generate.periodic import periodic_box
from ase_sph.lattice.orientation import orient, orientation_matrix

H0 = 1.0


def _shell_rows(net):
    table = ase_sph.neighbour_shells(net)
    return str(table).splitlines()[1:]


@pytest.mark.parametrize("name, z", [("fcc", (1, 1, 1)), ("fcc", (1, 1, 0)), ("bcc", (1, 1, 1)),
                                     ("hcp", (0, 0, 1)), ("cubic", (1, 2, 3))])
def test_turned_net_keeps_shells_and_space_group(name, z):
    net = ase_sph.net(name, spacing=H0)
    turned = orient(net, z=z)
    assert _shell_rows(turned) == _shell_rows(net)
    assert ase_sph.symmetry(turned).number == ase_sph.symmetry(net).number
    np.testing.assert_allclose(ase_sph.volume_per_particle(turned),
                               ase_sph.volume_per_particle(net), rtol=1e-12)
    # z points along Cartesian z; the rotation is proper and recorded.
    cell = np.asarray(net.cell[:])
    direction = np.asarray(z, float) @ np.asarray(turned.cell[:])
    np.testing.assert_allclose(direction / np.linalg.norm(direction), [0, 0, 1], atol=1e-12)
    rotation = np.asarray(turned.info["ase_sph_rotation"])
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) > 0
    np.testing.assert_allclose(cell @ rotation.T, np.asarray(turned.cell[:]), atol=1e-12)


def test_fcc_111_layers_are_close_packed_planes_normal_to_z():
    net = orient(ase_sph.net("fcc", spacing=H0), z=(1, 1, 1))
    ps = ase_sph.fill(Box([0.0, 0.0, 0.0], [6.0, 6.0, 6.0]), net, density=1.0)
    z = np.unique(np.round(ps.positions[:, 2] / H0, 9))
    assert z.size > 5
    np.testing.assert_allclose(np.diff(z), np.sqrt(2.0 / 3.0), rtol=0, atol=1e-9)
    # Each layer is a triangular net of spacing h0: 6 neighbours in the plane.
    layer = ps.positions[np.abs(ps.positions[:, 2] - ps.positions[:, 2].min() - z[2] + z[0]) < 1e-9]
    d = np.linalg.norm(layer[:, None, :2] - layer[None, :, :2], axis=2)
    assert np.isclose(np.min(d[d > 1e-9]), H0)


def test_x_is_honoured_and_checked():
    net = ase_sph.net("fcc", spacing=H0)
    turned = orient(net, z=(1, 1, 1), x=(1, -1, 0))
    x = np.array([1.0, -1.0, 0.0]) @ np.asarray(turned.cell[:])
    np.testing.assert_allclose(x / np.linalg.norm(x), [1, 0, 0], atol=1e-12)
    with pytest.raises(InputError, match="perpendicular"):
        orient(net, z=(1, 1, 1), x=(1, 0, 0))
    with pytest.raises(InputError, match="exactly one"):
        orient(net)
    with pytest.raises(InputError, match="z"):
        orient(net, z=(0, 0, 0))
    with pytest.raises(InputError, match="proper"):
        orient(net, rotation=np.diag([1.0, 1.0, -1.0]))
    matrix = orientation_matrix(net, z=(0, 0, 1), x=(1, 0, 0))
    np.testing.assert_allclose(matrix, np.eye(3), atol=1e-15)
    same = orient(net, rotation=matrix)
    np.testing.assert_allclose(same.positions, net.positions, atol=1e-15)


@pytest.mark.parametrize("z", [(1, 1, 1), (1, 1, 0), (0, 0, 1)])
def test_periodic_box_of_turned_fcc_fills_an_infinite_crystal(z):
    net = orient(ase_sph.net("fcc", spacing=H0), z=z)
    fitted = periodic_box(net, lo=(0.5, -1.0, 2.0), size=(5.0, 5.0, 5.0))
    assert fitted.exact and fitted.max_strain == 0.0
    edges = fitted.box.hi - fitted.box.lo
    assert (np.abs(edges - 5.0) <= np.linalg.norm(fitted.supercell @ net.cell[:], axis=1)
            / np.abs(fitted.supercell).max(axis=1).clip(1)).all()
    ps = ase_sph.fill(fitted.box, net, density=1.0, periodic=True)
    assert len(ps.positions) == fitted.cells * len(net)
    stats = ase_sph.neighbour_statistics(ps)
    assert stats.interior_fraction == 1.0


def test_periodic_box_reports_strain_when_nothing_fits():
    # A net turned by an irrational angle about z: no lattice vector along x.
    angle = 0.3
    rotation = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                         [0, 0, 1]])
    net = orient(ase_sph.net("cubic", spacing=H0), rotation=rotation)
    fitted = periodic_box(net, size=4.0, max_cells=4)
    assert not fitted.exact and 0 < fitted.max_strain < 0.2
    assert fitted.supercell[2].tolist() == [0, 0, 4]
    with pytest.raises(InputError):
        ase_sph.fill(fitted.box, net, density=1.0, periodic=True)
    with pytest.raises(InputError, match="size"):
        periodic_box(net, size=(1.0, -1.0, 1.0))
    with pytest.raises(InputError, match="max_cells"):
        periodic_box(net, size=1.0, max_cells=0)


@pytest.mark.parametrize("size", [1e300, (1.0, 1.0, 1e19), 3e6])
def test_periodic_box_refuses_a_size_whose_cells_overflow_int64(size):
    """size=1e300 gave a supercell of -9.2e18 cells (int64 wrapped); now a named refusal."""
    with pytest.raises(InputError, match="cells of the net"):
        periodic_box(ase_sph.fcc_net(h0=1.0), size=size)


def test_periodic_box_just_under_the_cell_bound_is_made():
    """The bound is the int64 count, not a smaller guess: 2**40 periods along x fit."""
    net = ase_sph.fcc_net(h0=1.0)
    one = periodic_box(net, size=1e-9)  # one period along each axis
    period = one.box.hi - one.box.lo
    long = periodic_box(net, size=period * (2.0**40, 1, 1))
    assert long.cells == 2**40 * one.cells
    # The cell count is the box's volume over the net's cell volume.
    assert long.cells == pytest.approx(np.prod(long.box.hi - long.box.lo) / net.cell.volume)
