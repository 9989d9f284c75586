"""SPH particle sets: fill a domain with a net, or adapt any ``ase.Atoms``.

Units: any consistent system (SI in the examples): lengths in m, densities
in kg/m^3, masses in kg, volumes in m^3.

Kernel support convention
-------------------------
Throughout ase_sph the kernel support radius is ``SUPPORT_FACTOR * h`` with
``SUPPORT_FACTOR = 2``, as in the source text ("weight functions vanish at
distance 2h") and in Monaghan's convention for the cubic spline. Kernels
with another support (issue on kernels) convert to this ``h`` explicitly.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
import numpy as np
from ase import Atoms

from .domains import Box, _vector, validate_domain
from .errors import InputError, validate_positive, validate_positive_int
from .nets import (
    CUSTOM_H_FACTOR,
    nearest_neighbour_distance,
    net_name,
    net_spec,
    validate_net,
    volume_per_particle,
)
from .placement import (
    BYTES_PER_PARTICLE,
    basis_fractions,
    check_commensurate,
    default_origin,
    estimate_count,
    lattice_points,
)

__all__ = [
    "DEFAULT_MAX_PARTICLES",
    "EmptyDomainError",
    "MemoryLimitError",
    "ParticleSet",
    "SUPPORT_FACTOR",
    "Summary",
    "fill",
    "particles_from_atoms",
]

#: Kernel support radius over smoothing length: W(r, h) = 0 for r >= 2h.
SUPPORT_FACTOR = 2.0

#: fill() refuses to make more particles than this unless told otherwise.
DEFAULT_MAX_PARTICLES = 50_000_000


class EmptyDomainError(InputError):
    """The domain holds no lattice point of the net."""


class MemoryLimitError(InputError):
    """The request would make more particles than the caller allowed."""


def _frozen(array: np.ndarray, dtype=np.float64) -> np.ndarray:
    array = np.array(array, dtype=dtype)
    array.flags.writeable = False
    return array


def _uniform(value: float, n: int) -> np.ndarray:
    """A read-only (n,) array of one value that takes 8 bytes, not 8 n."""
    return np.broadcast_to(np.float64(value), (n,))


def _is_uniform(array: np.ndarray) -> bool:
    return array.size > 0 and bool((array == array.flat[0]).all())


@dataclass(frozen=True)
class Summary:
    """Headline numbers of a particle set; ``str()`` reads as text, ``as_dict()`` as JSON."""

    n: int
    lattice: str
    spacing: float
    domain: str
    domain_volume: float | None
    density: float | None
    mass_rule: str
    nominal_mass: float | None
    consistent_mass: float | None
    relative_mass_difference: float | None
    total_mass: float
    h_min: float
    h_max: float
    support_radius: float | None
    net_neighbours_inclusive: int | None
    net_neighbours_strict: int | None

    def as_dict(self) -> dict:
        """Return the summary as plain Python types."""
        return dict(self.__dict__)

    def __str__(self) -> str:
        def num(value, fmt=".6g"):
            return "n/a" if value is None else format(value, fmt)

        h = num(self.h_min) if self.h_min == self.h_max else f"{self.h_min:.6g} .. {self.h_max:.6g}"
        lines = [
            f"particles            {self.n}",
            f"net                  {self.lattice}, spacing {self.spacing:.6g}",
            f"domain               {self.domain}, volume {num(self.domain_volume)}",
            f"density              {num(self.density)}",
            f"nominal mass         {num(self.nominal_mass)}  (rho * V_p)",
            f"consistent mass      {num(self.consistent_mass)}  (rho * V / n)",
            f"relative difference  {num(self.relative_mass_difference, '.3e')}  "
            "(consistent / nominal - 1)",
            f"mass used            {self.mass_rule}, total {self.total_mass:.6g}",
            f"smoothing length h   {h}",
        ]
        if self.support_radius is not None:
            lines.append(
                f"net neighbours       {num(self.net_neighbours_inclusive, 'd')} within "
                f"2h = {self.support_radius:.6g} inclusive, "
                f"{num(self.net_neighbours_strict, 'd')} strictly inside"
            )
        return "\n".join(lines)


@dataclass(frozen=True)
class ParticleSet:
    """An SPH particle set with read-only arrays.

    Attributes
    ----------
    positions : (n, 3) float64
        Particle positions (length unit).
    masses : (n,) float64
        Particle masses (mass unit).
    h : (n,) float64
        Smoothing lengths (length unit); kernel support is ``support_factor * h``.
    density : (n,) float64
        Material density at each particle (mass / length**3).
    volumes : (n,) float64
        ``masses / density`` (length**3).
    lattice : str
        Net name (``'fcc'``, ..., ``'custom'``) or ``'atoms'`` for a finite cluster.
    spacing : float
        Nearest-neighbour distance of the net (length unit).
    domain : str
        Description of the filled domain.
    domain_volume : float or None
        Exact volume V of the domain, where known.
    nominal_mass, consistent_mass : float or None
        ``rho * V_p`` and ``rho * V / n``; both kept whichever was used.
    mass_rule : str
        ``'consistent'``, ``'nominal'`` or ``'given'``.
    support_factor : float
        Kernel support radius over h (2).
    net_cell, net_basis : (3, 3) and (s, 3) float64, or None
        The net that made the set, so that its infinite shells are known.
    cell : (3, 3) float64 or None
        Periodic cell of a periodic set; None for a finite set.
    """

    positions: np.ndarray
    masses: np.ndarray
    h: np.ndarray
    density: np.ndarray
    volumes: np.ndarray
    lattice: str = "custom"
    spacing: float = float("nan")
    domain: str = "unknown"
    domain_volume: float | None = None
    nominal_mass: float | None = None
    consistent_mass: float | None = None
    mass_rule: str = "given"
    support_factor: float = SUPPORT_FACTOR
    net_cell: np.ndarray | None = None
    net_basis: np.ndarray | None = None
    cell: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        positions = np.asarray(self.positions, dtype=np.float64)
        if positions.ndim != 2 or positions.shape[1] != 3:
            raise InputError(f"positions must be (n, 3), got shape {positions.shape}")
        n = positions.shape[0]
        object.__setattr__(self, "positions", _readonly_view(positions))
        for name in ("masses", "h", "density", "volumes"):
            array = np.asarray(getattr(self, name), dtype=np.float64)
            if array.shape != (n,):
                raise InputError(f"{name} must have shape ({n},), got {array.shape}")
            object.__setattr__(self, name, _readonly_view(array))
        for name in ("net_cell", "net_basis", "cell"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, _frozen(value))

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    @property
    def n(self) -> int:
        """Number of particles."""
        return len(self)

    @property
    def periodic(self) -> bool:
        """True when the set is one cell of a periodic system."""
        return self.cell is not None

    @property
    def total_mass(self) -> float:
        """Sum of the masses (mass unit)."""
        return float(self.masses.sum())

    @property
    def relative_mass_difference(self) -> float | None:
        """``consistent_mass / nominal_mass - 1``, where both are known."""
        if self.nominal_mass is None or self.consistent_mass is None:
            return None
        return self.consistent_mass / self.nominal_mass - 1.0

    @property
    def support_radius(self) -> np.ndarray:
        """Kernel support radius of each particle, ``support_factor * h``, (n,)."""
        return self.support_factor * self.h

    def net(self) -> Atoms | None:
        """Return the net that made the set, as a periodic ``Atoms``, if known."""
        if self.net_cell is None or self.net_basis is None:
            return None
        return Atoms(
            numbers=np.zeros(len(self.net_basis), dtype=int),
            scaled_positions=self.net_basis,
            cell=self.net_cell,
            pbc=True,
        )

    def summary(self) -> Summary:
        """Return the headline numbers, with the net's neighbour counts within 2h."""
        from .shells import neighbour_shells

        net = self.net()
        support = inclusive = strict = None
        if net is not None and len(self) and _is_uniform(np.asarray(self.h)):
            support = float(self.support_factor * self.h[0])
            table = neighbour_shells(net, r_max=support)
            inclusive = table.count_within_radius(support) if table.uniform else None
            strict = (
                table.count_within_radius(support, inclusive=False) if table.uniform else None
            )
        density = float(self.density[0]) if len(self) and _is_uniform(self.density) else None
        return Summary(
            n=len(self),
            lattice=self.lattice,
            spacing=self.spacing,
            domain=self.domain,
            domain_volume=self.domain_volume,
            density=density,
            mass_rule=self.mass_rule,
            nominal_mass=self.nominal_mass,
            consistent_mass=self.consistent_mass,
            relative_mass_difference=self.relative_mass_difference,
            total_mass=self.total_mass,
            h_min=float(self.h.min()) if len(self) else float("nan"),
            h_max=float(self.h.max()) if len(self) else float("nan"),
            support_radius=support,
            net_neighbours_inclusive=inclusive,
            net_neighbours_strict=strict,
        )

    def __repr__(self) -> str:
        return (
            f"ParticleSet(n={len(self)}, lattice={self.lattice!r}, spacing={self.spacing:.6g}, "
            f"domain={self.domain}, mass_rule={self.mass_rule!r})"
        )

    # --- the ASE adapter -------------------------------------------------

    def metadata(self) -> dict:
        """The set's metadata as ``sph_*`` keys: numbers, strings and flat arrays.

        Every uniform per-particle quantity is included at full precision
        (``sph_mass``, ``sph_h_value``, ``sph_rho_value``, ``sph_volume_value``),
        so that a format that rounds the columns loses nothing. Unknown
        values are left out.
        """
        info = {
            "sph_lattice": self.lattice,
            "sph_spacing": self.spacing,
            "sph_domain": self.domain,
            "sph_mass_rule": self.mass_rule,
            "sph_support_factor": self.support_factor,
            "sph_domain_volume": self.domain_volume,
            "sph_nominal_mass": self.nominal_mass,
            "sph_consistent_mass": self.consistent_mass,
            "sph_net_cell": None if self.net_cell is None else self.net_cell.reshape(-1),
            "sph_net_basis": None if self.net_basis is None else self.net_basis.reshape(-1),
            "sph_cell": None if self.cell is None else self.cell.reshape(-1),
        }
        for key, name in _UNIFORM_KEYS.items():
            array = getattr(self, name)
            if len(self) and _is_uniform(array):
                info[key] = float(array[0])
        return {k: v for k, v in info.items() if v is not None}

    @classmethod
    def from_columns(
        cls,
        *,
        positions: np.ndarray,
        masses: np.ndarray,
        h: np.ndarray,
        density: np.ndarray,
        volumes: np.ndarray | None = None,
        metadata: dict | None = None,
    ) -> "ParticleSet":
        """Build a set from per-particle columns and :meth:`metadata`.

        Uniform quantities in ``metadata`` replace their column where the
        column agrees with them to the precision of an 8-decimal text
        format, so that rounding in a file is undone.

        Raises
        ------
        InputError
            If a column is not finite or the shapes disagree.
        """
        info = dict(metadata or {})
        values = {"masses": masses, "h": h, "density": density}
        values["volumes"] = volumes if volumes is not None else np.asarray(masses) / np.asarray(density)
        values = {name: np.asarray(v, dtype=np.float64) for name, v in values.items()}
        for key, name in _UNIFORM_KEYS.items():
            if key in info:
                values[name] = _restore_uniform(values[name], float(info[key]))
        for name, array in {"positions": positions, **values}.items():
            if not np.isfinite(np.asarray(array, dtype=np.float64)).all():
                raise InputError(f"particle {name} must be finite numbers")
        net_cell, net_basis, cell = (info.get(k) for k in ("sph_net_cell", "sph_net_basis", "sph_cell"))
        return cls(
            positions=positions,
            lattice=str(info.get("sph_lattice", "atoms")),
            spacing=float(info.get("sph_spacing", float("nan"))),
            domain=str(info.get("sph_domain", "unknown")),
            domain_volume=_optional_float(info.get("sph_domain_volume")),
            nominal_mass=_optional_float(info.get("sph_nominal_mass")),
            consistent_mass=_optional_float(info.get("sph_consistent_mass")),
            mass_rule=str(info.get("sph_mass_rule", "given")),
            support_factor=float(info.get("sph_support_factor", SUPPORT_FACTOR)),
            net_cell=None if net_cell is None else np.reshape(net_cell, (3, 3)),
            net_basis=None if net_basis is None else np.reshape(net_basis, (-1, 3)),
            cell=None if cell is None else np.reshape(cell, (3, 3)),
            **values,
        )

    def to_atoms(self) -> Atoms:
        """Return an ``ase.Atoms`` holding the set.

        Masses go to ``Atoms.masses``; ``sph_h``, ``sph_rho`` and
        ``sph_volume`` to ``Atoms.arrays``; :meth:`metadata` to ``Atoms.info``.
        ASE's extxyz writer keeps 8 decimal places of each per-particle
        value; :meth:`from_atoms` restores uniform quantities from ``info``.
        """
        atoms = Atoms(
            numbers=np.zeros(len(self), dtype=int),
            positions=np.array(self.positions),
            pbc=self.periodic,
            cell=self.cell if self.periodic else None,
        )
        atoms.set_masses(np.array(self.masses))
        for key, array in _ARRAY_KEYS.items():
            atoms.set_array(key, np.array(getattr(self, array)))
        info = self.metadata()
        info.pop("sph_cell", None)  # the Atoms' own cell and pbc carry it
        atoms.info.update(info)
        return atoms

    @classmethod
    def from_atoms(cls, atoms: Atoms) -> "ParticleSet":
        """Read a set written by :meth:`to_atoms` (directly or through a file).

        Raises
        ------
        InputError
            If ``atoms`` lacks the SPH arrays or they are not finite.
        """
        if not isinstance(atoms, Atoms):
            raise InputError(f"from_atoms needs an ase.Atoms, got {type(atoms).__name__}")
        missing = [key for key in _ARRAY_KEYS if key not in atoms.arrays]
        if missing:
            raise InputError(
                f"these Atoms are not an ase_sph particle set: missing arrays {missing}"
            )
        info = {k: v for k, v in atoms.info.items() if k != "sph_cell"}
        if atoms.pbc.all():
            info["sph_cell"] = np.array(atoms.cell[:]).reshape(-1)
        return cls.from_columns(
            positions=atoms.positions,
            masses=atoms.get_masses(),
            h=atoms.arrays["sph_h"],
            density=atoms.arrays["sph_rho"],
            volumes=atoms.arrays["sph_volume"],
            metadata=info,
        )

    def write(self, path: str | os.PathLike, format: str | None = None, *, force: bool = False) -> list:
        """Write the set atomically; return the files written (see :func:`ase_sph.io.formats.write`)."""
        from .io.formats import write

        return write(self, path, format=format, force=force)

    @classmethod
    def read(cls, path: str | os.PathLike, format: str | None = None) -> "ParticleSet":
        """Read a set; see :func:`ase_sph.io.formats.read`."""
        from .io.formats import read

        return read(path, format=format)


_ARRAY_KEYS = {"sph_h": "h", "sph_rho": "density", "sph_volume": "volumes"}
_UNIFORM_KEYS = {
    "sph_mass": "masses",
    "sph_h_value": "h",
    "sph_rho_value": "density",
    "sph_volume_value": "volumes",
}


def _readonly_view(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


def _optional_float(value) -> float | None:
    return None if value is None else float(value)


def _restore_uniform(array: np.ndarray, value: float) -> np.ndarray:
    """Take the full-precision value where the file's rounded copy agrees with it."""
    # extxyz writes '%16.8f': up to 5e-9 absolute rounding.
    if np.all(np.abs(np.asarray(array) - value) <= 5.000001e-9 + 1e-12 * abs(value)):
        return _uniform(value, np.asarray(array).shape[0])
    return np.asarray(array)


# --- masses and smoothing lengths ----------------------------------------

_MASS_RULES: dict[str, str] = {
    "consistent": "rho * V / n, V the domain's exact volume",
    "nominal": "rho * V_p, V_p the net's volume per particle",
}


def _validate_mass_rule(mass: object) -> str:
    if not isinstance(mass, str) or mass not in _MASS_RULES:
        raise InputError(
            f"mass must be one of {', '.join(map(repr, _MASS_RULES))}, got {mass!r}"
        )
    return mass


def _smoothing_length(
    nn: float, default_factor: float, h: float | None, h_factor: float | None
) -> float:
    """An explicit h wins; else h_factor times nn; else the net's default factor."""
    if h is not None:
        return validate_positive("h", h)
    if h_factor is not None:
        return validate_positive("h_factor", h_factor) * nn
    return default_factor * nn


def _default_h_factor(net: Atoms) -> float:
    name = net_name(net)
    return net_spec(name).h_factor if name != "custom" else CUSTOM_H_FACTOR


# --- fill ------------------------------------------------------------------


def fill(
    domain: object,
    net: Atoms,
    *,
    density: float,
    mass: str = "consistent",
    h: float | None = None,
    h_factor: float | None = None,
    origin: object = None,
    periodic: bool = False,
    max_particles: int = DEFAULT_MAX_PARTICLES,
) -> ParticleSet:
    """Fill a domain with the lattice points of a net.

    Parameters
    ----------
    domain : Domain
        :class:`~ase_sph.domains.Box`, :class:`~ase_sph.domains.Sphere`,
        :class:`~ase_sph.domains.Cylinder` or any object with
        ``contains``, ``volume`` and ``bounds``.
    net : ase.Atoms
        Any periodic net (:func:`ase_sph.net` or a user's cell).
    density : float
        Material density rho (mass / length**3).
    mass : {'consistent', 'nominal'}
        ``'consistent'``: every particle gets ``m = rho * V / n`` (V the
        domain's exact volume, n the particle count), so the set holds the
        material's mass exactly. ``'nominal'``: ``m = rho * V_p``. Both
        values are kept in the result either way.
    h : float, optional
        Smoothing length (length unit). Wins over ``h_factor``.
    h_factor : float, optional
        Smoothing length over the net's nearest-neighbour distance. Default:
        1 for fcc and hcp (h = h0, the source), 1.5 for cubic (h = 1.5 c,
        the source's example of 1.25c..1.5c), 1.2 for any other net.
    origin : (3,) float, optional
        Where the net's cell origin goes (length unit). Default: see
        :func:`ase_sph.placement.default_origin`; for a box whose sides are
        whole multiples of an axis-aligned cell, the particles' cells tile
        the box exactly and nominal and consistent masses agree.
    periodic : bool
        Make the set one cell of a periodic system (a Box only, whose edges
        span whole lattice vectors).
    max_particles : int
        Refuse, before allocating, a fill expected to make more particles.

    Returns
    -------
    ParticleSet

    Raises
    ------
    InputError
        For a bad density, h, h_factor, origin, mass rule or domain.
    EmptyDomainError
        If no lattice point lies in the domain.
    MemoryLimitError
        If the expected count exceeds ``max_particles``.
    NetError
        If ``net`` is not a valid periodic net.
    """
    validate_net(net)
    volume, lo, hi = validate_domain(domain)
    density = validate_positive("density", density)
    mass = _validate_mass_rule(mass)
    max_particles = validate_positive_int("max_particles", max_particles)
    nn = nearest_neighbour_distance(net)
    h_value = _smoothing_length(nn, _default_h_factor(net), h, h_factor)
    v_p = volume_per_particle(net)
    if periodic:
        if not isinstance(domain, Box):
            raise InputError(f"periodic=True needs a Box, got {type(domain).__name__}")
        check_commensurate(net, domain)
    expected = estimate_count(volume, v_p)
    if expected > max_particles:
        raise MemoryLimitError(
            f"filling {domain!r} at spacing {nn:.6g} would make about {expected:.3g} "
            f"particles ({expected * BYTES_PER_PARTICLE / 2**30:.3g} GiB of positions), "
            f"above max_particles={max_particles}; pass a larger max_particles"
        )
    origin_vector = default_origin(domain, net) if origin is None else _vector("origin", origin)
    points = lattice_points(net, domain, origin_vector, lo, hi)
    if periodic:
        # Faces are one plane of the periodic system: keep the lower one only.
        points = points[(points < domain.hi).all(axis=1)]
    n = points.shape[0]
    if n == 0:
        raise EmptyDomainError(
            f"{domain!r} (size {' x '.join(f'{x:.6g}' for x in hi - lo)}) holds no particle of the "
            f"{net_name(net)} net at spacing {nn:.6g}; use a smaller spacing or "
            "another origin"
        )
    nominal = density * v_p
    consistent = density * volume / n
    chosen = consistent if mass == "consistent" else nominal
    points.flags.writeable = False
    return ParticleSet(
        positions=points,
        masses=_uniform(chosen, n),
        h=_uniform(h_value, n),
        density=_uniform(density, n),
        volumes=_uniform(chosen / density, n),
        lattice=net_name(net),
        spacing=nn,
        domain=repr(domain),
        domain_volume=volume,
        nominal_mass=nominal,
        consistent_mass=consistent,
        mass_rule=mass,
        net_cell=np.asarray(net.cell[:], dtype=np.float64),
        net_basis=basis_fractions(net),
        cell=np.diag(domain.hi - domain.lo) if periodic else None,
    )


def particles_from_atoms(
    atoms: Atoms,
    *,
    density: float,
    volume: float | None = None,
    h: float | None = None,
    h_factor: float | None = None,
) -> ParticleSet:
    """Turn any ``ase.Atoms`` into an SPH particle set.

    Parameters
    ----------
    atoms : ase.Atoms
        Periodic in all three directions (a unit cell or supercell: the set
        is one cell of a periodic system) or a finite cluster.
    density : float
        Material density rho (mass / length**3).
    volume : float, optional
        Volume the particles represent (length**3). A periodic ``Atoms``
        defaults to its cell volume; a finite cluster needs it.
    h : float, optional
        Smoothing length (length unit); wins over ``h_factor``.
    h_factor : float, optional
        Smoothing length over the nearest-neighbour distance (default: as
        in :func:`fill`; 1.2 for a cluster).

    Raises
    ------
    InputError
        For a bad density, volume or h; for a cluster without ``volume``.
    """
    if not isinstance(atoms, Atoms) or len(atoms) == 0:
        raise InputError("particles_from_atoms needs an ase.Atoms with at least one atom")
    density = validate_positive("density", density)
    n = len(atoms)
    periodic = bool(atoms.pbc.all())
    if periodic:
        validate_net(atoms)
        nn = nearest_neighbour_distance(atoms)
        v_p = volume_per_particle(atoms)
        volume = v_p * n if volume is None else validate_positive("volume", volume)
        nominal = density * v_p
        h_value = _smoothing_length(nn, _default_h_factor(atoms), h, h_factor)
        net_cell, net_basis = np.asarray(atoms.cell[:]), basis_fractions(atoms)
        lattice = net_name(atoms)
    else:
        if volume is None:
            raise InputError(
                f"a finite cluster (pbc={atoms.pbc.tolist()}) has no cell to share among "
                "its particles: pass volume=, the volume the particles represent"
            )
        volume = validate_positive("volume", volume)
        nn = _cluster_spacing(atoms.positions)
        if h is None and not math.isfinite(nn):
            raise InputError("a single-particle cluster has no spacing: pass h=")
        h_value = _smoothing_length(nn, CUSTOM_H_FACTOR, h, h_factor)
        nominal, net_cell, net_basis, lattice = None, None, None, "atoms"
    consistent = density * volume / n
    return ParticleSet(
        positions=np.array(atoms.positions, dtype=np.float64),
        masses=_uniform(consistent, n),
        h=_uniform(h_value, n),
        density=_uniform(density, n),
        volumes=_uniform(consistent / density, n),
        lattice=lattice,
        spacing=nn,
        domain="Atoms cell" if periodic else "cluster",
        domain_volume=volume,
        nominal_mass=nominal,
        consistent_mass=consistent,
        mass_rule="consistent",
        net_cell=net_cell,
        net_basis=net_basis,
        cell=np.array(atoms.cell[:]) if periodic else None,
    )


def _cluster_spacing(positions: np.ndarray) -> float:
    """Smallest pair distance of a finite set (inf for one particle)."""
    if len(positions) < 2:
        return float("inf")
    from scipy.spatial import cKDTree

    distances, _ = cKDTree(positions).query(positions, k=2)
    return float(distances[:, 1].min())
