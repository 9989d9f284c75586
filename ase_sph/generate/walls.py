"""Wall particles cut from the same lattice as the fluid, layers thick.

``walls(domain, net, ...)`` returns the lattice points *outside* a domain and
within a wall thickness of it, on the same net and origin as
``fill(domain, net)`` uses, so that walls and fluid interlock with no gap
and no overlap: a point within ``tol * spacing`` of the boundary belongs to
the fluid (the fill's boundary rule), every other point within the
thickness to the wall.

Units: any consistent system (SI in the examples).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np
from ase import Atoms

from ..domains import AxisBoxDomain, DistanceDomain, GrowableDomain, Grown
from ..domains.growth import checked_open_sides, grown_box, grown_offset
from ..errors import DomainError, EmptyDomainError, InputError
from ..errors import validate_positive, validate_positive_int
from ..kernels import Kernel, get_kernel
from ..particles import ParticleSet, uniform
from ..particles.provenance import Body, Provenance
from ..lattice.shells import DEFAULT_TOL
from .fill import DEFAULT_MAX_PARTICLES, species_column
from .budget import check_count
from .collect import lattice_points
from .request import fill_request


__all__ = ["WallRegion", "walls"]


@dataclass(frozen=True, eq=False)
class WallRegion:
    """The points outside ``inner`` and inside ``outer``: where wall particles go.

    Membership follows the fill's boundary rule: a point within ``eps`` of
    the inner boundary belongs to the fluid, not to the wall; a point within
    ``eps`` of the outer boundary belongs to the wall.

    Attributes
    ----------
    inner : DistanceDomain
        The fluid's domain.
    outer_distance : callable
        Signed distance (negative inside) of the region's outer boundary.
    lo, hi : (3,) float64
        Bounds of the outer boundary (length unit).
    exact_volume : float or None
        The region's exact volume (length unit cubed), where it follows.
    eps : float
        The boundary rule's reach (length unit).
    """

    inner: Any
    outer_distance: Callable[[np.ndarray], np.ndarray]
    lo: np.ndarray
    hi: np.ndarray
    exact_volume: float | None
    eps: float

    @property
    def dim(self) -> int:
        """The fluid domain's dimension: a plane's walls lie in its plane."""
        return int(getattr(self.inner, "dim", 3))

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self.lo, self.hi

    @property
    def volume(self) -> float:
        # validate_domain needs a positive number; the bounding box bounds it.
        return self.exact_volume if self.exact_volume is not None else float(
            np.prod((self.hi - self.lo)[: self.dim]))

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=np.float64)
        beyond_fluid = np.asarray(self.inner.signed_distance(points)) > self.eps
        inside = beyond_fluid & (np.asarray(self.outer_distance(points)) <= self.eps)
        if self.dim == 2:
            # A plane's distances are measured in the plane: keep to the plane.
            inside &= np.abs(points[:, 2] - self.lo[2]) <= self.eps
        return inside


def _outer(domain: object, thickness: float, sides: tuple[str, ...]) -> Grown:
    """The outer boundary: the domain's own grown self where it has one, else an offset.

    An axis box that does not say how it grows grows as a box does
    (square-edged); any other domain by its signed distance.
    """
    if isinstance(domain, GrowableDomain):
        return domain.grown(thickness, sides)
    if isinstance(domain, AxisBoxDomain):
        lo, hi = domain.axis_box()
        return grown_box(lo, hi, getattr(domain, "dim", 3), thickness, sides)
    if not isinstance(domain, DistanceDomain):
        raise DomainError(
            f"walls need the domain's signed distance; {type(domain).__name__} has no "
            "signed_distance()"
        )
    return grown_offset(domain, thickness)


def _normals(domain: Any, points: np.ndarray, step: float) -> np.ndarray:
    """Unit normals into the fluid: minus the gradient of the domain's signed distance."""
    gradient = np.empty_like(points)
    for k in range(3):
        shift = np.zeros(3)
        shift[k] = step
        gradient[:, k] = (np.asarray(domain.signed_distance(points + shift))
                          - np.asarray(domain.signed_distance(points - shift))) / (2 * step)
    norm = np.linalg.norm(gradient, axis=1, keepdims=True)
    # On a medial line (a box corner's diagonal) the gradient still has a length.
    return -gradient / np.where(norm > 0, norm, 1.0)


def _wall_thickness(thickness, n_layers, kern: Kernel, h: float, spacing: float) -> float:
    if thickness is not None and n_layers is not None:
        raise InputError("pass thickness= or n_layers=, not both")
    if thickness is not None:
        return validate_positive("thickness", thickness)
    if n_layers is not None:
        return validate_positive_int("n_layers", n_layers) * spacing
    # Every fluid particle's support reaches at most support * h past the boundary.
    return kern.support * h


def walls(
    domain: object,
    net: Atoms,
    *,
    density: float,
    n_layers: int | None = None,
    thickness: float | None = None,
    open_sides: tuple[str, ...] | str = (),
    kernel: str | Kernel = "cubic_spline",
    h: float | None = None,
    h_factor: float | None = None,
    mass: str = "nominal",
    origin: object = None,
    normals: bool = True,
    name: str = "wall",
    tol: float = DEFAULT_TOL,
    max_particles: int = DEFAULT_MAX_PARTICLES,
) -> ParticleSet:
    """Wall particles around a domain, on the lattice a fill of the domain uses.

    Parameters
    ----------
    domain : Domain
        The fluid's domain; needs ``signed_distance`` (any
        :class:`~ase_sph.domains.DistanceDomain`). A
        :class:`~ase_sph.domains.GrowableDomain` (the shipped shapes but the
        polygon) gives the wall's outer boundary itself, with its sides and
        an exact volume; an axis box grows square-edged; any other domain
        by its signed distance.
    net : ase.Atoms or Net
        The fluid's net.
    density : float
        The wall material's density rho_wall (mass / length**3).
    n_layers : int, optional
        Wall thickness as a number of net spacings (nearest-neighbour
        distances).
    thickness : float, optional
        Wall thickness (length unit). Default: the kernel support
        ``kernel.support * h``, so that the support of every fluid particle
        lies inside fluid or wall.
    open_sides : tuple of str
        Faces left open, from the domain's ``wall_sides``: for a box
        ``'-x'``, ``'+x'``, ... (a tank is a box with ``open_sides=('+z',)``);
        for a cylinder ``'-axis'``, ``'+axis'`` (a pipe has both open).
    kernel : str or Kernel
        Its support sets the default thickness.
    h, h_factor : float, optional
        The particles' smoothing length, as in :func:`ase_sph.fill`.
    mass : {'nominal', 'consistent'}
        ``'nominal'`` (default): ``m = rho_wall * V_p``, the mass most
        solvers' boundary conditions expect. ``'consistent'``: the wall
        region's exact volume shared among its particles (where the domain's
        ``grown`` knows it: boxes, rectangles, spheres, discs and cylinders).
    origin : (3,) float, optional
        The net's origin; default: the one ``fill(domain, net)`` uses.
    normals : bool
        Add a ``normal`` column: unit vectors into the fluid, from the
        gradient of the domain's signed distance.
    name : str
        The body's name in the provenance.
    tol : float
        The boundary rule's tolerance relative to the spacing, as in fill.
    max_particles : int
        Refuse, before allocating, to make more particles.

    Returns
    -------
    ParticleSet
        One body named ``name``, with ``site``, ``cell_index``, (with
        ``normals``) ``normal`` and, for a net with species, ``numbers`` (as
        :func:`~ase_sph.fill` gives them).

    Raises
    ------
    InputError
        For bad parameters, open sides the domain does not have, a
        consistent mass where the wall's volume is not exact, or a domain so
        far from the origin that neighbours would coincide. The net, domain,
        density, mass rule, h, tol and origin are checked first, as
        :func:`ase_sph.fill` checks them.
    DomainError
        For a bad domain, one of another dimension than the net, or one
        with no signed distance.
    NetError
        If ``net`` is not a valid periodic net.
    EmptyDomainError
        If the wall holds no lattice point.
    MemoryLimitError
        If the wall would hold more than ``max_particles`` or the machine's
        memory.

    Warns
    -----
    UserWarning
        When the coordinates leave fewer than 8 significant digits between
        neighbours (a domain far from the origin), as :func:`ase_sph.fill` does.
    """
    # The start of a fill of the fluid's domain: the same net, h and origin as
    # fill(domain, net) derives. No budget there: its quick refusal counts the
    # fluid's volume, not the wall's; the wall's own is checked below.
    request = fill_request(domain, net, density=density, mass=mass, h=h, h_factor=h_factor,
                           origin=origin, tol=tol, max_particles=None)
    max_particles = validate_positive_int("max_particles", max_particles)
    atoms, net_value, density, h_value = request.atoms, request.net, request.density, request.h
    mass, eps, origin_vector = request.mass_rule, request.setup.eps, request.setup.origin
    spacing = net_value.spacing
    kern = get_kernel(kernel)
    wall = _wall_thickness(thickness, n_layers, kern, h_value, spacing)
    sides = checked_open_sides(domain, open_sides)
    grown = _outer(domain, wall, sides)
    outer, lo, hi, exact = grown.signed_distance, grown.lo, grown.hi, grown.shell_volume
    if mass == "consistent" and exact is None:
        raise InputError(f"the wall around {type(domain).__name__} has no exact volume; "
                         "use mass='nominal'")
    region = WallRegion(domain, outer, np.asarray(lo), np.asarray(hi), exact, eps)
    what = f"walls of thickness {wall:.6g} around {domain!r}"
    v_p = net_value.volume_per_particle
    check_count(region.volume / v_p, max_particles, what, exact=False)
    points = lattice_points(atoms, region, origin_vector, region.lo - eps, region.hi + eps,
                            eps=eps, max_particles=max_particles, what=what)
    n = len(points.positions)
    if n == 0:
        raise EmptyDomainError(f"{what} holds no particle of the {net_value.name} net")
    # The wall's own masses, not request.masses(): its volume is the region's,
    # not the fluid domain's.
    nominal = density * v_p
    consistent = density * exact / n if exact is not None else None
    chosen = nominal if mass == "nominal" else float(consistent)  # type: ignore[arg-type]
    columns: dict[str, Any] = {
        "positions": points.positions, "masses": uniform(chosen, n), "h": uniform(h_value, n),
        "rho": uniform(density, n), "volume": uniform(chosen / density, n),
        "site": points.site, "cell_index": points.cell_index,
    }
    numbers = species_column(atoms.numbers, points.site, n)
    if numbers is not None:
        columns["numbers"] = numbers
    if normals:
        columns["normal"] = _normals(domain, points.positions, 1e-3 * spacing)
    body = Body(
        # The region is described in words only: no spec rebuilds it from a file.
        name=name, net=net_value, domain=region, domain_spec=None,
        domain_text=f"wall of {wall:.6g} around {domain!r}"
                    + (f", open {', '.join(sides)}" if sides else ""),
        domain_volume=exact, origin=origin_vector, density=density, mass_rule=mass,
        nominal_mass=nominal, consistent_mass=consistent,
    )
    return ParticleSet(columns, provenance=Provenance((body,)))
