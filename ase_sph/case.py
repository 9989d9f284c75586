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
        (kind, value), = self.values["domain"].items()
        try:
            return from_flat(kind, value)
        except InputError as exc:
            raise CaseError(f"{str(self.path)!r}: [domain] {kind}: {exc}") from None

    @property
    def output(self) -> Path | None:
        path = self.get("output", "path")
        return None if path is None else self.path.parent / path

    def fill(self) -> ParticleSet:
        """Fill the case's domain with its net."""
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
    unknown = sorted(set(raw) - set(SCHEMA))
    if unknown:
        raise CaseError(f"{str(path)!r}: unknown sections {unknown}; known: {sorted(SCHEMA)}")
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
