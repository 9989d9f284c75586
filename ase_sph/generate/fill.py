"""Fill a domain with a net, or adapt any ``ase.Atoms``: masses, h and provenance.

Units: any consistent system (SI in the examples): lengths in m, densities
in kg/m^3, masses in kg, volumes in m^3.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from ase import Atoms

from ..domains import AxisBoxDomain, describe, validate_domain
from ..domains.shapes import _vector
from ..errors import EmptyDomainError, InputError
from ..errors import validate_positive, validate_positive_int
from ..nets import CUSTOM_H_FACTOR, as_atoms, nearest_neighbour_distance, net_spec
from ..particles import ParticleSet, uniform
from ..provenance import Body, Net, Provenance
from ..shells import DEFAULT_TOL
from .placement import (
    check_commensurate,
    check_count,
    default_origin,
    estimate_count,
    lattice_points,
)

__all__ = ["DEFAULT_MAX_PARTICLES", "fill", "particles_from_atoms"]

#: fill() refuses to make more particles than this unless told otherwise.
DEFAULT_MAX_PARTICLES = 50_000_000

_FILL_RULES = ("consistent", "nominal")


def _validate_mass_rule(mass: object) -> str:
    if not isinstance(mass, str) or mass not in _FILL_RULES:
        raise InputError(
            f"mass must be one of {', '.join(map(repr, _FILL_RULES))}, got {mass!r}"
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


def default_h_factor(net: Net) -> float:
    """The smoothing length over the spacing that a net gets by default."""
    return net_spec(net.name).h_factor if net.name != "custom" else CUSTOM_H_FACTOR


def _validate_tol(tol: object) -> float:
    tol = validate_positive("tol", tol)
    if tol >= 0.01:
        raise InputError(f"tol must be below 0.01 (relative to the spacing), got {tol!r}")
    return tol


# Digits a float64 holds, and how many must be left between neighbours.
_FLOAT_DIGITS = 15.95
_MIN_DIGITS = 8.0
_REFUSE_DIGITS = 4.0


def _check_precision(lo: np.ndarray, hi: np.ndarray, origin: np.ndarray, spacing: float) -> None:
    """Refuse, or warn, when coordinates are too large for the spacing.

    A coordinate of size X holds float64 positions to about X * 1e-16; with
    spacing s, log10(X / s) of the 16 digits are spent on the offset.
    """
    largest = float(np.abs(np.concatenate([lo, hi, origin])).max())
    if largest == 0.0:
        return
    left = _FLOAT_DIGITS - math.log10(largest / spacing)
    message = (f"coordinates up to {largest:.3g} at spacing {spacing:.3g} leave {left:.1f} "
               "significant digits between neighbours")
    if left < _REFUSE_DIGITS:
        raise InputError(message + "; particles would coincide: move the domain near the origin")
    if left < _MIN_DIGITS:
        warnings.warn(message + " (fewer than 8): shells at exactly 2h become coin tosses; "
                      "move the domain near the origin", stacklevel=3)


def _masses(density: float, volume: float, v_p: float, n: int) -> tuple[float, float]:
    """Nominal and consistent masses, refused unless positive and finite (with their volume)."""
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        nominal = float(np.float64(density) * np.float64(v_p))
        consistent = float(np.float64(density) * np.float64(volume) / n)
    for name, mass in (("nominal", nominal), ("consistent", consistent)):
        per_volume = mass / density if density else 0.0
        if not (math.isfinite(mass) and mass > 0.0 and math.isfinite(per_volume) and per_volume > 0):
            raise InputError(
                f"density={density!r} gives a {name} mass of {mass!r} (volume {volume!r}, "
                f"{n} particles): not a positive finite number"
            )
    return nominal, consistent


def _required_columns(positions, mass: float, h: float, density: float, n: int) -> dict:
    return {
        "positions": positions,
        "masses": uniform(mass, n),
        "h": uniform(h, n),
        "rho": uniform(density, n),
        "volume": uniform(mass / density, n),
    }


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
    tol: float = DEFAULT_TOL,
) -> ParticleSet:
    """Fill a domain with the lattice points of a net.

    Parameters
    ----------
    domain : Domain
        :class:`~ase_sph.domains.Box`, :class:`~ase_sph.domains.Sphere`,
        :class:`~ase_sph.domains.Cylinder` or any object with ``contains``,
        ``volume`` and ``bounds`` (:class:`~ase_sph.domains.Domain`).
    net : ase.Atoms or Net
        Any periodic net (:func:`ase_sph.net` or a user's cell).
    density : float
        Material density rho (mass / length**3).
    mass : {'consistent', 'nominal'}
        ``'consistent'``: every particle gets ``m = rho * V / n`` (V the
        domain's exact volume, n the particle count), so the set holds the
        material's mass exactly. ``'nominal'``: ``m = rho * V_p``. Both
        values are kept in the provenance either way.
    h : float, optional
        Smoothing length (length unit). Wins over ``h_factor``.
    h_factor : float, optional
        Smoothing length over the net's nearest-neighbour distance. Default:
        1 for fcc and hcp (h = h0, the reference text), 1.5 for cubic
        (h = 1.5 c), 1.2 for bcc and any other net.
    origin : (3,) float, optional
        Where the net's cell origin goes (length unit). Default: see
        :func:`ase_sph.generate.placement.default_origin`; for a box whose
        sides are whole multiples of an axis-aligned cell, the particles'
        cells tile the box exactly and nominal and consistent masses agree.
    periodic : bool
        Make the set one cell of a periodic system (an axis-aligned box
        only, whose edges span whole lattice vectors).
    max_particles : int
        Refuse, before allocating, a fill that would make more particles
        (the count is bounded from the lattice rows, not estimated from the
        volume).
    tol : float
        Boundary rule: the domain is closed, and a lattice point within
        ``tol * spacing`` of its boundary lies on it and is kept, so that
        rounding never decides and the count does not depend on where the
        domain sits. The same relative tolerance as the shell tables.

    Returns
    -------
    ParticleSet
        Columns positions, masses, h, rho, volume, ``site`` (the basis site)
        and ``cell_index`` (the integer lattice cell) of every particle.

    Raises
    ------
    InputError
        For a bad density, h, h_factor, origin or mass rule.
    DomainError
        For a bad domain.
    EmptyDomainError
        If no lattice point lies in the domain.
    MemoryLimitError
        If the count exceeds ``max_particles`` or the machine's memory.
    NetError
        If ``net`` is not a valid periodic net.
    """
    atoms = as_atoms(net)
    net_value = Net.from_atoms(atoms)
    volume, lo, hi = validate_domain(domain)
    density = validate_positive("density", density)
    mass = _validate_mass_rule(mass)
    max_particles = validate_positive_int("max_particles", max_particles)
    nn = net_value.spacing
    h_value = _smoothing_length(nn, default_h_factor(net_value), h, h_factor)
    v_p = net_value.volume_per_particle
    if periodic:
        if not isinstance(domain, AxisBoxDomain):
            raise InputError(f"periodic=True needs an axis-aligned box, got {type(domain).__name__}")
        check_commensurate(atoms, domain)
    tol = _validate_tol(tol)
    what = f"filling {domain!r} at spacing {nn:.6g}"
    # A quick refusal from the volume; the lattice rows bound the real count below.
    check_count(estimate_count(volume, v_p), max_particles, what, exact=False)
    origin_vector = default_origin(domain, atoms) if origin is None else _vector("origin", origin)
    _check_precision(lo, hi, origin_vector, nn)
    eps = tol * nn
    points = lattice_points(atoms, domain, origin_vector, lo, hi, eps=eps,
                            max_particles=max_particles, what=what)
    cell = None
    if periodic and isinstance(domain, AxisBoxDomain):
        box_lo, box_hi = (np.asarray(v, dtype=np.float64) for v in domain.axis_box())
        # Faces are one plane of the periodic system: keep the lower one only.
        points = points.select(np.asarray((points.positions < box_hi - eps).all(axis=1)))
        cell = np.diag(box_hi - box_lo)
    n = points.positions.shape[0]
    if n == 0:
        raise EmptyDomainError(
            f"{domain!r} (size {' x '.join(f'{x:.6g}' for x in hi - lo)}) holds no particle of the "
            f"{net_value.name} net at spacing {nn:.6g}; use a smaller spacing or "
            "another origin"
        )
    nominal, consistent = _masses(density, volume, v_p, n)
    chosen = consistent if mass == "consistent" else nominal
    for array in points:
        array.flags.writeable = False
    columns = _required_columns(points.positions, chosen, h_value, density, n)
    columns.update(site=points.site, cell_index=points.cell_index)
    body = Body(
        net=net_value, domain=domain, domain_spec=describe(domain), domain_text=repr(domain),
        domain_volume=volume, origin=origin_vector, density=density, mass_rule=mass,
        nominal_mass=nominal, consistent_mass=consistent,
    )
    return ParticleSet._adopt(columns, cell=cell, provenance=Provenance((body,)))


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
    pbc = np.asarray(atoms.pbc, dtype=bool)
    if pbc.any() and not pbc.all():
        raise InputError(
            f"particles_from_atoms takes a cell periodic in all three directions or a finite "
            f"cluster (pbc all False), got pbc={pbc.tolist()}"
        )
    if not np.isfinite(atoms.positions).all():
        bad = int(np.flatnonzero(~np.isfinite(atoms.positions).all(axis=1))[0])
        raise InputError(f"atom {bad} has a non-finite position {atoms.positions[bad].tolist()}")
    periodic = bool(pbc.all())
    net_value: Net | None = None
    if periodic:
        net_value = Net.from_atoms(as_atoms(atoms))
        nn = net_value.spacing
        v_p = net_value.volume_per_particle
        volume = v_p * n if volume is None else validate_positive("volume", volume)
        nominal: float | None = density * v_p
        h_value = _smoothing_length(nn, default_h_factor(net_value), h, h_factor)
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
        nominal = None
    consistent = density * volume / n
    columns = _required_columns(np.array(atoms.positions, dtype=np.float64), consistent,
                                h_value, density, n)
    body = Body(
        net=net_value, domain_text="Atoms cell" if periodic else "cluster",
        domain_volume=volume, density=density, mass_rule="consistent",
        nominal_mass=nominal, consistent_mass=consistent,
        spacing=None if periodic or not math.isfinite(nn) else nn,
    )
    return ParticleSet._adopt(columns, cell=np.array(atoms.cell[:]) if periodic else None,
                              provenance=Provenance((body,)))


def _cluster_spacing(positions: np.ndarray) -> float:
    """Smallest pair distance of a finite set (inf for one particle).

    Raises
    ------
    InputError
        If two atoms coincide: their smoothing length would be 0.
    """
    if len(positions) < 2:
        return float("inf")
    from scipy.spatial import cKDTree

    distances, neighbours = cKDTree(positions).query(positions, k=2)
    closest = int(np.argmin(distances[:, 1]))
    if distances[closest, 1] == 0.0:
        # Two points at distance 0: either may come first in the query.
        other = next(int(j) for j in neighbours[closest] if j != closest)
        raise InputError(
            f"atoms {closest} and {other} coincide at "
            f"{positions[closest].tolist()}; an SPH set needs distinct positions"
        )
    return float(distances[closest, 1])

