"""How a particle set was made, as values: the net, the domain, the masses.

:class:`Net` is a frozen value of a periodic net (validated once);
:class:`Body` records one body of a set (the net, the domain object and its
description, the origin, the density, the mass rule and both masses);
:class:`Provenance` holds the bodies of a set. All serialise to plain JSON
so that a set read back from a file knows how it was made.

Units: any consistent system (SI in the examples).
"""

from __future__ import annotations

import json
import math
import threading
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np
from ase import Atoms

from ..errors import NetError
from ..lattice.basis import basis_fractions

__all__ = ["Body", "Net", "Provenance"]


def _frozen(value: object, shape: tuple[int, ...] | None = None) -> np.ndarray:
    array = np.array(value, dtype=np.float64)
    if shape is not None:
        array = array.reshape(shape)
    array.flags.writeable = False
    return array


# Net values of recently seen Atoms, by geometry and labels (oldest dropped first).
_NET_VALUES: dict[tuple, "Net"] = {}
_NET_VALUES_KEPT = 64
_NET_VALUES_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class Net:
    """A periodic net as a value.

    Attributes
    ----------
    name : str
        Registry name (``'fcc'``, ``'hcp'``, ``'cubic'``, ``'bcc'``) when the
        geometry is that net's, else ``'custom'``.
    cell : (3, 3) float64
        Cell vectors as rows (length unit).
    basis : (s, 3) float64
        Fractional coordinates of the basis particles, in [0, 1).
    spacing : float
        Nearest-neighbour distance (length unit).
    dim : int
        Space dimensions: 3, or 2 for a net periodic in its plane only
        (``pbc = (True, True, False)``).
    note : str
        How the net came to be, where it matters (``'structure at its own
        size'``, ``'structure scaled to spacing 0.001'``); empty otherwise.
    """

    name: str
    cell: np.ndarray
    basis: np.ndarray
    spacing: float
    dim: int = 3
    note: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "cell", _frozen(self.cell, (3, 3)))
        object.__setattr__(self, "basis", _frozen(self.basis).reshape(-1, 3))
        if not self.basis.shape[0]:
            raise NetError("a net needs at least one basis particle")
        if self.dim not in (2, 3) or isinstance(self.dim, bool):
            raise NetError(f"a net's dim must be 2 or 3, got {self.dim!r}")

    @classmethod
    def from_atoms(cls, atoms: Atoms) -> "Net":
        """The value of a periodic ``Atoms`` (validated; name from its geometry).

        Raises
        ------
        NetError
            If ``atoms`` is not a valid periodic net.
        """
        from ..lattice.nets import NET_KEY, NOTE_KEY, SPACING_KEY, nearest_neighbour_distance, net_dim, net_name

        # Naming a net compares it with every named net (a few ms): a value
        # is kept for the geometry and labels it was made from.
        key = (cls, np.asarray(atoms.cell[:], dtype=np.float64).tobytes(),
               np.asarray(atoms.positions, dtype=np.float64).tobytes(),
               np.asarray(atoms.numbers).tobytes(), np.asarray(atoms.pbc).tobytes(),
               repr([atoms.info.get(k) for k in (NET_KEY, SPACING_KEY, NOTE_KEY)]))
        known = _NET_VALUES.get(key)
        if known is not None:
            return known
        spacing = nearest_neighbour_distance(atoms)
        value = cls(
            name=net_name(atoms),
            cell=np.asarray(atoms.cell[:], dtype=np.float64),
            basis=basis_fractions(atoms),
            spacing=spacing,
            dim=net_dim(atoms),
            note=str(atoms.info.get(NOTE_KEY, "")),
        )
        with _NET_VALUES_LOCK:
            if len(_NET_VALUES) >= _NET_VALUES_KEPT:
                _NET_VALUES.pop(next(iter(_NET_VALUES)))
            _NET_VALUES[key] = value
        return value

    def to_atoms(self) -> Atoms:
        """The net as a periodic ``Atoms`` (labelled with its name when named)."""
        from ..lattice.nets import NET_KEY, NOTE_KEY, PLANE_PBC, SPACING_KEY

        atoms = Atoms(
            symbols=["X"] * len(self.basis),
            scaled_positions=np.array(self.basis),
            cell=np.array(self.cell),
            pbc=PLANE_PBC if self.dim == 2 else True,
        )
        if self.name != "custom":
            atoms.info[NET_KEY] = self.name
            atoms.info[SPACING_KEY] = float(self.spacing)
        if self.note:
            atoms.info[NOTE_KEY] = self.note
        return atoms

    @property
    def periodic(self) -> tuple[bool, bool, bool]:
        """Which cell vectors repeat: all three, or the first two for ``dim = 2``."""
        return (True, True, self.dim == 3)

    @property
    def volume_per_particle(self) -> float:
        """Cell volume over basis count (length unit cubed); an area for ``dim = 2``."""
        from ..lattice.nets import cell_measure

        return cell_measure(self.cell, self.dim) / len(self.basis)

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "cell": self.cell.tolist(), "basis": self.basis.tolist(),
                "spacing": self.spacing, "dim": self.dim, "note": self.note}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Net":
        return cls(name=str(data["name"]), cell=data["cell"], basis=data["basis"],
                   spacing=float(data["spacing"]), dim=int(data.get("dim", 3)),
                   note=str(data.get("note", "")))

    def __repr__(self) -> str:
        return (f"Net({self.name!r}, spacing={self.spacing:.6g}, "
                f"{len(self.basis)} basis particles)")


MASS_RULES: dict[str, str] = {
    "consistent": "rho * V / n, V the domain's exact volume",
    "nominal": "rho * V_p, V_p the net's volume per particle",
    "given": "masses given by the caller or a file",
}


@dataclass(frozen=True, eq=False)
class Body:
    """One body of a particle set, and how it was made.

    Attributes
    ----------
    name : str
        The body's name (``'fluid'``, ``'wall'``, a user's name; ``'body'``).
    type : int
        Its value in the set's ``type`` column.
    net : Net or None
        The net that made it (None for a finite cluster).
    domain : object or None
        The domain object it was cut from (None when unknown). Read from a
        file, a mesh kept by its file is a
        :class:`~ase_sph.domains.spec.MeshDescription`: reading never opens
        the file it names (see :meth:`Provenance.with_domain`).
    domain_spec : dict or None
        The domain's description (see :func:`ase_sph.domains.from_spec`).
    domain_text : str
        The domain in words (its ``repr``), always kept.
    domain_volume : float or None
        Exact volume of the domain (length unit cubed).
    origin : (3,) float64 or None
        Where the net's cell origin went (length unit).
    density : float or None
        Material density rho (mass / length**3).
    mass_rule : str
        ``'consistent'``, ``'nominal'`` or ``'given'``.
    nominal_mass, consistent_mass : float or None
        ``rho * V_p`` and ``rho * V / n`` (mass unit).
    spacing : float or None
        Smallest pair distance of a body made without a net (a cluster);
        with a net, its ``net.spacing`` is the spacing.
    """

    name: str = "body"
    type: int = 0
    net: Net | None = None
    domain: object | None = field(default=None, repr=False)
    domain_spec: Mapping[str, Any] | None = None
    domain_text: str = "unknown"
    domain_volume: float | None = None
    origin: np.ndarray | None = None
    density: float | None = None
    mass_rule: str = "given"
    nominal_mass: float | None = None
    consistent_mass: float | None = None
    spacing: float | None = None

    def __post_init__(self) -> None:
        if self.origin is not None:
            object.__setattr__(self, "origin", _frozen(self.origin, (3,)))
        if self.domain_spec is not None:
            object.__setattr__(self, "domain_spec", json.loads(json.dumps(self.domain_spec)))

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "type": self.type,
            "net": None if self.net is None else self.net.as_dict(),
            "domain": self.domain_spec,
            "domain_text": self.domain_text,
            "domain_volume": self.domain_volume,
            "origin": None if self.origin is None else self.origin.tolist(),
            "density": self.density,
            "mass_rule": self.mass_rule,
            "nominal_mass": self.nominal_mass,
            "consistent_mass": self.consistent_mass,
            "spacing": self.spacing,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Body":
        from ..domains.spec import from_record

        spec = data.get("domain")
        net = data.get("net")
        text = str(data.get("domain_text", "unknown"))
        return cls(
            name=str(data.get("name", "body")),
            type=int(data.get("type", 0)),
            net=None if net is None else Net.from_dict(net),
            # Never from a file the description names: a mesh stays a description.
            domain=None if spec is None else from_record(spec, text),
            domain_spec=spec,
            domain_text=text,
            domain_volume=_optional_float(data.get("domain_volume")),
            origin=data.get("origin"),
            density=_optional_float(data.get("density")),
            mass_rule=str(data.get("mass_rule", "given")),
            nominal_mass=_optional_float(data.get("nominal_mass")),
            consistent_mass=_optional_float(data.get("consistent_mass")),
            spacing=_optional_float(data.get("spacing")),
        )

    def with_type(self, type: int) -> "Body":
        return replace(self, type=int(type))

    def with_domain(self, domain: object) -> "Body":
        """This body with its domain given again, checked against the one recorded.

        A set read from a file keeps a mesh as a description; the mesh
        itself (``Mesh.from_file(...)``) gives back its geometry, for point
        groups and lattice statistics, once its sha256 is the recorded one.

        Raises
        ------
        DomainError
            If the body recorded no rebuildable description (its domain is
            not a description), or ``domain`` is not the one described.
        """
        from ..errors import DomainError

        verify = getattr(self.domain, "verify", None)
        if not callable(verify):
            raise DomainError(f"body {self.name!r} keeps its domain {self.domain_text}; "
                              "only a domain read as a description is given again")
        return replace(self, domain=verify(domain))


def _optional_float(value: object) -> float | None:
    if value is None:
        return None
    number = float(value)  # type: ignore[arg-type]
    return number if math.isfinite(number) else None


@dataclass(frozen=True, eq=False)
class Provenance:
    """The bodies of a particle set; empty when nothing is known."""

    bodies: tuple[Body, ...] = ()

    @property
    def single(self) -> Body | None:
        """The one body, or None for an empty or several-body provenance."""
        return self.bodies[0] if len(self.bodies) == 1 else None

    @property
    def net_dims(self) -> frozenset[int]:
        """The dimensions of the bodies' nets (empty where no body records a net)."""
        return frozenset(body.net.dim for body in self.bodies if body.net is not None)

    def as_dict(self) -> dict[str, Any]:
        return {"bodies": [b.as_dict() for b in self.bodies]}

    def with_domain(self, domain: object, body: str | None = None) -> "Provenance":
        """The bodies, with the one named (default: the only one) given its domain again.

        See :meth:`Body.with_domain`; e.g. ``ParticleSet(ps.columns,
        cell=ps.cell, provenance=ps.provenance.with_domain(Mesh.from_file(f)))``.

        Raises
        ------
        DomainError
            If there is no such body, or as :meth:`Body.with_domain`.
        """
        from ..errors import DomainError

        names = [b.name for b in self.bodies]
        if body is None and len(self.bodies) != 1:
            raise DomainError(f"name the body to give its domain: the set has bodies {names}")
        index = 0 if body is None else next((k for k, n in enumerate(names) if n == body), -1)
        if index < 0:
            raise DomainError(f"no body {body!r}; the set has bodies {names}")
        bodies = list(self.bodies)
        bodies[index] = bodies[index].with_domain(domain)
        return Provenance(tuple(bodies))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Provenance":
        return cls(tuple(Body.from_dict(b) for b in data.get("bodies", ())))

    def __repr__(self) -> str:
        names = ", ".join(f"{b.name}:{b.type}" for b in self.bodies)
        return f"Provenance({names or 'unknown'})"
