"""The start of a fill: the user's arguments checked once, for every way of filling.

:func:`ase_sph.fill` (in memory) and :func:`ase_sph.store.fill_to_store`
(chunk by chunk into a store) make the same particles, so they must refuse
the same requests in the same order and derive the same masses, smoothing
length and provenance. :func:`fill_request` is the one place that does it;
:class:`FillRequest` is what it hands over.

Units: any consistent system. Lengths in the unit of the net and domain,
densities in mass / length**3 (mass / length**2 in two dimensions), masses
in the mass unit (per unit thickness in two dimensions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ase import Atoms

from ..domains import describe, validate_domain
from ..errors import InputError, validate_positive, validate_positive_int
from ..kernels import validate_smoothing_length
from ..lattice.nets import CUSTOM_H_FACTOR, as_atoms, net_spec
from ..lattice.shells import DEFAULT_TOL
from ..particles.provenance import Body, Net
from .plan import FillSetup, prepare

__all__ = ["FILL_MASS_RULES", "FillRequest", "default_h_factor", "fill_request",
           "smoothing_length"]

#: The mass rules of a fill: ``m = rho * V / n`` or ``m = rho * V_p``.
FILL_MASS_RULES = ("consistent", "nominal")


def _validate_mass_rule(mass: object) -> str:
    if not isinstance(mass, str) or mass not in FILL_MASS_RULES:
        raise InputError(
            f"mass must be one of {', '.join(map(repr, FILL_MASS_RULES))}, got {mass!r}"
        )
    return mass


def default_h_factor(net: Net) -> float:
    """The smoothing length over the spacing that a net gets by default (dimensionless)."""
    return net_spec(net.name).h_factor if net.name != "custom" else CUSTOM_H_FACTOR


def smoothing_length(
    nn: float, default_factor: float, h: float | None, h_factor: float | None
) -> float:
    """The smoothing length (length unit): an explicit h wins; else h_factor times nn.

    Parameters
    ----------
    nn : float
        The nearest-neighbour distance (length unit).
    default_factor : float
        The factor used when neither ``h`` nor ``h_factor`` is given.
    h, h_factor : float or None
        The caller's smoothing length (length unit) and factor (dimensionless).

    Raises
    ------
    InputError
        If the given ``h`` or ``h_factor`` is not a positive finite number,
        or the smoothing length has no kernel normalisation in float64
        (:func:`ase_sph.kernels.validate_smoothing_length`: ``h=1e308``).
    """
    if h is not None:
        return validate_smoothing_length("h", h)
    if h_factor is not None:
        factor = validate_positive("h_factor", h_factor)
        return validate_smoothing_length(f"h = h_factor * spacing = {factor!r} * {nn!r}",
                                         factor * nn)
    return validate_smoothing_length(f"h = {default_factor!r} * spacing = "
                                     f"{default_factor!r} * {nn!r}", default_factor * nn)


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


@dataclass(frozen=True, eq=False)
class FillRequest:
    """A checked fill request: the geometry and the material of a fill, before any point.

    Attributes
    ----------
    setup : FillSetup
        The checked geometry: net, domain, its volume and bounds, origin,
        tol, periodic cell (:func:`ase_sph.generate.plan.prepare`).
    density : float
        Material density rho (mass / length**3; mass / length**2 in 2D).
    mass_rule : {'consistent', 'nominal'}
        Which of the two masses the particles get.
    h : float
        The particles' smoothing length (length unit).
    max_particles : int or None
        The particle budget, or None for a fill that never holds its
        particles at once (a store written in chunks).
    """

    setup: FillSetup
    density: float
    mass_rule: str
    h: float
    max_particles: int | None

    @property
    def atoms(self) -> Atoms:
        """The net, validated, as a periodic ``Atoms``."""
        return self.setup.atoms

    @property
    def net(self) -> Net:
        """The net's value (cell, basis, spacing)."""
        return self.setup.net

    @property
    def domain(self) -> object:
        """The domain, validated."""
        return self.setup.domain

    def masses(self, n: int) -> tuple[float, float]:
        """Nominal ``rho * V_p`` and consistent ``rho * V / n`` masses of ``n`` particles.

        Raises
        ------
        InputError
            If either is not a positive finite number (an absurd density).
        """
        return _masses(self.density, self.setup.volume, self.net.volume_per_particle, n)

    def chosen_mass(self, nominal: float, consistent: float) -> float:
        """The mass the particles get under :attr:`mass_rule` (mass unit)."""
        return consistent if self.mass_rule == "consistent" else nominal

    def body(self, nominal: float, consistent: float) -> Body:
        """The provenance of the fill's one body, both masses kept."""
        setup = self.setup
        return Body(
            net=setup.net, domain=setup.domain, domain_spec=describe(setup.domain),
            domain_text=repr(setup.domain), domain_volume=setup.volume, origin=setup.origin,
            density=self.density, mass_rule=self.mass_rule, nominal_mass=nominal,
            consistent_mass=consistent,
        )


def fill_request(
    domain: object,
    net: object,
    *,
    density: float,
    mass: str = "consistent",
    h: float | None = None,
    h_factor: float | None = None,
    origin: object = None,
    periodic: bool = False,
    tol: float = DEFAULT_TOL,
    max_particles: int | None = None,
    stacklevel: int = 4,
) -> FillRequest:
    """Check the arguments of :func:`ase_sph.fill` and make its request.

    The checks run in this order, so that a request with two faults names
    the same one whoever fills it: the net, the domain, density, mass rule,
    ``max_particles``, h, then the geometry (:func:`~ase_sph.generate.plan.prepare`:
    dimensions, periodic box, tol, budget from the volume, origin, precision).

    Parameters
    ----------
    domain, net, density, mass, h, h_factor, origin, periodic, tol
        As for :func:`ase_sph.fill`.
    max_particles : int, optional
        Refuse at once a domain whose volume holds more particles; None
        for no budget.
    stacklevel : int
        A precision warning names the caller of the function that calls
        this one (as :func:`warnings.warn` counts, from that function).

    Raises
    ------
    InputError, DomainError, NetError, MemoryLimitError
        As :func:`ase_sph.fill` does, before any point is made.
    """
    atoms = as_atoms(net)
    net_value = Net.from_atoms(atoms)
    validate_domain(domain)
    density = validate_positive("density", density)
    mass = _validate_mass_rule(mass)
    if max_particles is not None:
        max_particles = validate_positive_int("max_particles", max_particles)
    h_value = smoothing_length(net_value.spacing, default_h_factor(net_value), h, h_factor)
    # One more frame between the caller and the warning: this function.
    setup = prepare(domain, atoms, origin=origin, periodic=periodic, tol=tol,
                    max_particles=max_particles, net_value=net_value,
                    stacklevel=stacklevel + 1)
    return FillRequest(setup, density, mass, h_value, max_particles)
