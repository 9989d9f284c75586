"""Domains that particle sets fill: the protocols, the shapes, their descriptions.

A domain is anything with ``dim``, ``volume``, ``bounds`` and
``contains(points)`` (:class:`Domain`); optional capabilities are protocols
of their own (:mod:`ase_sph.domains.protocol`).
"""

from .protocol import (
    AxisBoxDomain,
    CentredDomain,
    ConvexityDomain,
    DescribedDomain,
    DistanceDomain,
    Domain,
    GrowableDomain,
    Grown,
    RowDomain,
    domain_dim,
    is_convex,
    validate_domain,
)
from .csg import CSGOperators, Difference, Intersection, Union, difference, intersection, union
from .mesh import Mesh
from .planar import Disc, Polygon, Rectangle
from .shapes import Box, Cylinder, Sphere, _vector
from .spec import DOMAIN_KINDS, describe, from_flat, from_spec

__all__ = [
    "AxisBoxDomain",
    "Box",
    "CSGOperators",
    "CentredDomain",
    "ConvexityDomain",
    "Cylinder",
    "DOMAIN_KINDS",
    "DescribedDomain",
    "Difference",
    "Disc",
    "DistanceDomain",
    "Domain",
    "GrowableDomain",
    "Grown",
    "Intersection",
    "Mesh",
    "Polygon",
    "Rectangle",
    "RowDomain",
    "Sphere",
    "Union",
    "describe",
    "difference",
    "domain_dim",
    "from_flat",
    "from_spec",
    "intersection",
    "is_convex",
    "union",
    "validate_domain",
]
