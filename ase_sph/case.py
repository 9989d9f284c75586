"""Case files: a particle set described in one TOML file kept with the simulation.

Example (lengths in m, density in kg/m^3)::

    [net]
    lattice = "fcc"          # or structure = "cell.cif" (scaled to the
    spacing = 0.001          # spacing; without one it keeps its own size)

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
    path = "block.extxyz"    # relative to the case file
    format = "extxyz"
    force = false

A whole case replaces ``[domain]`` and ``[material]`` with named bodies
(type 0, 1, ... in the order written), all on the one net and origin::

    [bodies.fluid]
    box = [0, 0, 0, 0.03, 0.02, 0.016]    # or sphere, cylinder
    density = 1000
    velocity = [0, 0, 0]                  # optional: internal_energy, mass, h, h_factor
    hydrostatic = { c0 = 20, surface = 0.016 }   # optional: g, gamma

    [bodies.wall]
    walls = { box = [0, 0, 0, 0.03, 0.02, 0.03] }  # the domain the walls surround
    open_sides = ["+z"]                   # optional: n_layers or thickness, mass, normals
    density = 1000

The shared origin is ``[particles] origin`` when given, else the one a fill
of the first walled domain uses (else of the first body's domain), so that
fluid and walls interlock.

Read with the standard library's ``tomllib``; every error names the key.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ase import Atoms

from .domains import from_flat
from .errors import CaseError, InputError
from .generate.fill import DEFAULT_MAX_PARTICLES, fill
from .particles import ParticleSet

__all__ = ["Case", "CaseError", "load_case"]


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


# Every key a case file may hold: section -> key -> check.
SCHEMA: dict[str, dict[str, Callable[[str, Any], Any]]] = {
    "net": {"lattice": _string, "structure": _string, "spacing": _positive},
    "domain": {"box": _numbers(6), "sphere": _numbers(4), "cylinder": _numbers(8)},
    "material": {"density": _positive},
    "particles": {"mass": _mass_rule, "h": _positive, "h_factor": _positive, "origin": _numbers(3),
                  "periodic": _boolean, "max_particles": _integer},
    "output": {"path": _string, "format": _string, "force": _boolean},
}
_REQUIRED = {"net": (), "domain": (), "material": ("density",)}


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


_SHAPES = dict(SCHEMA["domain"])
#: The keys of one body: a shape (or the shape its walls surround) and its material.
BODY: dict[str, Callable[[str, Any], Any]] = {
    **_SHAPES,
    "walls": _table(_SHAPES),
    "open_sides": _strings, "n_layers": _integer, "thickness": _positive, "normals": _boolean,
    "density": _positive, "mass": _string, "h": _positive, "h_factor": _positive,
    "velocity": _numbers(3), "internal_energy": _number,
    "hydrostatic": _table({"c0": _positive, "surface": _number, "g": _positive,
                           "gamma": _positive}, required=("c0", "surface")),
}
_WALL_ONLY = ("open_sides", "n_layers", "thickness", "normals")


@dataclass(frozen=True)
class Case:
    """A validated case file."""

    path: Path
    values: dict[str, dict[str, Any]] = field(repr=False)

    def get(self, section: str, key: str, default: Any = None) -> Any:
        return self.values.get(section, {}).get(key, default)

    def net(self) -> Atoms:
        """Build the net the case names."""
        from .nets import net, read_net

        structure = self.get("net", "structure")
        if structure is not None:
            try:
                return net(read_net(self.path.parent / structure),
                           spacing=self.get("net", "spacing"))
            except InputError as exc:
                raise CaseError(f"{str(self.path)!r}: [net] structure: {exc}") from None
        try:
            return net(self.get("net", "lattice", "fcc"), spacing=self.get("net", "spacing"))
        except InputError as exc:
            raise CaseError(f"{str(self.path)!r}: [net] lattice: {exc}") from None

    def domain(self):
        """Build the domain the case names."""
        return self._shape("[domain]", self.values["domain"])

    def _shape(self, where: str, table: dict[str, Any]):
        (kind, value), = ((k, v) for k, v in table.items() if k in _SHAPES)
        try:
            return from_flat(kind, value)
        except InputError as exc:
            raise CaseError(f"{str(self.path)!r}: {where} {kind}: {exc}") from None

    @property
    def bodies(self) -> dict[str, dict[str, Any]]:
        """The ``[bodies.NAME]`` tables, in the order written (empty for a one-domain case)."""
        return self.values.get("bodies", {})

    def _body_domain(self, name: str, table: dict[str, Any]):
        if "walls" in table:
            return self._shape(f"[bodies.{name}] walls", table["walls"])
        return self._shape(f"[bodies.{name}]", table)

    def _shared_origin(self, net: Atoms):
        from .generate.placement import default_origin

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

    @property
    def output(self) -> Path | None:
        path = self.get("output", "path")
        return None if path is None else self.path.parent / path

    def fill(self) -> ParticleSet:
        """Fill the case's domain with its net, or make every body of a whole case."""
        if self.bodies:
            return self._fill_bodies()
        return fill(
            self.domain(),
            self.net(),
            density=self.get("material", "density"),
            mass=self.get("particles", "mass", "consistent"),
            h=self.get("particles", "h"),
            h_factor=self.get("particles", "h_factor"),
            origin=self.get("particles", "origin"),
            periodic=self.get("particles", "periodic", False),
            max_particles=self.get("particles", "max_particles", DEFAULT_MAX_PARTICLES),
        )


def load_case(path: str | Path) -> Case:
    """Read and validate a case file.

    Raises
    ------
    CaseError
        If the file cannot be read or parsed, or a section or key is unknown,
        missing or of the wrong type; the message names it.
    """
    path = Path(path)
    try:
        with open(path, "rb") as handle:
            raw = tomllib.load(handle)
    except OSError as exc:
        raise CaseError(f"cannot read case file {str(path)!r}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"case file {str(path)!r} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise CaseError(f"case file {str(path)!r} is not UTF-8 text (TOML)") from None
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
        values[section] = {k: keys[k](f"[{section}] {k}", v) for k, v in table.items()}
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
            f"{str(path)!r}: [domain] needs exactly one of box, sphere, cylinder, "
            f"got {sorted(values['domain']) or 'none'}"
        )
    case = Case(path=path, values=values)
    case.domain()  # a bad shape is named by its [domain] key now, not at fill time
    return case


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
            values[section] = _table(SCHEMA[section])(f"[{section}]", raw[section])
    if "net" not in values:
        raise CaseError(f"{where!r}: missing section [net]")
    checked = {}
    for name, table in bodies.items():
        key = f"[bodies.{name}]"
        try:
            body = _table(BODY, required=("density",))(key, table)
        except CaseError as exc:
            raise CaseError(f"{where!r}: {exc}") from None
        shapes = [k for k in body if k in _SHAPES] + (["walls"] if "walls" in body else [])
        if len(shapes) != 1 or ("walls" in body and len(body["walls"]) != 1):
            raise CaseError(f"{where!r}: {key} needs exactly one of box, sphere, cylinder, "
                            f"walls (one shape), got {shapes or 'none'}")
        wall_only = [k for k in _WALL_ONLY if k in body and "walls" not in body]
        if wall_only:
            raise CaseError(f"{where!r}: {key} {wall_only} go with walls only")
        checked[name] = body
    values["bodies"] = checked
    if "structure" not in values["net"] and "spacing" not in values["net"]:
        raise CaseError(f"{where!r}: missing key [net] spacing")
    case = Case(path=path, values=values)
    for name, table in checked.items():
        case._body_domain(name, table)  # bad shapes are named now, not at fill time
    return case

