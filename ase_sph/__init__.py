"""ase_sph: SPH particle sets from crystal lattices built with ASE.

Lengths, masses and densities are in any consistent system of units (SI in
the examples).

The public names below load on first use, so that ``import ase_sph`` (which
ASE does for its I/O plugin on every ``import ase.io``) stays light; type
checkers and IDEs see them through the ``TYPE_CHECKING`` imports.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.2.0"

if TYPE_CHECKING:
    from .errors import (
        AseSphError,
        CaseError,
        ColumnError,
        DomainError,
        EmptyDomainError,
        FileExistsInputError,
        FormatError,
        InputError,
        LammpsExportError,
        MemoryLimitError,
        NetError,
        ShellError,
        SymmetryError,
    )
    from .lattice.nets import (
        bcc_net,
        cubic_net,
        fcc_net,
        hcp_net,
        nearest_neighbour_distance,
        net,
        net_names,
        read_net,
        volume_per_particle,
    )
    from .lattice.shells import (
        ShellTable,
        neighbour_shells,
    )
    from .lattice.symmetry import (
        SymmetryReport,
        check_symmetry,
        symmetry,
    )
    from .domains import (
        AxisBoxDomain,
        Box,
        CSGOperators,
        CentredDomain,
        Cylinder,
        DescribedDomain,
        Difference,
        Disc,
        DistanceDomain,
        Domain,
        Intersection,
        Mesh,
        Polygon,
        Rectangle,
        RowDomain,
        Sphere,
        Union,
        difference,
        intersection,
        union,
    )
    from .particles.schema import (
        Column,
    )
    from .particles.provenance import (
        Body,
        Net,
        Provenance,
    )
    from .particles import (
        ParticleSet,
        Summary,
        concat,
    )
    from .generate.fill import (
        DEFAULT_MAX_PARTICLES,
        fill,
        particles_from_atoms,
    )
    from .generate.plan import (
        count,
        iter_chunks,
    )
    from .store import (
        StoredSet,
        fill_to_store,
        open_store,
        write_h5part,
    )
    from .lattice.orientation import (
        orient,
        orientation_matrix,
    )
    from .generate.periodic import (
        PeriodicBox,
        periodic_box,
    )
    from .sph.pointgroup import (
        PointGroupReport,
        expected_point_group,
        point_group,
    )
    from .generate.walls import (
        walls,
    )
    from .generate.bodies import (
        bodies,
        hydrostatic,
        with_fields,
    )
    from .sph.neighbours import (
        NeighbourStatistics,
        neighbour_counts,
        neighbour_statistics,
    )
    from .kernels import (
        Kernel,
        get_kernel,
        kernel_names,
    )
    from .sph.sums import (
        ConsistencyReport,
        HScan,
        consistency,
        scan_h,
        summation_density,
    )
    from .io.registry import (
        read,
        write,
    )
    from .io.extxyz import (
        write_extxyz,
    )

__all__ = [
    "AseSphError",
    "AxisBoxDomain",
    "Body",
    "Box",
    "CSGOperators",
    "CaseError",
    "CentredDomain",
    "Column",
    "ColumnError",
    "ConsistencyReport",
    "Cylinder",
    "DEFAULT_MAX_PARTICLES",
    "DescribedDomain",
    "Difference",
    "Disc",
    "DistanceDomain",
    "Domain",
    "DomainError",
    "EmptyDomainError",
    "FileExistsInputError",
    "FormatError",
    "HScan",
    "InputError",
    "Intersection",
    "Kernel",
    "LammpsExportError",
    "MemoryLimitError",
    "Mesh",
    "NeighbourStatistics",
    "Net",
    "NetError",
    "ParticleSet",
    "PeriodicBox",
    "PointGroupReport",
    "Polygon",
    "Provenance",
    "Rectangle",
    "RowDomain",
    "ShellError",
    "ShellTable",
    "Sphere",
    "StoredSet",
    "Summary",
    "SymmetryError",
    "SymmetryReport",
    "Union",
    "bcc_net",
    "bodies",
    "check_symmetry",
    "concat",
    "consistency",
    "count",
    "cubic_net",
    "difference",
    "expected_point_group",
    "fcc_net",
    "fill",
    "fill_to_store",
    "get_kernel",
    "hcp_net",
    "hydrostatic",
    "intersection",
    "iter_chunks",
    "kernel_names",
    "nearest_neighbour_distance",
    "neighbour_counts",
    "neighbour_shells",
    "neighbour_statistics",
    "net",
    "net_names",
    "open_store",
    "orient",
    "orientation_matrix",
    "particles_from_atoms",
    "periodic_box",
    "point_group",
    "read",
    "read_net",
    "scan_h",
    "summation_density",
    "symmetry",
    "union",
    "volume_per_particle",
    "walls",
    "with_fields",
    "write",
    "write_extxyz",
    "write_h5part",
    "__version__",
]

_EXPORTS = {
    "AseSphError": "errors",
    "CaseError": "errors",
    "ColumnError": "errors",
    "DomainError": "errors",
    "EmptyDomainError": "errors",
    "FileExistsInputError": "errors",
    "FormatError": "errors",
    "InputError": "errors",
    "LammpsExportError": "errors",
    "MemoryLimitError": "errors",
    "NetError": "errors",
    "ShellError": "errors",
    "SymmetryError": "errors",
    "bcc_net": "lattice.nets",
    "cubic_net": "lattice.nets",
    "fcc_net": "lattice.nets",
    "hcp_net": "lattice.nets",
    "nearest_neighbour_distance": "lattice.nets",
    "net": "lattice.nets",
    "net_names": "lattice.nets",
    "read_net": "lattice.nets",
    "volume_per_particle": "lattice.nets",
    "ShellTable": "lattice.shells",
    "neighbour_shells": "lattice.shells",
    "SymmetryReport": "lattice.symmetry",
    "check_symmetry": "lattice.symmetry",
    "symmetry": "lattice.symmetry",
    "AxisBoxDomain": "domains",
    "Box": "domains",
    "CentredDomain": "domains",
    "Cylinder": "domains",
    "DescribedDomain": "domains",
    "DistanceDomain": "domains",
    "Domain": "domains",
    "RowDomain": "domains",
    "Sphere": "domains",
    "Column": "particles.schema",
    "Body": "particles.provenance",
    "Net": "particles.provenance",
    "Provenance": "particles.provenance",
    "ParticleSet": "particles",
    "Summary": "particles",
    "concat": "particles",
    "DEFAULT_MAX_PARTICLES": "generate.fill",
    "fill": "generate.fill",
    "particles_from_atoms": "generate.fill",
    "walls": "generate.walls",
    "CSGOperators": "domains",
    "Difference": "domains",
    "Intersection": "domains",
    "Mesh": "domains",
    "Rectangle": "domains",
    "Disc": "domains",
    "Polygon": "domains",
    "Union": "domains",
    "difference": "domains",
    "intersection": "domains",
    "union": "domains",
    "PeriodicBox": "generate.periodic",
    "orient": "lattice.orientation",
    "orientation_matrix": "lattice.orientation",
    "periodic_box": "generate.periodic",
    "count": "generate.plan",
    "iter_chunks": "generate.plan",
    "StoredSet": "store",
    "fill_to_store": "store",
    "open_store": "store",
    "write_h5part": "store",
    "PointGroupReport": "sph.pointgroup",
    "expected_point_group": "sph.pointgroup",
    "point_group": "sph.pointgroup",
    "bodies": "generate.bodies",
    "hydrostatic": "generate.bodies",
    "with_fields": "generate.bodies",
    "NeighbourStatistics": "sph.neighbours",
    "neighbour_counts": "sph.neighbours",
    "neighbour_statistics": "sph.neighbours",
    "Kernel": "kernels",
    "get_kernel": "kernels",
    "kernel_names": "kernels",
    "ConsistencyReport": "sph.sums",
    "HScan": "sph.sums",
    "consistency": "sph.sums",
    "scan_h": "sph.sums",
    "summation_density": "sph.sums",
    "read": "io.registry",
    "write": "io.registry",
    "write_extxyz": "io.extxyz",
}


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ase_sph' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return list(__all__)
