"""Case files: a particle set described in one TOML file kept with the simulation.

Example (lengths in m, density in kg/m^3)::

    [net]
    lattice = "fcc"          # or structure = "cell.cif" (scaled to the
    spacing = 0.001          # spacing; without one it keeps its own size)
    orient = { z = [1, 1, 1], x = [1, -1, 0] }   # optional: see ase_sph.orient
                                        # or rotation = [[...], [...], [...]]
    [domain]
    box = [0, 0, 0, 0.02, 0.01, 0.01]   # or sphere = [cx, cy, cz, r]
                                        # or cylinder = [cx, cy, cz, ax, ay, az, r, l]
    [material]
    density = 7850

    [particles]              # all optional
    mass = "consistent"      # or "nominal"
    h_factor = 1.0           # or h = 0.001
    origin = [0, 0, 0]
    periodic = false
    max_particles = 50000000

    [output]                 # optional
    path = "block.extxyz"    # relative to the case file, and inside its folder
    format = "extxyz"
    force = false

A domain is one key naming its kind. Box, sphere and cylinder take the flat
list above or a table of named fields, the fields of
:func:`ase_sph.domains.from_spec` (box: lo, hi; sphere: center, radius;
cylinder: center, axis, radius, length); a mesh takes a file, relative to
the case file (path; optional unit_scale, distance_band, sha256); a
polygon of the plane z = 0, for a 2D net, takes ``{ vertices = [[x, y], ...] }``; union,
intersection and difference take a list of domains, each a table of one
kind, nested about ten deep at most (:data:`MAX_DEPTH` levels of tables and
arrays; a difference is its first domain less the others). TOML wants each
inline table on one line; arrays may span lines::

    [domain.difference]
    domains = [
      { box = { lo = [0, 0, 0], hi = [0.03, 0.02, 0.01] } },
      { cylinder = { center = [0.01, 0.01, 0.005], axis = [0, 0, 1], radius = 0.003, length = 0.01 } },
      { union = { domains = [
        { sphere = { center = [0.02, 0.01, 0.01], radius = 0.004 } },
        { mesh = { path = "pocket.stl", unit_scale = 0.001 } },
      ] } },
    ]

``[domain]`` holds exactly one such key; so does a body (or its ``walls``).

Every file a case names, the structure, a mesh, the output, is relative to
the case file and must stay in its folder: an absolute path, ``..`` or a
symbolic link leading out is refused (a case file shared with a simulation
must not read or replace files elsewhere); ``-o`` on the command line may
name any output. What a case reads must be a regular file: a FIFO or a
device is refused before it is opened.

A whole case replaces ``[domain]`` and ``[material]`` with named bodies
(type 0, 1, ... in the order written), all on the one net and origin::

    [bodies.fluid]
    box = [0, 0, 0, 0.03, 0.02, 0.016]    # or any domain, as above
    density = 1000
    velocity = [0, 0, 0]                  # optional: internal_energy, mass, h, h_factor
    hydrostatic = { c0 = 20, surface = 0.016 }   # optional: g, gamma

    [bodies.wall]
    walls = { box = [0, 0, 0, 0.03, 0.02, 0.03] }  # the domain the walls surround
    open_sides = ["+z"]                   # optional: n_layers or thickness, mass, normals
    density = 1000

The shared origin is ``[particles] origin`` when given, else the one a fill
of the first walled domain uses (else of the first body's domain), so that
fluid and walls interlock. For the same reason the net, and its
orientation, belong to ``[net]``, never to one body.

Read with the standard library's ``tomllib``; every error names the key.
"""

from __future__ import annotations

import math
import os
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ase import Atoms

from .domains import DOMAIN_KINDS, csg, from_flat, from_spec
from .errors import CaseError, InputError, validate_identifier
from .generate.fill import DEFAULT_MAX_PARTICLES, fill
from .generate.origin import default_origin
from .io.inputs import kind_of, regular_input
from .particles import ParticleSet

__all__ = ["Case", "CaseError", "load_case", "regular_input"]


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CaseError(f"{key} must be a finite number, got {value!r}")
    return float(value)


def _numbers(count: int) -> Callable[[str, Any], list[float]]:
    def check(key: str, value: Any) -> list[float]:
        if not isinstance(value, list) or len(value) != count:
            raise CaseError(f"{key} must be a list of {count} numbers, got {value!r}")
        return [_number(f"{key}[{i}]", v) for i, v in enumerate(value)]

    return check


def _string(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise CaseError(f"{key} must be a non-empty string, got {value!r}")
    return value


def _boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise CaseError(f"{key} must be true or false, got {value!r}")
    return value


def _integer(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise CaseError(f"{key} must be a whole number of at least 1, got {value!r}")
    return value


def _positive(key: str, value: Any) -> float:
    number = _number(key, value)
    if number <= 0.0:
        raise CaseError(f"{key} must be a positive number, got {value!r}")
    return number


def _mass_rule(key: str, value: Any) -> str:
    if value not in ("consistent", "nominal"):
        raise CaseError(f"{key} must be 'consistent' or 'nominal', got {value!r}")
    return value


def _strings(key: str, value: Any) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise CaseError(f"{key} must be a list of strings, got {value!r}")
    return value


def _table(keys: dict[str, Callable[[str, Any], Any]], required: tuple[str, ...] = ()):
    def check(key: str, value: Any) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise CaseError(f"{key} must be a table, got {value!r}")
        bad = sorted(set(value) - set(keys))
        if bad:
            raise CaseError(f"unknown keys in {key}: {bad}; known: {sorted(keys)}")
        missing = [k for k in required if k not in value]
        if missing:
            raise CaseError(f"{key} needs {missing}")
        return {k: keys[k](f"{key} {k}", v) for k, v in value.items()}

    return check


def _matrix(key: str, value: Any) -> list[list[float]]:
    if not isinstance(value, list) or len(value) != 3 or not all(
            isinstance(row, list) and len(row) == 3 for row in value):
        raise CaseError(f"{key} must be a 3 x 3 matrix [[...], [...], [...]], got {value!r}")
    return [[_number(f"{key}[{i}][{j}]", v) for j, v in enumerate(row)]
            for i, row in enumerate(value)]


# --- paths: a case file's own folder holds what it reads and writes ---------


def _within(folder: Path, name: str, key: str, where: Path) -> Path:
    """``folder / name``, if it stays in ``folder`` once every link is followed.

    Raises
    ------
    CaseError
        If the path is absolute or leaves the folder by ``..`` or a symbolic
        link; the message names ``key`` and the path.
    """
    path = folder / name
    base = folder.resolve()
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError) as exc:  # a loop of links
        raise CaseError(f"{str(where)!r}: {key} {name!r}: {exc}") from None
    if not resolved.is_relative_to(base):
        raise CaseError(f"{str(where)!r}: {key} {name!r} leads outside the case file's folder "
                        f"{str(base)!r} (to {str(resolved)!r}); keep it there, or name the "
                        "file on the command line")
    return path


# --- domains: one key naming the kind, its fields those of domains.from_spec ---

_COMBINATIONS = ("union", "intersection", "difference")
_MESH_FIELDS: dict[str, Callable[[str, Any], Any]] = {
    "path": _string, "unit_scale": _positive, "distance_band": _positive, "sha256": _string}


def _fields(kind: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The required and the optional fields of a domain table of this kind."""
    if kind in _COMBINATIONS:
        return ("domains",), ()
    if kind == "mesh":
        return ("path",), ("unit_scale", "distance_band", "sha256")
    if kind == "polygon":  # no flat form in the spec table: its list has any length
        return ("vertices",), ()
    return tuple(name for name, _ in DOMAIN_KINDS[kind][1]), ()


def _flat_size(kind: str) -> int:
    return sum(width for _, width in DOMAIN_KINDS[kind][1])


def _forms(kind: str) -> str:
    """How a domain of this kind is written, for error messages."""
    required, optional = _fields(kind)
    table = "a table of " + ", ".join(required) + \
        (f" (optional: {', '.join(optional)})" if optional else "")
    if _flat_size(kind):
        return f"a list of {_flat_size(kind)} numbers or {table}"
    return table


def _domain(kind: str) -> Callable[[str, Any], Any]:
    """The check of a domain of this kind: its shape and field names (values: at build)."""

    def check(key: str, value: Any) -> Any:
        if isinstance(value, list) and _flat_size(kind):
            if len(value) != _flat_size(kind):
                raise CaseError(f"{key} must be {_forms(kind)}, got {value!r}")
            return [_number(f"{key}[{i}]", v) for i, v in enumerate(value)]
        if not isinstance(value, dict):
            raise CaseError(f"{key} must be {_forms(kind)}, got {value!r}")
        required, optional = _fields(kind)
        bad = sorted(set(value) - set(required) - set(optional))
        if bad:
            raise CaseError(f"unknown keys in {key}: {bad}; known: {sorted(required + optional)}")
        missing = [k for k in required if k not in value]
        if missing:
            raise CaseError(f"{key} needs {missing}")
        if kind == "mesh":
            return {k: _MESH_FIELDS[k](f"{key}.{k}", v) for k, v in value.items()}
        if kind not in _COMBINATIONS:
            return dict(value)  # the numbers are from_spec's to check, at build
        parts = value["domains"]
        if not isinstance(parts, list) or not parts:
            raise CaseError(f"{key}.domains must be a list of domains, each a table of one kind "
                            f"such as {{ box = {{ lo = [0, 0, 0], hi = [1, 1, 1] }} }}, "
                            f"got {parts!r}")
        return {"domains": [_part(f"{key}.domains[{i}]", part) for i, part in enumerate(parts)]}

    return check


def _part(key: str, value: Any) -> dict[str, Any]:
    """One domain of a combination: a table of exactly one kind."""
    if not isinstance(value, dict) or len(value) != 1 or next(iter(value)) not in DOMAIN_KINDS:
        raise CaseError(f"{key} must be a table of one domain kind ({', '.join(DOMAIN_KINDS)}), "
                        f"got {value!r}")
    (kind, fields), = value.items()
    return {kind: _domain(kind)(f"{key}.{kind}", fields)}


def _net_only(key: str, value: Any) -> Any:
    raise CaseError(f"{key} belongs in [net]: every body is cut from the one net, turned once, "
                    f"so that the bodies interlock")


# Every key a case file may hold: section -> key -> check.
SCHEMA: dict[str, dict[str, Callable[[str, Any], Any]]] = {
    "net": {"lattice": _string, "structure": _string, "spacing": _positive,
            "orient": _table({"z": _numbers(3), "x": _numbers(3)}, required=("z",)),
            "rotation": _matrix},
    "domain": {kind: _domain(kind) for kind in DOMAIN_KINDS},
    "material": {"density": _positive},
    "particles": {"mass": _mass_rule, "h": _positive, "h_factor": _positive, "origin": _numbers(3),
                  "periodic": _boolean, "max_particles": _integer},
    "output": {"path": _string, "format": _string, "force": _boolean},
}
_REQUIRED = {"net": (), "domain": (), "material": ("density",)}


_SHAPES = dict(SCHEMA["domain"])
#: The keys of one body: a shape (or the shape its walls surround) and its material.
BODY: dict[str, Callable[[str, Any], Any]] = {
    **_SHAPES,
    "walls": _table(_SHAPES),
    "open_sides": _strings, "n_layers": _integer, "thickness": _positive, "normals": _boolean,
    "density": _positive, "mass": _string, "h": _positive, "h_factor": _positive,
    "velocity": _numbers(3), "internal_energy": _number,
    "orient": _net_only, "rotation": _net_only,
    "hydrostatic": _table({"c0": _positive, "surface": _number, "g": _positive,
                           "gamma": _positive}, required=("c0", "surface")),
}
_WALL_ONLY = ("open_sides", "n_layers", "thickness", "normals")


@dataclass(frozen=True)
class Case:
    """A validated case file."""

    path: Path
    values: dict[str, dict[str, Any]] = field(repr=False)
    # Domains built once (a mesh is read, a combination's volume found, at load).
    _built: dict[str, object] = field(default_factory=dict, init=False, repr=False,
                                      compare=False)

    def get(self, section: str, key: str, default: Any = None) -> Any:
        return self.values.get(section, {}).get(key, default)

    def net(self) -> Atoms:
        """Build the net the case names, turned as ``[net] orient`` or ``rotation`` say."""
        from .lattice.nets import net, read_net

        structure = self.get("net", "structure")
        if structure is not None:
            path = self.input_path("[net] structure", structure, "structure file")
            try:
                atoms = net(read_net(path), spacing=self.get("net", "spacing"))
            except InputError as exc:
                raise CaseError(f"{str(self.path)!r}: [net] structure: {exc}") from None
        else:
            try:
                atoms = net(self.get("net", "lattice", "fcc"), spacing=self.get("net", "spacing"))
            except InputError as exc:
                raise CaseError(f"{str(self.path)!r}: [net] lattice: {exc}") from None
        return self._turned(atoms)

    def _turned(self, atoms: Atoms) -> Atoms:
        from .lattice.orientation import orient

        direction, rotation = self.get("net", "orient"), self.get("net", "rotation")
        try:
            if direction is not None:
                return orient(atoms, z=direction["z"], x=direction.get("x"))
            if rotation is not None:
                return orient(atoms, rotation=rotation)
        except InputError as exc:
            key = "orient" if direction is not None else "rotation"
            raise CaseError(f"{str(self.path)!r}: [net] {key}: {exc}") from None
        return atoms

    def domain(self):
        """Build the domain the case names."""
        return self._shape("[domain]", self.values["domain"])

    def _shape(self, where: str, table: dict[str, Any]):
        (kind, value), = ((k, v) for k, v in table.items() if k in _SHAPES)
        key = f"{where} {kind}"
        if key not in self._built:
            self._built[key] = self._build(key, kind, value)
        return self._built[key]

    def _build(self, key: str, kind: str, value: Any) -> object:
        """The domain of one checked table: the spec machinery's, errors named by ``key``."""
        parts: list[object] = []
        if kind in _COMBINATIONS:  # each part named by its own key; built first
            parts = [self._build(f"{key}.domains[{i}].{k}", k, v)
                     for i, part in enumerate(value["domains"]) for k, v in part.items()]
        if kind == "mesh":  # relative to the case file, like every path in it
            value = {**value, "path": str(self.input_path(key, value["path"], "mesh file"))}
        try:
            if kind in _COMBINATIONS:
                return getattr(csg, kind)(*parts)
            if isinstance(value, list):
                return from_flat(kind, value)
            return from_spec({"kind": kind, **value})
        except InputError as exc:
            raise CaseError(f"{str(self.path)!r}: {key}: {exc}") from None

    @property
    def bodies(self) -> dict[str, dict[str, Any]]:
        """The ``[bodies.NAME]`` tables, in the order written (empty for a one-domain case)."""
        return self.values.get("bodies", {})

    def _body_domain(self, name: str, table: dict[str, Any]):
        if "walls" in table:
            return self._shape(f"[bodies.{name}] walls", table["walls"])
        return self._shape(f"[bodies.{name}]", table)

    def _shared_origin(self, net: Atoms):
        given = self.get("particles", "origin")
        if given is not None:
            return given
        walled = [(n, t) for n, t in self.bodies.items() if "walls" in t]
        name, table = (walled or list(self.bodies.items()))[0]
        return default_origin(self._body_domain(name, table), net)

    def _make_body(self, name: str, table: dict[str, Any], net: Atoms, origin) -> ParticleSet:
        from .generate.bodies import hydrostatic, with_fields
        from .generate.walls import walls

        domain = self._body_domain(name, table)
        common = dict(density=table["density"], h=table.get("h", self.get("particles", "h")),
                      h_factor=table.get("h_factor", self.get("particles", "h_factor")),
                      origin=origin,
                      max_particles=self.get("particles", "max_particles", DEFAULT_MAX_PARTICLES))
        where = f"{str(self.path)!r}: [bodies.{name}]"
        try:
            if "walls" in table:
                ps = walls(domain, net, name=name, mass=table.get("mass", "nominal"),
                           open_sides=tuple(table.get("open_sides", ())),
                           n_layers=table.get("n_layers"), thickness=table.get("thickness"),
                           normals=table.get("normals", True), **common)
            else:
                ps = fill(domain, net, mass=table.get("mass", "consistent"), **common)
            ps = with_fields(ps, velocity=table.get("velocity"),
                             internal_energy=table.get("internal_energy"))
            if "hydrostatic" in table:
                ps = hydrostatic(ps, body=None, **table["hydrostatic"])
        except InputError as exc:
            raise CaseError(f"{where}: {exc}") from None
        return ps

    def _fill_bodies(self) -> ParticleSet:
        from .generate.bodies import bodies

        net = self.net()
        origin = self._shared_origin(net)
        return bodies(**{name: self._make_body(name, table, net, origin)
                         for name, table in self.bodies.items()})

    def input_path(self, key: str, name: str, what: str) -> Path:
        """The file ``key`` names: in the case file's folder, and a regular file.

        Raises
        ------
        CaseError
            If it leaves the folder (``..``, an absolute path, a symbolic
            link), or is missing or not a regular file (a FIFO, a device),
            checked before it is opened; the message names ``key``.
        """
        path = _within(self.path.parent, name, key, self.path)
        try:
            return regular_input(path, what)
        except InputError as exc:
            raise CaseError(f"{str(self.path)!r}: {key}: {exc}") from None

    @property
    def output(self) -> Path | None:
        """Where ``[output] path`` writes: in the case file's folder (``-o`` goes anywhere).

        Raises
        ------
        CaseError
            If the path leaves the folder by ``..``, an absolute path or a
            symbolic link.
        """
        path = self.get("output", "path")
        return None if path is None else _within(self.path.parent, path, "[output] path",
                                                 self.path)

    def fill(self) -> ParticleSet:
        """Fill the case's domain with its net, or make every body of a whole case."""
        if self.bodies:
            return self._fill_bodies()
        domain, net = self.domain(), self.net()
        (kind,) = self.values["domain"]
        try:
            return fill(
                domain,
                net,
                density=self.get("material", "density"),
                mass=self.get("particles", "mass", "consistent"),
                h=self.get("particles", "h"),
                h_factor=self.get("particles", "h_factor"),
                origin=self.get("particles", "origin"),
                periodic=self.get("particles", "periodic", False),
                max_particles=self.get("particles", "max_particles", DEFAULT_MAX_PARTICLES),
            )
        except InputError as exc:  # a refusal of the fill is one of this file's keys
            raise CaseError(f"{str(self.path)!r}: filling [domain] {kind}: {exc}") from None


#: How deep tables and arrays may nest in a case file (``[domain]`` is level 1).
#: Each level of union, intersection or difference takes three (its table, its
#: ``domains`` list, the part's table), so this allows about ten combinations inside
#: one another, more than a hand-written case holds; and it is far below the
#: depth at which the parser (about 330 inline tables on a default stack) or the
#: checks below, which recurse once a level, would exhaust Python's stack.
MAX_DEPTH = 32


def _check_depth(path: Path, raw: dict[str, Any]) -> None:
    """Refuse a case nested deeper than :data:`MAX_DEPTH`, naming the key; without recursing."""
    stack: list[tuple[str, Any, int]] = [("", raw, 0)]
    while stack:
        key, value, depth = stack.pop()
        if isinstance(value, dict):
            children = [(f"{key}.{k}" if key else str(k), v) for k, v in value.items()]
        elif isinstance(value, list):
            children = [(f"{key}[{i}]", v) for i, v in enumerate(value)]
        else:
            continue
        if depth > MAX_DEPTH:
            raise CaseError(f"{str(path)!r}: {key} is nested {depth} tables or arrays deep; "
                            f"a case file nests at most {MAX_DEPTH}")
        # Reversed onto the stack, so that the first too-deep key in the file is named.
        stack.extend((k, v, depth + 1) for k, v in reversed(children))


def load_case(path: str | Path) -> Case:
    """Read and validate a case file.

    Raises
    ------
    CaseError
        If the file cannot be read or parsed, a section or key is unknown,
        missing or of the wrong type, or tables and arrays nest deeper than
        :data:`MAX_DEPTH`; the message names it.
    """
    path = Path(path)
    if os.path.exists(path) and not os.path.isfile(path):  # a FIFO would block the open
        raise CaseError(f"case file {str(path)!r} is {kind_of(os.stat(path).st_mode)}; "
                        "a regular file is needed")
    try:
        with open(path, "rb") as handle:
            raw = tomllib.load(handle)
    except OSError as exc:
        raise CaseError(f"cannot read case file {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case file {str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise CaseError(f"case file {str(path)!r} is not UTF-8 text (TOML)") from None
    except RecursionError:
        # tomllib parses inline arrays and tables recursively: too deep for the
        # stack is too deep for a case, which would be refused below anyway.
        raise CaseError(f"case file {str(path)!r} nests inline arrays or tables too deeply "
                        f"to parse; a case file nests at most {MAX_DEPTH}") from None
    _check_depth(path, raw)
    unknown = sorted(set(raw) - set(SCHEMA) - {"bodies"})
    if unknown:
        raise CaseError(f"{str(path)!r}: unknown sections {unknown}; "
                        f"known: {sorted(SCHEMA) + ['bodies']}")
    if "bodies" in raw:
        return _load_bodies(path, raw)
    values: dict[str, dict[str, Any]] = {}
    for section, table in raw.items():
        if not isinstance(table, dict):
            raise CaseError(f"{str(path)!r}: [{section}] must be a table")
        keys = SCHEMA[section]
        bad = sorted(set(table) - set(keys))
        if bad:
            raise CaseError(f"{str(path)!r}: unknown keys in [{section}]: {bad}; known: {sorted(keys)}")
        try:
            values[section] = {k: keys[k](f"[{section}] {k}", v) for k, v in table.items()}
        except CaseError as exc:
            raise CaseError(f"{str(path)!r}: {exc}") from None
    for section, required in _REQUIRED.items():
        if section not in values:
            raise CaseError(f"{str(path)!r}: missing section [{section}]")
        for key in required:
            if key not in values[section]:
                raise CaseError(f"{str(path)!r}: missing key [{section}] {key}")
    net = values["net"]
    if "lattice" in net and "structure" in net:
        raise CaseError(f"{str(path)!r}: [net] takes lattice or structure, not both")
    if "structure" not in net and "spacing" not in net:
        raise CaseError(f"{str(path)!r}: missing key [net] spacing")
    if len(values["domain"]) != 1:
        raise CaseError(
            f"{str(path)!r}: [domain] needs exactly one of {', '.join(DOMAIN_KINDS)}, "
            f"got {sorted(values['domain']) or 'none'}"
        )
    _check_orientation(path, net)
    case = Case(path=path, values=values)
    case.domain()  # a bad shape is named by its [domain] key now, not at fill time
    if "orient" in net or "rotation" in net:
        case.net()  # so is a bad orientation
    return case


def _check_orientation(path: Path, net: dict[str, Any]) -> None:
    if "orient" in net and "rotation" in net:
        raise CaseError(f"{str(path)!r}: [net] takes orient (directions) or rotation (a matrix), "
                        "not both")


def _load_bodies(path: Path, raw: dict[str, Any]) -> Case:
    """Validate a whole case: ``[net]``, ``[bodies.*]``, optional ``[particles]``, ``[output]``."""
    where = str(path)
    clash = sorted({"domain", "material"} & set(raw))
    if clash:
        raise CaseError(f"{where!r}: [bodies] replaces {['[' + c + ']' for c in clash]}; drop them")
    bodies = raw["bodies"]
    if not isinstance(bodies, dict) or not bodies:
        raise CaseError(f"{where!r}: [bodies] needs at least one [bodies.NAME] table")
    values: dict[str, Any] = {}
    for section in ("net", "particles", "output"):
        if section in raw:
            try:
                values[section] = _table(SCHEMA[section])(f"[{section}]", raw[section])
            except CaseError as exc:
                raise CaseError(f"{where!r}: {exc}") from None
    if "net" not in values:
        raise CaseError(f"{where!r}: missing section [net]")
    checked = {}
    for name, table in bodies.items():
        key = f"[bodies.{name}]"
        try:
            # The name becomes the body's, which bodies() checks only at fill time.
            validate_identifier("a body name", name)
        except InputError as exc:
            raise CaseError(f"{where!r}: {key}: {exc}") from None
        try:
            body = _table(BODY, required=("density",))(key, table)
        except CaseError as exc:
            raise CaseError(f"{where!r}: {exc}") from None
        shapes = [k for k in body if k in _SHAPES] + (["walls"] if "walls" in body else [])
        if len(shapes) != 1 or ("walls" in body and len(body["walls"]) != 1):
            raise CaseError(f"{where!r}: {key} needs exactly one of box, sphere, cylinder, "
                            f"walls (one domain), or a mesh, union, intersection or difference; "
                            f"got {shapes or 'none'}")
        wall_only = [k for k in _WALL_ONLY if k in body and "walls" not in body]
        if wall_only:
            raise CaseError(f"{where!r}: {key} {wall_only} go with walls only")
        checked[name] = body
    values["bodies"] = checked
    if "structure" not in values["net"] and "spacing" not in values["net"]:
        raise CaseError(f"{where!r}: missing key [net] spacing")
    _check_orientation(path, values["net"])
    case = Case(path=path, values=values)
    for name, table in checked.items():
        case._body_domain(name, table)  # bad shapes are named now, not at fill time
    if "orient" in values["net"] or "rotation" in values["net"]:
        case.net()  # so is a bad orientation
    return case

