"""Domains that particle sets fill: the protocols, the shapes, their descriptions.

A domain is anything with ``dim``, ``volume``, ``bounds`` and
``contains(points)`` (:class:`Domain`); optional capabilities are protocols
of their own (:mod:`ase_sph.domains.protocol`).
"""

from .protocol import (
    AxisBoxDomain,
    CentredDomain,
    DescribedDomain,
    DistanceDomain,
    Domain,
    RowDomain,
    domain_dim,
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
    "Cylinder",
    "DOMAIN_KINDS",
    "DescribedDomain",
    "Difference",
    "Disc",
    "DistanceDomain",
    "Domain",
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
    "union",
    "validate_domain",
]
