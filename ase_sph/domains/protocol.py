"""What ase_sph asks of a domain, written as protocols.

A domain is anything with ``dim``, ``volume``, ``bounds`` and
``contains(points)`` (:class:`Domain`). Optional capabilities are protocols
of their own; the code asks ``isinstance(domain, RowDomain)``, never for a
concrete class, so a user's shape gains a fast path by offering the method:

- :class:`RowDomain`: ``intervals`` along a lattice row, so that a fill makes
  each row's inside stretch directly instead of filtering a bounding box.
- :class:`InteriorRowDomain`: ``inner_intervals``, a row's stretches inside
  the domain by more than a pad, what a difference may take away (its
  subtrahend's surface stays in it).
- :class:`DistanceDomain`: ``signed_distance`` (negative inside), for walls,
  interior tests and lattice-aware statistics.
- :class:`BandedDistanceDomain`: ``distance_reach``, how far from the
  boundary ``signed_distance`` is measured before it is clipped (a Mesh's
  band); walls offset the distance no further (:func:`distance_reach`).
- :class:`CentredDomain`: a ``center``; a fill puts a particle there.
- :class:`AxisBoxDomain`: the domain *is* an axis-aligned box; fills by an
  axis-aligned cell take exact per-axis ranges, and periodic sets need it.
- :class:`DescribedDomain`: ``spec()``, a JSON-able description from which
  :func:`ase_sph.domains.from_spec` builds the domain again (files keep it).
- :class:`ConvexityDomain`: ``convex``, whether the domain is convex, so
  that combinations know a part holds another where it holds its hull
  (:func:`is_convex` asks it; a domain that does not say is not convex).
- :class:`GrowableDomain`: ``wall_sides`` and ``grown(thickness,
  open_sides)``, the domain grown by a wall (square-edged at a box's faces,
  a cylinder's ends; open sides left where they are) with the wall's exact
  volume, as a :class:`Grown`. Walls around any other domain offset its
  signed distance.

Each capability is a protocol of its own members alone (one method or
property; growing needs two), so that a user's domain need not spell out
``dim`` to gain it.

Lengths in any consistent unit; volumes in that unit cubed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ..errors import DomainError, InputError, validate_positive

__all__ = [
    "AxisBoxDomain",
    "CentredDomain",
    "ConvexityDomain",
    "DescribedDomain",
    "DistanceDomain",
    "Domain",
    "GrowableDomain",
    "Grown",
    "BandedDistanceDomain",
    "InteriorRowDomain",
    "RowDomain",
    "distance_reach",
    "domain_dim",
    "is_convex",
    "validate_domain",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


@runtime_checkable
class Domain(Protocol):
    """What :func:`ase_sph.fill` needs of a domain.

    A user-made domain states its own volume: the mass-consistent mass
    ``rho * V / n`` is only as good as that volume. A domain without a
    ``dim`` is taken to be three-dimensional.
    """

    @property
    def dim(self) -> int:
        """Number of space dimensions: 3, or 2 for a region of the plane z = 0."""
        ...

    @property
    def volume(self) -> float:
        """Exact volume of the domain (length unit cubed; an area for ``dim = 2``)."""
        ...

    @property
    def bounds(self) -> tuple[FloatArray, FloatArray]:
        """Corners ``(lo, hi)`` of an axis-aligned box holding the domain, each (3,)."""
        ...

    def contains(self, points: FloatArray) -> BoolArray:
        """Which of the (n, 3) points lie in the (closed) domain, (n,) bool."""
        ...


@runtime_checkable
class RowDomain(Protocol):
    """A domain that gives the inside stretches of straight rows."""

    def intervals(
        self, origins: FloatArray, direction: FloatArray, pad: float = 0.0
    ) -> tuple[NDArray[np.int64], FloatArray, FloatArray]:
        """Inside stretches of the rows ``origins[i] + t * direction``.

        Parameters
        ----------
        origins : (m, 3) float64
            One point of each row.
        direction : (3,) float64
            The rows' common direction (a lattice vector: not unit length).
        pad : float
            Give the stretches of the domain grown by ``pad`` (length unit),
            so that a row that only grazes the boundary is not missed; fills
            keep points within ``tol * spacing`` of the boundary.

        Returns
        -------
        row : (k,) int64
            Row of each interval; a row may have several (a non-convex shape)
            or none (it misses the domain).
        t_lo, t_hi : (k,) float64
            The row is inside for ``t_lo <= t <= t_hi``. They need only be
            right to within one step of ``t``: ``contains`` has the last word.
        """
        ...


@runtime_checkable
class DistanceDomain(Protocol):
    """A domain that knows the signed distance to its boundary."""

    def signed_distance(self, points: FloatArray) -> FloatArray:
        """Distance of each (n, 3) point to the boundary, negative inside, (n,) float64."""
        ...


@runtime_checkable
class BandedDistanceDomain(Protocol):
    """A distance domain whose ``signed_distance`` is measured within a band only."""

    @property
    def distance_reach(self) -> float:
        """Distance from the boundary (length unit) within which ``signed_distance`` is
        measured; beyond it the answer is ``+-distance_reach``, which says only "at least"."""
        ...


def distance_reach(domain: object) -> float:
    """How far from its boundary ``domain.signed_distance`` may be trusted (length unit).

    ``inf`` unless the domain states a band (:class:`BandedDistanceDomain`).
    """
    if isinstance(domain, BandedDistanceDomain):
        return float(domain.distance_reach)
    return math.inf


@runtime_checkable
class CentredDomain(Protocol):
    """A domain with a centre of symmetry, where a fill puts a particle."""

    @property
    def center(self) -> FloatArray:
        """Centre (3,) float64, length unit."""
        ...


@runtime_checkable
class AxisBoxDomain(Protocol):
    """A domain that is exactly the closed axis-aligned box ``lo <= x <= hi``."""

    def axis_box(self) -> tuple[FloatArray, FloatArray]:
        """Corners ``(lo, hi)``, each (3,) float64; ``contains`` is exactly the box."""
        ...


@runtime_checkable
class DescribedDomain(Protocol):
    """A domain that can describe itself for a file."""

    def spec(self) -> dict[str, Any]:
        """A JSON-able description, ``{"kind": name, ...}`` (see ``from_spec``)."""
        ...


@runtime_checkable
class ConvexityDomain(Protocol):
    """A domain that says whether it is convex."""

    @property
    def convex(self) -> bool:
        """True where every segment between two points of the domain lies in it."""
        ...


@dataclass(frozen=True, eq=False)
class Grown:
    """A domain grown by a wall: the wall's outer boundary and the wall's volume.

    Attributes
    ----------
    signed_distance : callable
        ``signed_distance(points)``: distance of each (n, 3) point to the outer
        boundary, negative inside, (n,) float64 (in the plane for ``dim = 2``).
    lo, hi : (3,) float64
        Corners of an axis-aligned box holding the outer boundary (length unit).
    shell_volume : float or None
        Exact volume between the domain and the outer boundary (length unit
        cubed; an area for ``dim = 2``), None where it is not known exactly.
    """

    signed_distance: Callable[[FloatArray], FloatArray]
    lo: FloatArray
    hi: FloatArray
    shell_volume: float | None


@runtime_checkable
class GrowableDomain(Protocol):
    """A domain that knows its outer boundary once grown by a wall."""

    @property
    def wall_sides(self) -> tuple[str, ...]:
        """Names of the sides a wall may leave open (``'-x'``, ``'+axis'``; may be empty)."""
        ...

    def grown(self, thickness: float, open_sides: tuple[str, ...] = ()) -> Grown:
        """The domain grown by ``thickness`` (length unit) except at ``open_sides``.

        Raises
        ------
        InputError
            For an open side not in :attr:`wall_sides`.
        """
        ...


def is_convex(domain: object) -> bool:
    """Whether ``domain`` says it is convex (:class:`ConvexityDomain`); False where it does not say."""
    return isinstance(domain, ConvexityDomain) and bool(domain.convex)


def domain_dim(domain: object) -> int:
    """The domain's ``dim``, 3 where it does not say.

    Raises
    ------
    DomainError
        Unless ``dim`` is 2 (a region of the plane z = 0) or 3.
    """
    dim = getattr(domain, "dim", 3)
    if dim not in (2, 3) or isinstance(dim, bool):
        raise DomainError(f"a domain's dim must be 2 (a region of the plane z = 0) or 3, "
                          f"got dim={dim!r}")
    return int(dim)


def _has_bool(value: object) -> bool:
    # numpy turns [True, False, True] into (1, 0, 1): a slip, not a point.
    try:
        items = np.asarray(value, dtype=object).reshape(-1)
    except (TypeError, ValueError):
        return False
    return any(isinstance(v, (bool, np.bool_)) for v in items)


def vector3(name: str, value: object) -> FloatArray:
    """``value`` as a read-only (3,) float64 of finite numbers (booleans refused).

    Raises
    ------
    DomainError
        Naming ``name`` and the value.
    """
    if _has_bool(value):
        raise DomainError(f"{name} must be three finite numbers, got {value!r}")
    try:
        array = np.array(value, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise DomainError(f"{name} must be three finite numbers, got {value!r}") from None
    if array.shape != (3,) or not np.isfinite(array).all():
        raise DomainError(f"{name} must be three finite numbers, got {value!r}")
    array.flags.writeable = False
    return array



def validate_domain(domain: object) -> tuple[float, FloatArray, FloatArray]:
    """Check a domain and return its volume and bounds.

    Raises
    ------
    DomainError
        If ``domain`` lacks ``contains``, ``volume`` or ``bounds``, they are
        not finite and positive, or its ``dim`` is neither 2 nor 3.
    """
    missing = [name for name in ("contains", "volume", "bounds") if not hasattr(domain, name)]
    if missing:
        raise DomainError(
            f"a domain needs contains(), volume and bounds; {type(domain).__name__} "
            f"lacks {', '.join(missing)}"
        )
    domain_dim(domain)
    try:
        volume = validate_positive("domain volume", getattr(domain, "volume"))
    except InputError as exc:
        raise DomainError(str(exc)) from None
    bounds = getattr(domain, "bounds")
    try:
        lo, hi = bounds
    except (TypeError, ValueError):
        raise DomainError(
            f"{type(domain).__name__}.bounds must be two corners (lo, hi) of 3 numbers each, "
            f"got {bounds!r}"
        ) from None
    lo, hi = vector3("domain bounds lo", lo), vector3("domain bounds hi", hi)
    if not (hi >= lo).all():
        raise DomainError(f"domain bounds need hi >= lo, got lo={lo.tolist()}, hi={hi.tolist()}")
    return volume, lo, hi


# --- capabilities the fill engine's fast paths ask for ----------------------
#
# Added for the engine (ase_sph.generate): a domain that offers one of these
# gets the matching fast path, whatever its class.


@runtime_checkable
class CoredRowDomain(Protocol):
    """A row domain that also names stretches of rows whose every point is inside (Mesh)."""

    @property
    def exact_intervals(self) -> bool:
        """Whether the cores and sure flags are to be trusted (a watertight mesh)."""
        ...

    def intervals_and_cores(self, origins: np.ndarray, direction: np.ndarray,
                            pad: float = 0.0) -> tuple:
        """(intervals, cores, sure): sure (one bool an interval) holds every point within pad."""
        ...


@runtime_checkable
class InteriorRowDomain(Protocol):
    """A row domain that also gives the stretches of its interior: what a difference removes.

    A :class:`~ase_sph.domains.Difference` keeps the boundary of what it
    subtracts, so it may remove from a row only the points inside a
    subtrahend by more than the fill's reach. A row that lies in the
    subtrahend's surface (a lattice plane on a box's face) is inside the
    closed domain along its whole length, yet none of its points is removed:
    the closed domain's :meth:`RowDomain.intervals` cannot say so, these can.
    A subtrahend without them is taken as closed (its surface rows lost).
    """

    def inner_intervals(self, origins: np.ndarray, direction: np.ndarray,
                        pad: float) -> tuple:
        """Stretches ``(row, t_lo, t_hi)`` of the rows in the domain shrunk by ``pad >= 0``.

        Every point of a stretch lies inside the domain by more than ``pad``
        (length unit) but for one step of ``t`` at each end; a row within
        ``pad`` of the boundary all along has none.
        """
        ...


@runtime_checkable
class ExactDistanceDomain(Protocol):
    """A domain whose ``signed_distance`` is the true distance to its boundary.

    It says so with ``signed_distance_is_exact = True``. Lattice statistics
    (:func:`ase_sph.neighbour_counts` with ``method="lattice"``) then trust
    the distance of each neighbour to the boundary.
    """

    signed_distance_is_exact: bool

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        """(n,) float64 distance to the boundary, negative inside (length unit)."""
        ...


@runtime_checkable
class ChordDomain(ExactDistanceDomain, Protocol):
    """A convex shape that cuts lattice rows itself (Box, Sphere, Cylinder, or a user's).

    With ``signed_distance_is_exact`` True, a fill by rows takes its fast
    path: the rows are cut by :meth:`chords`, bounded across by
    :meth:`support`, and only a few candidates at each row's ends are
    tested, the error bounds made with the shape's own part of them.
    """

    def chords(self, origins: np.ndarray, direction: np.ndarray,
               pads: tuple[float, ...]) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per pad, (t_lo, t_hi) (n,) float64: ``origins + t * direction`` in the shape grown by pad.

        ``t_lo > t_hi`` where a line misses; each pad's chord is bit for bit
        the one a single pad gives.
        """
        ...

    def support(self, normal: np.ndarray) -> float:
        """The largest ``dot(x, normal)`` over the shape, ``normal`` a unit vector (length unit)."""
        ...

    def distance_rounding(self, reach: float) -> float:
        """The shape formula's own part of the rounding of a signed distance (length unit).

        ``reach`` is how far one lattice cell reaches; 0.0 where the
        formula adds nothing to rounding of the coordinates (flat faces, a ball).
        """
        ...

    def chord_rounding(self, extent: float) -> float:
        """The curved surface's part of the error of a computed chord end (length unit).

        ``extent`` bounds every coordinate of the fill; 0.0 for flat faces.
        """
        ...
