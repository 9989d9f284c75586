"""ase_sph: SPH particle sets from crystal lattices built with ASE.

Lengths, masses and densities are in any consistent system of units (SI in
the examples).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import AseSphError, InputError, NetError, ShellError, SymmetryError
from .nets import (
    bcc_net,
    cubic_net,
    fcc_net,
    hcp_net,
    nearest_neighbour_distance,
    net,
    net_names,
    volume_per_particle,
)
from .shells import ShellTable, neighbour_shells
from .symmetry import SymmetryReport, check_symmetry, symmetry

__all__ = [
    "AseSphError",
    "InputError",
    "NetError",
    "ShellError",
    "ShellTable",
    "SymmetryError",
    "SymmetryReport",
    "__version__",
    "bcc_net",
    "check_symmetry",
    "cubic_net",
    "fcc_net",
    "hcp_net",
    "nearest_neighbour_distance",
    "neighbour_shells",
    "net",
    "net_names",
    "symmetry",
    "volume_per_particle",
]
