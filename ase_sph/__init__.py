"""ase_sph: SPH particle sets from crystal lattices built with ASE.

Lengths, masses and densities are in any consistent system of units (SI in
the examples).

The public names below load on first use, so that ``import ase_sph`` (which
ASE does for its I/O plugin on every ``import ase.io``) stays light.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "AseSphError": "errors",
    "InputError": "errors",
    "NetError": "errors",
    "ShellError": "errors",
    "SymmetryError": "errors",
    "bcc_net": "nets",
    "cubic_net": "nets",
    "fcc_net": "nets",
    "hcp_net": "nets",
    "nearest_neighbour_distance": "nets",
    "net": "nets",
    "net_names": "nets",
    "volume_per_particle": "nets",
    "ShellTable": "shells",
    "neighbour_shells": "shells",
    "SymmetryReport": "spacegroup",
    "check_symmetry": "spacegroup",
    "symmetry": "spacegroup",
    "Box": "domains",
    "Cylinder": "domains",
    "Domain": "domains",
    "Sphere": "domains",
    "SUPPORT_FACTOR": "particles",
    "EmptyDomainError": "particles",
    "MemoryLimitError": "particles",
    "ParticleSet": "particles",
    "Summary": "particles",
    "fill": "particles",
    "particles_from_atoms": "particles",
    "NeighbourStatistics": "neighbours",
    "neighbour_counts": "neighbours",
    "neighbour_statistics": "neighbours",
    "Kernel": "kernels",
    "get_kernel": "kernels",
    "kernel_names": "kernels",
    "ConsistencyReport": "sums",
    "HScan": "sums",
    "consistency": "sums",
    "scan_h": "sums",
    "summation_density": "sums",
    "write_extxyz": "io.extxyz",
    "FormatError": "io._text",
    "read": "io.formats",
    "write": "io.formats",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ase_sph' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
