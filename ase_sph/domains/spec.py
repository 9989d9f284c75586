"""Domains described as plain data, and built again from it.

One parser serves the command line, case files and file metadata, so that a
set read back from a file knows the domain it was cut from wherever the
domain can describe itself (:class:`~ase_sph.domains.DescribedDomain`).

A mesh read from a file is described for a particle file by what it was,
never by a path to follow: its file's name (as text), the file's sha256,
a sha256 of the cleaned vertices and faces, its bounds, volume and face
count. Reading a set never opens a mesh file (:func:`from_record`): the
domain is then a :class:`MeshDescription`, which states what the mesh was
and has no geometry until the mesh is given again and checked against it
(:meth:`MeshDescription.verify`).
"""

from __future__ import annotations

import hashlib
import math
import ntpath
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..errors import DomainError
from . import csg
from .mesh import Mesh
from .planar import Disc, Polygon, Rectangle
from .shapes import Box, Cylinder, Sphere

__all__ = ["DOMAIN_KINDS", "MeshDescription", "RecordedDomain", "describe", "from_flat",
           "from_record", "from_spec", "geometry_sha256", "mesh_description"]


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
    """The domain's description for a file, or None when it cannot describe itself.

    A mesh read from a file is described by what it was (see
    :func:`mesh_description`), not by its path: a file that names another
    file would make reading it depend on, and follow, that path.
    """
    spec = getattr(domain, "spec", None)
    return _described(domain, dict(spec())) if callable(spec) else None


def _described(domain: object, spec: dict[str, Any]) -> dict[str, Any]:
    """``spec`` with every mesh that names its file replaced by its description."""
    if spec.get("kind") == "mesh" and "path" in spec:
        return mesh_description(domain, spec)
    parts, specs = getattr(domain, "parts", None), spec.get("domains")
    if isinstance(parts, (list, tuple)) and isinstance(specs, list) and len(parts) == len(specs):
        return {**spec, "domains": [_described(part, dict(part_spec)) if isinstance(part_spec, Mapping)
                                    else part_spec for part, part_spec in zip(parts, specs)]}
    return spec


def geometry_sha256(vertices: object, faces: object) -> str:
    """sha256 of a mesh's vertices (float64) and faces (int64), shapes included."""
    v = np.ascontiguousarray(vertices, dtype="<f8")
    f = np.ascontiguousarray(faces, dtype="<i8")
    digest = hashlib.sha256()
    for array in (v, f):
        digest.update(np.asarray(array.shape, dtype="<i8").tobytes())
        digest.update(array.tobytes())
    return digest.hexdigest()


def _file_name(text: object) -> str | None:
    """The last component of a path written on any system, as text."""
    if not isinstance(text, str) or not text:
        return None
    return ntpath.basename(text.rstrip("/\\")) or text


def mesh_description(mesh: Any, spec: Mapping[str, Any]) -> dict[str, Any]:
    """What a particle file keeps of a mesh read from a file: no path, a description.

    ``{"kind": "mesh", "file": NAME, "unit_scale", "sha256" (of the file's
    bytes), "geometry_sha256" (of the cleaned vertices and faces), "bounds",
    "volume", "face_count", "vertex_count", "watertight"}`` and, as the
    mesh's spec had them, ``distance_band`` and ``notes``.
    """
    lo, hi = (np.asarray(v, dtype=np.float64) for v in mesh.bounds)
    described: dict[str, Any] = {
        "kind": "mesh",
        "file": _file_name(spec.get("path")),
        "unit_scale": spec.get("unit_scale", 1.0),
        "sha256": spec.get("sha256"),
        "geometry_sha256": geometry_sha256(mesh.vertices, mesh.faces),
        "bounds": [lo.tolist(), hi.tolist()],
        "volume": float(mesh.volume),
        "face_count": int(len(mesh.faces)),
        "vertex_count": int(len(mesh.vertices)),
        "watertight": bool(mesh.watertight),
    }
    for key in ("distance_band", "notes"):
        if key in spec:
            described[key] = spec[key]
    return described


def _names_a_file(spec: object) -> bool:
    """Whether a recorded spec holds a mesh kept by its file rather than inline."""
    if not isinstance(spec, Mapping):
        return False
    if spec.get("kind") == "mesh":
        return not ("vertices" in spec and "faces" in spec)
    parts = spec.get("domains")
    return isinstance(parts, (list, tuple)) and any(_names_a_file(p) for p in parts)


@dataclass(frozen=True, eq=False, repr=False)
class RecordedDomain:
    """A domain a file described, that reading does not rebuild: it names a mesh file.

    It states what it was (:meth:`spec`, :attr:`text`) and has no geometry:
    :meth:`contains` and :meth:`signed_distance` raise a DomainError that
    says so. Give the domain again to get its geometry back.
    """

    record: Mapping[str, Any]
    text: str = field(default="")

    dim = 3

    def spec(self) -> dict[str, Any]:
        """The description as the file holds it (written again unchanged)."""
        return dict(self.record)

    def _no_geometry(self, what: str) -> DomainError:
        return DomainError(
            f"{self!r} was read from a particle file and has no geometry ({what} needs it): "
            "a file never makes reading open the mesh it names; pass the mesh itself "
            "(Mesh.from_file) and Provenance.with_domain checks it against the description")

    def contains(self, points: np.ndarray) -> np.ndarray:
        raise self._no_geometry("contains")

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        raise self._no_geometry("signed_distance")

    def verify(self, domain: object) -> object:
        """``domain`` if its description is the recorded one, else DomainError."""
        given = describe(domain)
        if given != _json_plain(self.record):
            raise DomainError(f"{domain!r} is not the domain {self!r} describes")
        return domain

    def __repr__(self) -> str:
        return f"RecordedDomain({self.record.get('kind')!r}, not rebuilt: it names a mesh file)"


def _json_plain(value: object) -> object:
    """``value`` as JSON would give it back (tuples as lists)."""
    if isinstance(value, Mapping):
        return {str(k): _json_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_plain(v) for v in value]
    return value


def _recorded_number(spec: Mapping[str, Any], key: str) -> float | None:
    value = spec.get(key)
    if value is None:
        return None
    return float(_numbers("mesh", key, value, None)[0])


@dataclass(frozen=True, eq=False, repr=False)
class MeshDescription(RecordedDomain):
    """A mesh as a particle file describes it: what it was, not its geometry.

    Attributes
    ----------
    file : str or None
        The mesh file's name when the set was made, as text (never opened).
    sha256 : str or None
        sha256 of that file's bytes.
    geometry_sha256 : str or None
        sha256 of the cleaned vertices and faces (see :func:`geometry_sha256`).
    bounds : (lo, hi) of (3,) float64
    volume : float
        As recorded; a file written before recorded neither, and asking for
        them raises the DomainError that says the description has no
        geometry.
    face_count : int or None
    """

    def __post_init__(self) -> None:
        bounds = self.record.get("bounds")
        if bounds is not None:
            if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
                raise DomainError(f"mesh bounds must be [lo, hi], got {bounds!r:.80}")
            _numbers("mesh", "bounds lo", bounds[0], 3)
            _numbers("mesh", "bounds hi", bounds[1], 3)
        for key in ("volume", "unit_scale"):
            _recorded_number(self.record, key)
        count = self.record.get("face_count")
        if count is not None and (isinstance(count, bool) or not isinstance(count, int)):
            raise DomainError(f"mesh face_count must be a whole number, got {count!r:.80}")

    @property
    def file(self) -> str | None:
        # Files written before kept a "path": kept as text, never followed.
        return _file_name(self.record.get("file", self.record.get("path")))

    @property
    def sha256(self) -> str | None:
        value = self.record.get("sha256")
        return value if isinstance(value, str) else None

    @property
    def geometry_sha256(self) -> str | None:
        value = self.record.get("geometry_sha256")
        return value if isinstance(value, str) else None

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The recorded bounds; DomainError (no geometry) where none were recorded."""
        bounds = self.record.get("bounds")
        if bounds is None:
            raise self._no_geometry("its bounds, not recorded,")
        return (np.array(bounds[0], dtype=np.float64), np.array(bounds[1], dtype=np.float64))

    @property
    def volume(self) -> float:
        """The recorded volume; DomainError (no geometry) where none was recorded."""
        volume = _recorded_number(self.record, "volume")
        if volume is None:
            raise self._no_geometry("its volume, not recorded,")
        return volume

    @property
    def face_count(self) -> int | None:
        return self.record.get("face_count")

    def verify(self, domain: object) -> object:
        """``domain`` if it is the mesh described: same vertices and faces, or same file.

        Raises
        ------
        DomainError
            If ``domain`` is not a mesh, or neither its geometry's nor its
            file's sha256 (at the same unit scale) is the recorded one.
        """
        vertices, faces = getattr(domain, "vertices", None), getattr(domain, "faces", None)
        if vertices is None or faces is None:
            raise DomainError(f"{domain!r} is not a mesh; {self!r} describes one")
        if self.geometry_sha256 is not None and \
                geometry_sha256(vertices, faces) == self.geometry_sha256:
            return domain
        scale = _recorded_number(self.record, "unit_scale") or 1.0
        same_file = (self.sha256 is not None
                     and getattr(domain, "source_sha256", None) == self.sha256
                     and getattr(domain, "unit_scale", None) == scale)
        if same_file:
            return domain
        raise DomainError(f"{domain!r} is not the mesh {self!r} describes (its sha256 differs)")

    def __repr__(self) -> str:
        parts = [repr(self.file) if self.file else "a mesh file"]
        if self.face_count is not None:
            parts.append(f"{self.face_count} faces")
        volume = _recorded_number(self.record, "volume")
        if volume is not None:
            parts.append(f"volume {volume:.6g}")
        if self.sha256:
            parts.append(f"sha256 {self.sha256[:12]}")
        return f"MeshDescription({', '.join(parts)}; not rebuilt)"


def from_record(spec: Mapping[str, Any], text: str = "") -> object:
    """The domain a particle file describes, built without opening any file.

    Shapes and inline meshes are built again (:func:`from_spec`); a mesh
    kept by its file (described, or a path written by an earlier version)
    becomes a :class:`MeshDescription`, a combination holding one a
    :class:`RecordedDomain`: the path, if any, is kept as text.

    Raises
    ------
    DomainError
        For an unknown kind or a bad value.
    """
    if not _names_a_file(spec):
        return from_spec(spec)
    if spec.get("kind") == "mesh":
        return MeshDescription(spec, text)
    return RecordedDomain(spec, text)
