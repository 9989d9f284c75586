"""Paths that hold nothing: refused by name, not by a crash inside the walk."""

import pytest

import ase_sph
from ase_sph.errors import EmptyDomainError


def test_walls_of_a_plane_net_off_its_plane_hold_no_particle():
    """An origin off a 2D net's plane left no height to walk: a ZeroDivisionError.

    fill() refused the same request as empty; walls() now does too.
    """
    net = ase_sph.net("hexagonal", spacing=0.001)
    plate = ase_sph.Rectangle((0.0, 0.0), (0.02, 0.02))
    origin = (0.0003, -0.0002, 0.0001)
    with pytest.raises(EmptyDomainError, match="holds no particle"):
        ase_sph.fill(plate, net, density=1000.0, origin=origin)
    with pytest.raises(EmptyDomainError, match="walls of thickness .* holds no particle"):
        ase_sph.walls(plate, net, density=1000.0, origin=origin)
