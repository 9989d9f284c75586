"""Domains described as plain data, and built again from it.

One parser serves the command line, case files and file metadata, so that a
set read back from a file knows the domain it was cut from wherever the
domain can describe itself (:class:`~ase_sph.domains.DescribedDomain`).
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import DomainError
from . import csg
from .mesh import Mesh
from .planar import Disc, Polygon, Rectangle
from .shapes import Box, Cylinder, Sphere

__all__ = ["DOMAIN_KINDS", "describe", "from_flat", "from_spec"]


def _numbers(kind: str, key: str, value: Any, count: int | None) -> np.ndarray:
    values = value if isinstance(value, (list, tuple)) else [value]
    if (count is not None and len(values) != count) or not all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
        for v in values
    ):
        size = "a number" if count is None else f"{count} numbers"
        raise DomainError(f"{kind} {key} must be {size}, got {value!r}")
    return np.array(values, dtype=np.float64)


def _box(spec: Mapping[str, Any]) -> Box:
    return Box(_numbers("box", "lo", spec.get("lo"), 3), _numbers("box", "hi", spec.get("hi"), 3))


def _sphere(spec: Mapping[str, Any]) -> Sphere:
    return Sphere(_numbers("sphere", "center", spec.get("center"), 3),
                  float(_numbers("sphere", "radius", spec.get("radius"), None)[0]))


def _cylinder(spec: Mapping[str, Any]) -> Cylinder:
    return Cylinder(
        _numbers("cylinder", "center", spec.get("center"), 3),
        _numbers("cylinder", "axis", spec.get("axis"), 3),
        float(_numbers("cylinder", "radius", spec.get("radius"), None)[0]),
        float(_numbers("cylinder", "length", spec.get("length"), None)[0]),
    )


def _rectangle(spec: Mapping[str, Any]) -> Rectangle:
    return Rectangle(_numbers("rectangle", "lo", spec.get("lo"), 2),
                     _numbers("rectangle", "hi", spec.get("hi"), 2))


def _disc(spec: Mapping[str, Any]) -> Disc:
    return Disc(_numbers("disc", "center", spec.get("center"), 2),
                float(_numbers("disc", "radius", spec.get("radius"), None)[0]))


def _polygon(spec: Mapping[str, Any]) -> Polygon:
    vertices = spec.get("vertices")
    if not isinstance(vertices, (list, tuple)):
        raise DomainError(f"polygon vertices must be a list of [x, y] pairs, got {vertices!r:.80}")
    return Polygon(np.array([_numbers("polygon", f"vertex {k}", v, 2)
                             for k, v in enumerate(vertices)]).reshape(-1, 2))


def _mesh(spec: Mapping[str, Any]) -> Mesh:
    band = spec.get("distance_band")
    if "path" in spec:
        path = spec["path"]
        if not isinstance(path, str):
            raise DomainError(f"mesh path must be a file name, got {path!r}")
        scale = float(_numbers("mesh", "unit_scale", spec.get("unit_scale", 1.0), None)[0])
        mesh = Mesh.from_file(path, unit_scale=scale, distance_band=band)
        if spec.get("sha256") not in (None, mesh.source_sha256):
            raise DomainError(f"mesh file {path!r} changed since it was described "
                              f"(sha256 {mesh.source_sha256}, described {spec['sha256']})")
        return mesh
    if "vertices" not in spec or "faces" not in spec:
        raise DomainError("a mesh spec needs a path, or vertices and faces")
    return Mesh(spec["vertices"], spec["faces"], distance_band=band)


def _combination(kind: str) -> Callable[[Mapping[str, Any]], object]:
    def build(spec: Mapping[str, Any]) -> object:
        parts = spec.get("domains")
        if not isinstance(parts, (list, tuple)) or not all(isinstance(p, Mapping) for p in parts):
            raise DomainError(f"{kind} domains must be a list of domain specs, got {parts!r:.80}")
        return getattr(csg, kind.capitalize())(*(from_spec(p) for p in parts))

    return build


#: kind -> (builder from a spec, the keys of its flat form in order, their sizes)
DOMAIN_KINDS: dict[str, tuple[Callable[[Mapping[str, Any]], object], tuple[tuple[str, int], ...]]] = {
    "box": (_box, (("lo", 3), ("hi", 3))),
    "sphere": (_sphere, (("center", 3), ("radius", 1))),
    "cylinder": (_cylinder, (("center", 3), ("axis", 3), ("radius", 1), ("length", 1))),
    # Two-dimensional regions of the plane z = 0.
    "rectangle": (_rectangle, (("lo", 2), ("hi", 2))),
    "disc": (_disc, (("center", 2), ("radius", 1))),
    # No flat form: a mesh is a file, a combination a list of specs, a
    # polygon a list of vertices of any length.
    "polygon": (_polygon, ()),
    "mesh": (_mesh, ()),
    "union": (_combination("union"), ()),
    "intersection": (_combination("intersection"), ()),
    "difference": (_combination("difference"), ()),
}


def from_spec(spec: Mapping[str, Any]) -> object:
    """Build a domain from its description ``{"kind": ..., ...}``.

    Raises
    ------
    DomainError
        For an unknown kind or a bad value; the message names it.
    """
    if not isinstance(spec, Mapping) or spec.get("kind") not in DOMAIN_KINDS:
        kind = spec.get("kind") if isinstance(spec, Mapping) else spec
        raise DomainError(f"unknown domain kind {kind!r}; known: {', '.join(DOMAIN_KINDS)}")
    return DOMAIN_KINDS[spec["kind"]][0](spec)


def from_flat(kind: str, values: Sequence[float]) -> object:
    """Build a domain from the flat list of numbers the CLI and case files take.

    ``box``: x0 y0 z0 x1 y1 z1; ``sphere``: cx cy cz r; ``cylinder``:
    cx cy cz ax ay az r l; ``rectangle``: x0 y0 x1 y1; ``disc``: cx cy r.
    """
    if kind not in DOMAIN_KINDS:
        raise DomainError(f"unknown domain kind {kind!r}; known: {', '.join(DOMAIN_KINDS)}")
    layout = DOMAIN_KINDS[kind][1]
    size = sum(width for _, width in layout)
    if len(values) != size:
        raise DomainError(f"{kind} takes {size} numbers, got {len(values)}")
    spec: dict[str, Any] = {"kind": kind}
    start = 0
    for key, width in layout:
        chunk = list(values[start : start + width])
        spec[key] = chunk if width > 1 else chunk[0]
        start += width
    return from_spec(spec)


def describe(domain: object) -> dict[str, Any] | None:
    """The domain's description, or None when it cannot describe itself."""
    spec = getattr(domain, "spec", None)
    return dict(spec()) if callable(spec) else None
