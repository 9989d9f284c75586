"""Making particle sets: lattice points of a net in a domain, masses, h, provenance."""

from .fill import DEFAULT_MAX_PARTICLES, fill, particles_from_atoms
from .request import default_h_factor
from .collect import lattice_points
from .origin import default_origin
from .points import LatticePoints

__all__ = [
    "DEFAULT_MAX_PARTICLES",
    "LatticePoints",
    "default_h_factor",
    "default_origin",
    "fill",
    "lattice_points",
    "particles_from_atoms",
]
