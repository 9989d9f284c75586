"""Fill a domain with a net, or adapt any ``ase.Atoms``: masses, h and provenance.

Units: any consistent system (SI in the examples): lengths in m, densities
in kg/m^3, masses in kg, volumes in m^3. A two-dimensional fill (a 2D net in
a 2D domain) has areas in m^2 for volumes and masses ``rho * area`` in kg/m,
per unit thickness, as 2D SPH codes take them.
"""

from __future__ import annotations

import math

import numpy as np
from ase import Atoms

from ..errors import EmptyDomainError, InputError, validate_positive
from ..lattice.nets import CUSTOM_H_FACTOR, PLANE_PBC, as_atoms
from ..lattice.shells import DEFAULT_TOL
from ..particles import ParticleSet, uniform
from ..particles.deferred import DeferredColumn, shared
from ..particles.provenance import Body, Net, Provenance
from .collect import KeyMaker, collect_positions
from .plan import plan_from_setup
# default_h_factor is owned by .request; it is named here too, where callers
# of the fill have always found it.
from .request import default_h_factor, fill_request, smoothing_length

__all__ = ["DEFAULT_MAX_PARTICLES", "default_h_factor", "fill", "particles_from_atoms"]

#: fill() refuses to make more particles than this unless told otherwise.
DEFAULT_MAX_PARTICLES = 50_000_000

def varying_species(numbers: np.ndarray) -> bool:
    """Whether the sites (or atoms) of ``numbers`` differ in species, ASE's ``X`` aside."""
    numbers = np.asarray(numbers)
    return bool(numbers.any()) and not bool((numbers == numbers.flat[0]).all())


def species_column(numbers: np.ndarray, site: np.ndarray | None, n: int) -> np.ndarray | None:
    """The ``numbers`` column of ``n`` particles: the species of each one's site.

    ``numbers`` holds the atomic number of each site of the net (of each
    atom, with ``site`` None). None for a net of ASE's placeholder ``X``
    alone (the named nets), which adds no column; one value for every
    particle where every site has the same species (8 bytes, not n).
    """
    numbers = np.asarray(numbers, dtype=np.int8)
    if not numbers.any():
        return None
    if not varying_species(numbers):
        return np.broadcast_to(numbers[:1], (n,))
    return numbers if site is None else numbers[site]


def _key_columns(make_keys: KeyMaker, numbers: np.ndarray, n: int) -> dict[str, object]:
    """``cell_index``, ``site`` and, for a net with species, ``numbers``: made on first read.

    The keys follow from the rows the fill wrote (:mod:`ase_sph.particles.deferred`);
    a net whose sites differ in species reads ``numbers`` from ``site``. A
    path that made its keys with its positions (``make_keys.made``) hands
    them over as they are.
    """
    made = getattr(make_keys, "made", None)
    if made is not None:
        # The path made its keys with its positions: nothing is deferred.
        for array in made:
            array.flags.writeable = False
        cell_index, site = made
        columns: dict[str, object] = {"site": site, "cell_index": cell_index}
    else:
        keys = shared(make_keys)
        columns = {
            "site": DeferredColumn(np.dtype(np.int8), (n,), lambda: keys(1)),
            "cell_index": DeferredColumn(np.dtype(np.int32), (n, 3), lambda: keys(0)),
        }
    species = np.asarray(numbers, dtype=np.int8)
    if varying_species(species):
        # Species that differ by site follow the sites (made with them, if deferred).
        columns["numbers"] = (species[made[1]] if made is not None else
                              DeferredColumn(np.dtype(np.int8), (n,), lambda: species[keys(1)]))
    else:
        numbers_column = species_column(species, None, n)
        if numbers_column is not None:
            columns["numbers"] = numbers_column
    return columns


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
        :class:`~ase_sph.domains.Cylinder`, a mesh, a combination, or any
        object with ``contains``, ``volume`` and ``bounds``
        (:class:`~ase_sph.domains.Domain`); for a two-dimensional net a
        region of the plane z = 0 (``Rectangle``, ``Disc``, ``Polygon``).
    net : ase.Atoms or Net
        Any periodic net (:func:`ase_sph.net` or a user's cell), of the
        domain's dimension.
    density : float
        Material density rho (mass / length**3). In two dimensions the
        masses are ``rho * area``, per unit thickness (mass / length).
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
        :func:`ase_sph.generate.origin.default_origin`; for a box whose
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
        and ``cell_index`` (the integer lattice cell) of every particle, and
        ``numbers`` (the atomic number of its site's species) when the net
        is a structure with species (a CIF read with ASE): the named nets
        are ASE's placeholder ``X`` and add no ``numbers`` column.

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

    Examples
    --------
    A 1 cm cube of water on the cubic net of 1 mm: 1000 particles holding
    exactly rho V.

    >>> from ase_sph import Box, Disc, fill, net
    >>> ps = fill(Box([0, 0, 0], [0.01, 0.01, 0.01]), net("cubic", spacing=1e-3),
    ...           density=1000.0)
    >>> len(ps), round(ps.total_mass, 12), float(ps.h[0])
    (1000, 0.001, 0.0015)

    In the plane, masses are per unit thickness (kg/m here):

    >>> disc = fill(Disc([0, 0], 0.01), net("hexagonal", spacing=1e-3), density=1000.0)
    >>> disc.dim, round(disc.total_mass / (1000.0 * 3.141592653589793e-4), 12)
    (2, 1.0)
    """
    request = fill_request(domain, net, density=density, mass=mass, h=h, h_factor=h_factor,
                           origin=origin, periodic=periodic, tol=tol,
                           max_particles=max_particles)
    setup, net_value = request.setup, request.net
    plan = plan_from_setup(setup)
    positions, make_keys = collect_positions(plan.path, request.max_particles, setup.what)
    n = positions.shape[0]
    if n == 0:
        raise EmptyDomainError(
            f"{domain!r} (size {' x '.join(f'{x:.6g}' for x in setup.hi - setup.lo)}) holds no "
            f"particle of the {net_value.name} net at spacing {net_value.spacing:.6g}; use a "
            "smaller spacing or another origin"
        )
    nominal, consistent = request.masses(n)
    chosen = request.chosen_mass(nominal, consistent)
    positions.flags.writeable = False
    columns = _required_columns(positions, chosen, request.h, request.density, n)
    columns.update(_key_columns(make_keys, request.atoms.numbers, n))
    body = request.body(nominal, consistent)
    return ParticleSet._adopt(columns, cell=setup.cell, provenance=Provenance((body,)))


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

    Returns
    -------
    ParticleSet
        Columns positions, masses, h, rho and volume, and ``numbers`` (the
        atoms' atomic numbers) unless every atom is ASE's placeholder ``X``.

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
    if pbc.any() and not pbc.all() and tuple(pbc.tolist()) != PLANE_PBC:
        raise InputError(
            f"particles_from_atoms takes a cell periodic in all three directions, a plane "
            f"periodic in x and y (pbc (True, True, False)) or a finite cluster (pbc all "
            f"False), got pbc={pbc.tolist()}"
        )
    if not np.isfinite(atoms.positions).all():
        bad = int(np.flatnonzero(~np.isfinite(atoms.positions).all(axis=1))[0])
        raise InputError(f"atom {bad} has a non-finite position {atoms.positions[bad].tolist()}")
    periodic = bool(pbc.any())
    if periodic and not pbc.all() and np.abs(atoms.positions[:, 2]).max() > 0.0:
        raise InputError(
            "a two-dimensional Atoms (pbc (True, True, False)) must lie in the plane z = 0, "
            f"got z up to {float(np.abs(atoms.positions[:, 2]).max())!r}; shift its positions"
        )
    net_value: Net | None = None
    if periodic:
        net_value = Net.from_atoms(as_atoms(atoms))
        nn = net_value.spacing
        v_p = net_value.volume_per_particle
        volume = v_p * n if volume is None else validate_positive("volume", volume)
        nominal: float | None = density * v_p
        h_value = smoothing_length(nn, default_h_factor(net_value), h, h_factor)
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
        h_value = smoothing_length(nn, CUSTOM_H_FACTOR, h, h_factor)
        nominal = None
    consistent = density * volume / n
    columns = _required_columns(np.array(atoms.positions, dtype=np.float64), consistent,
                                h_value, density, n)
    numbers = species_column(atoms.numbers, None, n)
    if numbers is not None:
        columns["numbers"] = numbers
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

