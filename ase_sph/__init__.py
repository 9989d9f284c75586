"""ase_sph: SPH particle sets from crystal lattices built with ASE.

Lengths, masses and densities are in any consistent system of units (SI in
the examples).
"""

from __future__ import annotations

__version__ = "0.1.0"

from .domains import Box, Cylinder, Domain, Sphere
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
from .io.extxyz import write_extxyz
from .neighbours import NeighbourStatistics, neighbour_counts, neighbour_statistics
from .particles import (
    SUPPORT_FACTOR,
    EmptyDomainError,
    MemoryLimitError,
    ParticleSet,
    Summary,
    fill,
    particles_from_atoms,
)
from .kernels import Kernel, get_kernel, kernel_names
from .shells import ShellTable, neighbour_shells
from .sums import ConsistencyReport, HScan, consistency, scan_h, summation_density
from .symmetry import SymmetryReport, check_symmetry, symmetry

__all__ = [
    "SUPPORT_FACTOR",
    "AseSphError",
    "Box",
    "Cylinder",
    "Domain",
    "EmptyDomainError",
    "MemoryLimitError",
    "NeighbourStatistics",
    "ParticleSet",
    "Sphere",
    "Summary",
    "ConsistencyReport",
    "HScan",
    "Kernel",
    "consistency",
    "fill",
    "get_kernel",
    "kernel_names",
    "scan_h",
    "summation_density",
    "neighbour_counts",
    "neighbour_statistics",
    "particles_from_atoms",
    "write_extxyz",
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
